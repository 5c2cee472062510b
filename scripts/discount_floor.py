"""The price of a discount factor: how far the γ-discounted optimum is from J* on each exact task.

PPO, A2C, SAC and TD3 maximise the *discounted* return ``E Σ γ^t r_t``; the gap table scores the *undiscounted*
episode cost. Even a learner that converged exactly converges to the discounted optimum, whose undiscounted
cost is above J*. This script computes that floor exactly (the one solver, nothing simulated), for the zoo's
discount factors and a grid around them, on the gap table's configurations (RL units):

* **stationary (time-unaware)**: the optimum of the infinite-horizon discounted problem, ``u = K_γ x + k_γ``
  — the fixed point of a learner that does not observe time and bootstraps through time-limit truncations
  (SB3's default). Computed as the ``t = 0`` policy of the problem with stage costs weighted by ``γ^t`` over a
  long horizon (``γ^T_long = 1e-7``: the tail changes the gains by ~1e-7 relative, and the smallest weighted
  ``R`` stays positive definite to the validator), then scored on the task's finite horizon. Time-invariant
  tasks only.
* **time-aware (finite horizon)**: the optimum of ``Σ_{t<T} γ^t c_t + γ^T c_T`` — the ``γ^t``-weighted problem
  on the task's own horizon, a time-varying policy (what a learner observing ``t`` could reach).

Both are optimal policies of an LQ problem (the ``γ^t``-weighted one, :func:`lqr_gym.solvers.solve_lqr`) whose
undiscounted cost on the task is exact (:func:`lqr_gym.solvers.evaluate_linear_policy`). ``γ = 1`` gives the
DARE gain and J* itself. Writes ``results/discount_floor.json`` and ``.md``.

Usage::

    .venv/bin/python scripts/discount_floor.py [--gammas 0.9 0.99 ...] [--tasks T ...]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import lqr_gym  # noqa: F401  (registers the tasks)
from lqr_gym.errors import LQRGymError
from lqr_gym.problems import LQProblem
from lqr_gym.rl.zoo import load_zoo_entry
from lqr_gym.solvers import evaluate_linear_policy, expected_cost, solve_lqr, stationary_lqr
from reproduce_gap_table import ALGOS, GROUPS, TASK_ENV_KWARGS

EXACT = [t for group in GROUPS[:-1] for t, _ in group]
DEFAULT_GAMMAS = [0.9, 0.95, 0.98, 0.99, 0.995, 0.999, 0.9999, 1.0]
MAX_LONG_HORIZON = 400_000
TAIL_WEIGHT = 1e-7  # γ^T_long of the long horizon that stands for the infinite one


def discounted(problem: LQProblem, gamma: float, horizon: int) -> LQProblem:
    """The problem of minimising ``Σ_{t<T} γ^t c_t(x_t, u_t) + γ^T c_T(x_T)`` over ``horizon`` steps.

    Stage ``t``'s cost terms are scaled by ``γ^t``; the dynamics are the task's (time-invariant problems are
    extended to ``horizon`` by repeating their one stage; a time-varying one must have ``horizon = T``).
    """
    T = problem.horizon
    if horizon != T and not problem.time_invariant:
        raise ValueError("a time-varying problem keeps its own horizon")
    w = gamma ** np.arange(horizon, dtype=np.float64)

    def stage(x: np.ndarray) -> np.ndarray:  # the (T, ...) stack of a stage quantity, on the new horizon
        return np.asarray(x[0] if horizon != T else x)

    def weighted(x: np.ndarray) -> np.ndarray:
        s = stage(x)
        if horizon != T:  # the one stage, repeated over the long horizon
            s = np.broadcast_to(s, (horizon, *s.shape))
        return w.reshape((-1,) + (1,) * (s.ndim - 1)) * s

    dyn = {k: stage(getattr(problem, k)) for k in ("A", "B", "c", "noise_cov")}
    wT = gamma ** horizon
    return LQProblem.create(
        dyn["A"], dyn["B"], weighted(problem.Q), weighted(problem.R), horizon=horizon, P=weighted(problem.P),
        gx=weighted(problem.gx), gu=weighted(problem.gu), const=weighted(problem.const), offset=dyn["c"],
        noise_cov=dyn["noise_cov"], Qf=wT * problem.Qf, gf=wT * problem.gf, constf=wT * float(problem.constf),
        x0_mean=problem.x0_mean, x0_cov=problem.x0_cov, cost_form="half",
    )


def stationary_discounted_policy(problem: LQProblem, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """``(K_γ, k_γ)`` of the infinite-horizon discounted problem (the ``t = 0`` policy of a long horizon)."""
    if gamma >= 1.0:
        st = stationary_lqr(problem)
        return np.asarray(st.K), np.asarray(st.k)
    horizon = min(MAX_LONG_HORIZON, max(problem.horizon, math.ceil(math.log(TAIL_WEIGHT) / math.log(gamma))))
    sol = solve_lqr(discounted(problem, gamma, horizon))
    return np.asarray(sol.K[0]), np.asarray(sol.k[0])


def run_task(task: str, gammas: list[float]) -> dict[str, Any]:
    kwargs = TASK_ENV_KWARGS.get(task, {})
    env = gym.make(f"lqr_gym/{task}", **kwargs)
    problem: LQProblem = env.unwrapped.problem  # type: ignore[attr-defined]
    env.close()
    T = problem.horizon
    j_star = expected_cost(problem, solve_lqr(problem))
    rows = []
    for g in gammas:
        row: dict[str, Any] = {"gamma": g, "effective_horizon": None if g >= 1 else 1.0 / (1.0 - g)}
        row["stationary_gap"] = None
        if problem.time_invariant:
            try:
                K, k = stationary_discounted_policy(problem, g)
            except LQRGymError as exc:  # e.g. an unstabilisable mode growing faster than γ^(-t/2)
                row["stationary_note"] = f"{type(exc).__name__}: {exc}"
            else:
                j = expected_cost(problem, evaluate_linear_policy(problem, K, np.broadcast_to(k, (T, problem.m))))
                row["stationary_gap"] = j / j_star - 1.0
        tv = solve_lqr(discounted(problem, g, T)) if g < 1 else solve_lqr(problem)
        j = expected_cost(problem, evaluate_linear_policy(problem, np.asarray(tv.K), np.asarray(tv.k)))
        row["time_aware_gap"] = j / j_star - 1.0
        rows.append(row)
    return {"task": task, "env_kwargs": kwargs, "J_star": j_star, "horizon": T,
            "time_invariant": bool(problem.time_invariant), "rows": rows}


def _pct(x: float | None) -> str:
    if x is None:
        return "—"
    if abs(x) < 1e-4:
        return f"{100 * x:+.1e}%"
    return f"{100 * x:+.2f}%" if abs(x) < 1 else f"{100 * x:+.0f}%"


def zoo_gammas() -> dict[str, float]:
    """The discount factor of each algorithm's default zoo entry (ARS has none: it scores raw episode costs)."""
    out = {}
    for algo in ALGOS:
        hp = load_zoo_entry(algo, "lqr_gym/LinearPendulum-v0").hyperparams
        if "gamma" in hp:
            out[algo] = float(hp["gamma"])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--gammas", type=float, nargs="+")
    ap.add_argument("--tasks", nargs="+", default=EXACT)
    ap.add_argument("--out", default="results/discount_floor")
    args = ap.parse_args(argv)
    zoo = zoo_gammas()
    gammas = sorted(set(args.gammas or DEFAULT_GAMMAS) | set(zoo.values()))
    results = []
    for task in args.tasks:
        results.append(run_task(task, gammas))
        print(f"{task}: " + ", ".join(f"γ={r['gamma']}: {_pct(r['stationary_gap'])} / {_pct(r['time_aware_gap'])}"
                                     for r in results[-1]["rows"]), flush=True)
    by_gamma = {g: [a.upper() for a, v in zoo.items() if v == g] for g in gammas}
    head = [f"γ = {g:g}" + (f" ({', '.join(by_gamma[g])})" if by_gamma[g] else "") for g in gammas]
    lines = [
        "Undiscounted gap (J^π − J*)/J* of the γ-discounted optimum, exact (`scripts/discount_floor.py`). "
        "Cell: stationary (time-unaware, infinite-horizon discounted) / time-aware (finite-horizon discounted). "
        "Zoo discount factors in brackets.",
        "",
        "| task | " + " | ".join(head) + " |",
        "|---|" + "---:|" * len(gammas),
    ]
    for res in results:
        name = res["task"] + (f" ({', '.join(f'{k}={v}' for k, v in res['env_kwargs'].items())})"
                              if res["env_kwargs"] else "")
        cells = [f"{_pct(r['stationary_gap'])} / {_pct(r['time_aware_gap'])}" for r in res["rows"]]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"zoo_gammas": zoo, "gammas": gammas, "tasks": results},
                                                   indent=1) + "\n", encoding="utf-8")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
