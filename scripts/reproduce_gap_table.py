"""Reproduce the README's gap table: five RL baselines vs the exact optimum on every exact task (issue #9 §2).

Runs ``lqr-gym compare`` (:func:`lqr_gym.rl.compare.run_compare`) with the zoo's tuned hyperparameters and
budgets (``agents/*.yml``) for PPO, SAC, TD3, A2C and ARS on every exact task (3 seeds; 5 on
LinearPendulum-v0 and Laplacian-v0), then the nonlinear tasks against iLQR/LQR, and writes
``results/gap_table/``::

    results.json, results.csv        every row (and per-seed unit results in results.json)
    results.md                       the per-task tables of ``compare``
    learning_curves.png              cost vs timesteps per algorithm, shaded across seeds, J* drawn in
    gap_table.md                     the README's table: per task the best RL baseline's exact gap with its
                                     95% CI (the Monte Carlo gap beside it), the 5% target; then every
                                     algorithm's exact gap per task and the 20% target
    units/, models/                  per-unit results (resume; committed) and the trained SB3 zips (not)

Work is done in priority order (``GROUPS``): after each task the tables are rewritten over every task's
finished, up-to-date units (``--tasks`` restricts what is trained, not what is tabled), so an interrupted run
leaves a consistent partial table; ``last_run.json`` records the invocation's wall time, ``--jobs`` and
tasks. The run resumes: rerun the script and finished (task, algorithm, seed) units are reused. ``--jobs 2``
by default (this 2-core machine);
``--quick`` is a smoke test with tiny budgets (the first group only, 1 seed, 2000 steps, 10 episodes).

Usage::

    .venv/bin/python scripts/reproduce_gap_table.py [--out results/gap_table] [--jobs 2] [--tasks T ...]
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

import lqr_gym  # noqa: F401  (registers the tasks)
from lqr_gym.rl.compare import CompareConfig, ResultStore, atomic_write_text, plan_units, run_compare, validate_config
from lqr_gym.rl.results import AgentRow, Summary, markdown_tables, summarize, write_outputs
from lqr_gym.rl.tasks import has_exact_optimum
from lqr_gym.rl.units import check_unit_result

ALGOS = ["ppo", "sac", "td3", "a2c", "ars"]
#: The model-based reference (issue #9 §4): certainty equivalence, on the exact (LQ) tasks only. It is reported
#: beside the model-free baselines, never as "the best RL baseline" (it is given the task's cost and model class).
MODEL_BASED = ["ce"]
#: Tasks in priority order, grouped (tables are refreshed after each group), with their number of seeds.
GROUPS: list[list[tuple[str, int]]] = [
    [("LinearPendulum-v0", 5), ("Laplacian-v0", 5)],
    [("StochasticPendulum-v0", 3), ("SmoothPendulum-v0", 3), ("LinearTracking-v0", 3)],
    [("AffinePendulum-v0", 3), ("TimeVaryingPendulum-v0", 3), ("DelayedPendulum-v0", 3)],
    [("BrokenMotorPendulums-v0", 3), ("RandomLQR-v0", 3), ("LinearQuadratic-v0", 3)],
    [("PendulumBalance-v0", 3), ("CartPoleBalance-v0", 3), ("PendulumSwingUp-v0", 3)],
]
TASK_ENV_KWARGS: dict[str, dict[str, Any]] = {
    # The optimum is time-varying: observing t/T lets a stationary learned policy represent it (fair).
    "TimeVaryingPendulum-v0": {"observe_time": True},
    # The optimum's feedforward follows the reference: observing the target (x*_t, u*_t), as RL tracking tasks
    # do, makes the optimum almost exactly linear in the observation (+4e-6, scripts/linear_policy_floor.py);
    # with (x, t/T) the best linear policy is +1457% and RL sat at ~3e4% (session 2's table).
    "LinearTracking-v0": {"observe_reference": True},
    # The generic LQ task defaults to the pendulum in physical units; in RL units it is LinearPendulum-v0.
    "LinearQuadratic-v0": {"units": "rl"},
}
TARGET_BEST, TARGET_EACH = 0.05, 0.20
ROOT = Path(__file__).resolve().parents[1]
#: ``scripts/timing_rerun.py``'s summary of the clean full rerun (``--out results/gap_table_timing``).
CLEAN_TIMING = ROOT / "results/gap_table_timing/timing.json"


def _pct(x: float | None) -> str:
    if x is None or not np.isfinite(x):
        return "—" if x is None else "diverged"
    return f"{100 * x:+.1f}%" if abs(x) < 100 else f"{100 * x:+.1e}%"


def _headline(r: AgentRow) -> float | None:
    """The gap a verdict uses: the exact-gap estimate (excess cost), else the Monte Carlo gap."""
    return r.excess_gap if r.excess_gap is not None else r.gap


def _ci(r: AgentRow) -> str:
    if r.excess_gap_ci_low is None or r.excess_gap_ci_high is None:
        return ""
    return f" [{_pct(r.excess_gap_ci_low)}, {_pct(r.excess_gap_ci_high)}]"


def _seed_gaps(results: dict[str, dict[str, Any]], units: list[Any], task: str, algo: str,
               j_star: float | None, exact: bool = True) -> list[float]:
    """Each seed's own gap: its exact gap (mean episode excess cost / J*) on an exact task, else its Monte
    Carlo gap against the task's reference cost ``j_star`` (mean episode cost / J_ref − 1)."""
    out = []
    for u in units:
        if u.task == task and u.agent == algo and u.kind == "rl" and u.key in results and j_star:
            result = results[u.key]
            ex = result.get("excess_costs")
            if exact and ex is not None:
                out.append(float(np.mean(ex)) / j_star)
            elif not exact and result.get("mean_cost") is not None:
                out.append(float(result["mean_cost"]) / j_star - 1.0)
    return out


def gap_table_markdown(summary: Summary, units: list[Any], results: dict[str, dict[str, Any]],
                       last_run: dict[str, Any], episodes: int, clean: dict[str, Any] | None = None) -> str:
    """The README's tables: best RL baseline per task (5% target) and every algorithm per task (20% target)."""
    lines = [
        "| task | J* | best RL baseline | exact gap [95% CI] | MC gap | within 5%? |",
        "|---|---:|---|---:|---:|:---:|",
    ]
    columns = ALGOS + MODEL_BASED
    per_algo: list[str] = [
        "| task | " + " | ".join(a.upper() for a in ALGOS) + " | " + " | ".join(
            f"{a.upper()} (model-based)" for a in MODEL_BASED) + " |",
        "|---|" + "---:|" * len(columns),
    ]
    for ts in summary.tasks:
        everything = [r for r in ts.rows if r.kind == "rl" and _headline(r) is not None]
        rl = [r for r in everything if r.agent not in MODEL_BASED]
        name = ts.title.split("/", 1)[-1]
        ref = "" if ts.reference_exact else f" ({ts.reference_label}, not exact)"
        jstar = "—" if ts.J_star is None else f"{ts.J_star:.4g}{ref}"
        if not rl:
            lines.append(f"| {name} | {jstar} | — | — | — | not run |")
            continue
        best = min(rl, key=lambda r: h if (h := _headline(r)) is not None else np.inf)
        g = _headline(best)
        assert g is not None
        target = TARGET_BEST if ts.reference_exact else 0.10
        ok = "**yes**" if g <= target else "no"
        lines.append(
            f"| {name} | {jstar} | {best.label} ({best.n_seeds} seeds, {best.timesteps:,} steps) "
            f"| {_pct(best.excess_gap)}{_ci(best)} | {_pct(best.gap)} | {ok} |"
        )
        cells = []
        by_algo = {r.agent: r for r in everything}
        for a in columns:
            r = by_algo.get(a)
            if r is None:
                cells.append("—")
                continue
            h = _headline(r)
            seeds = _seed_gaps(results, units, ts.task, a, ts.J_star, ts.reference_exact)
            spread = (f" (seeds {_pct(min(seeds))}…{_pct(max(seeds))})" if len(seeds) > 1 else "")
            mark = " ✓" if (h is not None and ts.reference_exact and h <= TARGET_EACH and a in ALGOS) else ""
            cells.append(f"{_pct(h)}{_ci(r)}{spread}{mark}")
        per_algo.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Exact gap = mean over training seeds of each seed's mean episode sum of `info[\"excess_cost\"]` (the "
        "optimal advantage of every action taken) / J*, an unbiased low-variance estimate of (J^π − J*)/J*; "
        "its 95% CI is a t-interval over seeds (over episodes for one seed). MC gap = (J − J*)/J* from the "
        f"episode costs ({episodes} evaluation episodes, the same for every agent). Non-exact tasks use the "
        "MC gap against their reference (iLQR/LQR) and a 10% target.",
        "",
        "Every algorithm (exact gap, mean over seeds [95% CI] (seed range); the non-exact tasks: MC gap against "
        "the reference, mean over seeds (seed range); ✓ = within 20% of J*; CE = certainty equivalence, "
        "model-based, on the LQ tasks only, not counted as an RL baseline):",
        "",
        *per_algo,
        "",
        *selection_lines(units, results),
        _last_run_line(last_run),
        "",
        *unit_time_lines(units, results, clean),
    ]
    return "\n".join(lines)


def selection_lines(units: list[Any], results: dict[str, dict[str, Any]]) -> list[str]:
    """One line per (task, algorithm) whose units kept their best checkpoint (``KeepBest``, the unit's
    ``selection``): the step each seed's checkpoint was taken at and the selection episodes' env steps, which
    the learner spent beside the training budget that the tables show."""
    kept: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for u in units:
        sel = (results.get(u.key) or {}).get("selection")
        if sel is not None:
            kept.setdefault((u.task, u.agent), []).append(sel)
    if not kept:
        return []
    lines = ["Best checkpoint instead of the last iterate (`lqr_gym.rl.training.KeepBest`, the entry's `callback`; "
             "selected on held-out episodes, none of them an evaluation episode):"]
    for (task, agent), sels in kept.items():
        steps = ", ".join(f"{int(s['selected_timesteps']):,}" for s in sels)
        extra = [int(s["selection_env_steps"]) for s in sels]
        spread = f"{min(extra):,}" if min(extra) == max(extra) else f"{min(extra):,}–{max(extra):,}"
        lines.append(f"- {task.removeprefix('lqr_gym/')} {agent.upper()}: checkpoints at {steps} steps (per seed); "
                     f"{spread} selection env steps per unit beside its budget.")
    return [*lines, ""]


def _secs(t: float) -> str:
    return f"{t:.0f} s" if t >= 10 else f"{t:.1f} s"


def _last_run_line(last_run: dict[str, Any]) -> str:
    """The last invocation that trained: its wall time, ``--jobs`` and tasks (``last_run.json``)."""
    if not last_run:
        return "Run time of the last invocation: not recorded."
    tasks = last_run.get("tasks") or []
    scope = "every task" if last_run.get("all_tasks") else ", ".join(tasks)
    return (f"Run time of the last invocation that trained units: {last_run['wall_time_s'] / 60:.1f} min wall, "
            f"`--jobs {last_run['jobs']}` on a shared 2-core machine, over {scope} "
            "(`scripts/reproduce_gap_table.py`, resumable; finished units are reused).")


def unit_time_lines(units: list[Any], results: dict[str, dict[str, Any]],
                    clean: dict[str, Any] | None = None) -> list[str]:
    """Per algorithm: finished units, median and range of their training time, and the table's summed unit time.

    The times are those the units recorded when they ran (this machine, usually beside a second job). Without
    ``clean`` their sum estimates a full rerun from scratch: about half of it in wall time with ``--jobs 2``.
    ``clean`` is ``scripts/timing_rerun.py``'s summary (``timing.json``) of a clean rerun of every unit; with it
    the measured wall time and core-minutes of that rerun are printed beside the recorded sum instead.
    """
    train: dict[str, list[float]] = {}
    total = 0.0
    for u in units:
        r = results.get(u.key)
        if r is None or r.get("kind") != "rl":
            continue
        t = float(r.get("train_wall_time_s") or 0.0)
        train.setdefault(str(r["agent"]), []).append(t)
        total += t + float(r.get("eval_wall_time_s") or 0.0)
    if not train:
        return []
    lines = ["| algorithm | units | training time per unit: median (range) |", "|---|---:|---:|"]
    for a in [*ALGOS, *MODEL_BASED]:
        if a in train:
            ts = train[a]
            lines.append(f"| {a.upper()} | {len(ts)} | {_secs(float(np.median(ts)))} "
                         f"({_secs(min(ts))}–{_secs(max(ts))}) |")
    if clean is None:
        lines += ["", f"Summed unit time (training + evaluation, as recorded): {total / 60:.0f} core-minutes, i.e. "
                  f"≈ {total / 120:.0f} min of wall time for a rerun from scratch with `--jobs 2`.", ""]
        return lines
    remaining = int(clean.get("units_remaining") or 0)
    scope = "every unit" if remaining == 0 else f"{int(clean['units_compared'])} of its units"
    projected = float(clean["projected_total_s"])
    tail = (f"the projected clean sum of the table as it was then: {projected / 60:.0f} core-minutes" if remaining == 0
            else f"with the {remaining} units it did not reach projected at their algorithm's clean/recorded ratio, "
                 f"the full table's clean sum is {projected / 60:.0f} core-minutes, ≈ {projected / 120:.0f} min of "
                 "wall time with `--jobs 2`")
    lines += ["", f"Summed unit time (training + evaluation, as recorded): {total / 60:.0f} core-minutes. Most "
              f"units were trained beside other jobs, so this overstates a rerun: a clean rerun of {scope}, "
              f"`--jobs 2` with nothing beside it, took {float(clean['rerun_wall_s']) / 60:.1f} min of wall time "
              f"(the time at least one of its units was running) and {float(clean['rerun_s']) / 60:.0f} "
              f"core-minutes over {int(clean['units_compared'])} units "
              f"(`{CLEAN_TIMING.with_suffix('.md').relative_to(ROOT)}`, `scripts/timing_rerun.py`; {tail}). "
              "These times depend on the machine.", ""]
    return lines


def _config(tasks: list[tuple[str, int]], args: argparse.Namespace, seeds: int | None = None) -> CompareConfig:
    n = max(s for _, s in tasks) if seeds is None else seeds
    names = [t for t, _ in tasks]
    exact = [t for t in names if has_exact_optimum(f"lqr_gym/{t}")]
    return CompareConfig(
        tasks=names, algos=ALGOS, task_algos={t: ALGOS + MODEL_BASED for t in exact},
        seeds=list(range(1 if args.quick else n)),
        task_env_kwargs={t: TASK_ENV_KWARGS[t] for t in names if t in TASK_ENV_KWARGS},
        episodes=10 if args.quick else args.episodes, out=args.out, jobs=args.jobs,
        timesteps=2000 if args.quick else None,
    )


def write_tables(tasks: list[tuple[str, int]], args: argparse.Namespace, last_run: dict[str, Any],
                 failed: dict[str, str]) -> None:
    """Rewrite results.* and gap_table.md over every finished, up-to-date unit of ``tasks``."""
    units: list[Any] = []
    for task, n in tasks:
        cfg = _config([(task, n)], args)
        resolved, out = validate_config(cfg)
        units += plan_units(cfg, resolved, out)
    store = ResultStore(Path(args.out), check=check_unit_result)
    results = {u.key: r for u in units if (r := store.load(u.unit_path, u.config_hash)) is not None}
    summary = summarize(units, results)
    cfg_all = _config(tasks, args)
    write_outputs(Path(args.out), cfg_all, summary, units, results, failed=failed,
                  wall_time=float(last_run.get("wall_time_s", 0.0)))
    clean = (json.loads(CLEAN_TIMING.read_text())
             if CLEAN_TIMING.exists() and Path(args.out).resolve() != CLEAN_TIMING.parent else None)
    table = gap_table_markdown(summary, units, results, last_run, cfg_all.episodes, clean)
    atomic_write_text(Path(args.out) / "gap_table.md", table + "\n" + markdown_tables(summary))


def main(argv: list[str] | None = None) -> int:
    """Run the comparison group by group and write the tables."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="results/gap_table")
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--tasks", nargs="+", help="restrict to these tasks (kept in priority order)")
    parser.add_argument("--tables-only", action="store_true", help="rewrite the tables from finished units")
    parser.add_argument("--quick", action="store_true", help="smoke test: tiny budgets, 1 seed")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)

    start = time.perf_counter()
    groups = [[(t, n) for t, n in group if f"lqr_gym/{t}" in gym.registry]
              for group in (GROUPS[:1] if args.quick else GROUPS)]
    # The tables always cover every task (units finished in earlier invocations are reused; a stale unit, whose
    # recipe changed since, is left out); --tasks only restricts what this invocation trains.
    everything = [tn for group in groups for tn in group]
    last_path = Path(args.out) / "last_run.json"
    last_run: dict[str, Any] = json.loads(last_path.read_text()) if last_path.exists() else {}
    done: list[str] = []
    failed: dict[str, str] = {}
    for group in groups:
        for task, n in group:  # one compare per task (its own number of seeds), tables rewritten after each
            if args.tables_only or (args.tasks and task not in args.tasks):
                continue
            run = run_compare(_config([(task, n)], args), progress=not args.no_progress, print_table=False)
            failed.update(run.failed)
            done.append(task)
            last_run = {"wall_time_s": time.perf_counter() - start, "jobs": args.jobs, "tasks": done,
                        "all_tasks": not args.quick and len(done) == len(everything),
                        "finished": time.strftime("%Y-%m-%d %H:%M")}
            atomic_write_text(last_path, json.dumps(last_run, indent=1) + "\n")
            write_tables(everything, args, last_run, failed)
            print(f"[{time.strftime('%H:%M:%S')}] {task} done; tables over every task -> {args.out}/gap_table.md",
                  flush=True)
    if args.tables_only:
        write_tables(everything, args, last_run, failed)
    if failed:
        print(f"failed units: {failed}", file=sys.stderr)
    print((Path(args.out) / "gap_table.md").read_text(encoding="utf-8"))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
