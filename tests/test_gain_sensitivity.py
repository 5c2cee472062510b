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


def test_ars_parameters_include_affine_bias_and_the_bias_is_its_stiff_direction(sens) -> None:  # type: ignore[no-untyped-def]
    """AffinePendulum's ARS recipe has a bias; its Hessian, checked by rollouts-free direct evaluation."""
    import gymnasium as gym

    import lqr_gym  # noqa: F401
    from lqr_gym.agents import LinearFeedbackAgent

    assert sens.ars_has_bias("AffinePendulum-v0") and not sens.ars_has_bias("LinearPendulum-v0")
    row = sens.run_task("AffinePendulum-v0")
    a = row["ars_parameters"]
    assert (a["n"], a["n_bias"], a["n_feature_weights"]) == (3, 1, 0)
    H, theta = np.asarray(a["hessian"]), np.asarray(a["theta"])
    assert a["condition"] > 10 * row["condition"]  # the bias makes it far worse conditioned than the gains
    env = gym.make("lqr_gym/AffinePendulum-v0")
    problem, j_star = env.unwrapped.problem, float(env.unwrapped.optimal_cost)

    def exact_gap(t: np.ndarray) -> float:  # via the agent's own analytic cost, not the script's closure
        agent = LinearFeedbackAgent(t[:2].reshape(1, 2), np.tile(t[2:], (problem.horizon, 1)), problem=problem)
        return agent.expected_cost() / j_star - 1

    assert a["best_gap"] == pytest.approx(exact_gap(theta), rel=1e-9)
    assert a["best_gap"] == pytest.approx(row["best_linear_gap"], rel=1e-6)  # same class: gains + bias
    e = np.array([0.0, 0.0, 1e-3])
    assert H[2, 2] == pytest.approx((exact_gap(theta + e) - 2 * exact_gap(theta) + exact_gap(theta - e)) / 1e-6,
                                    rel=1e-3)
    rng = np.random.default_rng(1)
    for _ in range(3):
        v = rng.normal(size=3)
        v *= 0.002 / np.linalg.norm(v)
        assert 0.5 * v @ H @ v == pytest.approx(exact_gap(theta + v) - a["best_gap"], rel=0.05)
