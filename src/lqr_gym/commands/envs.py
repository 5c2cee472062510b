"""``lqr-gym envs``: the task catalogue with each task's sizes, horizon and whether ``J*`` is exact."""

from __future__ import annotations

import argparse
import json
from typing import Any

import gymnasium as gym

from lqr_gym.commands import console
from lqr_gym.problems import LQProblem

__all__ = ["add_parser", "describe", "run"]


def describe(env_id: str) -> dict[str, Any]:
    """``n``, ``m`` and ``horizon`` of a registered task, read from a default instance.

    For LQ tasks from ``env.unwrapped.problem``, with the env's units: ``J*`` (``optimal_cost``), the
    half-width of the divergence region and the union bound on the optimal policy leaving it or clipping
    (``exit_probability_bound``); otherwise from the spaces and ``env.unwrapped.horizon``.
    """
    env = gym.make(env_id)
    try:
        base = env.unwrapped
        problem = getattr(base, "problem", None)
        if isinstance(problem, LQProblem):
            region = getattr(base, "region", None)
            bound = getattr(base, "exit_probability_bound", None)
            j_star = getattr(base, "optimal_cost", None)
            return {
                "n": problem.n, "m": problem.m, "horizon": problem.horizon, "units": getattr(base, "units", None),
                "J_star": None if j_star is None else float(j_star),
                "region": None if region is None else float(max(region)),
                "exit_probability_bound": None if bound is None else float(bound),
            }
        obs_shape = getattr(env.observation_space, "shape", None) or (None,)
        act_shape = getattr(env.action_space, "shape", None) or (None,)
        n = obs_shape[0]
        if n is not None:  # entries after the state: t/T (observe_time), a task's features
            n -= int(getattr(base, "extra_features", int(bool(getattr(base, "observe_time", False)))))
        horizon = getattr(base, "horizon", None)
        return {"n": n, "m": act_shape[0], "horizon": None if horizon is None else int(horizon)}
    finally:
        env.close()


def run(args: argparse.Namespace) -> int:
    """Print the catalogue (only tasks whose module is installed)."""
    import lqr_gym  # noqa: F401  # registers the tasks
    from lqr_gym.envs.registration import TASKS

    rows: list[dict[str, Any]] = []
    missing = 0
    for task in TASKS:
        if task.id not in gym.registry:
            missing += 1
            continue
        row: dict[str, Any] = {"id": task.id, "exact_optimum": task.exact_optimum, "summary": task.summary}
        try:
            row.update(describe(task.id))
        except Exception as exc:  # one broken task must not hide the others
            row.update(n=None, m=None, horizon=None, error=f"{type(exc).__name__}: {exc}")
        rows.append(row)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0

    from rich import box
    from rich.table import Table

    table = Table(title="lqr_gym tasks", box=box.SIMPLE_HEAD, title_justify="left")
    table.add_column("id", no_wrap=True)
    table.add_column("n", justify="right")
    table.add_column("m", justify="right")
    table.add_column("T", justify="right")
    table.add_column("optimum", no_wrap=True)
    table.add_column("units", no_wrap=True)
    table.add_column("J*", justify="right")
    table.add_column("|obs| ≤", justify="right")
    table.add_column("P(exit or clip) ≤", justify="right")
    if args.verbose:
        table.add_column("what")

    def cell(v: Any) -> str:
        return "–" if v is None else str(v)

    for row in rows:
        optimum = "exact J*" if row["exact_optimum"] else "baseline"
        j_star, region, bound = row.get("J_star"), row.get("region"), row.get("exit_probability_bound")
        cells = [row["id"], cell(row["n"]), cell(row["m"]), cell(row["horizon"]), optimum, cell(row.get("units")),
                 "–" if j_star is None else f"{j_star:.4g}", "–" if region is None else f"{region:g}",
                 "–" if bound is None else f"{bound:.1e}"]
        if "error" in row:
            cells[4] = f"[red]error[/red] ({row['error'][:40]})"
        if args.verbose:
            cells.append(row["summary"])
        table.add_row(*cells)
    out = console()
    out.print(table)
    out.print("exact J*: analytic optimum known (lqr-gym solve ENV), in the env's units; baseline: reference only. "
              "|obs| ≤: the divergence region (the observation Box); leaving it ends the episode with the optimal "
              "cost-to-go as penalty. P(exit or clip): union bound on the optimal policy ever leaving it or "
              "clipping, from its exact Gaussian state distribution", style="dim")
    if missing:
        out.print(f"{missing} catalogued task(s) not installed yet", style="dim")
    return 0


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``envs``."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "envs", help="list the tasks", description="List the registered lqr_gym tasks: sizes n, m, horizon T "
        "and whether the optimum is exact.",
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("-v", "--verbose", action="store_true", help="add a one-line description per task")
    parser.set_defaults(handler=run)
    return parser
