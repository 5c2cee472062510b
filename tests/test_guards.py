"""Values that look numeric but are not numbers, through the public entry points.

Bools, timedeltas and masked arrays used to be read as matrices and observations (a masked entry silently
became its raw value); ``episode_start="False"``, NaN or 0.5 restarted the episode; and ``predict`` on an
observation like ``[1e300, 1e300]`` returned ``-inf``. The shared validator
(:func:`lqr_gym.validation.as_finite_array`) and the agents' readers now refuse them with typed errors
naming the argument; an action that is not finite in the agent's dtype is an error (``InvalidArgumentError``
naming ``observation``), never ``±inf`` and never a silently clipped number.
"""

from __future__ import annotations

import datetime
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import lqr_gym  # noqa: F401  # registers the tasks
from lqr_gym import LQProblem
from lqr_gym.agents import LQRAgent, TrackingLQRAgent
from lqr_gym.agents.base import LinearFeedbackAgent
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.validation import as_finite_array

A = np.array([[1.0, 0.05], [0.5, 1.0]])
B = np.array([[0.0], [0.05]])
Q = np.eye(2)
R = np.array([[0.1]])

NOT_NUMBERS: list[tuple[str, Any]] = [
    ("bool-array", np.eye(2, dtype=bool)),
    ("bool-list", [[True, False], [False, True]]),
    ("timedelta64", np.array([[1, 0], [0, 1]], dtype="m8[s]")),
    ("datetime64", np.array([["2020-01-01", "2020-01-02"], ["2020-01-03", "2020-01-04"]], dtype="M8[D]")),
    ("timedelta-objects", [[datetime.timedelta(seconds=1), 0], [0, 1]]),
    ("masked", np.ma.array(A, mask=[[False, True], [False, False]])),
    ("masked-nothing-masked", np.ma.array(A)),
]
IDS = [name for name, _ in NOT_NUMBERS]


@pytest.mark.parametrize("value", [v for _, v in NOT_NUMBERS], ids=IDS)
def test_validator_refuses_non_numbers(value: Any) -> None:
    with pytest.raises(ArgumentTypeError) as info:
        as_finite_array("M", value)
    assert info.value.argument == "M"


@pytest.mark.parametrize("scalar", [True, np.bool_(False), np.timedelta64(3, "s"), datetime.timedelta(days=1)])
def test_validator_refuses_non_number_scalars(scalar: Any) -> None:
    with pytest.raises(ArgumentTypeError):
        as_finite_array("x", scalar)


def test_validator_still_reads_real_numbers() -> None:
    for value, expected in [([1, 2], [1.0, 2.0]), (np.float32([0.5]), [0.5]), (np.uint8([3]), [3.0]),
                            ([1 + 0j, 2 + 0j], [1.0, 2.0]), (np.int64(4), 4.0)]:
        out = as_finite_array("x", value)
        assert out.dtype == np.float64 and type(out) is np.ndarray
        np.testing.assert_array_equal(out, expected)


@pytest.mark.parametrize("value", [v for _, v in NOT_NUMBERS], ids=IDS)
def test_problem_and_env_refuse_non_number_matrices(value: Any) -> None:
    with pytest.raises(ArgumentTypeError) as info:
        LQProblem.create(value, B, Q, R, horizon=10)
    assert info.value.argument == "A"
    with pytest.raises(ArgumentTypeError) as info:
        gym.make("lqr_gym/LinearQuadratic-v0", A=value, B=B, Q=Q, R=R)
    assert info.value.argument == "A"


@pytest.mark.parametrize("value", [v for _, v in NOT_NUMBERS], ids=IDS)
def test_agents_refuse_non_number_gains(value: Any) -> None:
    gains = value[:1]
    with pytest.raises(ArgumentTypeError) as info:
        LinearFeedbackAgent(gains)
    assert info.value.argument == "K"


OBSERVATIONS: list[tuple[str, Any]] = [
    ("bool", np.array([True, False])),
    ("bool-list", [True, False]),
    ("bool-batch", np.ones((3, 2), dtype=bool)),
    ("timedelta64", np.array([1, 2], dtype="m8[ms]")),
    ("timedelta-objects", [datetime.timedelta(seconds=1), datetime.timedelta(seconds=2)]),
    ("masked", np.ma.array([0.1, 0.2], mask=[True, False])),
    ("masked-batch", np.ma.array(np.zeros((2, 2)))),
]


@pytest.fixture(scope="module")
def agents() -> list[Any]:
    env = gym.make("lqr_gym/LinearPendulum-v0")
    tracking = gym.make("lqr_gym/LinearTracking-v0")
    return [LQRAgent.from_env(env), LQRAgent.from_env(env, infinite_horizon=True), TrackingLQRAgent.from_env(tracking),
            LinearFeedbackAgent(np.array([[-1.0, -0.5]]))]


@pytest.mark.parametrize("obs", [v for _, v in OBSERVATIONS], ids=[n for n, _ in OBSERVATIONS])
def test_predict_refuses_non_number_observations(agents: list[Any], obs: Any) -> None:
    for agent in agents:
        with pytest.raises(ArgumentTypeError) as info:
            agent.predict(obs)
        assert info.value.argument == "observation"


# --------------------------------------------------------------------------- episode_start
@pytest.mark.parametrize("flag", ["False", "True", np.array(["False"]), [None], np.nan, 0.5, [0.5], -1, 2,
                                  np.array([np.inf])])
def test_episode_start_only_bools_or_exact_zero_one(agents: list[Any], flag: Any) -> None:
    agent = agents[0]  # time-varying
    assert agent.horizon is not None
    with pytest.raises((ArgumentTypeError, InvalidArgumentError)) as info:
        agent.predict(np.zeros(2), state=(np.array([5]),), episode_start=flag)
    assert info.value.argument == "episode_start"  # type: ignore[union-attr]


@pytest.mark.parametrize(("flag", "restart"), [(True, True), (False, False), (np.bool_(True), True), (1, True),
                                               (0, False), (1.0, True), (0.0, False), (np.array([1]), True),
                                               (np.array([False]), False), (np.float32([1.0]), True)])
def test_episode_start_accepted_values(agents: list[Any], flag: Any, restart: bool) -> None:
    agent = agents[0]
    _, state = agent.predict(np.zeros(2), state=(np.array([5]),), episode_start=flag)
    assert state is not None
    assert int(state[0][0]) == (1 if restart else 6)


def test_episode_start_per_env_in_a_batch(agents: list[Any]) -> None:
    agent = agents[0]
    _, state = agent.predict(np.zeros((3, 2)), state=(np.array([4, 5, 6]),), episode_start=[1.0, 0.0, 1.0])
    assert state is not None
    np.testing.assert_array_equal(state[0], [1, 6, 1])
    with pytest.raises(InvalidArgumentError):
        agent.predict(np.zeros((3, 2)), state=(np.array([4, 5, 6]),), episode_start=[1.0, 0.5, 1.0])


# --------------------------------------------------------------------------- huge observations
@pytest.mark.filterwarnings("ignore::lqr_gym.errors.StatelessPredictWarning")  # deliberate t = 0 probes
@pytest.mark.parametrize("obs", [[1e300, 1e300], [-1e300, 1e300], [[0.1, 0.1], [1e300, 1e300]], [1e308, 1e308]])
def test_predict_never_returns_an_infinite_action(agents: list[Any], obs: Any) -> None:
    """Refused exactly when ``K x + k`` (an independent float64 matmul) is not finite in the action dtype."""
    x = np.atleast_2d(np.asarray(obs, dtype=np.float64))
    refused = 0
    for agent in agents:
        K = agent.K[0] if agent.K.ndim == 3 else agent.K
        k = agent.k[0] if agent.k.ndim == 2 else agent.k
        with np.errstate(over="ignore", invalid="ignore"):
            reference = x @ K.T + k
        if np.all(np.abs(reference) <= float(np.finfo(agent.action_dtype).max)):
            u, _ = agent.predict(obs)
            np.testing.assert_allclose(np.atleast_2d(u), reference.astype(agent.action_dtype), rtol=1e-6)
            continue
        refused += 1
        with pytest.raises(InvalidArgumentError) as info:
            agent.predict(obs)
        assert info.value.argument == "observation"
        assert "not finite" in str(info.value)
    assert refused >= 3  # the float32 agents (every from_env agent) always overflow here


def test_large_but_representable_actions_are_exact(agents: list[Any]) -> None:
    """Just inside the dtype's range the action is K x itself (independent float64 matmul), not clipped."""
    for agent in agents:
        K = agent.K[0] if agent.K.ndim == 3 else agent.K
        k = agent.k[0] if agent.k.ndim == 2 else agent.k
        limit = float(np.finfo(agent.action_dtype).max)
        scale = 0.5 * limit / float(np.abs(K).sum(axis=1).max())
        x = np.array([scale, -scale])
        u, _ = agent.predict(x)
        assert np.all(np.isfinite(u))
        np.testing.assert_allclose(u, (K @ x + k).astype(agent.action_dtype), rtol=1e-6)
