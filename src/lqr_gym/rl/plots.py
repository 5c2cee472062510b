"""Figures of a comparison: learning curves (cost vs timesteps) and sample-efficiency curves (gap vs steps).

Both take a :class:`~lqr_gym.rl.results.Summary` (duck-typed: only its attributes are read, this module
imports nothing of :mod:`lqr_gym.rl` but the atomic writer) and write a PNG atomically.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from lqr_gym.rl.store import atomic_write_bytes

__all__ = ["plot_learning_curves", "plot_sample_efficiency"]


def _seed_grid(curves: list[dict[str, Any]], n: int = 60) -> tuple[np.ndarray, np.ndarray] | None:
    """Interpolate each seed's curve onto a common timestep grid; rows are seeds."""
    series = [(np.array([p["timesteps"] for p in c["points"]], dtype=float),
               np.array([p["mean_cost"] for p in c["points"]], dtype=float))
              for c in curves if len(c["points"]) >= 1]
    if not series:
        return None
    t_max = min(float(t[-1]) for t, _ in series)
    grid = np.linspace(0.0, t_max, n) if t_max > 0 else np.zeros(1)
    # interpolate in log space (costs span decades)
    ys = np.stack([np.exp(np.interp(grid, t, np.log(np.maximum(y, 1e-300)))) for t, y in series])
    return grid, ys


def _seeds_note(counts: list[int]) -> str:
    if not counts:
        return ""
    lo, hi = min(counts), max(counts)
    n = f"{lo}" if lo == hi else f"{lo}-{hi}"
    return f"{n} seed{'s' * (hi > 1)}"


def plot_learning_curves(summary: Any, path: str | Path, *, dpi: int = 110) -> None:
    """One panel per task: each algorithm's mean cost over seeds (geometric mean), min–max band, ``J*``.

    One colour per algorithm across panels and one legend for the figure. Written atomically (rendered to
    memory, then :func:`~lqr_gym.rl.store.atomic_write_bytes`).
    """
    tasks = summary.tasks
    fig, axes = _panels(len(tasks))
    for ax, ts in zip(axes.flat, tasks, strict=False):
        drew = False
        seeds: list[int] = []
        finals: list[float] = []
        for i, (algo, curves) in enumerate(ts.curves.items()):
            grid_ys = _seed_grid(curves)
            if grid_ys is None:
                continue
            grid, ys = grid_ys
            centre = np.exp(np.log(ys).mean(axis=0))
            seeds.append(ys.shape[0])
            finals.append(float(centre[-1]))
            colour = _colour(algo, i)
            ax.plot(grid, centre, color=colour, label=algo.upper())
            if ys.shape[0] > 1:
                ax.fill_between(grid, ys.min(axis=0), ys.max(axis=0), color=colour, alpha=0.25)
            drew = True
        if ts.J_star is not None:
            kind = "exact optimum" if ts.reference_exact else "best analytic agent"
            ax.axhline(ts.J_star, color="black", linestyle="--", linewidth=1.2, label=f"J* ({kind})")
            ax.axhline(1.1 * ts.J_star, color="grey", linestyle=":", linewidth=1.0, label="1.1 J*")
        if ts.reference_curve_cost is not None:
            ax.axhline(ts.reference_curve_cost, color="black", linestyle=":", linewidth=1.0,
                       label="reference agent on the curve's episodes")
        greys = iter(["dimgray", "darkgray", "silver", "gainsboro"])
        for r in ts.rows:
            if r.kind == "analytic" and r.agent != ts.reference_agent and r.mean_cost is not None:
                ax.axhline(r.mean_cost, linestyle="-.", linewidth=1.0, color=next(greys, "grey"), label=r.label)
        title = ts.title.split("/", 1)[-1]
        notes = [n for n in (f"J* = {ts.J_star:.4g}" if ts.J_star is not None else "",
                             "" if ts.reference_exact else f"reference {ts.reference_label}",
                             _seeds_note(seeds)) if n]
        ax.set_title(title + ("\n" + "; ".join(notes) if notes else ""), fontsize=9)
        ax.set_xlabel("training timesteps")
        ax.set_ylabel("evaluation cost (mean episode cost)")
        positive = ts.J_star is None or ts.J_star > 0
        if drew and positive:
            ax.set_yscale("log")
            if ts.J_star is not None:
                # Keep the neighbourhood of J* readable: diverging early policies leave through the top, but
                # every algorithm's final cost stays in view (on tasks where all of them end far above J*).
                lo, hi = ax.get_ylim()
                top = max([50.0 * ts.J_star, *(3.0 * f for f in finals if np.isfinite(f))])
                ax.set_ylim(max(lo, 0.5 * ts.J_star), min(hi, top))
        if drew:  # budgets span 5e3 (SAC) to 1e6 (ARS) steps: log x, linear near the untrained t = 0 point
            steps = [float(p["timesteps"]) for cs in ts.curves.values() for c in cs for p in c["points"]
                     if float(p["timesteps"]) > 0]
            ax.set_xscale("symlog", linthresh=min(steps) if steps else 1.0)
            ax.set_xlim(left=0.0)
        ax.grid(True, alpha=0.3, which="both")
    _save(fig, path, dpi, legend_rows=_shared_legend(fig, axes))


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _panels(n_tasks: int) -> tuple[Any, Any]:
    plt = _pyplot()
    n = max(n_tasks, 1)
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.8 * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, axes


#: One colour per algorithm in every panel and figure, so one legend serves a whole figure.
_ALGO_COLOURS = {"ppo": "tab:blue", "sac": "tab:orange", "td3": "tab:green", "a2c": "tab:red", "ars": "tab:purple",
                 "ce": "tab:brown", "dqn": "tab:pink", "ddpg": "tab:olive", "tqc": "tab:cyan", "trpo": "tab:gray"}


def _colour(algo: str, fallback_index: int) -> str:
    return _ALGO_COLOURS.get(algo.lower(), f"C{fallback_index % 10}")


def _shared_legend(fig: Any, axes: Any) -> int:
    """One legend for the whole figure, below the panels: every distinct label of every panel, once.

    Returns the number of legend rows (for the space reserved under the panels).
    """
    handles: dict[str, Any] = {}
    for ax in axes.flat:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    if not handles:
        return 0
    # the algorithms first (in the zoo's order), then the reference lines and estimator styles
    rank = {a.upper(): i for i, a in enumerate(_ALGO_COLOURS)}
    handles = dict(sorted(handles.items(), key=lambda item: rank.get(item[0], len(rank))))  # stable sort
    cols = min(len(handles), {1: 2, 2: 3}.get(axes.shape[1], 4))  # as many as the panels' width holds
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=cols, fontsize=8,
               frameon=False, bbox_to_anchor=(0.5, 0.0))
    return (len(handles) + cols - 1) // cols


def _save(fig: Any, path: str | Path, dpi: int, *, legend_rows: int = 0) -> None:
    legend_height = 0.22 * legend_rows + 0.1 if legend_rows else 0.0  # inches under the panels
    fig.set_figheight(fig.get_figheight() + legend_height)
    fig.tight_layout(rect=(0.0, legend_height / fig.get_figheight(), 1.0, 1.0))
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    _pyplot().close(fig)
    atomic_write_bytes(path, buf.getvalue())


_GAP_FLOOR = 1e-6  # log axes: gaps at or below this (the optimum has gap 0) are drawn on the floor


#: Line style of a sample-efficiency curve by its estimator (solid: exact gap; dotted: Monte Carlo gap).
_ESTIMATOR_STYLE = {"exact": "-", "mc": ":"}


def _draw_sample_efficiency(ax: Any, title: str, data: dict[str, Any]) -> None:
    lowest = np.inf
    seeds: list[int] = []
    for i, (algo, curve) in enumerate(data["algos"].items()):
        t = np.asarray(curve["timesteps"], dtype=float)
        mean = np.asarray([np.nan if v is None else v for v in curve["gap_mean"]], dtype=float)
        lo = np.asarray([np.nan if v is None else v for v in curve["gap_ci_low"]], dtype=float)
        hi = np.asarray([np.nan if v is None else v for v in curve["gap_ci_high"]], dtype=float)
        keep = (t > 0) & np.isfinite(mean)  # log x: the untrained t = 0 point is in the JSON only
        if not keep.any():
            continue
        seeds.append(int(curve["n_seeds"]))
        est = "exact" if all(e == "exact" for e in np.asarray(curve["estimator"])[keep]) else "mc"
        colour = _colour(algo, i)
        ax.plot(t[keep], np.maximum(mean[keep], _GAP_FLOOR), marker="o", markersize=3, color=colour,
                linestyle=_ESTIMATOR_STYLE[est], label=algo.upper())
        ax.fill_between(t[keep], np.maximum(lo[keep], _GAP_FLOOR), np.maximum(hi[keep], _GAP_FLOOR),
                        color=colour, alpha=0.2)
        # legend proxies for the estimator (the shared legend keeps one of each label)
        ax.plot([], [], color="black", linestyle=_ESTIMATOR_STYLE[est],
                label="exact gap (Σ excess cost / J*)" if est == "exact" else "Monte Carlo gap (J − J*)/J*")
        lowest = min(lowest, float(np.nanmin(np.maximum(mean[keep], _GAP_FLOOR))))
    greys = iter(["dimgray", "darkgray", "silver"])
    for agent, gap in data.get("analytic_gaps", {}).items():
        if gap is not None and gap > _GAP_FLOOR:
            ax.axhline(gap, linestyle="-.", linewidth=1.0, color=next(greys, "grey"), label=f"{agent} (analytic)")
            lowest = min(lowest, gap)
    floor = _GAP_FLOOR if not np.isfinite(lowest) else max(_GAP_FLOOR, 0.3 * lowest)
    ax.axhline(floor, color="black", linestyle="--", linewidth=1.2, label="optimum: gap 0, drawn at the floor")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(bottom=0.8 * floor)
    notes = [f"J* = {data['J_star']:.4g} (exact)", _seeds_note(seeds)]
    ax.set_title(f"{title}\n" + "; ".join(n for n in notes if n), fontsize=9)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("gap, mean and 95% CI over seeds")
    ax.grid(True, alpha=0.3, which="both")


def plot_sample_efficiency(summary: Any, path: str | Path, *, dpi: int = 110) -> bool:
    """Gap against environment steps on log–log axes, one panel per task with an exact optimum.

    One line per algorithm, one colour per algorithm in every panel and one legend for the figure: the mean
    over seeds of each checkpoint's gap (the exact gap, mean episode excess cost / J*, where the checkpoint
    recorded it: solid; else the Monte Carlo gap: dotted), shaded by its 95% interval (Student t over seeds;
    one seed: over episodes); the optimum (gap 0) as the floor line, the other analytic agents' exact gaps
    as dash-dot lines. Reads ``summary.tasks[i].sample_efficiency`` (see
    :func:`lqr_gym.rl.results.sample_efficiency_curve`). Written atomically.

    Returns
    -------
    bool
        ``False`` (and nothing written) when no task has sample-efficiency data.
    """
    tasks = [ts for ts in summary.tasks if ts.sample_efficiency is not None and ts.sample_efficiency["algos"]]
    if not tasks:
        return False
    fig, axes = _panels(len(tasks))
    for ax, ts in zip(axes.flat, tasks, strict=False):
        _draw_sample_efficiency(ax, ts.title.split("/", 1)[-1], ts.sample_efficiency)
    _save(fig, path, dpi, legend_rows=_shared_legend(fig, axes))
    return True
