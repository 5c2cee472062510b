"""Shared test helpers (fixtures)."""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def load_script(name: str) -> ModuleType:
    """Import ``scripts/<name>.py`` as a module, with ``scripts/`` on ``sys.path`` while it imports (scripts
    import their siblings)."""
    sys.path.insert(0, str(SCRIPTS))
    try:
        spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    finally:
        sys.path.remove(str(SCRIPTS))


def _assert_zero_excess(env: Any, agent: Any, episodes: int, J: float) -> None:
    """Roll ``agent`` through ``episodes`` seeded episodes of ``env``; every step's ``info["excess_cost"]`` (the
    optimal advantage of the applied action) must be ``0 <= excess <= 1e-12·J*``."""
    for ep in range(episodes):
        obs, _ = env.reset(seed=ep)
        state, start, done = None, np.array([True]), False
        while not done:
            a, state = agent.predict(obs, state=state, episode_start=start)
            start = np.array([False])
            obs, _, term, trunc, info = env.step(a)
            assert 0.0 <= info["excess_cost"] <= 1e-12 * J
            done = term or trunc


@pytest.fixture
def assert_zero_excess() -> Callable[[Any, Any, int, float], None]:
    """``assert_zero_excess(env, agent, episodes, J)``: an optimal agent's every action has zero excess cost."""
    return _assert_zero_excess


def zoo_entries_naming(policy: str, algos: tuple[str, ...] = ("td3", "sac", "ppo", "a2c")) -> list[tuple[str, str]]:
    """``(algo, task)`` of every zoo entry (``agents/<algo>.yml``) whose ``policy`` is ``policy``."""
    import yaml

    from lqr_gym.rl.zoo import default_zoo_dir

    out = []
    for algo in algos:
        data = yaml.safe_load((default_zoo_dir() / f"{algo}.yml").read_text())
        out += [(algo, key) for key, value in data.items()
                if key.startswith("lqr_gym/") and isinstance(value, dict) and value.get("policy") == policy]
    return out


def table_env_kwargs(task: str, train_env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The task's keyword arguments as the gap table trains it: ``reproduce_gap_table.TASK_ENV_KWARGS`` with
    the entry's own ``env_kwargs`` over them."""
    table = load_script("reproduce_gap_table").TASK_ENV_KWARGS
    return {**table.get(task.removeprefix("lqr_gym/"), {}), **train_env_kwargs}
