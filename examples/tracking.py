"""Follow a demonstrated swing-up on a pendulum that is not the one it was planned for.

``PendulumTracking-v0``: the reference is an iLQR swing-up planned on the nominal pendulum; the true one is
heavier, longer, has friction and process noise. Replaying the demonstrated torques fails; the tracking LQR
(notes §2.3, homogeneous coordinates (2.3.6)–(2.3.11)) follows the reference.

Run: ``.venv/bin/python examples/tracking.py``
"""

import gymnasium as gym
import numpy as np
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

import lqr_gym  # noqa: F401  (registers the lqr_gym/ tasks)
from lqr_gym.agents import ReplayAgent, TrackingLQRAgent

env = Monitor(gym.make("lqr_gym/PendulumTracking-v0"))
for name, agent in [("replay", ReplayAgent.from_env(env)), ("tracking LQR", TrackingLQRAgent.from_env(env))]:
    returns, _ = evaluate_policy(agent, env, n_eval_episodes=10, return_episode_rewards=True)
    costs = -np.asarray(returns)
    print(f"{name:13s} mean cost {costs.mean():9.3f}  (10 noisy episodes)")
