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
