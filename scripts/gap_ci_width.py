"""CI width of the Monte Carlo gap against the exact-gap estimator, at equal episodes (issue #8, §2).

Run: ``PYTHONPATH=src .venv/bin/python scripts/gap_ci_width.py`` (needs tasks that report
``info["excess_cost"]``). Prints a table and writes ``results/gap_ci_width.json``.

On each task the policy is near-optimal: the optimal finite-horizon gain ``K_t`` perturbed by 5%
(``u = 1.05 K_t x + k_t``, a :class:`~lqr_gym.agents.base.LinearFeedbackAgent`). With ``N`` episodes
(default 500), repeated ``R`` times on disjoint seeds (default 5), both estimators of the gap
``(J^π − J*)/J*`` get a 95% Student-t interval from the same episodes:

- Monte Carlo: ``(mean episode cost − J*)/J*``;
- exact gap: ``mean episode Σ_t info["excess_cost"] / J*`` (the performance-difference lemma).

The ratio of the mean half-widths is the factor by which the exact gap narrows the error bar. The true gap
``(J^π − J*)/J*`` is known analytically (:func:`lqr_gym.solvers.evaluate_linear_policy`), so the script also
reports how often each interval covers it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np

import lqr_gym  # noqa: F401
from lqr_gym.agents.base import LinearFeedbackAgent
from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv
from lqr_gym.evaluation import evaluate
from lqr_gym.solvers import evaluate_linear_policy, expected_cost, solve_lqr

RESULTS = Path(__file__).resolve().parents[1] / "results" / "gap_ci_width.json"
TASKS = ("lqr_gym/LinearPendulum-v0", "lqr_gym/StochasticPendulum-v0", "lqr_gym/Laplacian-v0")


def measure(task: str, episodes: int, repeats: int, perturbation: float) -> dict[str, Any]:
    """Half-widths of both intervals over ``repeats`` evaluations of the perturbed-gain policy on ``task``."""
    env = gym.make(task)
    problem = cast(LinearQuadraticEnv, env.unwrapped).problem
    sol = solve_lqr(problem)
    J_star = float(getattr(env.unwrapped, "optimal_cost", expected_cost(problem, sol)))
    K = (1.0 + perturbation) * sol.K
    J_pi = expected_cost(problem, evaluate_linear_policy(problem, K, sol.k))
    truth = (J_pi - J_star) / J_star
    agent = LinearFeedbackAgent(K, sol.k, problem=problem)
    mc_half, ex_half, mc_cover, ex_cover, mc_vals, ex_vals = [], [], 0, 0, [], []
    for r in range(repeats):
        res = evaluate(agent, task, n_episodes=episodes, seed=r * episodes)
        exact = res.excess_gap(J_star)
        if exact is None:
            raise SystemExit(f"{task} reports no info['excess_cost']: this script needs the RL-scale envs")
        mc = res.gap(J_star)
        mc_half.append(0.5 * (mc.ci_high - mc.ci_low))
        ex_half.append(0.5 * (exact.ci_high - exact.ci_low))
        mc_cover += mc.ci_low <= truth <= mc.ci_high
        ex_cover += exact.ci_low <= truth <= exact.ci_high
        mc_vals.append(mc.value)
        ex_vals.append(exact.value)
    return {
        "task": task, "J_star": J_star, "J_policy": J_pi, "true_gap": truth,
        "mc_half_width": float(np.mean(mc_half)), "exact_half_width": float(np.mean(ex_half)),
        "ratio": float(np.mean(mc_half) / np.mean(ex_half)),
        "mc_gaps": mc_vals, "exact_gaps": ex_vals, "mc_covered": int(mc_cover), "exact_covered": int(ex_cover),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--perturbation", type=float, default=0.05)
    parser.add_argument("--tasks", nargs="+", default=list(TASKS))
    args = parser.parse_args()
    rows = [measure(t, args.episodes, args.repeats, args.perturbation) for t in args.tasks]
    print(f"policy u = {1 + args.perturbation:g}·K_t x + k_t; {args.episodes} episodes x {args.repeats} repeats; "
          "95% Student-t half-widths of the gap (mean over repeats)")
    print(f"{'task':<32} {'true gap':>10} {'MC ± ':>10} {'exact ± ':>10} {'ratio':>8} {'covered MC/exact':>17}")
    for r in rows:
        print(f"{r['task']:<32} {100 * r['true_gap']:>+9.3f}% {100 * r['mc_half_width']:>9.3f}% "
              f"{100 * r['exact_half_width']:>9.4f}% {r['ratio']:>7.0f}x "
              f"{r['mc_covered']:>8}/{args.repeats} {r['exact_covered']}/{args.repeats}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"episodes": args.episodes, "repeats": args.repeats,
                                   "perturbation": args.perturbation, "tasks": rows}, indent=1) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
