"""scripts/paired_check.py's summary and rule, and the linear-skip check's pairs (scripts/linear_skip_check.py)."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from conftest import load_script


def _pairs(ratios: list[float]) -> dict[str, dict[int, dict[bool, float]]]:
    """One task, one seed per ratio: without = 1, with = the ratio."""
    return {"T": {seed: {True: r, False: 1.0} for seed, r in enumerate(ratios)}}


def test_the_mean_log_ratio_and_its_interval_match_a_t_interval() -> None:
    paired = load_script("paired_check")
    ratios = [0.5, 2.0, 0.25, 1.5, 0.8]
    summary = paired.summarise(_pairs(ratios))
    logs = np.log(ratios)
    lo, hi = stats.t.interval(0.95, len(logs) - 1, loc=logs.mean(), scale=stats.sem(logs))
    assert math.isclose(summary["mean_log_ratio"], logs.mean(), rel_tol=1e-12)
    np.testing.assert_allclose(summary["ci95"], [lo, hi], rtol=1e-10)
    assert summary["pairs_better"] == 3 and summary["n_pairs"] == 5
    assert summary["rule_met"] is True and summary["rule"] == "mean below 0"


def test_an_interval_bound_can_fail_a_rule_whose_mean_is_below_zero() -> None:
    paired = load_script("paired_check")
    ratios = [0.1, 0.2, 3.0, 0.3, 2.0]  # mean log below 0, a wide interval
    plain = paired.summarise(_pairs(ratios))
    bounded = paired.summarise(_pairs(ratios), ci_upper_below=0.2)
    assert plain["mean_log_ratio"] < 0 and plain["ci95"][1] > 0.2
    assert plain["rule_met"] is True and bounded["rule_met"] is False
    assert "upper end below +0.2" in bounded["rule"]
    text = paired.markdown(bounded, change="X", script="s", gap_note="n")
    assert "Rule (mean below 0 and its 95% interval's upper end below +0.2): not met" in text
    tight = paired.summarise(_pairs([0.5, 0.55, 0.6, 0.5]), ci_upper_below=0.2)
    assert tight["rule_met"] is True


def test_the_linear_skip_check_pairs_each_task_on_seeds_that_did_not_choose_it() -> None:
    check = load_script("linear_skip_check")
    plan = check.plan()
    tasks = {t for t, _, _ in plan}
    assert len(plan) == 30 and len(tasks) == 10
    assert check.SAME_SYSTEM not in tasks  # LinearPendulum-v0's system, the same runs
    for task, _, seed in plan:
        assert seed in ((103, 104, 105) if task == check.SELECTION_TASK else (100, 101, 102))
    assert check.with_skip("Laplacian-v0")["policy"] == check.SKIP


def test_a_minimum_count_of_better_pairs_can_fail_the_rule() -> None:
    paired = load_script("paired_check")
    ratios = [0.1, 0.2, 0.3, 1.1, 1.2, 0.9]  # mean log below 0, lower in 4 of 6
    assert paired.summarise(_pairs(ratios), min_pairs_better=4)["rule_met"] is True
    summary = paired.summarise(_pairs(ratios), min_pairs_better=5)
    assert summary["pairs_better"] == 4 and summary["rule_met"] is False
    assert summary["rule"] == "mean below 0 and lower in at least 5 of the 6 pairs"


def test_a_rule_by_the_mean_compares_arithmetic_means_not_the_log_ratio() -> None:
    paired = load_script("paired_check")
    # with = 0.1, 0.1, 2.5 against 1, 1, 1: the mean log ratio is below 0 (two pairs 10x lower), but the
    # arithmetic mean with (0.9) is below the mean without (1.0) only by 0.1; then 3.5 lifts it to 1.23.
    met = paired.summarise(_pairs([0.1, 0.1, 2.5]), by_mean=True)
    assert met["mean_log_ratio"] < 0 and met["rule_met"] is True
    missed = paired.summarise(_pairs([0.1, 0.1, 3.5]), by_mean=True)
    assert missed["mean_log_ratio"] < 0 and missed["rule_met"] is False
    assert missed["rule"] == "mean with the change below the mean without, over all pairs"
