"""The best a stationary linear policy can do on each exact task: the floor under ARS's linear policies.

ARS (and any learner whose policy is linear in the observation) cannot beat the best policy of its class.
On a finite-horizon task without terminal cost the optimum ``u_t = K_t x_t + k_t`` is time-varying (its gains
relax near the end), so that best is NOT ``J*``. This script computes it exactly, per task of the gap table
(``scripts/reproduce_gap_table.py``'s configurations, RL units):

* **DARE gain**: ``u = K_∞ x`` (+ the stationary affine offset), the classic baseline;
* **the same without the bias** ``b`` — sb3-contrib's ``LinearPolicy`` has ``with_bias=False`` by default;
* **best stationary linear policy on the observation**: ``u = W·obs + b`` with ``obs = [x, f_t]``: the state
  (env units) and the features the gap table's configuration appends (``env.unwrapped.observed_features``:
  ``t/T`` with ``observe_time=True``, the reference ``x*_t, u*_t`` with ``observe_reference=True``) — so
  ``u_t = K x_t + (b + W f_t)``, a time-varying affine policy of the problem.
  Its cost is exact (:func:`lqr_gym.solvers.evaluate_linear_policy`, nothing simulated) and minimised over
  ``(K, b, W)`` by L-BFGS-B from the ``t = 0`` optimal gain (log-cost objective, numerical gradient).

Both costs are the LQ problem's expected cost, i.e. without the divergence region and the action clip; the
last column re-scores the best policy by rolling it out in the env (batched evaluator, ``info["excess_cost"]``,
which does include both) as a cross-check. Writes ``results/linear_policy_floor.json`` and ``.md``.

Usage::

    .venv/bin/python scripts/linear_policy_floor.py [--episodes 2000] [--tasks T ...]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from scipy.optimize import minimize

sys.path.insert(0, str(Path(__file__).resolve().parent))

import lqr_gym  # noqa: F401  (registers the tasks)
from lqr_gym.agents import LinearFeedbackAgent
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.evaluation import evaluate
from lqr_gym.solvers import evaluate_linear_policy, expected_cost, solve_lqr, stationary_lqr
from reproduce_gap_table import GROUPS, TASK_ENV_KWARGS

EXACT = [t for group in GROUPS[:-1] for t, _ in group]


def _policy(theta: np.ndarray, n: int, m: int, F: np.ndarray, bias: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(K (m, n), k (T, m))`` of ``u_t = K x_t + b + W f_t`` from the flat parameters (``F`` = the observed
    features ``f_t``, ``(T, e)``; ``b = 0`` without ``bias``)."""
    e = F.shape[1]
    K = theta[: m * n].reshape(m, n)
    nb = m if bias else 0
    b = theta[m * n : m * n + nb] if bias else np.zeros(m)
    W = theta[m * n + nb :].reshape(m, e)
    return K, b + F @ W.T


def best_stationary(problem: Any, F: np.ndarray, bias: bool = True) -> tuple[float, np.ndarray, np.ndarray]:
    """Exact cost and gains of the best ``u_t = K x_t + b + W f_t`` (``F`` rows ``f_t``, ``t < T``; ``b = 0``
    without ``bias``: sb3-contrib's ``LinearPolicy`` default, ``with_bias=False``)."""
    j, theta = best_stationary_parameters(problem, F, bias)
    K, k = _policy(theta, problem.n, problem.m, F, bias)
    return j, K, k


def best_stationary_parameters(problem: Any, F: np.ndarray, bias: bool = True) -> tuple[float, np.ndarray]:
    """:func:`best_stationary` as ``(cost, theta)``: ``theta = [vec K, b (with bias), vec W]`` (see ``_policy``)."""
    n, m = problem.n, problem.m
    opt = solve_lqr(problem)
    theta0 = np.concatenate([np.asarray(opt.K[0]).ravel(), np.asarray(opt.k).mean(axis=0)[: m if bias else 0],
                             np.zeros(m * F.shape[1])])

    def cost(theta: np.ndarray) -> float:
        K, k = _policy(theta, n, m, F, bias)
        j = expected_cost(problem, evaluate_linear_policy(problem, K, k))
        return float(np.log(j)) if np.isfinite(j) and j > 0 else 1e3

    res = minimize(cost, theta0, method="L-BFGS-B", options={"maxiter": 2000, "maxfun": 200000, "ftol": 1e-15,
                                                              "gtol": 1e-12})
    return float(np.exp(res.fun)), np.asarray(res.x)


def task_setup(task: str) -> tuple[Any, float, np.ndarray]:
    """``(problem, J*, F)`` of an exact task in the gap table's configuration (``TASK_ENV_KWARGS``, RL units):
    its ``LQProblem``, exact optimum and observed features ``f_t`` (rows, ``t < T``)."""
    env = gym.make(f"lqr_gym/{task}", **TASK_ENV_KWARGS.get(task, {}))
    u: Any = env.unwrapped  # a lqr_gym linear env (problem, optimal_cost)
    problem = u.problem
    features = np.asarray(u.observed_features)[: problem.horizon]  # f_t observed after the state, t < T
    j_star = float(u.optimal_cost)
    env.close()
    return problem, j_star, features


def run_task(task: str, episodes: int) -> dict[str, Any]:
    kwargs = TASK_ENV_KWARGS.get(task, {})
    problem, j_star, features = task_setup(task)
    timed = bool(kwargs.get("observe_time", False))
    out: dict[str, Any] = {"task": task, "env_kwargs": kwargs, "J_star": j_star, "n": problem.n, "m": problem.m,
                           "horizon": problem.horizon, "observe_time": timed,
                           "extra_features": int(features.shape[1])}
    try:
        st = stationary_lqr(problem)
        j_dare = expected_cost(problem, evaluate_linear_policy(problem, st.K, st.k))
        out["dare_gap"] = j_dare / j_star - 1
    except InvalidArgumentError as exc:  # time-varying, or not stabilisable: no DARE gain
        out["dare_gap"], out["dare_note"] = None, f"{type(exc).__name__}: {exc}"
    t0 = time.perf_counter()
    j_best, K, k = best_stationary(problem, features)
    out["best_linear_gap"] = j_best / j_star - 1
    out["best_linear_K"], out["best_linear_k0"] = K.tolist(), k[0].tolist()
    out["optimise_seconds"] = round(time.perf_counter() - t0, 2)
    j_nobias, _, _ = best_stationary(problem, features, bias=False)
    out["best_linear_no_bias_gap"] = j_nobias / j_star - 1
    agent = LinearFeedbackAgent(K, k, problem=problem, observe_time=timed,
                                extra_features=int(features.shape[1]))
    res = evaluate(agent, f"lqr_gym/{task}", n_episodes=episodes, seed=1000003, env_kwargs=kwargs)
    gap = res.excess_gap(j_star)
    out["rollout_exact_gap"] = None if gap is None else gap.value
    out["rollout_exact_gap_ci"] = None if gap is None else [gap.ci_low, gap.ci_high]
    out["rollout_episodes"] = episodes
    return out


def _pct(x: float | None) -> str:
    """Percent; ``0`` below 1e-10 (round-off of two equal costs), two significant digits below 0.01%."""
    if x is None:
        return "—"
    if abs(x) < 1e-10:
        return "0"
    return f"{100 * x:+.1e}%" if abs(x) < 1e-4 else f"{100 * x:+.2f}%"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=2000)
    ap.add_argument("--tasks", nargs="+", default=EXACT)
    ap.add_argument("--out", default="results/linear_policy_floor")
    args = ap.parse_args(argv)
    rows = []
    for task in args.tasks:
        row = run_task(task, args.episodes)
        rows.append(row)
        print(f"{task}: DARE {_pct(row['dare_gap'])}, best stationary linear {_pct(row['best_linear_gap'])}, "
              f"rollout {_pct(row['rollout_exact_gap'])}", flush=True)
    lines = ["| task | observation | DARE gain gap | best stationary linear policy gap | same, re-scored by "
             f"{args.episodes} rollouts (exact gap, 95% CI) | best without bias (`with_bias=False`) |",
             "|---|---|---:|---:|---:|---:|"]
    for r in rows:
        ci = r["rollout_exact_gap_ci"]
        obs = "x" + (", x*_t, u*_t" if r["env_kwargs"].get("observe_reference") else "")
        obs += ", t/T" if r["observe_time"] else ""
        lines.append(f"| {r['task']} | {obs} | {_pct(r['dare_gap'])} | "
                     f"{_pct(r['best_linear_gap'])} | {_pct(r['rollout_exact_gap'])}"
                     f"{'' if ci is None else f' [{_pct(ci[0])}, {_pct(ci[1])}]'} | "
                     f"{_pct(r['best_linear_no_bias_gap'])} |")
    Path(args.out + ".json").write_text(json.dumps({"rows": rows, "created": time.strftime("%Y-%m-%d %H:%M")},
                                                   indent=1) + "\n", encoding="utf-8")
    Path(args.out + ".md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
