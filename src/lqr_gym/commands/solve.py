"""``lqr-gym solve ENV``: the exact LQR solution of a task — gains, value matrix, closed loop and ``J*``."""

from __future__ import annotations

import argparse
import json
from typing import Any, get_args

import numpy as np

from lqr_gym.agents.lqr import LQRAgent
from lqr_gym.commands import (
    CLIError,
    add_env_arguments,
    console,
    fmt,
    fmt_complex,
    fmt_matrix,
    fmt_pct,
    lq_problem,
    make_env,
    parse_env_kwargs,
)
from lqr_gym.solvers import DareMethod, default_engine

__all__ = ["add_parser", "run", "solve_summary"]


def _eig_list(eig: np.ndarray) -> list[Any]:
    return [complex(v) if abs(np.imag(v)) > 1e-12 else float(np.real(v)) for v in eig]


def solve_summary(env: Any, *, infinite_horizon: bool = False, method: DareMethod | None = None) -> dict[str, Any]:
    """Everything ``solve`` prints, as plain Python values.

    Keys: ``horizon, n, m, infinite_horizon, K, k_ff, V0, G0, W0, eigenvalues, spectral_radius, J`` (the
    agent's analytic expected cost over the task's horizon) and ``J_star`` (the finite-horizon optimum);
    stationary solves add ``average_cost`` and ``dare_iterations``.
    """
    optimum = LQRAgent.from_env(env)
    agent = optimum if not infinite_horizon else LQRAgent.from_env(env, infinite_horizon=True, method=method)
    problem = agent.problem
    K, k = agent.gain(0)
    eig = agent.closed_loop_eigenvalues(0)
    out: dict[str, Any] = {
        "horizon": problem.horizon,
        "n": problem.n,
        "m": problem.m,
        "infinite_horizon": infinite_horizon,
        "K": K.tolist(),
        "k_ff": k.tolist(),
        "V0": agent.V0.tolist(),
        "eigenvalues": _eig_list(eig),
        "spectral_radius": float(np.max(np.abs(eig))),
        "J": agent.expected_cost(),
        "J_star": optimum.expected_cost(),
    }
    if infinite_horizon:
        from lqr_gym.solvers import StationaryLQR

        assert isinstance(agent.solution, StationaryLQR)
        out["G0"] = agent.solution.G.tolist()
        out["average_cost"] = agent.solution.average_cost
        out["dare_iterations"] = agent.solution.iterations
        out["method"] = agent.method
    else:
        sol = optimum.policy_solution
        out["G0"] = sol.G[0].tolist()
        out["W0"] = float(sol.W[0])
    return out


def run(args: argparse.Namespace) -> int:
    """Solve and print."""
    if args.method is not None and not args.infinite_horizon:
        raise CLIError("--method selects the DARE solver; it only applies with --infinite-horizon")
    # A few small solves (the env's own, then the agent's): milliseconds in Python, while the compiled engine
    # would first import numba and load its kernels (~0.5 s of this command's cold start).
    with default_engine("python"):
        env_id, env = make_env(args.env, parse_env_kwargs(args.env_kwargs))
        try:
            lq_problem(env, env_id)
            summary = solve_summary(env, infinite_horizon=args.infinite_horizon, method=args.method)
        finally:
            env.close()
    summary["env_id"] = env_id
    if args.json:
        print(json.dumps(summary, indent=2, default=lambda z: [z.real, z.imag]))
        return 0

    from rich import box
    from rich.table import Table

    inf = args.infinite_horizon
    T, n, m = summary["horizon"], summary["n"], summary["m"]
    kind = "stationary LQR (DARE, 2.2.15)" if inf else "finite-horizon LQR (2.2.11)"
    table = Table(box=box.SIMPLE, show_header=False, pad_edge=False)
    table.add_column(style="bold", no_wrap=True)
    table.add_column()
    sub = "∞" if inf else "0"
    table.add_row(f"K_{sub}", fmt_matrix(summary["K"]))
    if np.any(np.asarray(summary["k_ff"])):
        table.add_row(f"k_{sub}", fmt_matrix(summary["k_ff"]))
    table.add_row("V∞" if inf else "V_0", fmt_matrix(summary["V0"]))
    eig = "  ".join(fmt_complex(e) for e in summary["eigenvalues"])
    table.add_row(f"eig(A + B K_{sub})", f"{eig}   (max |λ| = {fmt(summary['spectral_radius'], 4)})")
    if inf:
        table.add_row("average cost/step", fmt(summary["average_cost"]))
        table.add_row(f"J of K∞ over T={T}", fmt(summary["J"]))
        table.add_row("J* (optimum)", fmt(summary["J_star"]))
        if summary["J_star"]:
            excess = (summary["J"] - summary["J_star"]) / abs(summary["J_star"])
            table.add_row("excess (J − J*)/J*", fmt_pct(excess))
    else:
        table.add_row("J* = E[J_0(x_0)]", fmt(summary["J_star"]))
    out = console()
    out.print(f"[bold]{env_id}[/bold] — {kind}, n={n}, m={m}, T={T}")
    out.print(table)
    out.print("u = K x + k;  J_t(x) = ½ xᵀV_t x + G_tᵀx + W_t (half form)", style="dim")
    out.print("J* is analytic — over the env's x0 distribution and noise — not simulated", style="dim")
    return 0


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``solve``."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "solve", help="print the exact LQR solution of a task",
        description="Solve a linear-quadratic task exactly: gains K_0 (or the stationary K∞), the value "
        "matrix, the closed-loop eigenvalues of A + BK and the optimal expected cost J*.",
    )
    add_env_arguments(parser)
    parser.add_argument("--infinite-horizon", action="store_true",
                        help="the stationary DARE policy (2.2.15) instead of the finite-horizon optimum")
    parser.add_argument("--method", choices=get_args(DareMethod), default=None,
                        help="DARE solver for --infinite-horizon (default: doubling)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.set_defaults(handler=run)
    return parser
