"""Swing a pendulum up with iLQR, open loop around its plan and with receding-horizon replanning (MPC).

``PendulumSwingUp-v0`` observes ``[cos θ, sin θ, θ̇]``; the iLQR agent maps observations back to states itself.
Under a small model mismatch (friction the planner does not know), replanning every step keeps the cost low.

Run: ``.venv/bin/python examples/mpc_swingup.py``
"""

import gymnasium as gym
import numpy as np
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

import lqr_gym  # noqa: F401  (registers the lqr_gym/ tasks)
from lqr_gym.agents import ILQRAgent

nominal = gym.make("lqr_gym/PendulumSwingUp-v0")
plan = ILQRAgent.from_env(nominal)  # closed-loop iLQR plan (feedback gains around the nominal trajectory)

true_env = Monitor(gym.make("lqr_gym/PendulumSwingUp-v0", friction=0.05))  # the planner's model has none
mpc = ILQRAgent.from_env(nominal, mpc=True, replan_every=1, mpc_max_iter=5)
for name, agent in [("closed-loop plan", plan), ("MPC, replan every step", mpc)]:
    costs = -np.asarray(evaluate_policy(agent, true_env, n_eval_episodes=3, return_episode_rewards=True)[0])
    print(f"{name:24s} cost with unmodelled friction: {costs.mean():9.3f}  (3 episodes)")
