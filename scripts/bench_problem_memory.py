"""Memory of a time-invariant ``LQProblem``: ``create``'s traced peak against the per-step stacks it no longer holds.

Run: ``.venv/bin/python scripts/bench_problem_memory.py [--n 4] [--m 2] [--horizons 10000 100000 1000000]``.
For each horizon ``T`` it prints the :mod:`tracemalloc` peak of :meth:`lqr_gym.problems.LQProblem.create`
(a time-invariant problem with every optional term given) and, as the baseline measured in the same run, the
bytes of its ten stage fields materialised as contiguous ``(T, ...)`` stacks (what the problem stored before
it kept one broadcast stage, issue 11). The peak should not grow with ``T``.
"""

from __future__ import annotations

import argparse
import tracemalloc

import numpy as np

from lqr_gym.problems import LQProblem

STAGE_FIELDS = ("A", "B", "c", "Q", "P", "R", "gx", "gu", "const", "noise_cov")


def build(T: int, n: int, m: int) -> LQProblem:
    """A time-invariant problem with offsets, cross term, linear terms and noise."""
    rng = np.random.default_rng(0)
    return LQProblem.create(
        np.eye(n) + 0.05 * rng.standard_normal((n, n)), rng.standard_normal((n, m)), np.eye(n), np.eye(m),
        horizon=T, P=0.01 * rng.standard_normal((n, m)), gx=rng.standard_normal(n), gu=rng.standard_normal(m),
        const=1.0, offset=rng.standard_normal(n), noise_cov=0.01 * np.eye(n),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=4)
    parser.add_argument("--m", type=int, default=2)
    parser.add_argument("--horizons", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    args = parser.parse_args()
    build(3, args.n, args.m)  # warm-up: imports and caches are not the problem's memory
    print(f"n={args.n}, m={args.m}")
    print(f"{'T':>10} {'create peak':>14} {'materialised stacks':>20} {'ratio':>10}")
    for T in args.horizons:
        tracemalloc.start()
        p = build(T, args.n, args.m)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        stacks = sum(int(np.prod(getattr(p, f).shape)) * 8 for f in STAGE_FIELDS)
        print(f"{T:>10} {peak / 1024:>11.1f} KiB {stacks / 2**20:>16.1f} MiB {stacks / peak:>9.0f}x")


if __name__ == "__main__":
    main()
