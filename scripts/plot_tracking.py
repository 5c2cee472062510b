"""Figure 2.3.1 of the notes, measured: LQR tracking vs open-loop replay of an iLQR swing-up demonstration.

Run: ``.venv/bin/python scripts/plot_tracking.py`` (about half a minute). Writes

* ``results/tracking.png`` — on ``PendulumTracking-v0`` (true pendulum 20% heavier, 10% longer, with friction
  and process noise; the demonstration was planned on the nominal model): θ over time, the phase portrait
  (θ, θ̇) and the torque, for the reference, the tracking LQR and the replay (one highlighted episode, the
  others faint), and the episode cost of both agents against the model mismatch;
* ``results/tracking.json`` — those costs (SB3 ``evaluate_policy`` means with 95% CIs, final angles) at each
  mismatch level, the noise-free costs, and ``LinearTracking-v0``'s analytic optimum for (2.3.8) and (2.3.9)
  beside its Monte Carlo estimate.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import lqr_gym  # noqa: F401  (registers the tasks)
from lqr_gym.agents import LQRAgent, ReplayAgent, TrackingLQRAgent
from lqr_gym.dynamics import wrap_angle
from lqr_gym.evaluation import evaluate

ROOT = Path(__file__).resolve().parents[1]
PT, LT = "lqr_gym/PendulumTracking-v0", "lqr_gym/LinearTracking-v0"
LEVELS = (0.0, 0.25, 0.5, 1.0, 1.5)
"""Mismatch levels s: mass ×(1 + 0.2s), length ×(1 + 0.1s), friction 0.1s (s = 1 is the env default)."""
COLORS = {"reference": "#222222", "track": "#1f77b4", "replay": "#d62728"}


def mismatch(s: float) -> dict[str, float]:
    """The env kwargs of mismatch level ``s``."""
    return {"mass_scale": 1 + 0.2 * s, "length_scale": 1 + 0.1 * s, "friction": 0.1 * s}


def episode(env: Any, agent: Any, seed: int | None) -> dict[str, Any]:
    """One episode by hand: true (unwrapped) states, applied torques, cost."""
    obs, _ = env.reset(seed=seed)
    xs, us, cost, state, done = [env.unwrapped.state], [], 0.0, None, False
    while not done:
        u, state = agent.predict(obs, state)
        obs, r, term, trunc, _ = env.step(u)
        xs.append(env.unwrapped.state)
        us.append(float(np.clip(u[0], -env.unwrapped.action_bound[0], env.unwrapped.action_bound[0])))
        cost -= float(r)
        done = term or trunc
    return {"x": np.array(xs), "u": np.array(us), "cost": cost}


def measure(n_episodes: int) -> dict[str, Any]:
    """All numbers of the figure and the JSON file."""
    out: dict[str, Any] = {"levels": [], "noise_free": [], "linear_tracking": {}}
    for s in LEVELS:
        kw: dict[str, Any] = mismatch(s)
        env: Any = gym.make(PT, **kw)
        agents = {"track": TrackingLQRAgent.from_env(env), "replay": ReplayAgent.from_env(env)}
        row: dict[str, Any] = {"s": s, **kw}
        for name, agent in agents.items():
            res = evaluate(agent, PT, env_kwargs=kw, n_episodes=n_episodes, seed=0)
            finals = [abs(float(wrap_angle(episode(env, agent, seed)["x"][-1, 0]))) for seed in range(n_episodes)]
            row[name] = {"mean_cost": res.mean_cost, "ci_low": res.ci_low, "ci_high": res.ci_high,
                         "final_abs_theta_mean": float(np.mean(finals)),
                         "final_abs_theta_max": float(np.max(finals)),
                         "upright_fraction": float(np.mean(np.array(finals) < 0.05))}
        row["replay_over_track"] = row["replay"]["mean_cost"] / row["track"]["mean_cost"]
        out["levels"].append(row)
        clean = gym.make(PT, hold_steps=0, noise_std=0.0, x0_std=0.0, **kw)
        nf: dict[str, Any] = {"s": s}
        for name, cls in (("track", TrackingLQRAgent), ("replay", ReplayAgent)):
            ep = episode(clean, cls.from_env(clean), None)
            nf[name] = {"cost": ep["cost"], "final_theta": float(wrap_angle(ep["x"][-1, 0]))}
        out["noise_free"].append(nf)
    for cost in ("2.3.8", "2.3.9"):
        env = gym.make(LT, cost=cost)
        agent = TrackingLQRAgent.from_env(env)
        other = TrackingLQRAgent.from_env(gym.make(LT, cost="2.3.9" if cost == "2.3.8" else "2.3.8"))
        res = evaluate(agent, LT, env_kwargs={"cost": cost}, n_episodes=200, seed=0)
        out["linear_tracking"][cost] = {
            "J_star": agent.expected_cost(), "mc_mean": res.mean_cost, "mc_ci": [res.ci_low, res.ci_high],
            "lqr_agent_J": LQRAgent.from_env(env).expected_cost(),
            "other_form_optimum_on_this_cost": other.expected_cost(env.unwrapped.problem),
            "replay_J": ReplayAgent.from_env(env).expected_cost(),
        }
    return out


def plot(numbers: dict[str, Any], path: Path, n_faint: int) -> None:
    """The four panels (see the module docstring)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    env: Any = gym.make(PT)
    base = env.unwrapped
    ref = base.reference
    trk, rep = TrackingLQRAgent.from_env(env), ReplayAgent.from_env(env)
    runs = {name: [episode(env, agent, seed) for seed in range(n_faint)] for name, agent in
            (("track", trk), ("replay", rep))}
    t = ref.times
    demo_T = ref.meta["demo_horizon"] * ref.dt
    plt.rcParams.update({"font.size": 10, "axes.spines.top": False, "axes.spines.right": False})
    fig, axes = plt.subplots(2, 2, figsize=(12.5, 8.6), constrained_layout=True)
    ax_th, ax_ph, ax_u, ax_mm = axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]
    labels = {"track": "tracking LQR (2.3.10)", "replay": "open-loop replay of u*"}

    for ax in (ax_th, ax_u):
        ax.axvspan(demo_T, t[-1], color="#f2f2f2", zorder=0)
        ax.axvline(demo_T, color="#bbbbbb", lw=0.8, zorder=0)
    ax_th.text(demo_T + 0.12, 0.04, "hold upright (u* = 0)", transform=ax_th.get_xaxis_transform(),
               fontsize=9, color="#777777")
    ax_th.text(demo_T - 0.12, 0.04, "iLQR swing-up demo", transform=ax_th.get_xaxis_transform(),
               fontsize=9, color="#777777", ha="right")
    for name in ("replay", "track"):
        for i, run in enumerate(runs[name]):
            x = run["x"]
            th = x[:, 0]  # the simulated angle, not wrapped
            main = i == 0
            kw = {"color": COLORS[name], "lw": 2.0 if main else 0.7, "alpha": 1.0 if main else 0.25,
                  "zorder": 3 if main else 2}
            ax_th.plot(t, th, label=labels[name] if main else None, **kw)
            ax_ph.plot(th, x[:, 1], label=labels[name] if main else None, **kw)
            if main and name == "track":
                ax_u.step(t[:-1], run["u"], where="post", label=labels[name], color=COLORS[name], lw=1.6, zorder=3)
    ax_th.plot(t, ref.x[:, 0], color=COLORS["reference"], lw=1.6, ls="--", label="reference θ* (demo)", zorder=4)
    ax_ph.plot(ref.x[:101, 0], ref.x[:101, 1], color=COLORS["reference"], lw=1.6, ls="--",
               label="reference (demo)", zorder=4)
    ax_u.step(t[:-1], ref.u[:, 0], where="post", color=COLORS["replay"], lw=2.4, alpha=0.55,
              label="reference u* = what replay applies", zorder=2)
    yt = np.arange(-1, 3) * np.pi / 2
    ax_th.set_yticks(np.r_[yt, 3 * np.pi / 2], ["−π/2", "0 (up)", "π/2", "π (down)", "3π/2"])
    ax_th.set(xlabel="time (s)", ylabel="θ (rad, not wrapped)",
              title="Angle: the tracker follows the demo; replay falls back")
    ax_th.legend(loc="lower left", bbox_to_anchor=(0.0, 0.08), fontsize=9, frameon=False)

    ax_ph.scatter([ref.x[0, 0]], [ref.x[0, 1]], marker="o", s=50, color="k", zorder=5, label="start (hanging)")
    ax_ph.scatter([0.0], [0.0], marker="*", s=160, color="#2ca02c", zorder=5, label="goal (upright)")
    ax_ph.set_xticks([*yt.tolist(), 3 * np.pi / 2], ["−π/2", "0", "π/2", "π", "3π/2"])
    ax_ph.set(xlabel="θ (rad, not wrapped)", ylabel="θ̇ (rad/s)", title="Phase portrait (θ, θ̇)")
    ax_ph.legend(loc="upper left", fontsize=9, frameon=False)

    b = float(base.action_bound[0])
    for y, txt in ((3.0, "demo limit ±3"), (b, f"actuator limit ±{b:g}")):
        for sgn in (1, -1):
            ax_u.axhline(sgn * y, color="#999999", lw=0.8, ls=":")
        ax_u.text(t[-1], y + 0.12, txt, ha="right", fontsize=8, color="#777777")
    ax_u.set_ylim(-b - 0.8, b + 0.8)
    ax_u.set(xlabel="time (s)", ylabel="torque u (N·m)", title="Torque (highlighted episode)")
    ax_u.legend(loc="lower right", fontsize=9, frameon=False)

    levels = numbers["levels"]
    s = np.array([row["s"] for row in levels])
    for name in ("track", "replay"):
        mean = np.array([row[name]["mean_cost"] for row in levels])
        lo = np.array([row[name]["ci_low"] for row in levels])
        hi = np.array([row[name]["ci_high"] for row in levels])
        ax_mm.errorbar(s, mean, yerr=[mean - np.maximum(lo, 1e-3), hi - mean], color=COLORS[name], marker="o",
                       lw=1.8, capsize=3, label=labels[name])
    for row in levels:
        mid = np.sqrt(row["track"]["mean_cost"] * row["replay"]["mean_cost"])
        ax_mm.text(row["s"], mid, f"×{row['replay_over_track']:.0f}", ha="center", va="center", fontsize=8.5,
                   color="#555555", bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "#dddddd"})
    ax_mm.set_yscale("log")
    ax_mm.axvline(1.0, color="#bbbbbb", lw=0.8)
    ax_mm.text(1.02, 0.04, "env default", transform=ax_mm.get_xaxis_transform(), fontsize=8, color="#777777")
    ax_mm.set_xticks(s, [f"{v:g}" for v in s])
    ax_mm.set(xlabel="model mismatch s: mass ×(1 + 0.2s), length ×(1 + 0.1s), friction 0.1s",
              ylabel="episode tracking cost (2.3.8)",
              title="Cost vs model mismatch (mean, 95% CI; ×: replay / tracking)")
    ax_mm.set_xlim(s[0] - 0.12, s[-1] + 0.12)
    ax_mm.legend(loc="lower right", bbox_to_anchor=(1.0, 0.12), fontsize=9, frameon=False)
    default = next(row for row in levels if row["s"] == 1.0)
    fig.suptitle(
        "PendulumTracking-v0 — tracking an iLQR swing-up planned on the nominal pendulum (notes Fig. 2.3.1); "
        f"default env: replay costs {default['replay_over_track']:.0f}× the tracker", fontsize=12)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=40, help="episodes per agent and mismatch level")
    parser.add_argument("--faint", type=int, default=12, help="episodes drawn in the trajectory panels")
    parser.add_argument("--out", type=Path, default=ROOT / "results", help="output directory")
    parser.add_argument("--plot-only", action="store_true", help="redraw from an existing tracking.json")
    args = parser.parse_args()
    if args.plot_only:
        plot(json.loads((args.out / "tracking.json").read_text()), args.out / "tracking.png", args.faint)
        return
    t0 = time.perf_counter()
    numbers = measure(args.episodes)
    plot(numbers, args.out / "tracking.png", args.faint)
    numbers["n_episodes"] = args.episodes
    numbers["mismatch_levels"] = "mass x(1+0.2s), length x(1+0.1s), friction 0.1s; noise_std 0.02, x0_std 0.01"
    numbers["seconds"] = time.perf_counter() - t0
    (args.out / "tracking.json").write_text(json.dumps(numbers, indent=2) + "\n")
    for row in numbers["levels"]:
        print(f"s={row['s']:<4g} track {row['track']['mean_cost']:9.2f}  replay {row['replay']['mean_cost']:9.2f}"
              f"  ratio {row['replay_over_track']:7.1f}  final |θ| track {row['track']['final_abs_theta_mean']:.3f}"
              f" replay {row['replay']['final_abs_theta_mean']:.3f}")
    for cost, row in numbers["linear_tracking"].items():
        print(f"LinearTracking {cost}: J* = {row['J_star']:.3f}, MC {row['mc_mean']:.3f} "
              f"[{row['mc_ci'][0]:.3f}, {row['mc_ci'][1]:.3f}]")
    print(f"wrote {args.out / 'tracking.png'} and tracking.json in {numbers['seconds']:.1f} s")


if __name__ == "__main__":
    main()
