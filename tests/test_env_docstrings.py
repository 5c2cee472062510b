"""The numbers each linear task's docstring quotes are the env's own, to the printed precision.

Every linear task documents its default configuration's RL units in one sentence ("Numbers of the default
configuration ..."); this test reads the values back from ``env.unwrapped`` so the docs cannot go stale.
"""

from __future__ import annotations

import re
import warnings
from decimal import Decimal

import gymnasium as gym
import numpy as np
import pytest

import lqr_gym  # noqa: F401
from lqr_gym.envs.registration import TASKS

LINEAR_TASKS = [t for t in TASKS if t.exact_optimum and t.name != "LinearQuadratic-v0"]
_NUM = r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"


def _half_ulp(text: str) -> float:
    """Half a unit in the last printed place of ``text`` (``"0.00275"`` → 5e-6, ``"3.1e-10"`` → 5e-12)."""
    exponent = Decimal(text).as_tuple().exponent
    assert isinstance(exponent, int)
    return 0.5 * 10.0**exponent


def _matches(printed: str, value: float) -> bool:
    return abs(float(printed) - value) <= _half_ulp(printed) * (1 + 1e-9)


def _quoted(doc: str) -> dict[str, list[str]]:
    text = " ".join(doc.split())
    m = re.search(r"Numbers of the default configuration .*?exit_probability_bound`` = " + _NUM, text)
    assert m, "the docstring has no 'Numbers of the default configuration' sentence"
    sentence = m.group(0)
    out: dict[str, list[str]] = {}
    for key in ("scales.state", "scales.action"):
        vec = re.search(re.escape(f"``{key}`` = (") + r"([^)]*)\)", sentence)
        assert vec, key
        out[key] = [v.strip() for v in vec.group(1).split(",")]
    for key in ("scales.cost", "optimal_cost", "region_halfwidth", "exit_probability_bound"):
        scalar = re.search(re.escape(f"``{key}`` = ") + f"({_NUM})", sentence)
        assert scalar, key
        out[key] = [scalar.group(1)]
    phys = re.search(r"J\* in physical units: (" + _NUM + r")\)", sentence)
    assert phys
    out["physical J*"] = [phys.group(1)]
    return out


def test_half_ulp_reads_the_printed_precision() -> None:
    assert _half_ulp("0.00275") == pytest.approx(5e-6)
    assert _half_ulp("6.5") == pytest.approx(0.05)
    assert _half_ulp("100") == pytest.approx(0.5)
    assert _half_ulp("3.1e-10") == pytest.approx(5e-12)
    assert _matches("3.85", 3.8515) and not _matches("3.85", 3.86)


@pytest.mark.parametrize("task", LINEAR_TASKS, ids=lambda t: t.name)
def test_docstring_numbers_match_the_env(task) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(task.id).unwrapped
    quoted = _quoted(type(env).__doc__ or "")
    actual = {
        "scales.state": list(env.scales.state),
        "scales.action": list(env.scales.action),
        "scales.cost": [float(env.scales.cost)],
        "optimal_cost": [env.optimal_cost],
        "region_halfwidth": [env.region_halfwidth],
        "exit_probability_bound": [env.exit_probability_bound],
        "physical J*": [env.optimal_cost * float(env.scales.cost)],
    }
    assert env.units == "rl"  # the docstring describes the default, RL units
    for key, printed in quoted.items():
        values = actual[key]
        assert len(printed) == len(values), (key, printed, values)
        for p, v in zip(printed, values, strict=True):
            assert _matches(p, float(v)), f"{task.name}: docstring says {key} = {p}, the env has {v:.6g}"
    # the RL action Box is [-1, 1] and the observation Box is the region ±b, as the docstring says
    np.testing.assert_array_equal(env.action_space.high, np.ones(env.problem.m, dtype=np.float32))
    np.testing.assert_array_equal(env.observation_space.high[: env.problem.n], env.region_halfwidth)
