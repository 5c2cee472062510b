"""``scripts/tracking_landscape.py``: LinearTracking-v0's cost landscape, checked by two rollout paths and exactly."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from conftest import load_script


@pytest.fixture(scope="module")
def land():  # type: ignore[no-untyped-def]
    return load_script("tracking_landscape").Landscape()


def test_best_linear_policy_is_the_optimum_and_stays_in_the_region(land) -> None:  # type: ignore[no-untyped-def]
    assert land.best_cost / land.j_star - 1 == pytest.approx(0.0, abs=1e-4)
    assert np.array_equal(land.scaled(1.0, 1.0), land.theta_star)
    assert land.analytic_ratio(land.theta_star) == pytest.approx(1.0, abs=1e-4)
    row = land.monte_carlo(land.theta_star, 20)
    assert row["exit_share"] == 0.0 and row["mean_length"] == 200.0
    assert row["cost_ratio"] == pytest.approx(1.0, rel=0.5)  # Monte Carlo of 20 episodes around J*


def test_exits_counted_by_hand_match_the_batched_evaluator(land) -> None:  # type: ignore[no-untyped-def]
    """The per-face exit counts come from a plain env loop; the exit share from ``lqr_gym.evaluation.evaluate``."""
    for s in (0.0, 0.5, 0.9, 0.95):
        theta = s * land.theta_star
        faces = land.exit_faces(theta, 12)
        assert sum(faces) == round(12 * land.monte_carlo(theta, 12)["exit_share"])


def test_the_barrier_is_the_regions_not_the_policy_class(land) -> None:  # type: ignore[no-untyped-def]
    """Without the region the exact cost falls monotonically along the segment to θ*; in the env it does not:
    a weak policy that leaves early (s = 0.3) is far cheaper than a better one that leaves later (s = 0.8)."""
    s = np.linspace(0.0, 1.0, 11)
    exact = [land.analytic_ratio(v * land.theta_star) for v in s]
    assert all(a > b for a, b in itertools.pairwise(exact))
    early, late = land.monte_carlo(0.3 * land.theta_star, 20), land.monte_carlo(0.8 * land.theta_star, 20)
    assert early["exit_share"] == late["exit_share"] == 1.0
    assert early["mean_length"] < late["mean_length"]
    assert early["cost_ratio"] < 0.2 * late["cost_ratio"]


def test_learner_costs_read_the_units_and_skip_missing_algorithms(tmp_path: Path) -> None:
    mod = load_script("tracking_landscape")
    d = tmp_path / mod.TASK / "ars"
    d.mkdir(parents=True)
    for seed, cost in ((0, 8.0), (1, 12.0)):
        (d / f"seed{seed}.json").write_text(json.dumps({"mean_cost": cost}), encoding="utf-8")
    assert mod.learner_costs(tmp_path, 4.0) == {"ars": [2.0, 3.0]}
