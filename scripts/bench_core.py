"""Benchmarks of the LQ core and the linear envs, each as a ratio against a baseline measured in the same run.

Run: ``.venv/bin/python scripts/bench_core.py`` (or ``make bench``). Prints a table and writes
``results/bench_core.json``. Timings are the best of several repeats (the least noisy statistic on a
shared machine); ratios compare two timings taken back to back in this process.

Targets (issues #2 and #10; single-threaded BLAS, set below before NumPy is imported):
- finite-horizon backward pass, LinearPendulum-v0, T=1000: >= 100x a plain per-step NumPy loop of (2.2.11);
- infinite-horizon solve: >= 10x ``scipy.linalg.solve_discrete_are`` for n <= 10, never slower than scipy
  up to n=200, relative DARE residual <= 1e-10;
- one env step through ``gym.make``: >= 2x faster than ``gym.make("Pendulum-v1")``;
- ``gym.make_vec`` at 1024 envs: >= 500x the env-steps/s of ``SyncVectorEnv`` over Pendulum-v1 at 1024.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # single-threaded BLAS (issue #10)
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from functools import partial  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, cast  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402
import scipy.linalg  # noqa: E402

import lqr_gym  # noqa: E402
from lqr_gym import solvers  # noqa: E402
from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv  # noqa: E402

RESULTS = Path(__file__).resolve().parents[1] / "results" / "bench_core.json"


def best_time(fn: Callable[[], object], *, number: int, repeat: int) -> float:
    """Best mean time per call (seconds) over ``repeat`` runs of ``number`` calls."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def plain_riccati_loop(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, T: int) -> list[np.ndarray]:
    """The baseline: (2.2.11) written as a plain per-step NumPy loop (chapter-2.2 form, V_T = 0)."""
    V = np.zeros_like(Q)
    gains = []
    for _ in range(T):
        K = -np.linalg.solve(R + B.T @ V @ B, B.T @ V @ A)
        V = Q + K.T @ R @ K + (A + B @ K).T @ V @ (A + B @ K)
        gains.append(K)
    return gains[::-1]


def bench_backward(repeat: int) -> dict[str, Any]:
    env = gym.make("lqr_gym/LinearPendulum-v0", horizon=1000)
    problem = cast(LinearQuadraticEnv, env.unwrapped).problem
    A, B = problem.A[0], problem.B[0]
    Q, R = problem.Q[0] / 2, problem.R[0] / 2  # back to the chapter-2.2 (standard) form
    ours = best_time(lambda: solvers.solve_lqr(problem), number=20, repeat=repeat)
    base = best_time(lambda: plain_riccati_loop(A, B, Q, R, 1000), number=2, repeat=repeat)
    K_plain = np.array(plain_riccati_loop(A, B, Q, R, 1000))
    err = float(np.abs(solvers.solve_lqr(problem).K - K_plain).max() / np.abs(K_plain).max())
    return {"name": "finite-horizon backward pass, LinearPendulum-v0, T=1000", "ours_s": ours, "baseline_s": base,
            "baseline": "plain per-step NumPy loop of (2.2.11)", "ratio": base / ours, "target": ">= 100x",
            "met": base / ours >= 100, "max_rel_gain_difference": err}


def random_stabilisable(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    m = max(1, n // 3)
    A = rng.standard_normal((n, n)) * (1.05 / np.sqrt(n))
    B = rng.standard_normal((n, m))
    return A, B, np.eye(n), np.eye(m)


def bench_dare(sizes: list[int], repeat: int) -> list[dict[str, Any]]:
    rng = np.random.default_rng(0)
    rows = []
    env = gym.make("lqr_gym/LinearPendulum-v0")
    p = cast(LinearQuadraticEnv, env.unwrapped).problem
    systems = [("LinearPendulum-v0 (n=2)", (p.A[0], p.B[0], p.Q[0] / 2, p.R[0] / 2))]
    systems += [(f"random n={n}", random_stabilisable(n, rng)) for n in sizes]
    for name, (A, B, Q, R) in systems:
        n = A.shape[0]
        number = 200 if n <= 10 else (20 if n <= 50 else 2)
        ours = best_time(partial(solvers.solve_dare, A, B, Q, R), number=number, repeat=repeat)
        ref = best_time(partial(scipy.linalg.solve_discrete_are, A, B, Q, R), number=number, repeat=repeat)
        V, _ = solvers.solve_dare(A, B, Q, R)
        residual = solvers.dare_residual(A, B, Q, R, V)
        ratio = ref / ours
        target = 10.0 if n <= 10 else 1.0
        rows.append({"name": f"infinite-horizon DARE, {name}", "n": n, "ours_s": ours, "baseline_s": ref,
                     "baseline": "scipy.linalg.solve_discrete_are", "ratio": ratio,
                     "target": ">= 10x" if n <= 10 else ">= 1x (never slower than scipy)",
                     "met": bool(ratio >= target and residual <= 1e-10), "relative_residual": residual})
    return rows


def _lqr_actions(env: Any, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The optimal (LQR) policy's actions ``(T, ...)`` over one episode from ``reset(seed=seed)``, and ``x_0``.

    Replaying them after ``reset(options={"x0": x_0})`` IS the optimal closed loop (deterministic task, same
    ``x_0``; no re-seeding of every sub-env): no exits, no clips, and the policy's own cost is not timed (as
    for the baseline's zero action).
    """
    un = env.unwrapped
    K, k, n = un.optimal_solution.K, un.optimal_solution.k, un.problem.n
    obs, _ = env.reset(seed=seed)
    x0 = un.state
    out = []
    for t in range(un.horizon):
        a = (obs[..., :n] @ K[t].T + k[t]).astype(np.float32)
        out.append(a)
        obs, _, term, _, _ = env.step(a)
        assert not np.any(term), "the optimal policy left the region"
    return np.array(out), x0


def bench_env_step(repeat: int) -> dict[str, Any]:
    def stepper(env_id: str) -> Callable[[], object]:
        env = gym.make(env_id)
        # Ours replays its optimal (LQR) closed loop: a zero action would leave the unstable pendulum's
        # divergence region every ~17 steps and time resets. Pendulum-v1 (zero torque) never ends early.
        opts = None
        if env_id.startswith("lqr_gym/"):
            acts, x0 = _lqr_actions(env, seed=0)
            actions, opts = list(acts), {"x0": x0}
        else:
            actions = [np.zeros(env.action_space.shape, dtype=env.action_space.dtype)] * 200
        env.reset(seed=0, options=opts)
        step = env.step
        reset = env.reset
        state = {"t": 0}
        T = len(actions)

        def run() -> None:
            t = state["t"]
            for _ in range(100):
                _, _, term, trunc, _ = step(actions[t])
                t += 1
                if term or trunc or t == T:
                    reset(options=opts)
                    t = 0
            state["t"] = t

        return run

    ours = best_time(stepper("lqr_gym/LinearPendulum-v0"), number=20, repeat=repeat) / 100
    base = best_time(stepper("Pendulum-v1"), number=20, repeat=repeat) / 100
    return {"name": "one env step through gym.make (LinearPendulum-v0, LQR closed loop)", "ours_s": ours,
            "baseline_s": base, "baseline": 'gym.make("Pendulum-v1").step', "ratio": base / ours, "target": ">= 2x",
            "met": base / ours >= 2}


def bench_vector(num_envs: int, repeat: int, *, workload: str = "lqr") -> dict[str, Any]:
    """``workload="lqr"``: our sub-envs replay the optimal closed loop (:func:`_lqr_actions`; no exits, one
    ``reset`` per 200 steps). ``"zero"``: zero actions, which leave the region every ~17 steps, so
    this times mostly exits and partial autoresets; its own row, for information."""
    ours_env = gym.make_vec("lqr_gym/LinearPendulum-v0", num_envs=num_envs)
    base_env = gym.vector.SyncVectorEnv([lambda: gym.make("Pendulum-v1") for _ in range(num_envs)])
    results = {}
    for label, venv in (("ours", ours_env), ("base", base_env)):
        space = venv.action_space
        assert isinstance(space, gym.spaces.Box), "both vector envs have Box action spaces"
        zero = np.zeros(space.shape, dtype=space.dtype)
        actions, opts = None, None
        if label == "ours" and workload == "lqr":
            actions, x0 = _lqr_actions(venv, seed=0)
            opts = {"x0": x0}
        venv.reset(seed=0, options=opts)
        state = {"t": 0}

        def run(venv: Any = venv, zero: np.ndarray = zero, actions: np.ndarray | None = actions,
                state: dict[str, int] = state, opts: dict[str, Any] | None = opts) -> None:
            if actions is None:
                venv.step(zero)
                return
            t = state["t"]
            venv.step(actions[t])
            t += 1
            if t == len(actions):  # every sub-env truncated: start the same closed loop again
                venv.reset(options=opts)
                t = 0
            state["t"] = t

        n_steps = 200 if label == "ours" else 3
        results[label] = best_time(run, number=n_steps, repeat=repeat)
    ours_sps = num_envs / results["ours"]
    base_sps = num_envs / results["base"]
    what = "LQR closed loop" if workload == "lqr" else "zero action: exits every ~17 steps"
    return {"name": f"gym.make_vec at {num_envs} envs (LinearPendulum-v0, {what}), env-steps/s",
            "ours_s": results["ours"], "baseline_s": results["base"],
            "baseline": f"SyncVectorEnv over {num_envs} Pendulum-v1",
            "ours_steps_per_s": ours_sps, "baseline_steps_per_s": base_sps, "ratio": ours_sps / base_sps,
            "target": ">= 500x" if workload == "lqr" else "(info)",
            "met": ours_sps / base_sps >= 500 or workload != "lqr",
            "vector_env_class": type(ours_env).__name__}


def _fmt(seconds: float) -> str:
    return f"{seconds * 1e6:.1f} µs" if seconds < 1e-3 else f"{seconds * 1e3:.2f} ms"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5, help="repeats per timing (best is kept)")
    parser.add_argument("--sizes", default="3,5,10,20,50,100,200", help="random DARE sizes")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",") if s]
    solvers.load_kernels()  # the compiled engine from the first call on (engine="auto" would start in Python)
    warm_env = cast(LinearQuadraticEnv, gym.make("lqr_gym/LinearPendulum-v0").unwrapped)
    warm = solvers.solve_lqr(warm_env.problem)  # load the cached kernels
    del warm
    load_before = os.getloadavg()
    rows = [bench_backward(args.repeat)]
    rows += bench_dare(sizes, args.repeat)
    rows.append(bench_env_step(args.repeat))
    rows.append(bench_vector(1024, args.repeat))
    rows.append(bench_vector(1024, args.repeat, workload="zero"))
    print(f"{'benchmark':<62} {'ours':>11} {'baseline':>11} {'ratio':>8}  target   met")
    for r in rows:
        print(f"{r['name']:<62} {r['ours_s'] * 1e6:>9.1f}us {r['baseline_s'] * 1e6:>9.1f}us {r['ratio']:>7.1f}x "
              f" {r['target']:<8} {'yes' if r['met'] else 'NO'}")
    meta = {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
            "gymnasium": gym.__version__, "lqr_gym": lqr_gym.__version__, "machine": platform.machine(),
            "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "repeat": args.repeat,
            "load_average_before": load_before, "load_average_after": os.getloadavg(), "cpu_count": os.cpu_count()}
    print(f"load average (1 min) before / after: {load_before[0]:.2f} / {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} shared CPUs")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"meta": meta, "benchmarks": rows}, indent=2, default=float))
    md = args.out.with_suffix(".md")
    lines = ["| benchmark | lqr_gym | baseline | ratio | target | met |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['name']} | {_fmt(r['ours_s'])} | {_fmt(r['baseline_s'])} ({r['baseline']}) | "
                     f"{r['ratio']:.1f}× | {r['target']} | {'yes' if r['met'] else '**no**'} |")
    md.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out} and {md}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
