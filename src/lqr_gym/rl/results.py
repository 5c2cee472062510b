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

from lqr_gym.rl.plots import plot_learning_curves, plot_sample_efficiency
from lqr_gym.rl.provenance import environment_counts, environment_info
from lqr_gym.rl.store import atomic_write_text
from lqr_gym.rl.tasks import task_info

__all__ = [
    "CSV_FIELDS",
    "AgentRow",
    "Summary",
    "TaskSummary",
    "markdown_tables",
    "read_csv_rows",
    "render_tables",
    "sample_efficiency_curve",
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
    seed_gaps: str = ""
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
    sample_efficiency: dict[str, Any] | None = None  # exact tasks: gap vs steps per algorithm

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
    mean = float(arr.mean())
    if arr.size < 2:
        return mean, mean
    half = float(stats.t.ppf(0.975, arr.size - 1) * arr.std(ddof=1) / math.sqrt(arr.size))
    return mean - half, mean + half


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


def _seed_aggregate(per_seed: Sequence[tuple[float, float, float] | None]) -> tuple[float | None, ...]:
    """Aggregate per-seed ``(value, low, high)``: several seeds get the mean and a t-interval over the seed
    values (the spread that matters: training luck); one seed keeps its own interval over episodes."""
    if not per_seed or any(p is None for p in per_seed):
        return (None, None, None)
    vals = [p[0] for p in per_seed if p is not None]
    if len(vals) >= 2:
        return (float(np.mean(vals)), *_t_interval(vals))
    first = per_seed[0]
    assert first is not None
    return first


@dataclass
class _Reference:
    """The reference of one task: ``J*``, the agent it comes from, and that agent's Monte Carlo costs."""

    J_star: float | None = None
    agent: str | None = None
    label: str | None = None
    exact: bool = False
    costs: np.ndarray | None = None
    curve_cost: float | None = None

    @property
    def exact_J_star(self) -> float | None:
        """``J*`` if it is the exact optimum (what the exact gap is relative to), else ``None``."""
        return self.J_star if self.exact else None


def _ok(units: Sequence[Any], results: Mapping[str, Mapping[str, Any]]) -> list[tuple[Any, Mapping[str, Any]]]:
    return [(u, results[u.key]) for u in units if u.key in results and results[u.key].get("status") == "ok"]


def _reference(exact_task: bool, ok_analytic: list[tuple[Any, Mapping[str, Any]]]) -> _Reference:
    """The exact LQR's ``expected_cost()`` on an exact task, else the analytic agent of lowest MC cost."""
    lqr = next((r for u, r in ok_analytic if u.agent == "lqr"), None)
    if exact_task and lqr is not None and lqr.get("expected_cost") is not None:
        ref = _Reference(float(lqr["expected_cost"]), "lqr", lqr["label"], True)
        chosen: Mapping[str, Any] = lqr
    elif ok_analytic:
        best_u, chosen = min(ok_analytic, key=lambda ur: ur[1]["mean_cost"])
        ref = _Reference(float(chosen["mean_cost"]), best_u.agent, chosen["label"], False)
    else:
        return _Reference()
    ref.costs = np.asarray(chosen["costs"], dtype=float)
    ref.curve_cost = chosen.get("curve_episodes_cost")
    return ref


def _triple(t: tuple[float, float, float] | None) -> tuple[float | None, float | None, float | None]:
    return (None, None, None) if t is None else t


def _analytic_row(task: str, u: Any, r: Mapping[str, Any], ref: _Reference) -> AgentRow:
    pg = _triple(_paired(r, ref.costs, ref.J_star))
    xg = _seed_aggregate([_excess(r, ref.exact_J_star)])
    exp_cost = r.get("expected_cost")
    return AgentRow(
        task=task, agent=u.agent, label=r["label"], kind="analytic", status="ok", J_star=ref.J_star,
        reference_agent=ref.agent, reference_exact=ref.exact, mean_cost=r["mean_cost"], ci_low=r["ci_low"],
        ci_high=r["ci_high"], excess_gap=xg[0], excess_gap_ci_low=xg[1], excess_gap_ci_high=xg[2],
        gap=_gap(r["mean_cost"], ref.J_star), gap_ci_low=_gap(r["ci_low"], ref.J_star),
        gap_ci_high=_gap(r["ci_high"], ref.J_star),
        paired_gap=pg[0], paired_gap_ci_low=pg[1], paired_gap_ci_high=pg[2],
        expected_cost=exp_cost, exact_gap=_gap(exp_cost, ref.J_star) if ref.exact else None,
        n_episodes=r["n_episodes"], timesteps=0, train_wall_time_s=r.get("train_wall_time_s"),
        note="reference" if u.agent == ref.agent else "",
    )


def _cost_interval(done: list[tuple[Any, Mapping[str, Any]]]) -> tuple[float, float, float]:
    means = [float(r["mean_cost"]) for _, r in done]
    if len(done) >= 2:
        lo, hi = _t_interval(means)
    else:
        lo, hi = float(done[0][1]["ci_low"]), float(done[0][1]["ci_high"])
    return float(np.mean(means)), lo, hi


def _mean_or_none(values: Sequence[Any]) -> float | None:
    if not values or any(v is None for v in values):
        return None
    return float(np.mean([float(v) for v in values]))


def _seed_gaps(done: list[tuple[Any, Mapping[str, Any]]], ref: _Reference) -> str:
    """Each seed's gap in percent, in seed order: the exact gap where the task has one, else the MC gap."""
    out = []
    for _, r in sorted(done, key=lambda ur: ur[0].seed):
        xg = _excess(r, ref.exact_J_star)
        g = xg[0] if xg is not None else _gap(float(r["mean_cost"]), ref.J_star)
        out.append("—" if g is None else _fmt_gap(g))
    return " ".join(out)


def _rl_row(task: str, algo: str, specs: list[Any], done: list[tuple[Any, Mapping[str, Any]]],
            ref: _Reference) -> AgentRow:
    if not done:
        return AgentRow(task=task, agent=algo, label=algo.upper(), kind="rl", status="missing",
                        J_star=ref.J_star, reference_agent=ref.agent, reference_exact=ref.exact)
    mean, lo, hi = _cost_interval(done)
    status = "ok" if len(done) == len(specs) else "partial"
    pg = _seed_aggregate([_paired(r, ref.costs, ref.J_star) for _, r in done])
    xg = _seed_aggregate([_excess(r, ref.exact_J_star) for _, r in done])
    exact_mean = _mean_or_none([r.get("expected_cost") for _, r in done])
    return AgentRow(
        seed_gaps=_seed_gaps(done, ref),
        task=task, agent=algo, label=algo.upper(), kind="rl", status=status, J_star=ref.J_star,
        reference_agent=ref.agent, reference_exact=ref.exact, mean_cost=mean, ci_low=lo, ci_high=hi,
        excess_gap=xg[0], excess_gap_ci_low=xg[1], excess_gap_ci_high=xg[2],
        gap=_gap(mean, ref.J_star), gap_ci_low=_gap(lo, ref.J_star), gap_ci_high=_gap(hi, ref.J_star),
        best_seed_gap=_gap(min(float(r["mean_cost"]) for _, r in done), ref.J_star), n_seeds=len(done),
        paired_gap=pg[0], paired_gap_ci_low=pg[1], paired_gap_ci_high=pg[2],
        expected_cost=exact_mean, exact_gap=_gap(exact_mean, ref.J_star) if ref.exact else None,
        seeds=" ".join(str(u.seed) for u, _ in done), n_episodes=int(done[0][1]["n_episodes"]),
        timesteps=int(np.mean([r["timesteps"] for _, r in done])),
        train_wall_time_s=float(np.mean([r["train_wall_time_s"] for _, r in done])),
        note="" if status == "ok" else f"{len(done)}/{len(specs)} seeds finished",
    )


def _point_gap(p: Mapping[str, Any], J_star: float) -> tuple[float, float, float, str]:
    """One curve point's gap with its episode interval: exact (excess cost) if recorded, else Monte Carlo."""
    if p.get("excess_mean") is not None:
        return (float(p["excess_mean"]) / J_star, float(p["excess_ci_low"]) / J_star,
                float(p["excess_ci_high"]) / J_star, "exact")
    return ((float(p["mean_cost"]) - J_star) / J_star, (float(p["ci_low"]) - J_star) / J_star,
            (float(p["ci_high"]) - J_star) / J_star, "mc")


def sample_efficiency_curve(curves: Sequence[Mapping[str, Any]], J_star: float) -> dict[str, Any] | None:
    """Gap against environment steps for one algorithm, mean and 95% CI across seeds (issue 9 §3).

    Seeds are aligned by checkpoint index (the same hyperparameters give the same checkpoints; the
    ``timesteps`` of a checkpoint is the median over seeds, truncated to the shortest curve). Each point's
    gap is the exact gap ``mean Σ excess_cost / J*`` where the checkpoint recorded it, else the Monte Carlo
    gap ``(J − J*)/J*`` (``estimator`` says which, per checkpoint). Several seeds: Student t over the seed
    gaps; one seed: that seed's interval over episodes.

    Returns ``None`` without checkpoints.
    """
    seeds = [c for c in curves if c.get("points")]
    if not seeds or not J_star > 0:
        return None
    n = min(len(c["points"]) for c in seeds)
    out: dict[str, list[Any]] = {k: [] for k in ("timesteps", "gap_mean", "gap_ci_low", "gap_ci_high",
                                                 "estimator")}
    per_seed: dict[str, list[float]] = {str(c["seed"]): [] for c in seeds}
    for i in range(n):
        points = [(str(c["seed"]), c["points"][i]) for c in seeds]
        gaps = [(_point_gap(p, J_star), s) for s, p in points]
        exact = all(g[3] == "exact" for g, _ in gaps)
        if not exact:  # one estimator per checkpoint: Monte Carlo for every seed
            gaps = [(_point_gap({k: v for k, v in p.items() if not k.startswith("excess")}, J_star), s)
                    for s, p in points]
        for g, s in gaps:
            per_seed[s].append(g[0])
        agg = _seed_aggregate([g[:3] for g, _ in gaps])
        out["timesteps"].append(int(np.median([p["timesteps"] for _, p in points])))
        out["gap_mean"].append(agg[0])
        out["gap_ci_low"].append(agg[1])
        out["gap_ci_high"].append(agg[2])
        out["estimator"].append("exact" if exact else "mc")
    return {**out, "n_seeds": len(seeds), "per_seed": per_seed}


def _sample_efficiency(ts: TaskSummary, ref: _Reference) -> dict[str, Any] | None:
    if not ref.exact or ref.J_star is None:
        return None
    algos = {algo: sample_efficiency_curve(curves, ref.J_star) for algo, curves in ts.curves.items()}
    floors = {r.agent: r.excess_gap for r in ts.rows
              if r.kind == "analytic" and r.agent != ref.agent and r.excess_gap is not None}
    return {"J_star": ref.J_star, "reference_agent": ref.agent,
            "algos": {a: c for a, c in algos.items() if c is not None}, "analytic_gaps": floors}


def _summarize_task(task: str, mine: list[Any], results: Mapping[str, Mapping[str, Any]]) -> TaskSummary:
    info = task_info(task)
    analytic = [u for u in mine if u.kind == "analytic"]
    ref = _reference(bool(info is not None and info.exact_optimum), _ok(analytic, results))
    ts = TaskSummary(task, ref.J_star, ref.agent, ref.label, ref.exact, reference_curve_cost=ref.curve_cost,
                     env_kwargs=dict(mine[0].env_kwargs) if mine else {})
    for u in analytic:
        r = results.get(u.key)
        if r is None:
            continue
        if r.get("status") != "ok":
            ts.notes.append(f"{r.get('label', u.agent)} unavailable: {r.get('reason', '')}")
            continue
        ts.rows.append(_analytic_row(task, u, r, ref))
    algos = list(dict.fromkeys(u.agent for u in mine if u.kind == "rl"))
    for algo in algos:
        specs = [u for u in mine if u.agent == algo]
        done = [(u, results[u.key]) for u in specs if u.key in results]
        ts.rows.append(_rl_row(task, algo, specs, done, ref))
        if done:
            ts.curves[algo] = [{"seed": u.seed, "points": r.get("curve", [])} for u, r in done]
    ts.sample_efficiency = _sample_efficiency(ts, ref)
    return ts


def summarize(units: Sequence[Any], results: Mapping[str, Mapping[str, Any]]) -> Summary:
    """Aggregate the unit results of ``units`` (a list of :class:`~lqr_gym.rl.units.UnitSpec`), task by task."""
    tasks = list(dict.fromkeys(u.task for u in units))
    return Summary([_summarize_task(t, [u for u in units if u.task == t], results) for t in tasks])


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
    seeds = r.seed_gaps if r.kind == "rl" else "—"
    return [label, _gap_ci(r.excess_gap, r.excess_gap_ci_low, r.excess_gap_ci_high), seeds,
            _gap_ci(r.gap, r.gap_ci_low, r.gap_ci_high), _fmt_cost(r.mean_cost), ci, _fmt_cost(r.J_star),
            paired, _fmt_gap(r.exact_gap), steps, wall]


HEADERS = ["agent", "gap % [95% CI]", "per-seed gap %", "MC gap % [95% CI]", "mean cost", "95% CI", "J*",
           "paired gap % [95% CI]", "analytic gap %", "timesteps", "train wall time"]
CONSOLE_COLUMNS = (0, 1, 2, 3, 4, 6, 9, 10)
"""The columns the terminal table shows (the markdown and CSV outputs have all of them)."""
EXPLAIN = ("gap = exact gap: mean episode excess cost Σ A*_t(x_t, u_t) (the optimal advantage of each applied "
           "action, info['excess_cost']) / J*, unbiased for any policy; several seeds: mean and t-interval over "
           "the seeds (per-seed gap: each seed's own); MC gap = (J − J*)/J*, the Monte Carlo cross-check; paired "
           "gap = (J − J_ref)/J* with J_ref the reference agent's cost on the same episodes; analytic gap = "
           "analytic cost of a linear policy vs J* (no simulation)")


def render_tables(summary: Summary, console: Any) -> None:
    """Print one rich table per task (agent, mean cost, 95% CI, J*, gap %, timesteps, train wall time)."""
    from rich.table import Table

    for ts in summary.tasks:
        table = Table(title=ts.title, caption=ts.reference_note, caption_justify="left")
        for i in CONSOLE_COLUMNS:
            table.add_column(HEADERS[i], justify="left" if i == 0 else "right")
        for r in ts.rows:
            style = "bold" if r.note == "reference" else None
            if r.status == "missing":
                table.add_row(r.label, "not run", *[""] * (len(CONSOLE_COLUMNS) - 2), style="dim")
                continue
            cells = _cells(r)
            table.add_row(*[cells[i] for i in CONSOLE_COLUMNS], style=style)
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
    text_fields = {"task", "agent", "label", "kind", "status", "reference_agent", "seeds", "seed_gaps", "note"}
    rows = []
    with open(path, encoding="utf-8", newline="") as f:
        for raw in csv.DictReader(f):
            row: dict[str, Any] = {}
            for k, v in raw.items():
                if k in text_fields:
                    row[k] = v if v != "" or k in {"seeds", "seed_gaps", "note"} else None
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
    """Write ``results.json``, ``results.csv``, ``results.md``, ``learning_curves.png`` and (tasks with an exact
    optimum and RL curves) ``sample_efficiency.png``, each atomically."""
    from lqr_gym import __version__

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
        # the machine and package versions that aggregated the table (each unit records its own)
        "environment": environment_info(),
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
                "sample_efficiency": ts.sample_efficiency,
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
    machines = [f"- {n} unit{'s' if n != 1 else ''}: {line}"
                for line, n in environment_counts(results[u.key] for u in units if u.key in results)]
    footer = ("\nRL units by machine and package versions (`environment` in each unit file; RL numbers are "
              "deterministic on one machine, not across machines):\n\n" + "\n".join(machines) + "\n"
              if machines else "")
    atomic_write_text(out / "results.md", markdown_tables(summary) + footer)
    plot_learning_curves(summary, out / "learning_curves.png")
    plot_sample_efficiency(summary, out / "sample_efficiency.png")
