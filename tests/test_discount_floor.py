"""``scripts/discount_floor.py``: the γ-discounted optimum, checked against scipy's DARE and the one solver."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

import lqr_gym  # noqa: F401
from conftest import load_script


@pytest.fixture(scope="module")
def floor():  # type: ignore[no-untyped-def]
    return load_script("discount_floor")


@pytest.mark.parametrize("gamma", [0.9, 0.99, 0.999])
def test_stationary_discounted_gain_is_scipys_dare_of_the_scaled_system(floor, gamma: float) -> None:  # type: ignore[no-untyped-def]
    """Σ γ^t (x'Qx + u'Ru) is the undiscounted problem of (√γ A, √γ B): its gain from scipy, independently."""
    problem = gym.make("lqr_gym/Laplacian-v0").unwrapped.problem  # type: ignore[attr-defined]
    A, B, Q, R = (np.asarray(getattr(problem, k)[0]) for k in ("A", "B", "Q", "R"))
    assert not np.any(problem.P[0]) and not np.any(problem.c[0])
    X = solve_discrete_are(np.sqrt(gamma) * A, np.sqrt(gamma) * B, Q, R)
    K_ref = -np.linalg.solve(R + gamma * B.T @ X @ B, gamma * B.T @ X @ A)
    K, k = floor.stationary_discounted_policy(problem, gamma)
    np.testing.assert_allclose(K, K_ref, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(k, 0.0, atol=1e-12)


def test_gamma_one_is_the_optimum_and_discounting_costs_more(floor) -> None:  # type: ignore[no-untyped-def]
    res = floor.run_task("LinearPendulum-v0", [0.9, 0.99, 1.0])
    gaps = {r["gamma"]: r for r in res["rows"]}
    assert abs(gaps[1.0]["time_aware_gap"]) < 1e-10 and abs(gaps[1.0]["stationary_gap"]) < 1e-9
    for g in (0.9, 0.99):  # any other policy costs more than J* (exact costs)
        assert gaps[g]["time_aware_gap"] > 0 and gaps[g]["stationary_gap"] > 0
    assert gaps[0.9]["time_aware_gap"] > gaps[0.99]["time_aware_gap"]
