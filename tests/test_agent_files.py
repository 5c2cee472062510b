"""Agent files whose JSON header lies about sizes, or holds NaN/inf, are refused before anything big is built.

Each test saves a real agent, rewrites its header by hand (as an attacker or a careless script would) and
loads it back through :meth:`BaseAgent.load`. "Before allocating" is checked with :mod:`tracemalloc` (NumPy
reports its array buffers to it): the peak during a refused load must stay far below what the declared size
would need — a memory bound, not a timing assertion.
"""

from __future__ import annotations

import json
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import lqr_gym  # noqa: F401  # registers the tasks
from lqr_gym.agents import ILQRAgent, LQRAgent, ReplayAgent, TrackingLQRAgent
from lqr_gym.agents.base import BaseAgent
from lqr_gym.agents.io import HEADER_KEY, MAX_DECLARED_BYTES
from lqr_gym.errors import InvalidArgumentError

PEAK_LIMIT = 32 * 2**20  # bytes; every refused file below would need gigabytes to terabytes


def _arrays_and_header(path: Path) -> tuple[dict[str, np.ndarray], str]:
    with np.load(path, allow_pickle=False) as npz:
        arrays = {name: np.asarray(npz[name]) for name in npz.files}
    return arrays, str(arrays.pop(HEADER_KEY)[()])


def _write(path: Path, arrays: dict[str, np.ndarray], header_text: str) -> Path:
    np.savez(path, allow_pickle=False, **arrays, **{HEADER_KEY: np.array(header_text)})
    return path


def tampered(saved: Path, out: Path, edit: Callable[[dict[str, Any]], None]) -> Path:
    """A copy of ``saved`` whose header's ``metadata.params`` went through ``edit``."""
    arrays, text = _arrays_and_header(saved)
    header = json.loads(text)
    edit(header["metadata"]["params"])
    return _write(out, arrays, json.dumps(header))


def assert_refused_cheaply(path: Path, *needles: str) -> InvalidArgumentError:
    tracemalloc.start()
    try:
        with pytest.raises(InvalidArgumentError) as info:
            BaseAgent.load(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    e = info.value
    assert e.argument == "path"
    for needle in needles:
        assert needle in str(e), str(e)
    assert peak < PEAK_LIMIT, f"refusing {path.name} allocated {peak / 2**20:.1f} MiB first"
    return e


@pytest.fixture(scope="module")
def pendulum() -> gym.Env[Any, Any]:
    return gym.make("lqr_gym/LinearPendulum-v0")


# --------------------------------------------------------------------------- declared horizons
@pytest.mark.parametrize("horizon", [3 * 10**6, 10**12])
def test_finite_horizon_lqr_file_with_a_false_horizon(pendulum: Any, tmp_path: Path, horizon: int) -> None:
    saved = LQRAgent.from_env(pendulum).save(tmp_path / "lqr")
    bad = tampered(saved, tmp_path / "bad.npz", lambda p: p.update(problem_horizon=horizon))
    assert_refused_cheaply(bad, "problem_horizon", f"{horizon}", "200 stages")


@pytest.mark.parametrize("horizon", [3 * 10**6, 10**12])
def test_stationary_lqr_file_cannot_declare_a_huge_unbacked_horizon(pendulum: Any, tmp_path: Path,
                                                                    horizon: int) -> None:
    saved = LQRAgent.from_env(pendulum, infinite_horizon=True).save(tmp_path / "lqr_inf")
    bad = tampered(saved, tmp_path / "bad.npz", lambda p: p.update(problem_horizon=horizon))
    assert_refused_cheaply(bad, "problem_horizon", f"{MAX_DECLARED_BYTES}-byte limit")


def test_stationary_lqr_file_with_another_modest_horizon_still_loads(pendulum: Any, tmp_path: Path) -> None:
    agent = LQRAgent.from_env(pendulum, infinite_horizon=True)
    saved = agent.save(tmp_path / "lqr_inf")
    edited = tampered(saved, tmp_path / "edited.npz", lambda p: p.update(problem_horizon=500))
    loaded = BaseAgent.load(edited)
    assert isinstance(loaded, LQRAgent) and loaded.problem is not None and loaded.problem.horizon == 500
    np.testing.assert_array_equal(loaded.K, agent.K)  # the stationary gain does not depend on the horizon


@pytest.mark.parametrize("bad_value", [0, -3, 2.5, True, "200"])
def test_problem_horizon_must_be_a_positive_integer(pendulum: Any, tmp_path: Path, bad_value: Any) -> None:
    saved = LQRAgent.from_env(pendulum, infinite_horizon=True).save(tmp_path / "lqr_inf")
    bad = tampered(saved, tmp_path / "bad.npz", lambda p: p.update(problem_horizon=bad_value))
    assert_refused_cheaply(bad)


def test_time_varying_problem_stacks_must_match_the_declared_horizon(tmp_path: Path) -> None:
    env = gym.make("lqr_gym/LinearTracking-v0")  # a time-varying LQ problem: full stacks are stored
    saved = ReplayAgent.from_env(env).save(tmp_path / "replay")
    arrays, text = _arrays_and_header(saved)
    header = json.loads(text)
    assert header["metadata"]["params"]["problem_time_invariant"] is False
    T = header["metadata"]["params"]["problem_horizon"]
    # keep u_ref consistent with the lie, so only the problem stacks can reveal it
    arrays["u_ref"] = np.concatenate([arrays["u_ref"], arrays["u_ref"]])
    header["metadata"]["params"]["problem_horizon"] = 2 * T
    bad = _write(tmp_path / "bad.npz", arrays, json.dumps(header))
    assert_refused_cheaply(bad, "problem_horizon", f"declares {2 * T} stages")


def test_tracking_file_with_a_false_problem_horizon(tmp_path: Path) -> None:
    saved = TrackingLQRAgent.from_env(gym.make("lqr_gym/LinearTracking-v0")).save(tmp_path / "trk")
    bad = tampered(saved, tmp_path / "bad.npz", lambda p: p.update(problem_horizon=10**12))
    assert_refused_cheaply(bad, "problem_horizon", "stages")


@pytest.mark.parametrize("task", ["lqr_gym/PendulumTracking-v0", "lqr_gym/LinearTracking-v0"])
def test_replay_file_with_a_huge_observation_dim(tmp_path: Path, task: str) -> None:
    saved = ReplayAgent.from_env(gym.make(task)).save(tmp_path / "replay")
    bad = tampered(saved, tmp_path / "bad.npz", lambda p: p.update(observation_dim=10**12))
    assert_refused_cheaply(bad, "observation_dim")


@pytest.fixture(scope="module")
def ilqr_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    env = gym.make("lqr_gym/PendulumSwingUp-v0", horizon=20)
    return ILQRAgent.from_env(env).save(tmp_path_factory.mktemp("ilqr") / "ilqr")


def test_ilqr_file_with_a_false_horizon(ilqr_file: Path, tmp_path: Path) -> None:
    bad = tampered(ilqr_file, tmp_path / "bad.npz", lambda p: p.update(horizon=10**12))
    assert_refused_cheaply(bad, "1000000000000")


# --------------------------------------------------------------------------- non-finite numbers in headers
@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e400", "-1e999"])
def test_non_finite_numbers_in_a_header_are_refused(ilqr_file: Path, tmp_path: Path, literal: str) -> None:
    arrays, text = _arrays_and_header(ilqr_file)
    header = json.loads(text)
    cost = header["metadata"]["params"]["cost"]
    needle = f'"cost": {json.dumps(cost)}'
    assert needle in text
    bad = _write(tmp_path / "bad.npz", arrays, text.replace(needle, f'"cost": {literal}'))
    assert_refused_cheaply(bad, "not valid JSON")
    assert isinstance(BaseAgent.load(ilqr_file), ILQRAgent)  # the untouched file loads


def test_nan_anywhere_in_the_header_is_refused(pendulum: Any, tmp_path: Path) -> None:
    saved = LQRAgent.from_env(pendulum).save(tmp_path / "lqr")
    arrays, text = _arrays_and_header(saved)
    header = json.loads(text)
    header["metadata"]["extra"] = [1.0, float("nan")]  # json.dumps writes the non-standard NaN
    bad = _write(tmp_path / "bad.npz", arrays, json.dumps(header))
    assert_refused_cheaply(bad, "NaN")


@pytest.mark.parametrize("payload", ["[" * 200_000 + "]" * 200_000, "1" * 5000])
def test_pathological_json_is_refused(pendulum: Any, tmp_path: Path, payload: str) -> None:
    saved = LQRAgent.from_env(pendulum).save(tmp_path / "lqr")
    arrays, text = _arrays_and_header(saved)
    header = json.loads(text)
    header["metadata"]["params"]["method"] = "__PAYLOAD__"
    bad = _write(tmp_path / "bad.npz", arrays, json.dumps(header).replace('"__PAYLOAD__"', payload))
    assert_refused_cheaply(bad)


# --------------------------------------------------------------------------- paths
@pytest.mark.parametrize("path", ["", ".", "..", "/"])
def test_load_of_a_path_that_is_no_file_name(path: str) -> None:
    with pytest.raises(InvalidArgumentError) as info:
        BaseAgent.load(path)
    assert info.value.argument == "path"
    with pytest.raises(InvalidArgumentError):
        LQRAgent.load(path)
