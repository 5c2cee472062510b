"""Benchmark of the batched evaluator against SB3's ``evaluate_policy``, measured in the same run.

Run: ``PYTHONPATH=src .venv/bin/python scripts/bench_eval.py`` (single-threaded torch). Prints a table and
writes ``results/bench_eval.json``.

Targets (issue #8, §3), on ``LinearPendulum-v0`` (T = 200 steps per episode):

- 10,000 episodes of the LQR agent through the batched evaluator in under 1 s;
- 10,000 episodes of an SB3 ``MlpPolicy`` (PPO, untrained, deterministic) through the batched evaluator in
  under 10 s, and >= 50x faster than ``evaluate_policy`` on the same episodes.

``evaluate_policy`` is timed on fewer episodes (``--sb3-episodes``, default 200) and scaled linearly to
10,000 (its cost is per step and per episode; nothing in it amortises). It is run the usual way, one
``Monitor``-wrapped env in a ``DummyVecEnv`` (``n_envs=1``, the package's SB3 path with every episode
reseeded), and, for reference, with one sub-env per episode (``n_envs = episodes``, which batches the
``predict`` calls but still steps the envs one by one in Python).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

import lqr_gym
from lqr_gym.agents import LQRAgent
from lqr_gym.evaluation import evaluate

RESULTS = Path(__file__).resolve().parents[1] / "results" / "bench_eval.json"
TASK = "lqr_gym/LinearPendulum-v0"


def timed(fn: Any) -> tuple[float, Any]:
    """Wall-clock seconds of one call, and its result."""
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=10_000)
    parser.add_argument("--sb3-episodes", type=int, default=200)
    parser.add_argument("--repeat", type=int, default=3, help="best of REPEAT for the batched timings")
    args = parser.parse_args()
    torch.set_num_threads(1)
    N, M = args.episodes, args.sb3_episodes
    from stable_baselines3 import PPO

    env = gym.make(TASK)
    lqr = LQRAgent.from_env(env)
    ppo = PPO("MlpPolicy", env, seed=0, device="cpu")

    def best(agent: Any) -> tuple[float, Any]:
        runs = [timed(lambda: evaluate(agent, TASK, n_episodes=N, seed=0)) for _ in range(args.repeat)]
        return min(runs, key=lambda r: r[0])

    t_lqr, r_lqr = best(lqr)
    t_ppo, r_ppo = best(ppo)
    t_sb3_1, r_sb3_1 = timed(lambda: evaluate(ppo, TASK, n_episodes=M, seed=0, evaluator="sb3", n_envs=1))
    t_sb3_m, r_sb3_m = timed(lambda: evaluate(ppo, TASK, n_episodes=M, seed=0, evaluator="sb3", n_envs=M))
    t_sb3_lqr, _ = timed(lambda: evaluate(lqr, TASK, n_episodes=M, seed=0, evaluator="sb3", n_envs=1))
    scale = N / M
    # the same episodes: the first M of the batched run are evaluate_policy's M (episode i seeded 0 + i)
    # (a torch MLP's float32 output depends slightly on the batch size, so an episode that grazes the
    # divergence region can exit one step earlier or later in one of the runs: count them, don't hide them)
    close_1 = np.isclose(r_ppo.costs[:M], r_sb3_1.costs, rtol=1e-6, atol=1e-6)
    close_m = np.isclose(r_ppo.costs[:M], r_sb3_m.costs, rtol=1e-6, atol=1e-6)
    n_same = int(np.sum(close_1 & close_m))
    same = n_same == M
    rows = {
        "lqr_batched_s": t_lqr,
        "ppo_batched_s": t_ppo,
        "ppo_sb3_n_envs_1_s_scaled": t_sb3_1 * scale,
        "ppo_sb3_n_envs_M_s_scaled": t_sb3_m * scale,
        "lqr_sb3_n_envs_1_s_scaled": t_sb3_lqr * scale,
        "ratio_ppo_vs_sb3_n_envs_1": t_sb3_1 * scale / t_ppo,
        "ratio_ppo_vs_sb3_n_envs_M": t_sb3_m * scale / t_ppo,
        "ratio_lqr_vs_sb3_n_envs_1": t_sb3_lqr * scale / t_lqr,
    }
    steps = int(r_lqr.lengths.sum())
    print(f"{N:,} episodes of {TASK} (T={int(r_lqr.lengths[0])}, {steps:,} env steps); torch threads = "
          f"{torch.get_num_threads()}; evaluate_policy timed on {M} episodes and scaled x{scale:g}")
    print(f"  LQR agent, batched evaluator           {t_lqr:8.3f} s   (target < 1 s)"
          f"   {'OK' if t_lqr < 1 else 'MISSED'}")
    print(f"  PPO MlpPolicy, batched evaluator       {t_ppo:8.3f} s   (target < 10 s)"
          f"  {'OK' if t_ppo < 10 else 'MISSED'}")
    print(f"  PPO MlpPolicy, evaluate_policy n_envs=1 {t_sb3_1 * scale:7.1f} s   (scaled from {t_sb3_1:.2f} s)"
          f"  -> batched is {rows['ratio_ppo_vs_sb3_n_envs_1']:.0f}x faster (target >= 50x)"
          f"  {'OK' if rows['ratio_ppo_vs_sb3_n_envs_1'] >= 50 else 'MISSED'}")
    print(f"  PPO MlpPolicy, evaluate_policy n_envs={M} {t_sb3_m * scale:6.1f} s   (scaled from {t_sb3_m:.2f} s)"
          f"  -> batched is {rows['ratio_ppo_vs_sb3_n_envs_M']:.0f}x faster")
    print(f"  LQR agent, evaluate_policy n_envs=1     {t_sb3_lqr * scale:7.1f} s   (scaled from {t_sb3_lqr:.2f} s)"
          f"  -> batched is {rows['ratio_lqr_vs_sb3_n_envs_1']:.0f}x faster")
    print(f"  same episodes: {n_same}/{M} of the first PPO episode costs equal to evaluate_policy's (rtol 1e-6; "
          "the others differ by the batch-size dependence of torch's float32 output)")
    doc = {
        "task": TASK, "episodes": N, "sb3_episodes": M, "torch_threads": torch.get_num_threads(),
        "lqr_gym_version": lqr_gym.__version__, "python": platform.python_version(),
        "machine": platform.machine(), "same_episodes": same, "n_same_episodes": n_same, **rows,
        "lqr_mean_cost": r_lqr.mean_cost, "ppo_mean_cost": r_ppo.mean_cost,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
