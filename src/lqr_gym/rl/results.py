"""Aggregate finished units into the gap table; write ``results.json``, ``results.csv``, ``results.md``.

For each task the **reference** ``J*`` is the analytic ``expected_cost()`` of the exact LQR agent on tasks
with an exact optimum (DESIGN.md, "Evaluation protocol and the gap"); on other tasks it is the lowest
Monte Carlo cost among the analytic agents (iLQR, tracking LQR, LQR of the linearisation), and the table
says so. Every agent's row has::

    gap = (J − J*) / J*

where ``J`` is the mean evaluation cost. For an RL algorithm trained with several seeds, ``J`` is the mean
over seeds of each seed's mean cost and the 95% interval is Student's t over those seed means (the spread
that matters: training luck); with one seed it is that seed's episode interval.

The **headline** is the exact gap, on tasks with an exact optimum::

    excess_gap = mean episode Σ_t info["excess_cost"] / J*

The env reports per step the optimal advantage ``A*_t(x_t, u_t)`` of the applied action. Its episode sum
is an unbiased estimate of ``J^π − J*`` for any policy (performance-difference lemma, DESIGN.md). Each term is
``>= 0`` and zero for the optimal policy, so its interval (Student t over episodes, or over seed means for
several seeds) is far narrower than the Monte Carlo gap's. ``gap`` (the *MC gap*) stays beside it as the
cross-check. Tasks without the info key (nonlinear ones) show "—".

Two further companions (episode costs of LQR tasks are roughly chi-square: 100 episodes leave a ±25%
Monte Carlo error on ``J`` itself):

* ``paired_gap = (J − J_ref,MC)/J*`` — against the reference agent's Monte Carlo cost *on the same
  episodes* (common random numbers: same initial states, same noise), its interval from the per-episode
  differences (one seed) or over seeds;
* ``exact_gap = (J_exact − J*)/J*`` — for agents whose policy is linear (LQR agents, ARS's
  ``LinearPolicy``), ``J_exact`` is the policy's analytic expected cost (``expected_cost``), no simulation.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "CSV_FIELDS",
    "AgentRow",
    "Summary",
    "TaskSummary",
    "markdown_tables",
    "read_csv_rows",
    "render_tables",
    "summarize",
    "write_outputs",
]


@dataclass
class AgentRow:
    """One row of the gap table (an agent on a task, aggregated over seeds)."""

    task: str
    agent: str
    label: str
    kind: str
    status: str
    J_star: float | None
    reference_agent: str | None
    reference_exact: bool
    mean_cost: float | None = None
    ci_low: float | None = None
    ci_high: float | None = None
    excess_gap: float | None = None
    excess_gap_ci_low: float | None = None
    excess_gap_ci_high: float | None = None
    gap: float | None = None
    gap_ci_low: float | None = None
    gap_ci_high: float | None = None
    best_seed_gap: float | None = None
    paired_gap: float | None = None
    paired_gap_ci_low: float | None = None
    paired_gap_ci_high: float | None = None
    expected_cost: float | None = None
    exact_gap: float | None = None
    n_seeds: int = 0
    seeds: str = ""
    n_episodes: int = 0
    timesteps: int = 0
    train_wall_time_s: float | None = None
    note: str = ""


CSV_FIELDS: tuple[str, ...] = tuple(AgentRow.__dataclass_fields__)


@dataclass
class TaskSummary:
    """The rows of one task, its reference and its learning curves."""

    task: str
    J_star: float | None
    reference_agent: str | None
    reference_label: str | None
    reference_exact: bool
    rows: list[AgentRow] = field(default_factory=list)
    curves: dict[str, list[dict[str, Any]]] = field(default_factory=dict)  # algo -> [{seed, points}]
    notes: list[str] = field(default_factory=list)
    reference_curve_cost: float | None = None  # the reference agent's cost on the curve's episodes
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    @property
    def title(self) -> str:
        """The task id with its keyword arguments, if any."""
        if not self.env_kwargs:
            return self.task
        return f"{self.task} ({', '.join(f'{k}={v!r}' for k, v in self.env_kwargs.items())})"

    @property
    def reference_note(self) -> str:
        """What ``J*`` is, in words."""
        if self.J_star is None:
            return "no analytic reference on this task: gaps not available"
        if self.reference_exact:
            return f"J* = exact optimum: expected_cost() of {self.reference_label} (analytic, not simulated)"
        return (f"J* = best analytic agent ({self.reference_label}), Monte Carlo cost — a local optimum, "
                "not an exact one")


@dataclass
class Summary:
    """All tasks of a comparison."""

    tasks: list[TaskSummary]

    def rows(self) -> list[AgentRow]:
        """Every row, task by task."""
        return [r for t in self.tasks for r in t.rows]


def _gap(J: float | None, J_star: float | None) -> float | None:
    if J is None or J_star is None or not J_star > 0:
        return None
    return (J - J_star) / J_star


def _t_interval(values: Sequence[float]) -> tuple[float, float]:
    from scipy import stats

    arr = np.asarray(values, dtype=float)
    m = float(arr.mean())
    if arr.size < 2:
        return m, m
    half = float(stats.t.ppf(0.975, arr.size - 1) * arr.std(ddof=1) / math.sqrt(arr.size))
    return m - half, m + half


def _paired(
    r: Mapping[str, Any], ref_costs: np.ndarray | None, J_star: float | None
) -> tuple[float, float, float] | None:
    """``(J − J_ref)/J*`` on the same episodes, with the t-interval of the per-episode differences."""
    if ref_costs is None or J_star is None or not J_star > 0:
        return None
    c = np.asarray(r["costs"], dtype=float)
    if c.shape != ref_costs.shape:
        return None
    d = (c - ref_costs) / J_star
    lo, hi = _t_interval(d)
    return float(d.mean()), lo, hi


def _excess(r: Mapping[str, Any], J_star: float | None) -> tuple[float, float, float] | None:
    """Exact gap of one unit: mean episode excess cost ``/ J*`` with the t-interval over episodes."""
    ex = r.get("excess_costs")
    if ex is None or J_star is None or not J_star > 0:
        return None
    d = np.asarray(ex, dtype=float) / J_star
    lo, hi = _t_interval(d.tolist())
    return float(d.mean()), lo, hi


def _excess_row(per_seed: Sequence[tuple[float, float, float] | None]) -> tuple[float | None, ...]:
    """Aggregate per-seed exact gaps: one seed keeps its episode interval, several get a t over seeds."""
    if not per_seed or any(p is None for p in per_seed):
        return (None, None, None)
    vals = [p[0] for p in per_seed if p is not None]
    if len(vals) >= 2:
        return (float(np.mean(vals)), *_t_interval(vals))
    first = per_seed[0]
    assert first is not None
    return first


def summarize(units: Sequence[Any], results: Mapping[str, Mapping[str, Any]]) -> Summary:
    """Aggregate the unit results of ``units`` (a list of :class:`~lqr_gym.rl.compare.UnitSpec`)."""
    from lqr_gym.rl.compare import _task_info

    tasks: list[str] = []
    for u in units:
        if u.task not in tasks:
            tasks.append(u.task)
    out: list[TaskSummary] = []
    for task in tasks:
        info = _task_info(task)
        exact_task = bool(info is not None and info.exact_optimum)
        mine = [u for u in units if u.task == task]
        analytic = [u for u in mine if u.kind == "analytic"]
        # Reference
        J_star: float | None = None
        ref: str | None = None
        ref_label: str | None = None
        ref_exact = False
        notes: list[str] = []
        ok_analytic = [(u, results[u.key]) for u in analytic
                       if u.key in results and results[u.key].get("status") == "ok"]
        lqr = next(((u, r) for u, r in ok_analytic if u.agent == "lqr"), None)
        if exact_task and lqr is not None and lqr[1].get("expected_cost") is not None:
            J_star = float(lqr[1]["expected_cost"])
            ref, ref_label, ref_exact = "lqr", lqr[1]["label"], True
        elif ok_analytic:
            best_u, best_r = min(ok_analytic, key=lambda ur: ur[1]["mean_cost"])
            J_star = float(best_r["mean_cost"])
            ref, ref_label = best_u.agent, best_r["label"]
        ts = TaskSummary(task, J_star, ref, ref_label, ref_exact, notes=notes)
        ref_costs: np.ndarray | None = None
        ref_curve_cost: float | None = None
        if ref is not None:
            ref_result = next(r for u, r in ok_analytic if u.agent == ref)
            ref_costs = np.asarray(ref_result["costs"], dtype=float)
            ref_curve_cost = ref_result.get("curve_episodes_cost")
        ts.reference_curve_cost = ref_curve_cost
        ts.env_kwargs = dict(mine[0].env_kwargs) if mine else {}

        # Analytic rows
        for u in analytic:
            r = results.get(u.key)
            if r is None:
                continue
            if r.get("status") != "ok":
                notes.append(f"{r.get('label', u.agent)} unavailable: {r.get('reason', '')}")
                continue
            pg = _paired(r, ref_costs, J_star)
            xg = _excess_row([_excess(r, J_star if ref_exact else None)])
            exp_cost = r.get("expected_cost")
            ts.rows.append(AgentRow(
                task=task, agent=u.agent, label=r["label"], kind="analytic", status="ok", J_star=J_star,
                reference_agent=ref, reference_exact=ref_exact, mean_cost=r["mean_cost"], ci_low=r["ci_low"],
                ci_high=r["ci_high"], excess_gap=xg[0], excess_gap_ci_low=xg[1], excess_gap_ci_high=xg[2],
                gap=_gap(r["mean_cost"], J_star), gap_ci_low=_gap(r["ci_low"], J_star),
                gap_ci_high=_gap(r["ci_high"], J_star),
                paired_gap=None if pg is None else pg[0], paired_gap_ci_low=None if pg is None else pg[1],
                paired_gap_ci_high=None if pg is None else pg[2],
                expected_cost=exp_cost, exact_gap=_gap(exp_cost, J_star) if ref_exact else None,
                n_episodes=r["n_episodes"], timesteps=0, train_wall_time_s=r.get("train_wall_time_s"),
                note="reference" if u.agent == ref else "",
            ))
        # RL rows, one per algorithm
        algos: list[str] = []
        for u in mine:
            if u.kind == "rl" and u.agent not in algos:
                algos.append(u.agent)
        for algo in algos:
            specs = [u for u in mine if u.agent == algo]
            done = [(u, results[u.key]) for u in specs if u.key in results]
            if not done:
                ts.rows.append(AgentRow(
                    task=task, agent=algo, label=algo.upper(), kind="rl", status="missing",
                    J_star=J_star, reference_agent=ref, reference_exact=ref_exact,
                ))
                continue
            means = [float(r["mean_cost"]) for _, r in done]
            if len(done) >= 2:
                lo, hi = _t_interval(means)
            else:
                lo, hi = float(done[0][1]["ci_low"]), float(done[0][1]["ci_high"])
            mean = float(np.mean(means))
            status = "ok" if len(done) == len(specs) else "partial"
            pgs = [_paired(r, ref_costs, J_star) for _, r in done]
            pg_row: tuple[float | None, float | None, float | None] = (None, None, None)
            if all(p is not None for p in pgs):
                vals = [p[0] for p in pgs if p is not None]
                if len(vals) >= 2:
                    pg_row = (float(np.mean(vals)), *_t_interval(vals))
                elif pgs[0] is not None:
                    pg_row = pgs[0]
            xg = _excess_row([_excess(r, J_star if ref_exact else None) for _, r in done])
            exacts = [r.get("expected_cost") for _, r in done]
            exact_mean = (float(np.mean([float(e) for e in exacts if e is not None]))
                          if exacts and all(e is not None for e in exacts) else None)
            ts.rows.append(AgentRow(
                task=task, agent=algo, label=algo.upper(), kind="rl", status=status, J_star=J_star,
                reference_agent=ref, reference_exact=ref_exact, mean_cost=mean, ci_low=lo, ci_high=hi,
                excess_gap=xg[0], excess_gap_ci_low=xg[1], excess_gap_ci_high=xg[2],
                gap=_gap(mean, J_star), gap_ci_low=_gap(lo, J_star), gap_ci_high=_gap(hi, J_star),
                best_seed_gap=_gap(min(means), J_star), n_seeds=len(done),
                paired_gap=pg_row[0], paired_gap_ci_low=pg_row[1], paired_gap_ci_high=pg_row[2],
                expected_cost=exact_mean, exact_gap=_gap(exact_mean, J_star) if ref_exact else None,
                seeds=" ".join(str(u.seed) for u, _ in done), n_episodes=int(done[0][1]["n_episodes"]),
                timesteps=int(np.mean([r["timesteps"] for _, r in done])),
                train_wall_time_s=float(np.mean([r["train_wall_time_s"] for _, r in done])),
                note="" if status == "ok" else f"{len(done)}/{len(specs)} seeds finished",
            ))
            ts.curves[algo] = [{"seed": u.seed, "points": r.get("curve", [])} for u, r in done]
        out.append(ts)
    return Summary(out)


# --------------------------------------------------------------------------- formatting
def _fmt_cost(x: float | None) -> str:
    if x is None:
        return "—"
    return f"{x:.4g}" if abs(x) < 1e5 else f"{x:.3e}"


def _fmt_gap(x: float | None) -> str:
    if x is None:
        return "—"
    return f"{100 * x:+.2f}%" if abs(x) < 100 else f"{100 * x:+.2e}%"


def _fmt_time(x: float | None) -> str:
    if x is None:
        return "—"
    return f"{x:.1f} s" if x < 600 else f"{x / 60:.1f} min"


def _gap_ci(value: float | None, low: float | None, high: float | None) -> str:
    if value is None:
        return "—"
    return f"{_fmt_gap(value)} [{_fmt_gap(low)}, {_fmt_gap(high)}]"


def _cells(r: AgentRow) -> list[str]:
    ci = "—" if r.ci_low is None else f"[{_fmt_cost(r.ci_low)}, {_fmt_cost(r.ci_high)}]"
    label = r.label + (f" ×{r.n_seeds} seeds" if r.kind == "rl" and r.n_seeds > 1 else "")
    steps = "—" if r.kind == "analytic" else f"{r.timesteps:,}"
    wall = _fmt_time(r.train_wall_time_s) if r.kind == "rl" else "—"
    paired = _gap_ci(r.paired_gap, r.paired_gap_ci_low, r.paired_gap_ci_high)
    return [label, _gap_ci(r.excess_gap, r.excess_gap_ci_low, r.excess_gap_ci_high),
            _gap_ci(r.gap, r.gap_ci_low, r.gap_ci_high), _fmt_cost(r.mean_cost), ci, _fmt_cost(r.J_star),
            paired, _fmt_gap(r.exact_gap), steps, wall]


HEADERS = ["agent", "gap % [95% CI]", "MC gap % [95% CI]", "mean cost", "95% CI", "J*", "paired gap % [95% CI]",
           "analytic gap %", "timesteps", "train wall time"]
EXPLAIN = ("gap = exact gap: mean episode excess cost Σ A*_t(x_t, u_t) (the optimal advantage of each applied "
           "action, info['excess_cost']) / J*, unbiased for any policy; MC gap = (J − J*)/J*, the Monte Carlo "
           "cross-check; paired gap = (J − J_ref)/J* with J_ref the reference agent's cost on the same episodes; "
           "analytic gap = analytic cost of a linear policy vs J* (no simulation)")


def render_tables(summary: Summary, console: Any) -> None:
    """Print one rich table per task (agent, mean cost, 95% CI, J*, gap %, timesteps, train wall time)."""
    from rich.table import Table

    for ts in summary.tasks:
        table = Table(title=ts.title, caption=ts.reference_note, caption_justify="left")
        for i, h in enumerate(HEADERS):
            table.add_column(h, justify="left" if i == 0 else "right")
        for r in ts.rows:
            style = "bold" if r.note == "reference" else None
            if r.status == "missing":
                table.add_row(r.label, "not run", *[""] * (len(HEADERS) - 2), style="dim")
                continue
            table.add_row(*_cells(r), style=style)
        console.print(table)
        console.print(f"  {EXPLAIN}", style="dim")
        for note in ts.notes:
            console.print(f"  note: {note}")


def markdown_tables(summary: Summary) -> str:
    """The gap table(s) as GitHub markdown (for the README)."""
    lines: list[str] = []
    for ts in summary.tasks:
        lines.append(f"**{ts.title}** — {ts.reference_note}")
        lines.append("")
        lines.append("| " + " | ".join(HEADERS) + " |")
        lines.append("|" + "|".join(["---"] + ["---:"] * (len(HEADERS) - 1)) + "|")
        for r in ts.rows:
            if r.status == "missing":
                continue
            cells = _cells(r)
            if r.note == "reference":
                cells[0] = f"**{cells[0]}**"
            lines.append("| " + " | ".join(cells) + " |")
        for note in ts.notes:
            lines.append("")
            lines.append(f"_note: {note}_")
        lines.append("")
    lines.append(f"_{EXPLAIN}._")
    lines.append("")
    return "\n".join(lines)


def _csv_value(v: Any) -> Any:
    if v is None:
        return ""
    return repr(v) if isinstance(v, float) else v


def _csv_text(rows: Sequence[AgentRow]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(CSV_FIELDS), lineterminator="\n")
    writer.writeheader()
    for r in rows:
        d = asdict(r)
        writer.writerow({k: _csv_value(v) for k, v in d.items()})
    return buf.getvalue()


def read_csv_rows(path: str | Path) -> list[dict[str, Any]]:
    """Read ``results.csv`` back with numbers as numbers (``""`` → ``None``)."""
    ints = {"n_seeds", "n_episodes", "timesteps"}
    bools = {"reference_exact"}
    text_fields = {"task", "agent", "label", "kind", "status", "reference_agent", "seeds", "note"}
    rows = []
    with open(path, encoding="utf-8", newline="") as f:
        for raw in csv.DictReader(f):
            row: dict[str, Any] = {}
            for k, v in raw.items():
                if k in text_fields:
                    row[k] = v if v != "" or k in {"seeds", "note"} else None
                elif k in bools:
                    row[k] = v == "True"
                elif v == "":
                    row[k] = None
                elif k in ints:
                    row[k] = int(v)
                else:
                    row[k] = float(v)
            rows.append(row)
    return rows


def write_outputs(
    out: Path,
    config: Any,
    summary: Summary,
    units: Sequence[Any],
    results: Mapping[str, Mapping[str, Any]],
    *,
    failed: Mapping[str, str],
    wall_time: float,
) -> None:
    """Write ``results.json``, ``results.csv``, ``results.md`` and ``learning_curves.png`` atomically."""
    from lqr_gym import __version__
    from lqr_gym.rl.compare import atomic_write_text
    from lqr_gym.rl.plots import plot_learning_curves

    cfg = {
        "tasks": [t.task for t in summary.tasks],
        "algos": list(config.algos),
        "task_algos": {k: list(v) for k, v in config.task_algos.items()},
        "seeds": list(config.seeds),
        "timesteps": config.timesteps,
        "episodes": config.episodes,
        "eval_seed": config.eval_seed,
        "evaluator": getattr(config, "evaluator", "batched"),
        "env_kwargs": dict(config.env_kwargs),
        "task_env_kwargs": {k: dict(v) for k, v in config.task_env_kwargs.items()},
        "hyperparams": dict(config.hyperparams),
        "curve_points": config.curve_points,
        "curve_episodes": config.curve_episodes,
        "jobs": config.jobs,
        "ray_address": config.ray_address,
    }
    doc = {
        "format_version": 1,
        "lqr_gym_version": __version__,
        "written_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "wall_time_s": wall_time,
        "config": cfg,
        "tasks": [
            {
                "task": ts.task,
                "env_kwargs": ts.env_kwargs,
                "J_star": ts.J_star,
                "reference_agent": ts.reference_agent,
                "reference_exact": ts.reference_exact,
                "reference_note": ts.reference_note,
                "notes": ts.notes,
                "rows": [asdict(r) for r in ts.rows],
                "curves": ts.curves,
                "reference_curve_cost": ts.reference_curve_cost,
            }
            for ts in summary.tasks
        ],
        "units": {
            u.key: {k: v for k, v in results[u.key].items() if k not in ("curve", "config")}
            for u in units if u.key in results
        },
        "failed": dict(failed),
    }
    atomic_write_text(out / "results.json", json.dumps(doc, indent=1) + "\n")
    atomic_write_text(out / "results.csv", _csv_text(summary.rows()))
    atomic_write_text(out / "results.md", markdown_tables(summary))
    plot_learning_curves(summary, out / "learning_curves.png")
