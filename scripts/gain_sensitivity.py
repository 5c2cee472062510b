"""How sharp each exact task's optimum is for a linear policy: the Hessian of the exact gap in the state gains.

ARS (and any learner that moves a linear policy's gains by noisy steps) ends near the optimum with some gain
error ``δK``; the gap it pays is ``½ δKᵀ H δK`` with ``H`` the Hessian of ``gap(K) = J(K)/J* − 1`` at the
best stationary linear policy (``scripts/linear_policy_floor.py``). With the same step noise, a task whose
``H`` has a larger top eigenvalue pays a larger gap. For each exact task this script computes, analytically
(``evaluate_linear_policy`` + ``expected_cost``, the backward recursion of notes (2.2.6); no rollouts):

* ``H`` by central second differences of the exact gap in the entries of ``K`` (bias and feature weights
  held at their optimum), its extreme eigenvalues and condition number;
* the gap of a gain error of 0.01 along ``H``'s stiffest direction (exact, not the quadratic model).

Writes ``results/gain_sensitivity.json`` and ``.md``. Usage::

    PYTHONPATH=src .venv/bin/python scripts/gain_sensitivity.py
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import lqr_gym  # noqa: F401  (registers the tasks)
from linear_policy_floor import EXACT, best_stationary
from lqr_gym.solvers import evaluate_linear_policy, expected_cost
from reproduce_gap_table import TASK_ENV_KWARGS

STEP = 1e-3  # finite-difference step in gain units (the optimal gains are ~0.05-0.2 in RL units)
PROBE = 0.01  # the gain error whose exact gap is reported


def gap_function(problem: Any, j_star: float, shape: tuple[int, int], k: np.ndarray) -> Any:
    """``theta -> J(K)/J* − 1`` for ``u_t = K x_t + k_t``, ``K = theta.reshape(shape)``, exactly."""

    def gap(theta: np.ndarray) -> float:
        return float(expected_cost(problem, evaluate_linear_policy(problem, theta.reshape(shape), k)) / j_star - 1)

    return gap


def hessian(f: Any, x0: np.ndarray, h: float = STEP) -> np.ndarray:
    """Central second differences ``(f(x+hi+hj) − f(x+hi−hj) − f(x−hi+hj) + f(x−hi−hj)) / 4h²``."""
    d = x0.size
    eye = np.eye(d) * h
    H = np.empty((d, d))
    for i in range(d):
        for j in range(i, d):
            H[i, j] = H[j, i] = (f(x0 + eye[i] + eye[j]) - f(x0 + eye[i] - eye[j]) - f(x0 - eye[i] + eye[j])
                                 + f(x0 - eye[i] - eye[j])) / (4 * h * h)
    return H


def run_task(task: str) -> dict[str, Any]:
    env = gym.make(f"lqr_gym/{task}", **TASK_ENV_KWARGS.get(task, {}))
    u: Any = env.unwrapped
    problem = u.problem
    features = np.asarray(u.observed_features)[: problem.horizon]
    j_star = float(u.optimal_cost)
    j_best, K, k = best_stationary(problem, features)
    env.close()
    gap = gap_function(problem, j_star, K.shape, k)
    H = hessian(gap, K.ravel())
    eig, vec = np.linalg.eigh(H)
    floor = j_best / j_star - 1
    return {"task": task, "n_gains": int(K.size), "best_linear_gap": floor,
            "best_linear_K": K.tolist(), "hessian": H.tolist(), "eig_min": float(eig[0]), "eig_max": float(eig[-1]),
            "condition": float(eig[-1] / eig[0]) if eig[0] > 0 else None,
            "probe": PROBE, "gap_at_probe_stiff": gap(K.ravel() + PROBE * vec[:, -1]) - floor,
            "gap_at_probe_soft": gap(K.ravel() + PROBE * vec[:, 0]) - floor}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tasks", nargs="+", default=None, help="exact tasks (default: every exact task)")
    ap.add_argument("--out", default="results/gain_sensitivity")
    args = ap.parse_args(argv)
    tasks = args.tasks or [t for t in EXACT if t != "LinearTracking-v0"]
    unknown = sorted(set(tasks) - set(EXACT))
    if unknown:
        ap.error(f"--tasks: not exact tasks of the gap table: {', '.join(unknown)}")
    rows = [run_task(t) for t in tasks]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"step": STEP, "rows": rows}, indent=1) + "\n", encoding="utf-8")
    lines = ["| task | gains | H eigenvalues (min, max) | condition | extra gap of a 0.01 gain error: stiffest "
             "direction | softest direction |", "|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        cond = "—" if r["condition"] is None else f"{r['condition']:.3g}"
        lines.append(f"| {r['task']} | {r['n_gains']} | {r['eig_min']:.3g}, {r['eig_max']:.3g} | {cond} | "
                     f"{100 * r['gap_at_probe_stiff']:+.2f}% | {100 * r['gap_at_probe_soft']:+.3f}% |")
    lines.append(f"\nHessian of the exact gap J(K)/J* − 1 in the state gains at the best stationary linear policy "
                 f"(central differences, step {STEP:g}); `scripts/gain_sensitivity.py`.")
    text = "\n".join(lines) + "\n"
    out.with_suffix(".md").write_text(text, encoding="utf-8")
    print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
