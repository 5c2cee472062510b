"""Why every learner stalls on LinearTracking-v0 at ~100x J*: the cost landscape of its linear policy class.

On ``LinearTracking-v0`` (``observe_reference=True``, the gap table's configuration) the best policy linear in
the observation ``[x_t, x*_t, u*_t]`` is within 1e-6 of ``J*`` (``scripts/linear_policy_floor.py``), yet PPO,
SAC, TD3, A2C and ARS all end at 100-1,000x ``J*``. This script measures the landscape they descend, in the
env itself (the region, the episode's end on leaving it, the exit penalty ``J*_tau(x_tau)``; Monte Carlo,
``lqr_gym.evaluation.evaluate``), in ARS's own parameters ``theta = [K, b, W]`` of ``u = K x + b + W f``
(``linear_policy_floor._policy``):

* along the segment ``theta(s) = s theta*`` from the zero policy (``s = 0``) to the best linear policy
  ``theta*`` (``s = 1``): mean cost / ``J*``, mean episode length, share of episodes that leave the region,
  which face of the region they leave by, and how many actions the env clips to its Box;
* on a grid over a feedback scale ``a`` (``K -> a K*``) and a feedforward scale ``c`` (``b, W -> c b*, c W*``);
* next to the learners' own costs: each trained unit's Monte Carlo mean cost in the gap table
  (``results/gap_table/units/LinearTracking-v0/<algo>/seed*.json``), to show where they stopped.

Writes ``results/tracking_landscape.{json,md,png}``. Usage::

    PYTHONPATH=src .venv/bin/python scripts/tracking_landscape.py [--episodes 100] [--grid 31] [--action-bound B]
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

from linear_policy_floor import _policy, best_stationary_parameters, task_setup
from lqr_gym.agents import LinearFeedbackAgent
from lqr_gym.evaluation import evaluate
from lqr_gym.solvers import evaluate_linear_policy, expected_cost
from reproduce_gap_table import TASK_ENV_KWARGS

TASK = "LinearTracking-v0"
ENV_KWARGS: dict[str, Any] = TASK_ENV_KWARGS[TASK]  # observe_reference=True: the gap table's configuration
SEED = 1000003  # linear_policy_floor's evaluation seed
SEGMENT = [0.0, 0.1, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.925, 0.95, 0.975, 1.0, 1.05, 1.1]
ALGOS = ["ppo", "sac", "td3", "a2c", "ars"]
FACES = ["angle", "angular velocity"]


class Landscape:
    """The exact task and its best linear policy; costs of scaled copies of that policy in the env."""

    def __init__(self, action_bound: float | None = None) -> None:
        self.env_kwargs = dict(ENV_KWARGS) if action_bound is None else {**ENV_KWARGS, "action_bound": action_bound}
        self.problem, self.j_star, self.features = task_setup(TASK)
        self.best_cost, self.theta_star = best_stationary_parameters(self.problem, self.features)

    def agent(self, theta: np.ndarray) -> LinearFeedbackAgent:
        K, k = _policy(theta, self.problem.n, self.problem.m, self.features, True)
        return LinearFeedbackAgent(K, k, problem=self.problem, extra_features=int(self.features.shape[1]))

    def scaled(self, feedback: float, feedforward: float) -> np.ndarray:
        """``[a K*, c b*, c W*]``."""
        n, m = self.problem.n, self.problem.m
        theta = self.theta_star.copy()
        theta[: m * n] *= feedback
        theta[m * n :] *= feedforward
        return theta

    def monte_carlo(self, theta: np.ndarray, episodes: int) -> dict[str, float]:
        res = evaluate(self.agent(theta), f"lqr_gym/{TASK}", n_episodes=episodes, seed=SEED, env_kwargs=self.env_kwargs)
        term = np.asarray(res.terminated if res.terminated is not None else np.zeros(episodes, bool))
        clipped = np.asarray(res.n_clipped if res.n_clipped is not None else np.zeros(episodes))
        return {"cost_ratio": float(res.mean_cost / self.j_star), "mean_length": float(np.mean(res.lengths)),
                "exit_share": float(term.mean()), "clipped_per_episode": float(clipped.mean())}

    def analytic_ratio(self, theta: np.ndarray) -> float:
        """Exact cost / ``J*`` without the region or the action bound (notes (2.2.6) for the fixed policy)."""
        K, k = _policy(theta, self.problem.n, self.problem.m, self.features, True)
        return float(expected_cost(self.problem, evaluate_linear_policy(self.problem, K, k)) / self.j_star)

    def exit_faces(self, theta: np.ndarray, episodes: int) -> list[int]:
        """Episodes (seeds ``SEED + i``) that leave the region by each face (angle, angular velocity)."""
        env = gym.make(f"lqr_gym/{TASK}", **self.env_kwargs)
        u: Any = env.unwrapped  # a lqr_gym linear env (its region in RL coordinates)
        agent, region = self.agent(theta), np.asarray(u.region)
        counts = [0, 0]
        for i in range(episodes):
            obs, _ = env.reset(seed=SEED + i)
            state, start = None, np.ones(1, bool)
            while True:
                action, state = agent.predict(obs[None], state=state, episode_start=start, deterministic=True)
                start = np.zeros(1, bool)
                obs, _, terminated, truncated, _ = env.step(action[0])
                if terminated:  # the observation is clipped into the Box at an exit; the true state is not
                    counts[int(np.argmax(np.abs(u.state) / region))] += 1
                if terminated or truncated:
                    break
        env.close()
        return counts


def learner_costs(units: Path, j_star: float) -> dict[str, list[float]]:
    """Each algorithm's per-seed Monte Carlo mean cost / ``J*`` from the gap table's units (missing: skipped)."""
    out: dict[str, list[float]] = {}
    for algo in ALGOS:
        files = sorted((units / TASK / algo).glob("seed*.json"))
        costs = [json.loads(f.read_text(encoding="utf-8"))["mean_cost"] / j_star for f in files]
        if costs:
            out[algo] = costs
    return out


def plot(data: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.6))
    seg = data["segment"]
    s = [r["s"] for r in seg]
    ax1.semilogy(s, [r["cost_ratio"] for r in seg], "o-", color="k", label="s·θ* in the env (Monte Carlo)")
    ax1.semilogy(s, [r["analytic_ratio"] for r in seg], ":", color="grey",
                 label="s·θ* without the region or the action bound (exact)")
    colours = plt.get_cmap("tab10")
    for i, (algo, costs) in enumerate(data["learners"].items()):
        ax1.axhline(float(np.mean(costs)), color=colours(i), ls="--", lw=1,
                    label=f"{algo.upper()} in the gap table (seed mean)")
    ax1.axhline(1.0, color="green", lw=1, label="J*")
    ax1.set_ylim(0.5, 1e5)
    ax1.set_xlabel("s (θ = s·θ*: 0 = zero policy, 1 = best linear policy)")
    ax1.set_ylabel("episode cost / J*")
    bound = data["env_kwargs"].get("action_bound")
    ax1.set_title(f"{TASK}: the segment from the zero policy to θ*"
                  + ("" if bound is None else f"\n(what-if: action_bound={bound:g}, not the task's 1)"))
    ax1.legend(fontsize=7, loc="upper left")
    grid = np.asarray(data["grid"]["log10_cost_ratio"])
    a, c = data["grid"]["feedback"], data["grid"]["feedforward"]
    im = ax2.imshow(grid, origin="lower", aspect="auto", extent=(c[0], c[-1], a[0], a[-1]), cmap="viridis")
    fig.colorbar(im, ax=ax2, label="log10(episode cost / J*)")
    ax2.plot([0, 1], [0, 1], "w:", lw=1)
    ax2.plot([1], [1], "w*", ms=12)
    ax2.set_xlabel("feedforward scale c (b, W → c·b*, c·W*)")
    ax2.set_ylabel("feedback scale a (K → a·K*)")
    ax2.set_title("the same, over feedback × feedforward (white: the segment)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=100, help="Monte Carlo episodes per segment point")
    ap.add_argument("--grid", type=int, default=31, help="grid points per axis (scales 0 to 1.5; 31: steps of 0.05)")
    ap.add_argument("--grid-episodes", type=int, default=20)
    ap.add_argument("--units", default="results/gap_table/units")
    ap.add_argument("--action-bound", type=float, default=None,
                    help="the env's action_bound (RL units; default: the task's 1) — a what-if, not the task")
    ap.add_argument("--out", default="results/tracking_landscape")
    args = ap.parse_args(argv)
    if args.action_bound is not None and not args.action_bound > 0:
        ap.error(f"--action-bound must be > 0, got {args.action_bound}")
    for name in ("episodes", "grid", "grid_episodes"):
        if getattr(args, name) < 2:
            ap.error(f"--{name.replace('_', '-')} must be at least 2, got {getattr(args, name)}")
    land = Landscape(args.action_bound)
    segment = []
    for s in SEGMENT:
        theta = s * land.theta_star
        row: dict[str, Any] = {"s": s, **land.monte_carlo(theta, args.episodes),
                               "analytic_ratio": land.analytic_ratio(theta)}
        row["exits_by_face"] = dict(zip(FACES, land.exit_faces(theta, min(args.episodes, 30)), strict=True))
        segment.append(row)
        print(f"s = {s:5.3f}: {row['cost_ratio']:10.1f} x J*, length {row['mean_length']:5.1f}, "
              f"exits {row['exit_share']:.0%}", file=sys.stderr, flush=True)
    axis = np.linspace(0.0, 1.5, args.grid)
    grid = [[float(np.log10(land.monte_carlo(land.scaled(a, c), args.grid_episodes)["cost_ratio"])) for c in axis]
            for a in axis]
    data: dict[str, Any] = {
        "task": TASK, "env_kwargs": land.env_kwargs, "J_star": land.j_star,
        "best_linear_gap": land.best_cost / land.j_star - 1,
        "theta_star": land.theta_star.tolist(), "theta_layout": "[K (1x2), b, W on (x*_theta, x*_thetadot, u*)]",
        "episodes": args.episodes, "seed": SEED, "segment": segment,
        "grid": {"feedback": axis.tolist(), "feedforward": axis.tolist(), "episodes": args.grid_episodes,
                 "log10_cost_ratio": grid},
        "learners": learner_costs(Path(args.units), land.j_star),
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    kwargs = ", ".join(f"{k}={v!r}" for k, v in land.env_kwargs.items())
    lines = [f"**{TASK}** (`{kwargs}`), J* = {land.j_star:.4g}; best linear policy θ* = "
             f"{np.round(land.theta_star, 4).tolist()} ({data['theta_layout']}), gap {data['best_linear_gap']:+.1e}.",
             "", "| s (θ = s·θ*) | cost / J* in the env | mean length | episodes that leave | by angle / velocity face "
             "(of 30) | clipped actions per episode | cost / J* without the region or the action bound (exact) |",
             "|---:|---:|---:|---:|---:|---:|---:|"]
    for r in segment:
        f = r["exits_by_face"]
        lines.append(f"| {r['s']:g} | {r['cost_ratio']:.4g} | {r['mean_length']:.0f} | {r['exit_share']:.0%} | "
                     f"{f['angle']} / {f['angular velocity']} | {r['clipped_per_episode']:.1f} | "
                     f"{r['analytic_ratio']:.3g} |")
    lines += ["", "| learner (gap table units) | cost / J* per seed |", "|---|---|"]
    for algo, costs in data["learners"].items():
        lines.append(f"| {algo.upper()} | {' '.join(f'{c:.0f}' for c in costs)} |")
    lines.append(f"\nMonte Carlo: {args.episodes} episodes per point (seeds {SEED}+i), the env's region and exit "
                 "penalty included. `scripts/tracking_landscape.py`.")
    text = "\n".join(lines) + "\n"
    out.with_suffix(".md").write_text(text, encoding="utf-8")
    plot(data, out.with_suffix(".png"))
    print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
