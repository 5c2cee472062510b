"""``scripts/reproduce_gap_table.py``'s per-seed gaps: exact on the exact tasks, Monte Carlo elsewhere."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from conftest import load_script


def test_seed_gaps_are_exact_on_exact_tasks_and_monte_carlo_against_the_reference_elsewhere() -> None:
    script = load_script("reproduce_gap_table")
    units = [SimpleNamespace(task="t", agent="sac", kind="rl", key=k) for k in ("a", "b")]
    units += [SimpleNamespace(task="t", agent="td3", kind="rl", key="c"),
              SimpleNamespace(task="u", agent="sac", kind="rl", key="d")]
    results = {"a": {"excess_costs": [1.0, 3.0], "mean_cost": 15.0}, "b": {"excess_costs": [0.0], "mean_cost": 9.0},
               "c": {"excess_costs": [5.0], "mean_cost": 20.0}, "d": {"excess_costs": [7.0], "mean_cost": 30.0}}
    assert script._seed_gaps(results, units, "t", "sac", 10.0) == pytest.approx([0.2, 0.0])
    assert script._seed_gaps(results, units, "t", "sac", 10.0, exact=False) == pytest.approx([0.5, -0.1])
    assert script._seed_gaps({"a": {"mean_cost": 15.0}}, units, "t", "sac", 10.0) == []  # no excess on an exact task
    assert script._seed_gaps(results, units, "t", "sac", None, exact=False) == []
