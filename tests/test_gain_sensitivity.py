"""``scripts/gain_sensitivity.py``: the Hessian of the exact gap, checked on a closed form and by direct evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import load_script


@pytest.fixture(scope="module")
def sens():  # type: ignore[no-untyped-def]
    return load_script("gain_sensitivity")


def test_second_differences_recover_a_known_quadratic(sens) -> None:  # type: ignore[no-untyped-def]
    A = np.array([[3.0, 1.0, 0.0], [1.0, 2.0, -0.5], [0.0, -0.5, 1.0]])
    b = np.array([0.3, -1.0, 2.0])
    H = sens.hessian(lambda x: 0.5 * x @ A @ x + b @ x, np.array([0.1, -0.2, 0.3]), h=1e-3)
    assert np.allclose(H, A, atol=1e-6)


def test_quadratic_model_predicts_the_exact_gap_of_a_small_gain_error(sens) -> None:  # type: ignore[no-untyped-def]
    row = sens.run_task("LinearPendulum-v0")
    H, K = np.asarray(row["hessian"]), np.asarray(row["best_linear_K"])
    assert row["best_linear_gap"] == pytest.approx(0.0, abs=1e-9)  # the optimum is stationary linear here
    assert np.all(np.linalg.eigvalsh(H) > 0)  # a strict minimum
    import gymnasium as gym

    import lqr_gym  # noqa: F401
    from lqr_gym.solvers import evaluate_linear_policy, expected_cost

    env = gym.make("lqr_gym/LinearPendulum-v0")
    problem, j_star = env.unwrapped.problem, float(env.unwrapped.optimal_cost)
    k = np.zeros((problem.horizon, problem.m))
    rng = np.random.default_rng(0)
    for _ in range(3):
        v = rng.normal(size=K.size)
        v *= 0.003 / np.linalg.norm(v)
        exact = expected_cost(problem, evaluate_linear_policy(problem, K + v.reshape(K.shape), k)) / j_star - 1
        assert 0.5 * v @ H @ v == pytest.approx(exact, rel=0.05)
