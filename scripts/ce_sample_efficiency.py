"""Sample efficiency of the certainty-equivalent baseline: exact gap vs number of samples.

For each task and budget ``N`` (env steps of Gaussian excitation) and each seed, trains
:class:`lqr_gym.agents.CertaintyEquivalentAgent` with the zoo's ``agents/ce.yml`` settings for that task (all
but ``n_timesteps``) and records the EXACT gap of its policy on the true task,

    gap = evaluate_linear_policy(problem, K, k) cost / J* − 1,

both costs analytic (:func:`lqr_gym.solvers.expected_cost`, nothing simulated), so the spread across seeds is
the estimator's own, not Monte Carlo noise. Writes ``results/ce_sample_efficiency.json`` (every seed's gap,
per-budget mean / median / std / min / max, the estimate's max-abs (A, B) error, the samples kept for the fit
— the rest ended in exits from the divergence region) and prints a table.

The tasks are in the env's current units (whatever ``env.unwrapped.problem`` is); the agent reads nothing else.

Usage::

    PYTHONPATH=src .venv/bin/python scripts/ce_sample_efficiency.py [--seeds 5] [--out results/ce_eff.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import time
import warnings
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np

import lqr_gym
from lqr_gym.agents import CertaintyEquivalentAgent
from lqr_gym.agents.certainty_equivalent import NotStabilisableEstimateWarning
from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv
from lqr_gym.rl.zoo import load_zoo_entry
from lqr_gym.solvers import evaluate_linear_policy, expected_cost, solve_lqr

TASKS = ["LinearPendulum-v0", "Laplacian-v0", "StochasticPendulum-v0", "AffinePendulum-v0",
         "TimeVaryingPendulum-v0", "DelayedPendulum-v0", "SmoothPendulum-v0"]
BUDGETS = [50, 100, 200, 500, 1000, 2000, 5000, 10000]
_AGENT_KEYS = ("exploration_std", "rollout_length", "restart_fraction", "initial_timesteps", "fit_offset",
               "infinite_horizon")


def _git_commit() -> str | None:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).resolve().parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def run_task(env_id: str, budgets: list[int], seeds: int) -> dict[str, Any]:
    """Every (budget, seed) of one task."""
    gym_id = f"lqr_gym/{env_id}"
    entry = load_zoo_entry("ce", gym_id)
    settings = {k: entry.hyperparams[k] for k in _AGENT_KEYS if k in entry.hyperparams}
    env = gym.make(gym_id)
    p = cast(LinearQuadraticEnv, env.unwrapped).problem
    j_star = float(expected_cost(p, solve_lqr(p)))
    rows = []
    for n in budgets:
        gaps, errs, unstab, used, kept = [], [], 0, [], []
        for seed in range(seeds):
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", NotStabilisableEstimateWarning)
                agent = CertaintyEquivalentAgent(env, seed=seed, **settings).learn(n)
            unstab += int(any(issubclass(w.category, NotStabilisableEstimateWarning) for w in caught))
            cost = float(expected_cost(p, evaluate_linear_policy(p, agent.K, agent.k)))
            gaps.append(cost / j_star - 1.0 if np.isfinite(cost) else float("inf"))
            assert agent.A_hat is not None and agent.B_hat is not None
            errs.append(float(max(np.abs(agent.A_hat - p.A[0]).max(), np.abs(agent.B_hat - p.B[0]).max())))
            used.append(int(agent.num_timesteps))
            kept.append(int(agent.samples_used))
        g = np.asarray(gaps)
        finite = g[np.isfinite(g)]
        rows.append({
            "samples": n,
            "timesteps_used": used,
            "samples_kept": kept,
            "kept_fraction_mean": float(np.sum(kept) / np.sum(used)),
            "gaps": gaps,
            "gap_mean": float(finite.mean()) if finite.size == g.size else float("inf"),
            "gap_median": float(np.median(g)),
            "gap_std": float(finite.std(ddof=1)) if finite.size == g.size and g.size > 1 else None,
            "gap_min": float(g.min()),
            "gap_max": float(g.max()),
            "ab_error_max_abs": errs,
            "ab_error_median": float(np.median(errs)),
            "seeds_with_unstabilisable_warning": unstab,
        })
    return {"env_id": gym_id, "J_star": j_star, "agent_settings": settings, "zoo_source": entry.source,
            "action_bound": np.asarray(getattr(env.unwrapped, "action_bound", np.nan)).tolist(),
            "horizon": p.horizon, "rows": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--tasks", nargs="+", default=TASKS)
    ap.add_argument("--budgets", nargs="+", type=int, default=BUDGETS)
    ap.add_argument("--out", default="results/ce_sample_efficiency.json")
    args = ap.parse_args()
    start = time.perf_counter()
    results = [run_task(t, args.budgets, args.seeds) for t in args.tasks]
    out = {
        "description": "exact gap (analytic cost of the CE policy / J* - 1) vs excitation samples",
        "seeds": list(range(args.seeds)),
        "lqr_gym_version": lqr_gym.__version__,
        "git_commit": _git_commit(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "wall_time_s": time.perf_counter() - start,
        "tasks": results,
    }
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    print(f"{'task':24s} {'N':>6s} {'gap mean':>10s} {'median':>10s} {'std':>10s} {'min':>10s} {'max':>10s} "
          f"{'|AB err|':>9s} {'kept':>6s} unstab")
    for task in results:
        for r in task["rows"]:
            std = "—" if r["gap_std"] is None else f"{r['gap_std']:.2e}"
            print(f"{task['env_id'].split('/')[1]:24s} {r['samples']:6d} {r['gap_mean']:10.2e} "
                  f"{r['gap_median']:10.2e} {std:>10s} {r['gap_min']:10.2e} {r['gap_max']:10.2e} "
                  f"{r['ab_error_median']:9.1e} {r['kept_fraction_mean']:6.3f} "
                  f"{r['seeds_with_unstabilisable_warning']}")
    print(f"wrote {path} ({out['wall_time_s']:.1f} s)")


if __name__ == "__main__":
    main()
