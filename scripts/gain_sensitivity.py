"""How sharp each exact task's optimum is for a linear policy: the Hessian of the exact gap in the state gains.

ARS (and any learner that moves a linear policy's gains by noisy steps) ends near the optimum with some gain
error ``δK``; the gap it pays is ``½ δKᵀ H δK`` with ``H`` the Hessian of ``gap(K) = J(K)/J* − 1`` at the
best stationary linear policy (``scripts/linear_policy_floor.py``). With the same step noise, a task whose
``H`` has a larger top eigenvalue pays a larger gap. For each exact task this script computes, analytically
(``evaluate_linear_policy`` + ``expected_cost``, the backward recursion of notes (2.2.6); no rollouts):

* ``H`` by central second differences of the exact gap in the entries of ``K`` (bias and feature weights
  held at their optimum), its extreme eigenvalues and condition number;
* the gap of a gain error of 0.01 along ``H``'s stiffest direction (exact, not the quadratic model);
* the same in **all of ARS's parameters**: the gains, the bias where the task's ARS recipe has one
  (``with_bias=True`` in ``agents/ars.yml``: AffinePendulum-v0) and the weights of the observed features
  (``t/T``, a reference), at the best policy of that class. ARS moves every parameter by the same noise, so
  this Hessian's condition number is what its random search has to cross (on AffinePendulum-v0 the bias is
  the stiff direction: the gains alone look benign).

Writes ``results/gain_sensitivity.json`` and ``.md``. Usage::

    PYTHONPATH=src .venv/bin/python scripts/gain_sensitivity.py
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import lqr_gym  # noqa: F401  (registers the tasks)
from linear_policy_floor import EXACT, _policy, best_stationary, best_stationary_parameters, task_setup
from lqr_gym.rl.zoo import load_zoo_entry, model_kwargs
from lqr_gym.solvers import evaluate_linear_policy, expected_cost

STEP = 1e-3  # finite-difference step in gain units (the optimal gains are ~0.05-0.2 in RL units)
PROBE = 0.01  # the gain error whose exact gap is reported


def gap_function(problem: Any, j_star: float, shape: tuple[int, int], k: np.ndarray) -> Any:
    """``theta -> J(K)/J* − 1`` for ``u_t = K x_t + k_t``, ``K = theta.reshape(shape)``, exactly."""

    def gap(theta: np.ndarray) -> float:
        return float(expected_cost(problem, evaluate_linear_policy(problem, theta.reshape(shape), k)) / j_star - 1)

    return gap


def parameter_gap_function(problem: Any, j_star: float, F: np.ndarray, bias: bool) -> Any:
    """``theta -> J/J* − 1`` for ARS's linear policy ``u_t = K x_t + b + W f_t`` (``theta`` as in ``_policy``)."""

    def gap(theta: np.ndarray) -> float:
        K, k = _policy(theta, problem.n, problem.m, F, bias)
        return float(expected_cost(problem, evaluate_linear_policy(problem, K, k)) / j_star - 1)

    return gap


def ars_has_bias(task: str) -> bool:
    """Whether the task's ARS recipe (``agents/ars.yml``) gives its ``LinearPolicy`` a bias."""
    kwargs = model_kwargs(load_zoo_entry("ars", f"lqr_gym/{task}"), 1).get("policy_kwargs") or {}
    return bool(kwargs.get("with_bias", False))


def spectrum(f: Any, x0: np.ndarray, floor: float) -> dict[str, Any]:
    """Hessian of ``f`` at ``x0``, its extreme eigenvalues, condition, and the exact extra gap of a 0.01 step
    along its stiffest and softest eigenvectors."""
    H = hessian(f, x0)
    eig, vec = np.linalg.eigh(H)
    return {"hessian": H.tolist(), "eig_min": float(eig[0]), "eig_max": float(eig[-1]),
            "condition": float(eig[-1] / eig[0]) if eig[0] > 0 else None,
            "gap_at_probe_stiff": f(x0 + PROBE * vec[:, -1]) - floor,
            "gap_at_probe_soft": f(x0 + PROBE * vec[:, 0]) - floor}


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
    problem, j_star, features = task_setup(task)
    j_best, K, k = best_stationary(problem, features)
    gap = gap_function(problem, j_star, K.shape, k)
    floor = j_best / j_star - 1
    bias = ars_has_bias(task)
    j_ars, theta = best_stationary_parameters(problem, features, bias)
    ars_floor = j_ars / j_star - 1
    ars = spectrum(parameter_gap_function(problem, j_star, features, bias), theta, ars_floor)
    return {"task": task, "n_gains": int(K.size), "best_linear_gap": floor, "best_linear_K": K.tolist(),
            **spectrum(gap, K.ravel(), floor),
            "ars_parameters": {"n": int(theta.size), "n_bias": problem.m if bias else 0,
                               "n_feature_weights": problem.m * int(features.shape[1]),
                               "best_gap": ars_floor, "theta": theta.tolist(), **ars}}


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
    def cells(r: dict[str, Any]) -> str:
        cond = "—" if r["condition"] is None else f"{r['condition']:.3g}"
        return (f"{r['eig_min']:.3g}, {r['eig_max']:.3g} | {cond} | {100 * r['gap_at_probe_stiff']:+.2f}% | "
                f"{100 * r['gap_at_probe_soft']:+.3f}%")

    lines = ["| task | gains | H eigenvalues (min, max) | condition | extra gap of a 0.01 gain error: stiffest "
             "direction | softest direction |", "|---|---:|---:|---:|---:|---:|"]
    lines += [f"| {r['task']} | {r['n_gains']} | {cells(r)} |" for r in rows]
    lines.append(f"\nHessian of the exact gap J(K)/J* − 1 in the state gains at the best stationary linear policy "
                 f"(central differences, step {STEP:g}); `scripts/gain_sensitivity.py`.")
    lines += ["\nThe same in all of ARS's parameters (its recipe's `LinearPolicy`: gains, bias if `with_bias`, "
              "weights of the observed features), at the best policy of that class:\n",
              "| task | parameters | H eigenvalues (min, max) | condition | extra gap of a 0.01 error: stiffest "
              "direction | softest direction |", "|---|---|---:|---:|---:|---:|"]
    for r in rows:
        a = r["ars_parameters"]
        nw = a["n_feature_weights"]
        what = (f"{r['n_gains']} gains" + (f" + {a['n_bias']} bias" if a["n_bias"] else "")
                + (f" + {nw} feature weight{'s' if nw > 1 else ''}" if nw else ""))
        lines.append(f"| {r['task']} | {what} | {cells(a)} |")
    text = "\n".join(lines) + "\n"
    out.with_suffix(".md").write_text(text, encoding="utf-8")
    print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
