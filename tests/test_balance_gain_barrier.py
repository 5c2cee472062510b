"""``scripts/balance_gain_barrier.py``: the scaled LQR law's costs, checked against a hand-written rollout."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import lqr_gym  # noqa: F401
from conftest import load_script


@pytest.fixture(scope="module")
def barrier():  # type: ignore[no-untyped-def]
    return load_script("balance_gain_barrier")


def test_zero_scale_is_the_zero_policy_and_full_scale_stabilises(barrier) -> None:  # type: ignore[no-untyped-def]
    task = "lqr_gym/CartPoleBalance-v0"
    zero = barrier.scaled_law_costs(task, 0.0, 2)
    # independent: the zero action rolled out by hand from the same starts
    env = gym.make(task)
    costs = []
    for episode in range(2):
        env.reset(seed=barrier.SEED + episode)
        cost, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(np.zeros(1, dtype=np.float32))
            cost -= float(reward)
            done = terminated or truncated
        costs.append(cost)
    assert zero["mean_cost"] == pytest.approx(np.mean(costs))
    full = barrier.scaled_law_costs(task, 1.0, 2)
    assert full["exit_fraction"] == 0.0 and full["mean_length"] == 200.0
    assert full["mean_cost"] < 0.01 * zero["mean_cost"]


def test_scaled_law_uses_the_time_varying_gains(barrier) -> None:  # type: ignore[no-untyped-def]
    """At a partial scale the law is ``s · K_t obs`` with the agent's own time index (session 6's loop used K_0)."""
    from lqr_gym.agents.registry import get_agent

    task, scale, episodes = "lqr_gym/PendulumBalance-v0", 0.4, 3
    env = gym.make(task)
    agent = get_agent("lqr").build(env)
    bound = np.asarray(env.action_space.high)
    costs = []
    for episode in range(episodes):
        obs, _ = env.reset(seed=barrier.SEED + episode)
        cost, done, state, t = 0.0, False, None, 0
        while not done:
            action, state = agent.predict(obs, state=state, episode_start=np.array(t == 0))
            assert state is not None and int(np.asarray(state).ravel()[0]) == t + 1  # the agent counts time
            obs, reward, terminated, truncated, _ = env.step(np.clip(scale * action, -bound, bound))
            cost -= float(reward)
            done, t = terminated or truncated, t + 1
        costs.append(cost)
    got = barrier.scaled_law_costs(task, scale, episodes)
    assert got["mean_cost"] == pytest.approx(np.mean(costs), rel=1e-9)
