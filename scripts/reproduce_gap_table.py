"""Reproduce the README's gap table: RL baselines vs the analytic optimum on the linear tasks (and more).

Runs ``lqr-gym compare`` (:func:`lqr_gym.rl.compare.run_compare`) on LinearPendulum-v0,
StochasticPendulum-v0, Laplacian-v0, SmoothPendulum-v0 and, where they are registered, PendulumSwingUp-v0
and LinearTracking-v0, with the zoo's tuned hyperparameters (``agents/*.yml``) and several seeds, and writes
``results/gap_table/``::

    results.json, results.csv        every row (and per-seed unit results in results.json)
    results.md                       the per-task tables
    learning_curves.png              cost vs timesteps per algorithm, shaded across seeds, J* drawn in
    gap_table.md                     the README's table: best RL baseline per task, within 10% of J* or not
    units/, models/                  per-unit results (resume) and the trained SB3 zips (not committed)

The run resumes: rerun the script after an interruption and finished (task, algorithm, seed) units are
reused. ``--jobs 2`` by default (this 2-core machine); ``--quick`` is a smoke test with tiny budgets.

Usage::

    .venv/bin/python scripts/reproduce_gap_table.py [--out results/gap_table] [--seeds 3] [--jobs 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym

import lqr_gym  # noqa: F401  (registers the tasks)
from lqr_gym.rl.compare import CompareConfig, atomic_write_text, run_compare
from lqr_gym.rl.results import AgentRow, Summary, markdown_tables, render_tables

LINEAR_TASKS = ["LinearPendulum-v0", "StochasticPendulum-v0", "Laplacian-v0", "SmoothPendulum-v0"]
OPTIONAL_TASKS = ["LinearTracking-v0", "PendulumSwingUp-v0"]
ALGOS = {
    # Which baselines run on which task (budgets and hyperparameters: agents/<algo>.yml).
    "LinearPendulum-v0": ["ars", "ppo"],
    "StochasticPendulum-v0": ["ars", "ppo"],
    "Laplacian-v0": ["ars", "ppo"],
    "SmoothPendulum-v0": ["ars", "ppo"],
    "LinearTracking-v0": ["ars", "ppo"],
    "PendulumSwingUp-v0": ["ppo"],
}
TASK_ENV_KWARGS = {
    # The tracking optimum is time-varying: observing t/T lets a stationary learned policy represent it.
    "LinearTracking-v0": {"observe_time": True},
}
THRESHOLD = 0.10


def _verdict_gap(r: AgentRow) -> float | None:
    """The gap the verdict uses: exact (analytic cost of a linear policy) if known, else the paired one."""
    if r.exact_gap is not None:
        return r.exact_gap
    return r.paired_gap if r.paired_gap is not None else r.gap


def _pct(x: float | None) -> str:
    if x is None:
        return "—"
    return f"{100 * x:+.1f}%" if abs(x) < 100 else f"{100 * x:+.1e}%"


def gap_table_markdown(summary: Summary, wall_time: float, seeds: int, episodes: int) -> str:
    """The README's table: per task the best RL baseline, its gaps, and whether it is within 10% of J*."""
    lines = [
        "| task | J* | best RL baseline | J (mean over seeds) [95% CI] | gap | paired gap [95% CI] "
        "| exact gap | within 10%? |",
        "|---|---:|---|---:|---:|---:|---:|:---:|",
    ]
    for ts in summary.tasks:
        rl = [r for r in ts.rows if r.kind == "rl" and _verdict_gap(r) is not None]
        name = ts.title.split("/", 1)[-1]
        if ts.J_star is None:
            lines.append(f"| {name} | — | — | — | — | — | — | no reference |")
            continue
        ref = "" if ts.reference_exact else f" ({ts.reference_label}, not exact)"
        if not rl:
            lines.append(f"| {name} | {ts.J_star:.4g}{ref} | — | — | — | — | — | not run |")
            continue
        best = min(rl, key=lambda r: _verdict_gap(r) or float("inf"))
        g = _verdict_gap(best)
        assert g is not None and best.mean_cost is not None
        ok = "**yes**" if g <= THRESHOLD else f"no ({_pct(g)})"
        ci = f"[{best.ci_low:.4g}, {best.ci_high:.4g}]"
        pci = ("" if best.paired_gap_ci_low is None
               else f" [{_pct(best.paired_gap_ci_low)}, {_pct(best.paired_gap_ci_high)}]")
        lines.append(
            f"| {name} | {ts.J_star:.4g}{ref} | {best.label} ({best.n_seeds} seeds, {best.timesteps:,} steps) "
            f"| {best.mean_cost:.4g} {ci} | {_pct(best.gap)} | {_pct(best.paired_gap)}{pci} "
            f"| {_pct(best.exact_gap)} | {ok} |"
        )
    lines += [
        "",
        f"J = mean over {seeds} training seeds of each seed's mean cost over {episodes} evaluation episodes "
        "(SB3 `evaluate_policy`; the same seeds, initial states and noise for every agent). "
        "gap = (J − J*)/J*. Episode costs are roughly chi-square, so J itself carries a Monte Carlo error of "
        "about ±10% at this N; the **paired gap** (J − J_ref)/J*, with J_ref the exact optimum's cost on the "
        "same episodes, removes most of it, and the **exact gap** is the analytic expected cost of a learned "
        "*linear* policy (ARS) — no simulation. The verdict uses the exact gap where there is one, else the "
        "paired gap. "
        f"Run time: {wall_time / 60:.1f} min wall, `--jobs 2` on a shared 2-core machine "
        "(`scripts/reproduce_gap_table.py`).",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the comparison and write the tables."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="results/gap_table")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--tasks", nargs="+", help="restrict to these tasks")
    parser.add_argument("--quick", action="store_true", help="smoke test: tiny budgets, 1 seed")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)

    tasks = [t for t in LINEAR_TASKS if f"lqr_gym/{t}" in gym.registry]
    tasks += [t for t in OPTIONAL_TASKS if f"lqr_gym/{t}" in gym.registry]
    missing = [t for t in LINEAR_TASKS if t not in tasks]
    if args.tasks:
        tasks = [t for t in tasks if t in args.tasks]
    if missing:
        print(f"not registered (skipped): {', '.join(missing)}", file=sys.stderr)
    start = time.perf_counter()
    seeds = 1 if args.quick else args.seeds
    episodes = 10 if args.quick else args.episodes
    cfg = CompareConfig(
        tasks=tasks, algos=["ars", "ppo"], task_algos={t: ALGOS[t] for t in tasks if t in ALGOS},
        task_env_kwargs={t: TASK_ENV_KWARGS[t] for t in tasks if t in TASK_ENV_KWARGS},
        seeds=list(range(seeds)), episodes=episodes, out=args.out, jobs=args.jobs,
        timesteps=2000 if args.quick else None,
    )
    run = run_compare(cfg, progress=not args.no_progress, print_table=False)
    summary = run.summary
    wall = time.perf_counter() - start
    if run.failed:
        print(f"failed units: {run.failed}", file=sys.stderr)
    out = Path(args.out)
    table = gap_table_markdown(summary, wall, seeds, episodes)
    atomic_write_text(out / "gap_table.md", table + "\n" + markdown_tables(summary))
    from rich.console import Console

    console = Console()
    render_tables(summary, console)
    console.print(table)
    print(f"wrote {out}/gap_table.md, results.json, results.csv, learning_curves.png in {wall / 60:.1f} min")
    return 1 if run.failed else 0


if __name__ == "__main__":
    sys.exit(main())
