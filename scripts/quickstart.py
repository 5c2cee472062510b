"""The README's quickstart: the exact LQR optimum scored by SB3's own evaluate_policy, beside its analytic J*.

Run: ``.venv/bin/python scripts/quickstart.py``
"""

import gymnasium as gym
import numpy as np
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

import lqr_gym  # noqa: F401  (registers the lqr_gym/ tasks)
from lqr_gym.agents import LQRAgent

env = Monitor(gym.make("lqr_gym/LinearPendulum-v0"))
env.reset(seed=0)
agent = LQRAgent.from_env(env)  # exact finite-horizon optimum: time-varying K_t (2.2.11)
stationary = LQRAgent.from_env(env, infinite_horizon=True)  # the DARE policy (2.2.15)

returns, _ = evaluate_policy(agent, env, n_eval_episodes=1000, return_episode_rewards=True)
costs = -np.asarray(returns)
half_width = 1.96 * costs.std(ddof=1) / np.sqrt(costs.size)
print(f"analytic J* (finite-horizon LQR)  {agent.expected_cost():.3f}")
print(f"analytic J  (stationary DARE)     {stationary.expected_cost():.3f}")
print(f"Monte Carlo J, 1000 episodes      {costs.mean():.3f} ± {half_width:.3f} (95% CI)")
