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


def test_the_timing_rerun_compares_times_and_results_and_projects_the_rest() -> None:
    script = load_script("timing_rerun")

    def unit(agent: str, cost: float, train: float, finished: str = "2026-12-24T10:00:00Z") -> dict[str, object]:
        return {"agent": agent, "mean_cost": cost, "train_wall_time_s": train, "eval_wall_time_s": 0.0,
                "finished_at": finished}

    table = {"t/sac/seed0": unit("sac", 1.0, 200.0), "t/sac/seed1": unit("sac", 2.0, 100.0),
             "t/ppo/seed0": unit("ppo", 3.0, 60.0), "u/sac/seed0": unit("sac", 4.0, 400.0)}
    rerun = {"t/sac/seed0": unit("sac", 1.0, 100.0, "2026-12-24T11:00:00Z"),
             "t/sac/seed1": unit("sac", 2.0 * (1 + 1e-15), 50.0, "2026-12-24T11:01:00Z"),
             "t/ppo/seed0": unit("ppo", 3.5, 30.0, "2026-12-24T11:00:30Z")}
    s = script.summarise(table, rerun)
    assert s["units_compared"] == 3 and s["identical_mean_cost"] == 1
    assert s["within_1e-12"] == ["t/sac/seed1"] and s["different"] == ["t/ppo/seed0"]
    assert s["per_algorithm"]["sac"]["ratio"] == pytest.approx(2.0)
    assert s["ratio"] == pytest.approx(360.0 / 180.0)
    assert s["projected_total_s"] == pytest.approx(180.0 + 400.0 / 2.0)  # the unrerun SAC unit at SAC's ratio
    assert s["rerun_wall_s"] == pytest.approx(60.0 + 100.0)  # from seed0's start (11:00 - 100 s) to 11:01
    assert s["rerun_span_s"] == pytest.approx(160.0)


def test_the_timing_rerun_does_not_compare_units_whose_configuration_changed() -> None:
    script = load_script("timing_rerun")

    def unit(agent: str, train: float, config: str) -> dict[str, object]:
        return {"agent": agent, "mean_cost": 1.0, "train_wall_time_s": train, "eval_wall_time_s": 0.0,
                "config_hash": config}

    # the table's t/sac/seed1 is four times the work of the rerun's (another budget): not a speed sample
    table = {"t/sac/seed0": unit("sac", 200.0, "a"), "t/sac/seed1": unit("sac", 800.0, "b")}
    rerun = {"t/sac/seed0": unit("sac", 100.0, "a"), "t/sac/seed1": unit("sac", 100.0, "b-short")}
    s = script.summarise(table, rerun)
    assert s["units_compared"] == 1 and s["config_changed"] == ["t/sac/seed1"]
    assert s["per_algorithm"]["sac"]["ratio"] == pytest.approx(2.0)
    assert s["units_remaining"] == 1
    assert s["projected_total_s"] == pytest.approx(100.0 + 800.0 / 2.0)  # the changed unit from the table's time
    text = script.markdown(s, "results/x", "results/y")
    assert "1 more units are in both with a different configuration" in text and "`results/y`" in text


def test_the_machine_projection_scales_the_baseline_by_each_algorithms_slowdown() -> None:
    script = load_script("timing_rerun")

    def unit(agent: str, train: float, config: str = "c") -> dict[str, object]:
        return {"agent": agent, "mean_cost": 1.0, "train_wall_time_s": train, "eval_wall_time_s": 0.0,
                "config_hash": config}

    baseline = {"t/sac/seed0": unit("sac", 100.0), "t/sac/seed1": unit("sac", 50.0),
                "t/ppo/seed0": unit("ppo", 10.0), "u/sac/seed0": unit("sac", 20.0, "old budget")}
    probe = {"t/sac/seed0": unit("sac", 300.0), "t/ppo/seed0": unit("ppo", 50.0)}  # SAC ×3, PPO ×5
    table = {**baseline, "u/sac/seed0": unit("sac", 80.0, "new budget")}  # recorded, changed after the baseline
    m = script.machine_projection(table, baseline, probe)
    assert m["slowdown"] == pytest.approx({"ppo": 5.0, "sac": 3.0})
    assert m["probe_machine_s"] == pytest.approx(300.0 + 50.0 * 3 + 50.0 + 80.0 * 3)
    assert m["baseline_machine_s"] == pytest.approx(100.0 + 50.0 + 10.0 + 80.0)
    assert m["units_by_source"] == {"probe": 2, "baseline × slowdown": 1, "recorded × slowdown": 1}

    # a unit retrained on the probe's machine after the probe: its recorded time is already that machine's
    probe = {k: {**v, "environment": {"platform": "new-kernel"}} for k, v in probe.items()}
    table["v/sac/seed0"] = {**unit("sac", 90.0, "x"), "environment": {"platform": "new-kernel"}}
    m = script.machine_projection(table, baseline, probe)
    assert m["probe_machine_s"] == pytest.approx(300.0 + 50.0 * 3 + 50.0 + 80.0 * 3 + 90.0)
    assert m["baseline_machine_s"] == pytest.approx(100.0 + 50.0 + 10.0 + 80.0 + 90.0 / 3)


def test_the_rerun_wall_time_leaves_out_the_pauses_between_resumed_pieces() -> None:
    script = load_script("timing_rerun")
    t0 = script.datetime.datetime(2026, 12, 24, 10, 0, 0)

    def at(minutes: float) -> object:
        return t0 + script.datetime.timedelta(minutes=minutes)

    # two jobs overlapping (0-10, 5-12), then a pause, then a resumed piece (30-40): 12 + 10 minutes busy
    spans = [(at(0), at(10)), (at(30), at(40)), (at(5), at(12)), (at(31), at(33))]
    assert script.busy_seconds(spans) == pytest.approx(22 * 60)
    assert script.busy_seconds([]) == 0.0
    s = {"per_algorithm": {}, "rerun_wall_s": 22 * 60.0, "rerun_span_s": 40 * 60.0, "units_compared": 4,
         "identical_mean_cost": 4, "within_1e-12": [], "different": [], "largest_relative_difference": 0.0,
         "recorded_s": 1.0, "rerun_s": 1.0, "ratio": 1.0, "projected_total_s": 60.0, "table_total_s": 60.0,
         "units_remaining": 0}
    text = script.markdown(s, "results/x")
    assert "in 22.0 min of wall time (the time at least one unit was running" in text and "40.0 min" in text


def test_the_unit_time_summary_prints_the_clean_rerun_beside_the_recorded_sum() -> None:
    script = load_script("reproduce_gap_table")
    units = [SimpleNamespace(key=k) for k in ("a", "b", "c")]
    results = {"a": {"kind": "rl", "agent": "sac", "train_wall_time_s": 1200.0, "eval_wall_time_s": 600.0},
               "b": {"kind": "rl", "agent": "ppo", "train_wall_time_s": 600.0, "eval_wall_time_s": 0.0},
               "c": {"kind": "analytic", "agent": "lqr"}}
    recorded = script.unit_time_lines(units, results)[-2]
    assert "40 core-minutes" in recorded and "≈ 20 min of wall time" in recorded
    clean = {"rerun_wall_s": 600.0, "rerun_s": 1080.0, "units_compared": 2, "projected_total_s": 1140.0}
    text = script.unit_time_lines(units, results, clean)[-2]
    assert "40 core-minutes" in text and "took 10.0 min of wall time" in text
    assert "18 core-minutes over 2 units" in text
    assert "19 core-minutes" in text and "≈ 20 min" not in text
    assert "a clean rerun of every unit" in text
    # a partial clean rerun says how much it covered and projects the rest
    partial = script.unit_time_lines(units, results, {**clean, "units_remaining": 3, "projected_total_s": 3000.0})[-2]
    assert "a clean rerun of 2 of its units" in partial and "every unit" not in partial
    assert "with the 3 units it did not reach" in partial and "50 core-minutes, ≈ 25 min of wall time" in partial


def test_units_that_kept_their_best_checkpoint_are_listed_with_their_selection_steps() -> None:
    script = load_script("reproduce_gap_table")
    units = [SimpleNamespace(task="t", agent="ppo", key=k) for k in ("a", "b")]
    units.append(SimpleNamespace(task="t", agent="sac", key="c"))
    sel = {"selected_timesteps": 240000, "selection_env_steps": 22000}
    results = {"a": {"selection": sel}, "b": {"selection": {**sel, "selected_timesteps": 303104}}, "c": {}}
    lines = script.selection_lines(units, results)
    assert len(lines) == 3 and "SAC" not in "".join(lines)
    assert lines[1] == ("- t PPO: checkpoints at 240,000, 303,104 steps (per seed); 22,000 selection env steps per "
                        "unit beside its budget.")
    results["b"]["selection"] = {**sel, "selection_env_steps": 9000}
    assert "9,000–22,000 selection env steps" in script.selection_lines(units, results)[1]
    assert script.selection_lines(units, {"c": {}}) == []
