"""CommonStarts: every ARS candidate of an iteration is scored on the same start states, new ones each iteration."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import lqr_gym  # noqa: F401
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl.common_starts import CommonStarts
from lqr_gym.rl.training import make_training_env

sb3_contrib = pytest.importorskip("sb3_contrib")

N_DELTA, N_EVAL = 3, 2


def _starts_per_candidate(common: bool, n_iterations: int = 3) -> np.ndarray:
    """Train ARS for ``n_iterations`` and return the start state of every episode, shape (candidates, N_EVAL, n)."""
    env: Any = make_training_env("lqr_gym/LinearPendulum-v0", env_kwargs={"horizon": 20}, n_envs=1, seed=5,
                                 normalize_kwargs=None)
    if common:
        env = CommonStarts(env, 2 * N_DELTA, seed=5)
    starts: list[np.ndarray] = []
    inner = env.venv if common else env
    step_wait, reset = inner.step_wait, inner.reset

    def recording_reset() -> Any:
        obs = reset()
        starts.append(obs[0].copy())
        return obs

    def recording_step_wait() -> Any:
        obs, rew, done, info = step_wait()
        if done[0]:
            starts.append(obs[0].copy())  # the auto-reset's first observation
        return obs, rew, done, info

    inner.reset, inner.step_wait = recording_reset, recording_step_wait
    model = sb3_contrib.ARS("LinearPolicy", env, n_delta=N_DELTA, n_top=N_DELTA, n_eval_episodes=N_EVAL,
                            zero_policy=True, seed=5)
    model.learn(total_timesteps=n_iterations * 2 * N_DELTA * N_EVAL * 20)
    # starts[0] is learn()'s set-up reset; each candidate then has 1 explicit reset + N_EVAL auto-resets, the
    # last of which (after its final episode) is never used.
    per = np.array(starts[1:], dtype=float)
    n_cand = n_iterations * 2 * N_DELTA
    return per[: n_cand * (N_EVAL + 1)].reshape(n_cand, N_EVAL + 1, -1)[:, :N_EVAL]


def test_candidates_of_an_iteration_share_their_starts() -> None:
    starts = _starts_per_candidate(common=True)
    for it in range(3):
        block = starts[it * 2 * N_DELTA:(it + 1) * 2 * N_DELTA]
        np.testing.assert_array_equal(block, np.broadcast_to(block[0], block.shape))
    # ... and the starts change from one iteration to the next, and within a candidate's episodes
    assert not np.allclose(starts[0], starts[2 * N_DELTA])
    assert not np.allclose(starts[0, 0], starts[0, 1])


def test_without_the_wrapper_candidates_see_different_starts() -> None:
    starts = _starts_per_candidate(common=False)
    block = starts[: 2 * N_DELTA, 0]
    assert len({tuple(np.round(s, 12)) for s in block}) == len(block)


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"candidates_per_iteration": 0}, "candidates_per_iteration"),
    ({"candidates_per_iteration": 2.0}, "candidates_per_iteration"),
    ({"candidates_per_iteration": True}, "candidates_per_iteration"),
    ({"candidates_per_iteration": 4, "seed": -1}, "seed"),
])
def test_bad_arguments_are_refused(kwargs: dict[str, Any], name: str) -> None:
    env = make_training_env("lqr_gym/LinearPendulum-v0", env_kwargs={}, n_envs=1, seed=0, normalize_kwargs=None)
    with pytest.raises(InvalidArgumentError, match=name):
        CommonStarts(env, **kwargs)
