"""The one episode contract (lqr_gym.envs.episode) for every registered id, and the unguarded values of issue #11.

Every check goes through ``gym.make`` / ``gym.make_vec``, the way a user reaches the envs.
"""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import lqr_gym  # noqa: F401  # registers the ids
from lqr_gym.envs.episode import EXACT_INFO_KEYS, INFO_KEYS
from lqr_gym.envs.pendulum_params import PendulumParams, pendulum_matrices
from lqr_gym.envs.registration import TASKS
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.validation import MAX_HORIZON, MAX_NUM_ENVS, MIN_ACTION_BOUND

ALL = [t.id for t in TASKS]
EXACT = [t.id for t in TASKS if t.exact_optimum]
NONLINEAR = [t.id for t in TASKS if not t.exact_optimum]
PENDULUM_FAMILY = [
    "lqr_gym/LinearPendulum-v0", "lqr_gym/AffinePendulum-v0", "lqr_gym/StochasticPendulum-v0",
    "lqr_gym/TimeVaryingPendulum-v0", "lqr_gym/DelayedPendulum-v0", "lqr_gym/SmoothPendulum-v0",
    "lqr_gym/BrokenMotorPendulums-v0", "lqr_gym/LinearTracking-v0",
]


def _expected_keys(env_id: str) -> set[str]:
    keys = set(INFO_KEYS)
    if env_id in EXACT:
        keys |= set(EXACT_INFO_KEYS)
    if env_id == "lqr_gym/PendulumTracking-v0":
        keys.add("theta_error")
    return keys


@pytest.mark.parametrize("env_id", ALL)
def test_single_env_info_contract(env_id: str) -> None:
    env = gym.make(env_id)
    with pytest.raises(ResetNeeded):
        env.unwrapped.step(env.action_space.sample())
    _, info = env.reset(seed=0)
    assert info == {}
    assert env.unwrapped.t == 0
    T = env.unwrapped.horizon
    for step in range(3):
        a = np.zeros(env.action_space.shape, dtype=np.float32)
        _, reward, term, trunc, info = env.step(a)
        assert set(info) == _expected_keys(env_id)
        assert info["t"] == step == env.unwrapped.t - 1  # the stage just paid
        assert info["cost"] == pytest.approx(-float(reward), rel=1e-12, abs=1e-300)
        paid = info["stage_cost"] + info["terminal_cost"] + info.get("exit_cost", 0.0)
        assert info["cost"] == pytest.approx(paid, rel=1e-12, abs=1e-300)
        assert info["clipped"] is False and info["n_clipped"] == 0
        if term or trunc:
            break
    # a clipped action is clipped and counted
    env.reset(seed=1)
    big = 2.0 * env.action_space.high
    _, _, _, _, info = env.step(big.astype(np.float32))
    assert info["clipped"] is True and info["n_clipped"] == 1 == env.unwrapped.n_clipped
    assert T >= 1


@pytest.mark.parametrize("env_id", ALL)
def test_vector_env_info_contract(env_id: str) -> None:
    venv = gym.make_vec(env_id, num_envs=2)
    _, info = venv.reset(seed=0)
    assert {k for k in info if not k.startswith("_")} == set()
    a = np.zeros(venv.action_space.shape, dtype=np.float32)
    _, reward, _, _, info = venv.step(a)
    keys = {k for k in info if not k.startswith("_")}
    assert keys == _expected_keys(env_id)
    np.testing.assert_array_equal(info["t"], [0, 0])
    np.testing.assert_allclose(info["cost"], -reward, rtol=1e-12)
    venv.close()


@pytest.mark.parametrize("env_id", ALL)
def test_reset_options_contract(env_id: str) -> None:
    env = gym.make(env_id)
    with pytest.raises(InvalidArgumentError, match=r"^options"):
        env.reset(options={"x_0": [0.0]})
    with pytest.raises(ArgumentTypeError, match=r"^options"):
        env.reset(options=[("x0", 0.0)])  # type: ignore[arg-type]


@pytest.mark.parametrize("env_id", ALL)
def test_bad_actions_are_refused_naming_action(env_id: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    m = env.action_space.shape[0]
    for bad in (np.full(m, np.nan), np.full(m, np.inf), np.full(m, 1j), "a", np.zeros(m + 1), np.ones(m, bool)):
        with pytest.raises((InvalidArgumentError, ArgumentTypeError), match=r"^action"):
            env.step(bad)
    assert env.unwrapped.t == 0  # nothing happened


# --------------------------------------------------------------------------- unguarded values (issue #11 §1)
@pytest.mark.parametrize("env_id", ["lqr_gym/LinearPendulum-v0", "lqr_gym/LinearQuadratic-v0",
                                    "lqr_gym/PendulumBalance-v0", "lqr_gym/PendulumTracking-v0"])
def test_tiny_action_bound_is_refused(env_id: str) -> None:
    with pytest.raises(InvalidArgumentError, match=r"^action_bound"):
        gym.make(env_id, action_bound=1e-50)
    # the documented minimum itself is accepted and gives a Box of non-zero width
    env = gym.make(env_id, action_bound=MIN_ACTION_BOUND) if env_id in EXACT else None
    if env is not None:
        assert np.all(env.action_space.high > 0) and np.all(env.action_space.high > env.action_space.low)


@pytest.mark.parametrize(("env_id", "kwargs"), [
    ("lqr_gym/LinearPendulum-v0", {}),
    ("lqr_gym/LinearQuadratic-v0", {}),
    ("lqr_gym/LinearQuadratic-v0", {"A": np.eye(2), "B": np.ones((2, 1)), "Q": np.eye(2), "R": np.eye(1)}),
    ("lqr_gym/DelayedPendulum-v0", {}),
    ("lqr_gym/RandomLQR-v0", {}),
    ("lqr_gym/Laplacian-v0", {}),
    ("lqr_gym/PendulumBalance-v0", {}),
])
@pytest.mark.parametrize("horizon", [10**12, MAX_HORIZON + 1])
def test_huge_horizon_is_refused_with_a_clear_limit(env_id: str, kwargs: dict, horizon: int) -> None:
    with pytest.raises(InvalidArgumentError, match=rf"^horizon: must be <= {MAX_HORIZON}"):
        gym.make(env_id, horizon=horizon, **kwargs)


def test_per_step_memory_budget_is_checked_before_allocating() -> None:
    # within MAX_HORIZON, but a large system's per-step matrices would need far more than the budget
    with pytest.raises(InvalidArgumentError, match=r"^horizon: would need"):
        gym.make("lqr_gym/RandomLQR-v0", n=200, m=100, horizon=MAX_HORIZON)


@pytest.mark.parametrize("num_envs", [10**9, MAX_NUM_ENVS + 1])
def test_huge_num_envs_is_refused(num_envs: int) -> None:
    with pytest.raises(InvalidArgumentError, match=r"^num_envs"):
        gym.make_vec("lqr_gym/LinearPendulum-v0", num_envs=num_envs)


def test_num_envs_memory_budget() -> None:
    # allowed count, but the noise blocks of a stochastic task would need more than the budget
    with pytest.raises(InvalidArgumentError, match=r"^num_envs: would need"):
        gym.make_vec("lqr_gym/StochasticPendulum-v0", num_envs=MAX_NUM_ENVS)


@pytest.mark.parametrize("env_id", ALL)
def test_x0_outside_the_observation_box_is_refused(env_id: str) -> None:
    env = gym.make(env_id)
    n = env.unwrapped.state.shape[0]
    x0 = np.zeros(n)
    x0[-1] = 1e300  # the last coordinate is never an angle in these tasks
    with pytest.raises(InvalidArgumentError, match=r"^x0"):
        env.reset(options={"x0": x0})
    # a start inside is accepted and observed inside the observation space
    inside = np.array(env.unwrapped.state)
    obs, _ = env.reset(options={"x0": inside})
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize("env_id", EXACT)
def test_vector_x0_outside_the_region_is_refused(env_id: str) -> None:
    venv = gym.make_vec(env_id, num_envs=2)
    n = venv.unwrapped.problem.n
    with pytest.raises(InvalidArgumentError, match=r"^x0"):
        venv.reset(options={"x0": np.full(n, 1e300)})
    x0 = np.zeros((2, n))
    x0[1, 0] = 2.0 * venv.unwrapped.region[0]
    with pytest.raises(InvalidArgumentError, match=r"^x0: x0\[1, 0\]"):
        venv.reset(options={"x0": x0})


# --------------------------------------------------------------------------- PendulumParams
@pytest.mark.parametrize("env_id", PENDULUM_FAMILY)
def test_pendulum_kwargs_map_onto_pendulum_params(env_id: str) -> None:
    """``gym.make(id, g=..., ...)`` still works: the kwargs reach the problem (checked against (2.1.3))."""
    env = gym.make(env_id, g=9.81, l=1.2, dt=0.02, units="physical", horizon=50)
    p = env.unwrapped.problem
    A, B = pendulum_matrices(9.81, 1.2, 1.0, 0.02)
    if env_id == "lqr_gym/TimeVaryingPendulum-v0":
        np.testing.assert_allclose(p.A[0], A, rtol=1e-14)  # the rod is l at t = 0
    elif env_id == "lqr_gym/DelayedPendulum-v0":  # the stored command acts through A's third column
        np.testing.assert_allclose(p.A[0][:2, :2], A, rtol=1e-14)
        np.testing.assert_allclose(p.A[0][:2, 2:], B, rtol=1e-14)
    else:
        np.testing.assert_allclose(p.A[0][:2, :2], A, rtol=1e-14)
        np.testing.assert_allclose(p.B[0][:2, :1], B, rtol=1e-14)
    assert p.horizon == 50 and env.unwrapped.units == "physical"
    with pytest.raises(TypeError, match="not_a_kwarg"):
        gym.make(env_id, not_a_kwarg=1)


def test_pendulum_params_defaults_are_the_documented_ones() -> None:
    p = PendulumParams()
    assert (p.g, p.l, p.m, p.dt, p.horizon, p.units) == (10.0, 1.0, 1.0, 0.05, 200, "rl")
    with pytest.raises(ArgumentTypeError, match=r"^foo"):
        PendulumParams.from_kwargs("X", {"foo": 1})


# --------------------------------------------------------------------------- layering
def test_linear_quadratic_does_not_import_the_pendulum_task() -> None:
    """The base env's default problem lives in the neutral pendulum_params module: no import circle."""
    code = ("import sys, lqr_gym.envs.linear_quadratic as lq; env = lq.LinearQuadraticEnv(); "
            "print('lqr_gym.envs.linear_pendulum' in sys.modules, env.problem.n)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "2"]
