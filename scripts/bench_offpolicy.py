"""Steps/s of SAC and TD3 on LinearPendulum-v0 for network sizes, train_freq/gradient_steps and n_envs (issue #9 §1).

Each configuration trains ``--steps`` environment steps after ``learning_starts`` = 100 with one torch thread
and reports environment steps per second of wall time (the warm-up steps excluded), plus the number of gradient
updates per environment step (UTD). The machine's load average is printed with the table: on a shared machine
the absolute numbers move with it, the ratios between rows less so.

Usage::

    PYTHONPATH=src .venv/bin/python scripts/bench_offpolicy.py [--steps 1500] [--out results/bench_offpolicy.json]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import lqr_gym  # noqa: F401
from lqr_gym.rl.training import make_training_env, single_threaded_torch

CONFIGS = [
    # (algo, net, n_envs, train_freq, gradient_steps)
    ("sac", [256, 256], 1, 1, 1),
    ("sac", [64, 64], 1, 1, 1),
    ("sac", [64, 64], 1, 4, 4),
    ("sac", [64, 64], 1, 8, 2),
    ("sac", [64, 64], 4, 1, -1),
    ("sac", [64, 64], 4, 1, 1),
    ("sac", [32], 1, 4, 4),
    ("td3", [256, 256], 1, 1, 1),
    ("td3", [64, 64], 1, 1, 1),
    ("td3", [64, 64], 1, 4, 4),
    ("td3", [64, 64], 4, 1, -1),
    ("td3", [64, 64], 4, 1, 1),
]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--out", default="results/bench_offpolicy.json")
    args = ap.parse_args()
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.callbacks import BaseCallback

    class Clock(BaseCallback):
        def __init__(self, start_at: int) -> None:
            super().__init__()
            self.start_at = start_at
            self.t0: float | None = None

        def _on_step(self) -> bool:
            if self.t0 is None and self.num_timesteps >= self.start_at:
                self.t0, self.n0 = time.perf_counter(), self.num_timesteps
            return True

    rows = []
    load0 = os.getloadavg()[0]
    for algo, net, n_envs, tf, gs in CONFIGS:
        with single_threaded_torch():
            env = make_training_env("lqr_gym/LinearPendulum-v0", env_kwargs={}, n_envs=n_envs, seed=0,
                                    normalize_kwargs=None)
            cls = SAC if algo == "sac" else TD3
            model = cls("MlpPolicy", env, seed=0, learning_starts=100, train_freq=tf, gradient_steps=gs,
                        batch_size=256, policy_kwargs={"net_arch": net}, verbose=0)
            clock = Clock(100)
            model.learn(total_timesteps=100 + args.steps, callback=clock)
            assert clock.t0 is not None, "learn() ran past learning_starts, so the clock started"
            dt = time.perf_counter() - clock.t0
            sps = (model.num_timesteps - clock.n0) / dt
            utd = (n_envs if gs == -1 else gs) / (tf * n_envs)
            row = {"algo": algo, "net_arch": net, "n_envs": n_envs, "train_freq": tf, "gradient_steps": gs,
                   "updates_per_env_step": utd, "steps_per_s": sps, "load_1min": os.getloadavg()[0]}
            rows.append(row)
            print(f"{algo} net={net} n_envs={n_envs} tf={tf} gs={gs} UTD={utd:.2f}: {sps:.0f} steps/s "
                  f"(load {row['load_1min']:.1f})", flush=True)
            env.close()
    Path(args.out).write_text(json.dumps({"load_at_start": load0, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
