"""The comparison behind ``lqr-gym compare``: RL baselines beside the analytic optimum.

A comparison is a set of **units** — (task, agent, seed) — each scored on the same evaluation protocol
(:class:`~lqr_gym.rl.training.EvalProtocol`: the same evaluation seed and hence the same initial states for
every agent). Analytic units (the named agents of :mod:`lqr_gym.agents.registry`: ``lqr``, the exact
finite-horizon optimum, ``lqr_stationary``, ``ilqr`` where it exists, ...) are cheap; RL units train one
model with one seed.

The results directory::

    OUT/units/<task>/<agent>/seed<k>.json   one finished unit (the completion marker; analytic: <agent>.json)
    OUT/models/<task>/<agent>_seed<k>.zip   its SB3 model (``lqr-gym evaluate <task> --agent ...zip``)
    OUT/results.json, results.csv, results.md, learning_curves.png, sample_efficiency.png   the aggregate
    OUT/tensorboard/...                     SB3's TensorBoard logs (``--tensorboard``)
    OUT/.lock                               held (flock) while a run uses the directory

This module is only the orchestration, :func:`run_compare`; the pieces, one concept per module:

* :mod:`lqr_gym.rl.config` — :class:`CompareConfig`, up-front validation, the unit plan, seeds;
* :mod:`lqr_gym.rl.tasks` — task lookup and the analytic agents tried on each task;
* :mod:`lqr_gym.rl.units` — :class:`UnitSpec` and its hash, :func:`execute_unit`, the unit schema;
* :mod:`lqr_gym.rl.store` — atomic writes, the verified unit store, the directory lock;
* :mod:`lqr_gym.rl.backends` — serial, process pool (workers die with the driver), Ray;
* :mod:`lqr_gym.rl.progress` — progress bars;
* :mod:`lqr_gym.rl.results` and :mod:`lqr_gym.rl.plots` — aggregation, tables and figures.

A rerun skips every unit whose file exists with the same configuration hash and an intact content digest
(resume) and redoes the rest; a unit file that was edited, is corrupt or malformed is redone with a
warning. The names other modules import from here (``CompareConfig``, ``atomic_write_text``, ...) are
re-exported.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lqr_gym.rl.backends import run_pool, run_ray, run_serial
from lqr_gym.rl.config import CompareConfig, cost_estimate, parse_seeds, plan_units, validate_config
from lqr_gym.rl.progress import Progress
from lqr_gym.rl.provenance import environment_counts
from lqr_gym.rl.store import OutDirLock, ResultStore, UnitFileWarning, atomic_write_bytes, atomic_write_text
from lqr_gym.rl.tasks import ANALYTIC_AGENTS, analytic_agents_for, resolve_task, task_slug
from lqr_gym.rl.units import (
    DEFAULT_EVAL_SEED,
    FORMAT_VERSION,
    UnitOutcome,
    UnitSpec,
    check_unit_result,
    execute_unit,
)

__all__ = [
    "ANALYTIC_AGENTS",
    "DEFAULT_EVAL_SEED",
    "FORMAT_VERSION",
    "CompareConfig",
    "CompareRun",
    "OutDirLock",
    "ResultStore",
    "UnitFileWarning",
    "UnitOutcome",
    "UnitSpec",
    "analytic_agents_for",
    "atomic_write_bytes",
    "atomic_write_text",
    "execute_unit",
    "parse_seeds",
    "plan_units",
    "resolve_task",
    "run_compare",
    "task_slug",
    "validate_config",
]


@dataclass
class CompareRun:
    """What :func:`run_compare` returns."""

    config: CompareConfig
    out: Path
    units: list[UnitSpec]
    results: dict[str, dict[str, Any]]
    skipped: list[str]
    failed: dict[str, str]
    summary: Any  # lqr_gym.rl.results.Summary
    wall_time: float
    recomputed: dict[str, str]  # key -> why its file was not reused (edited, corrupt, malformed)


def _load_finished(store: ResultStore, units: list[UnitSpec]) -> tuple[dict[str, dict[str, Any]], dict[str, str]]:
    """Finished results by key, and the keys whose files exist but were rejected (why)."""
    results: dict[str, dict[str, Any]] = {}
    rejected: dict[str, str] = {}
    for spec in units:
        prev = store.load(spec.unit_path, spec.config_hash)
        if prev is not None:
            results[spec.key] = prev
        elif spec.unit_path in store.rejected:
            rejected[spec.key] = store.rejected[spec.unit_path]
    return results, rejected


def _consoles(console: Any) -> tuple[Any, Any]:
    from rich.console import Console

    if console is not None:
        return console, console
    out_console = Console()
    if not out_console.is_terminal or out_console.width < 150:
        out_console = Console(width=max(out_console.width, 150))  # the table has 10 columns
    return Console(stderr=True), out_console


def run_compare(
    config: CompareConfig,
    *,
    progress: bool = True,
    console: Any = None,
    print_table: bool = True,
) -> CompareRun:
    """Run (or resume) a comparison and write its results.

    Parameters
    ----------
    config
        The comparison.
    progress
        Show rich progress bars (training timesteps per unit, evaluation, units done).
    console
        A ``rich.console.Console`` (default: a new one on stderr for bars, stdout for the table).
    print_table
        Print the table(s) when done.

    Returns
    -------
    CompareRun
        Unit results by key (finished now or earlier), the keys skipped because they were already done,
        the units that failed (key → error), the units whose files were rejected and redone, and the
        aggregate summary.

    Raises
    ------
    InvalidArgumentError
        For a bad configuration (before any work starts), or when another run holds ``config.out``.
    """
    from lqr_gym.rl.results import render_tables, summarize, write_outputs

    start = time.perf_counter()
    tasks, out = validate_config(config)
    units = plan_units(config, tasks, out)
    with OutDirLock(out):
        store = ResultStore(out, check=check_unit_result)
        results, recomputed = _load_finished(store, units) if config.resume else ({}, {})
        skipped = [u.key for u in units if u.key in results]
        todo = sorted((u for u in units if u.key not in results), key=lambda u: -cost_estimate(u))
        failed: dict[str, str] = {}
        err_console, out_console = _consoles(console)

        with Progress(err_console, enabled=progress, n_units=len(units), n_done=len(skipped)) as bars:

            def done(spec: UnitSpec, outcome: UnitOutcome | BaseException) -> None:
                if isinstance(outcome, BaseException):
                    failed[spec.key] = f"{type(outcome).__name__}: {outcome}"
                    bars.finish(spec.key, failed=True)
                    return
                reason = check_unit_result(outcome.result)
                if reason is not None:
                    failed[spec.key] = f"malformed unit result: {reason}"
                    bars.finish(spec.key, failed=True)
                    return
                results[spec.key] = store.save(spec.unit_path, outcome.result, outcome.files)
                bars.finish(spec.key)

            reporter = bars.report if progress else None
            execute = execute_unit  # looked up now: tests replace it on this module
            if config.ray_address is not None:
                run_ray(todo, config.ray_address, execute, done)
            elif config.jobs > 1 and len(todo) > 1:
                run_pool(todo, config.jobs, execute, done, reporter)
            else:
                run_serial(todo, execute, done, reporter)

        summary = summarize(units, results)
        wall = time.perf_counter() - start
        write_outputs(out, config, summary, units, results, failed=failed, wall_time=wall)
    if print_table:
        render_tables(summary, out_console)
        if skipped:
            out_console.print(f"resumed: {len(skipped)} finished unit(s) reused from {out}")
        for key, why in recomputed.items():
            out_console.print(f"[yellow]recomputed[/yellow] {key}: {why}")
        for key, err in failed.items():
            out_console.print(f"[red]failed[/red] {key}: {err}")
        for line, n in environment_counts(results.values()):
            out_console.print(f"RL units ({n}) trained on: {line}", style="dim", soft_wrap=True)
        out_console.print(f"results: {out / 'results.json'}, {out / 'results.csv'}, "
                          f"{out / 'learning_curves.png'}")
    return CompareRun(config, out, units, results, skipped, failed, summary, wall, recomputed)
