"""Train SB3's PPO on an lqr_gym task and read off how far it is from the exact optimum.

The env reports ``info["excess_cost"]`` every step: the optimal advantage of the action it applied. Its episode
sum is an unbiased estimate of ``J^π − J*`` for any policy, with a far smaller error bar than the difference of
Monte Carlo costs. ``lqr_gym.evaluation.evaluate`` sums it for you; SB3's ``evaluate_policy`` gives the plain
Monte Carlo cost beside it.

Run: ``.venv/bin/python examples/sb3_gap.py`` (``LQR_GYM_EXAMPLE_STEPS`` sets the training budget).
"""

import os
from typing import cast

import gymnasium as gym
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.type_aliases import PolicyPredictor

import lqr_gym  # noqa: F401  (registers the lqr_gym/ tasks)
from lqr_gym.agents import LQRAgent
from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv
from lqr_gym.evaluation import evaluate

torch.set_num_threads(1)
steps = int(os.environ.get("LQR_GYM_EXAMPLE_STEPS", "30000"))
task = "lqr_gym/LinearPendulum-v0"

env = gym.make(task)
j_star = cast(LinearQuadraticEnv, env.unwrapped).optimal_cost  # analytic J* of the task, in the env's units
model = PPO("MlpPolicy", env, seed=0, device="cpu").learn(steps)

result = evaluate(model, task, n_episodes=500, seed=0)  # batched: 500 episodes in one vector env
exact = result.excess_gap(j_star)
mc = result.gap(j_star)
assert exact is not None, "an exact LQ task reports info['excess_cost'] at every step"
print(f"J* = {j_star:.4f}   PPO after {steps:,} steps:")
print(f"  exact gap  {100 * exact.value:+.3f}%  95% CI [{100 * exact.ci_low:+.3f}%, {100 * exact.ci_high:+.3f}%]")
print(f"  MC gap     {100 * mc.value:+.3f}%  95% CI [{100 * mc.ci_low:+.3f}%, {100 * mc.ci_high:+.3f}%]")

# The same numbers through SB3's own evaluate_policy (Monte Carlo only), and the exact optimum beside them.
monitored = Monitor(gym.make(task))
lqr = LQRAgent.from_env(monitored)
agents: list[tuple[str, PolicyPredictor]] = [("PPO", model), ("LQR", lqr)]
for name, agent in agents:
    mean_return, std_return = evaluate_policy(agent, monitored, n_eval_episodes=100)
    assert isinstance(mean_return, float)  # a list only with return_episode_rewards=True
    print(f"  evaluate_policy {name}: mean cost {-mean_return:.4f} (std {std_return:.4f})")
