"""Learning curves: evaluation cost vs training timesteps per algorithm, shaded across seeds, with ``J*``."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["plot_learning_curves"]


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


def plot_learning_curves(summary: Any, path: str | Path, *, dpi: int = 110) -> None:
    """One panel per task: each algorithm's mean cost over seeds (geometric mean), min–max band, ``J*``.

    Written atomically (rendered to memory, then :func:`~lqr_gym.rl.compare.atomic_write_bytes`).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lqr_gym.rl.compare import atomic_write_bytes

    tasks = summary.tasks
    n = max(len(tasks), 1)
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.8 * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax, ts in zip(axes.flat, tasks, strict=False):
        drew = False
        for algo, curves in ts.curves.items():
            grid_ys = _seed_grid(curves)
            if grid_ys is None:
                continue
            grid, ys = grid_ys
            centre = np.exp(np.log(ys).mean(axis=0))
            n_seeds = ys.shape[0]
            (line,) = ax.plot(grid, centre, label=f"{algo.upper()} ({n_seeds} seed{'s' * (n_seeds > 1)})")
            if ys.shape[0] > 1:
                ax.fill_between(grid, ys.min(axis=0), ys.max(axis=0), color=line.get_color(), alpha=0.25)
            drew = True
        if ts.J_star is not None:
            kind = "exact optimum" if ts.reference_exact else f"best analytic: {ts.reference_label}"
            ax.axhline(ts.J_star, color="black", linestyle="--", linewidth=1.2, label=f"J* ({kind})")
            ax.axhline(1.1 * ts.J_star, color="grey", linestyle=":", linewidth=1.0, label="1.1 J*")
        if ts.reference_curve_cost is not None:
            ax.axhline(ts.reference_curve_cost, color="black", linestyle=":", linewidth=1.0,
                       label=f"{ts.reference_label} on the curve's episodes")
        greys = iter(["dimgray", "darkgray", "silver", "gainsboro"])
        for r in ts.rows:
            if r.kind == "analytic" and r.agent != ts.reference_agent and r.mean_cost is not None:
                ax.axhline(r.mean_cost, linestyle="-.", linewidth=1.0, color=next(greys, "grey"), label=r.label)
        ax.set_title(ts.title.split("/", 1)[-1], fontsize=9)
        ax.set_xlabel("training timesteps")
        ax.set_ylabel("evaluation cost (mean episode cost)")
        positive = ts.J_star is None or ts.J_star > 0
        if drew and positive:
            ax.set_yscale("log")
            if ts.J_star is not None:
                # Keep the neighbourhood of J* readable: diverging early policies leave through the top.
                lo, hi = ax.get_ylim()
                ax.set_ylim(max(lo, 0.5 * ts.J_star), min(hi, 50.0 * ts.J_star))
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
