"""Analytic agents refuse envs whose observations (or action units) a wrapper changes (issue 8 §4).

Each case also checks, independently of the refusal, that the wrapper really does change what the agent
would see (so a refusal is warranted), and harmless wrappers stay accepted.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import (
    ClipAction,
    NormalizeObservation,
    RescaleAction,
    RescaleObservation,
    TransformObservation,
)
from gymnasium.wrappers import vector as vector_wrappers
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecFrameStack, VecNormalize

import lqr_gym  # noqa: F401
from lqr_gym.agents import LQRAgent
from lqr_gym.agents.base import TransformedObservationError, read_env
from lqr_gym.agents.ilqr import ILQRAgent
from lqr_gym.agents.tracking import ReplayAgent, TrackingLQRAgent

TASK = "lqr_gym/LinearPendulum-v0"


def _make() -> gym.Env[Any, Any]:
    return gym.make(TASK)


class _Double(gym.ObservationWrapper[Any, Any, Any]):
    """A user's own ObservationWrapper."""

    def observation(self, observation: Any) -> Any:
        return 2 * observation


SINGLE: dict[str, Callable[[gym.Env[Any, Any]], gym.Env[Any, Any]]] = {
    "NormalizeObservation": lambda e: NormalizeObservation(e),
    "TransformObservation": lambda e: TransformObservation(e, lambda o: 10 * o, e.observation_space),
    "RescaleObservation": lambda e: RescaleObservation(e, -1.0, 1.0),
    "_Double": _Double,
    "RescaleAction": lambda e: RescaleAction(e, -0.5, 0.5),
}


@pytest.mark.parametrize("name", list(SINGLE))
def test_single_env_wrappers_refused(name: str) -> None:
    env = SINGLE[name](_make())
    with pytest.raises(TransformedObservationError, match=name) as info:
        LQRAgent.from_env(env)
    assert info.value.argument == "env" and name in info.value.wrapper
    assert "unwrapped env" in str(info.value)
    # under another harmless wrapper too
    with pytest.raises(TransformedObservationError, match=name):
        LQRAgent.from_env(Monitor(ClipAction(env)))
    env.close()


@pytest.mark.parametrize("name", [n for n in SINGLE if n != "RescaleAction"])
def test_the_wrappers_do_change_observations(name: str) -> None:
    """Independent of the refusal: the wrapped observation is not the state the env holds."""
    env = SINGLE[name](_make())
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        obs, *_ = env.step(np.zeros(1, dtype=np.float32))
    assert not np.allclose(obs, env.unwrapped.state)  # type: ignore[attr-defined]
    env.close()


VECTOR: dict[str, Callable[[Any], Any]] = {
    "NormalizeObservation": lambda v: vector_wrappers.NormalizeObservation(v),
    "TransformObservation": lambda v: vector_wrappers.TransformObservation(v, lambda o: 10 * o),
    "RescaleObservation": lambda v: vector_wrappers.RescaleObservation(v, -1.0, 1.0),
    "RescaleAction": lambda v: vector_wrappers.RescaleAction(v, -0.5, 0.5),
}


@pytest.mark.parametrize("name", list(VECTOR))
def test_gymnasium_vector_wrappers_refused(name: str) -> None:
    venv = VECTOR[name](gym.make_vec(TASK, num_envs=2, vectorization_mode="sync"))
    with pytest.raises(TransformedObservationError, match=name):
        LQRAgent.from_env(venv)
    venv.close()


@pytest.mark.parametrize("name", list(SINGLE))
def test_gymnasium_vector_sub_env_wrappers_refused(name: str) -> None:
    venv = gym.vector.SyncVectorEnv([lambda: SINGLE[name](_make()) for _ in range(2)])
    with pytest.raises(TransformedObservationError, match=name):
        LQRAgent.from_env(venv)
    venv.close()


def test_vecnormalize_refused() -> None:
    venv = VecNormalize(DummyVecEnv([_make]), norm_reward=False)
    with pytest.raises(TransformedObservationError, match="VecNormalize"):
        LQRAgent.from_env(venv)
    with pytest.raises(TransformedObservationError, match="VecNormalize"):
        LQRAgent.from_env(VecFrameStack(venv, 1))
    # what the refusal prevents: the normalised observations are not the states
    obs0 = venv.reset()
    raw = venv.get_original_obs()
    assert not np.allclose(obs0, raw)
    venv.close()


@pytest.mark.parametrize("name", list(SINGLE))
def test_sb3_vecenv_sub_env_wrappers_refused(name: str) -> None:
    venv = DummyVecEnv([lambda: Monitor(SINGLE[name](_make()))])
    with pytest.raises(TransformedObservationError, match=name):
        LQRAgent.from_env(venv)
    venv.close()


def test_sb3_subproc_sub_env_wrapper_refused() -> None:
    venv = SubprocVecEnv([lambda: NormalizeObservation(_make())], start_method="fork")
    try:
        with pytest.raises(TransformedObservationError, match="ObservationWrapper"):
            LQRAgent.from_env(venv)
    finally:
        venv.close()


def test_every_analytic_agent_refuses() -> None:
    lin = NormalizeObservation(_make())
    with pytest.raises(TransformedObservationError):
        LQRAgent.from_env(lin, infinite_horizon=True)
    with pytest.raises(TransformedObservationError):
        ILQRAgent.from_env(NormalizeObservation(gym.make("lqr_gym/PendulumBalance-v0")))
    for cls in (TrackingLQRAgent, ReplayAgent):
        with pytest.raises(TransformedObservationError):
            cls.from_env(NormalizeObservation(gym.make("lqr_gym/LinearTracking-v0")))  # type: ignore[attr-defined]
    with pytest.raises(TransformedObservationError):
        read_env(VecNormalize(DummyVecEnv([_make])))


def test_harmless_wrappers_accepted() -> None:
    """Monitor, ClipAction, VecNormalize without norm_obs and plain vector envs change no observation."""
    want = LQRAgent.from_env(_make())
    envs = [
        Monitor(ClipAction(_make())),
        DummyVecEnv([lambda: Monitor(_make())]),
        VecNormalize(DummyVecEnv([_make]), norm_obs=False, norm_reward=True),
        gym.make_vec(TASK, num_envs=2, vectorization_mode="sync"),
        vector_wrappers.ClipAction(gym.make_vec(TASK, num_envs=2, vectorization_mode="sync")),
    ]
    for env in envs:
        agent = LQRAgent.from_env(env)
        np.testing.assert_array_equal(agent.K, want.K)
        env.close()
