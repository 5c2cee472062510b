"""Where ARS's parameter noise moves its target: the minimiser of the Gaussian-smoothed exact cost, per noise level.

ARS with antithetic directions ``θ ± ν δ`` follows the gradient of the *smoothed* cost
``f_ν(θ) = E_δ[J(θ + ν δ)]``, ``δ ~ N(0, I)`` (Mania et al. 2018; Nesterov & Spokoiny 2017), not of ``J`` itself.
On a quadratic the two have the same minimiser. Next to a stability cliff they do not: perturbations that cross
it cost the plateau of an episode that leaves the region (the zero policy's cost), so ``f_ν`` pushes ``θ`` away
from the cliff by an amount that grows with ``ν``. SmoothPendulum-v0's best linear gain sits ~0.1 from
instability along its softest direction (a 0.1 step there is unstable, a 0.02 step along the stiffest costs
+121%), so the noise ARS needs to leave the zero policy's plateau (0.05-0.13) also biases where it converges.

For each task and noise level this script computes, exactly apart from the cap:

* ``f_ν`` with common random numbers: ``N`` antithetic pairs ``δ`` fixed across ``θ``; each ``J`` exact
  (``evaluate_linear_policy`` + ``expected_cost``, the backward recursion of notes (2.2.6)) in ARS's own
  parameters (``gain_sensitivity.parameter_gap_function``: gains, bias where the recipe has one, feature
  weights), capped at the task's *plateau*: the Monte Carlo gap of the zero policy in the env (500 episodes),
  which is what an episode that leaves the region costs ARS (the analytic cost of an unstable policy is
  unbounded; the env's is not). The cap is the one approximation.
* its minimiser ``θ_ν`` (Nelder-Mead from the best stationary linear policy) and the exact gap ``J(θ_ν)/J* - 1``
  there: the gap ARS would converge to with that noise held fixed, with every other error removed.

Writes ``results/ars_smoothing_bias.json``, ``.md`` and ``.png`` (gap against noise, log-log). Usage::

    PYTHONPATH=src .venv/bin/python scripts/ars_smoothing_bias.py [--tasks T ...] [--noise 0.01 0.05 ...]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize

sys.path.insert(0, str(Path(__file__).resolve().parent))

import lqr_gym  # noqa: F401  (registers the tasks)
from gain_sensitivity import ars_has_bias, parameter_gap_function
from linear_policy_floor import EXACT, _policy, best_stationary_parameters, task_setup
from lqr_gym.agents import LinearFeedbackAgent
from lqr_gym.evaluation import evaluate
from reproduce_gap_table import TASK_ENV_KWARGS

NOISE = (0.005, 0.01, 0.02, 0.05, 0.1272)  # 0.1272: the ARS default's starting noise; 0.05: the best per-task
PAIRS = 200  # antithetic pairs: 400 exact costs per evaluation of f_nu
PLATEAU_EPISODES = 500


def smoothed(f: Callable[[np.ndarray], float], deltas: np.ndarray, noise: float, cap: float) -> Callable[
        [np.ndarray], float]:
    """``θ -> mean_i min(f(θ + noise·δ_i), cap)`` over the fixed directions ``deltas`` (rows; include ``±δ``)."""

    def f_nu(theta: np.ndarray) -> float:
        return float(np.mean([min(f(theta + noise * d), cap) for d in deltas]))

    return f_nu


def antithetic_directions(dim: int, pairs: int, seed: int) -> np.ndarray:
    """``2·pairs`` rows ``±δ_i``, ``δ_i ~ N(0, I_dim)``."""
    d = np.random.default_rng(seed).standard_normal((pairs, dim))
    return np.concatenate([d, -d])


def smoothed_minimiser(f: Callable[[np.ndarray], float], theta0: np.ndarray, deltas: np.ndarray, noise: float,
                       cap: float) -> np.ndarray:
    """Nelder-Mead minimiser of the capped smoothed cost from ``theta0`` (the unsmoothed optimum)."""
    f_nu = smoothed(f, deltas, noise, cap)
    step = max(noise, 1e-3)
    simplex = np.vstack([theta0] + [theta0 + step * e for e in np.eye(theta0.size)])
    res = minimize(f_nu, theta0, method="Nelder-Mead",
                   options={"initial_simplex": simplex, "xatol": 1e-5, "fatol": 1e-7, "maxfev": 4000})
    return np.asarray(res.x)


def plateau_gap(task: str, problem: Any, j_star: float, n_features: int, timed: bool) -> float:
    """Monte Carlo gap of the zero policy in the env (what a perturbation that leaves the region costs ARS)."""
    zero = LinearFeedbackAgent(np.zeros((problem.m, problem.n)), np.zeros((problem.horizon, problem.m)),
                               problem=problem, observe_time=timed, extra_features=n_features)
    res = evaluate(zero, f"lqr_gym/{task}", n_episodes=PLATEAU_EPISODES, seed=7,
                   env_kwargs=TASK_ENV_KWARGS.get(task, {}))
    return float(res.gap(j_star).value)


def run_task(task: str, noises: Sequence[float], pairs: int = PAIRS) -> dict[str, Any]:
    kwargs = TASK_ENV_KWARGS.get(task, {})
    problem, j_star, features = task_setup(task)
    bias = ars_has_bias(task)
    j_best, theta_star = best_stationary_parameters(problem, features, bias)
    exact = parameter_gap_function(problem, j_star, features, bias)
    cap = plateau_gap(task, problem, j_star, int(features.shape[1]), bool(kwargs.get("observe_time", False)))
    deltas = antithetic_directions(theta_star.size, pairs, seed=0)
    rows = []
    for noise in noises:
        t0 = time.perf_counter()
        theta = smoothed_minimiser(exact, theta_star, deltas, noise, cap)
        K, _ = _policy(theta, problem.n, problem.m, features, bias)
        crossed = float(np.mean([exact(theta_star + noise * d) >= cap for d in deltas]))
        rows.append({"noise": noise, "gap_at_smoothed_minimiser": exact(theta),
                     "shift": float(np.linalg.norm(theta - theta_star)), "theta": theta.tolist(),
                     "K": K.tolist(), "perturbations_at_plateau_from_optimum": crossed,
                     "seconds": round(time.perf_counter() - t0, 1)})
    return {"task": task, "J_star": j_star, "best_linear_gap": j_best / j_star - 1, "parameters": int(theta_star.size),
            "theta_star": theta_star.tolist(), "plateau_gap": cap, "pairs": pairs, "rows": rows}


def plot(results: list[dict[str, Any]], path: Path) -> None:
    """Exact gap at the smoothed minimiser against the noise, one line per task (log-log)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for r in results:
        noise = [row["noise"] for row in r["rows"]]
        gap = [100 * max(row["gap_at_smoothed_minimiser"], 1e-4) for row in r["rows"]]
        ax.plot(noise, gap, marker="o", label=r["task"])
    ax.axhline(5, color="grey", linestyle=":", linewidth=1)
    ax.text(min(row["noise"] for r in results for row in r["rows"]), 5.5, "5% target", color="grey", fontsize=8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("ARS parameter noise ν (held fixed)")
    ax.set_ylabel("exact gap at the smoothed cost's minimiser (%)")
    ax.set_title("Where ARS's smoothed objective points, per noise level")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tasks", nargs="+", default=["SmoothPendulum-v0", "LinearPendulum-v0", "AffinePendulum-v0"])
    ap.add_argument("--noise", nargs="+", type=float, default=list(NOISE))
    ap.add_argument("--pairs", type=int, default=PAIRS)
    ap.add_argument("--out", default="results/ars_smoothing_bias")
    args = ap.parse_args(argv)
    unknown = sorted(set(args.tasks) - set(EXACT) | ({"LinearTracking-v0"} & set(args.tasks)))
    if unknown:
        ap.error(f"--tasks: not exact tasks with a linear ARS policy class: {', '.join(unknown)}")
    if any(not (0 < n < 1) for n in args.noise):
        ap.error(f"--noise: each level must be in (0, 1), got {args.noise}")
    if args.pairs < 10:
        ap.error(f"--pairs must be at least 10, got {args.pairs}")
    results = []
    for task in args.tasks:
        results.append(run_task(task, args.noise, args.pairs))
        print(f"{task}: done", file=sys.stderr, flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"noise": args.noise, "pairs": args.pairs, "tasks": results},
                                                   indent=1) + "\n", encoding="utf-8")
    head = " | ".join(f"ν = {n:g}" for n in args.noise)
    lines = [f"| task | plateau (zero policy, MC gap) | best linear (ν → 0) | {head} |",
             "|---|---:|---:|" + "---:|" * len(args.noise)]
    for r in results:
        cells = " | ".join(f"{100 * row['gap_at_smoothed_minimiser']:+.2f}% "
                           f"({100 * row['perturbations_at_plateau_from_optimum']:.0f}%)" for row in r["rows"])
        lines.append(f"| {r['task']} | {100 * r['plateau_gap']:+.0f}% | {100 * r['best_linear_gap']:+.2f}% | {cells} |")
    lines.append(
        "\nCell: exact gap J(θ_ν)/J* − 1 at the minimiser θ_ν of ARS's smoothed cost E[min(J(θ + νδ), plateau)] "
        f"({args.pairs} antithetic pairs, common to every θ), in ARS's own parameters (gains, the bias where its "
        "recipe has one), started from the best stationary linear policy; in brackets, the share of the noise's "
        "perturbations of that policy that reach the plateau. `scripts/ars_smoothing_bias.py`.")
    text = "\n".join(lines) + "\n"
    out.with_suffix(".md").write_text(text, encoding="utf-8")
    plot(results, out.with_suffix(".png"))
    print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
