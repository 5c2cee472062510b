"""The README's quickstart: the exact optimum scored by SB3's own evaluate_policy, and the exact gap of a policy.

Run: ``.venv/bin/python scripts/quickstart.py``
"""

import gymnasium as gym
import numpy as np
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

import lqr_gym  # noqa: F401  (registers the lqr_gym/ tasks)
from lqr_gym.agents import LinearFeedbackAgent, LQRAgent
from lqr_gym.evaluation import evaluate

env = Monitor(gym.make("lqr_gym/LinearPendulum-v0"))  # RL units: observations O(1), actions in [-1, 1]
agent = LQRAgent.from_env(env)  # exact finite-horizon optimum: time-varying K_t (2.2.11)
j_star = agent.expected_cost()  # analytic, = env.unwrapped.optimal_cost

returns, _ = evaluate_policy(agent, env, n_eval_episodes=1000, return_episode_rewards=True)
costs = -np.asarray(returns)
print(f"analytic J* (finite-horizon LQR)   {j_star:.4f}")
print(f"Monte Carlo J, evaluate_policy     {costs.mean():.4f} ± {1.96 * costs.std(ddof=1) / np.sqrt(costs.size):.4f}"
      " (1000 episodes, 95% CI)")

# Any policy's gap, from the optimal advantage the env reports in info["excess_cost"] at every step:
# here the optimal gain made 5% too strong. Its exact cost is known too, to check the estimate against.
K, k = agent.K, agent.k
near_optimal = LinearFeedbackAgent(1.05 * K, k, problem=agent.problem)  # the env's LQProblem
result = evaluate(near_optimal, "lqr_gym/LinearPendulum-v0", n_episodes=1000, seed=0)  # batched, seeded
exact, mc = result.excess_gap(j_star), result.gap(j_star)
assert exact is not None, "an exact LQ task reports info['excess_cost'] at every step"
print(f"gap of u = 1.05·K_t x, exact       {100 * exact.value:+.3f}%  [{100 * exact.ci_low:+.3f}%, "
      f"{100 * exact.ci_high:+.3f}%]  (Σ info['excess_cost'] / J*)")
print(f"gap of u = 1.05·K_t x, Monte Carlo {100 * mc.value:+.3f}%  [{100 * mc.ci_low:+.3f}%, {100 * mc.ci_high:+.3f}%]")
print(f"gap of u = 1.05·K_t x, analytic    {100 * (near_optimal.expected_cost() / j_star - 1):+.3f}%")
