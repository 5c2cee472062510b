"""``lqr-gym compare``: J*, JSON/CSV agreement, resume, atomic writes, --jobs 2 == --jobs 1, Ray, errors."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import lqr_gym  # noqa: F401
from lqr_gym.agents import LQRAgent
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl import compare as compare_mod
from lqr_gym.rl.compare import CompareConfig, atomic_write_text, plan_units, run_compare, validate_config
from lqr_gym.rl.results import CSV_FIELDS, read_csv_rows

TASK = "lqr_gym/LinearPendulum-v0"

# Tiny budgets: ARS iterations of 2 candidates x 200 steps, PPO one rollout of 2 x 128 steps per update.
TINY_HP = {"n_delta": 1, "n_top": 1, "n_steps": 128, "n_envs": 2, "batch_size": 64, "n_epochs": 1}


def _config(out: Path, **kw: Any) -> CompareConfig:
    base: dict[str, Any] = dict(tasks=["LinearPendulum-v0"], algos=["ars", "ppo"], seeds=[0, 1], timesteps=800,
                                episodes=8, out=out, curve_points=2, curve_episodes=2)
    base.update(kw)
    cfg = CompareConfig(**base)
    return cfg


def _tiny_zoo(tmp: Path) -> Path:
    """A zoo with tiny models (a PPO update on 256 steps, ARS with one direction)."""
    zoo = tmp / "zoo"
    zoo.mkdir()
    (zoo / "ppo.yml").write_text(
        "default:\n  n_envs: 2\n  n_timesteps: 256\n  policy: MlpPolicy\n  n_steps: 128\n  batch_size: 64\n"
        "  n_epochs: 1\n  normalize: \"dict(norm_obs=True, norm_reward=True)\"\n"
        "  policy_kwargs: \"dict(net_arch=[16], log_std_init=-5.0)\"\n")
    (zoo / "ars.yml").write_text(
        "default:\n  n_timesteps: 400\n  policy: LinearPolicy\n  n_delta: 1\n  n_top: 1\n  delta_std: 2.0\n"
        "  learning_rate: 1.0\n")
    return zoo


@pytest.fixture(scope="module")
def zoo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _tiny_zoo(tmp_path_factory.mktemp("zoo"))


@pytest.fixture(scope="module")
def serial(tmp_path_factory: pytest.TempPathFactory, zoo: Path) -> compare_mod.CompareRun:
    out = tmp_path_factory.mktemp("serial")
    return run_compare(_config(out, zoo_dir=zoo, timesteps=None), progress=False, print_table=False)


def test_j_star_is_the_analytic_optimum(serial: compare_mod.CompareRun) -> None:
    doc = json.loads((serial.out / "results.json").read_text())
    (task,) = doc["tasks"]
    j_star = LQRAgent.from_env(gym.make(TASK)).expected_cost()
    assert task["J_star"] == pytest.approx(j_star, rel=1e-12)
    assert task["reference_exact"] is True and task["reference_agent"] == "lqr"
    rows = {r["agent"]: r for r in task["rows"]}
    assert set(rows) == {"lqr", "lqr_stationary", "ars", "ppo"}
    # every row's gap is (J - J*)/J* of its own mean cost
    for r in rows.values():
        assert r["gap"] == pytest.approx((r["mean_cost"] - j_star) / j_star, rel=1e-12)
    # the exact agent's Monte Carlo cost agrees with J* (the check that makes the table trustworthy)
    assert rows["lqr"]["ci_low"] <= j_star <= rows["lqr"]["ci_high"]
    # RL rows aggregate both seeds: the mean of the per-seed means
    units = doc["units"]
    for algo in ("ars", "ppo"):
        per_seed = [units[f"LinearPendulum-v0/{algo}/seed{s}"]["mean_cost"] for s in (0, 1)]
        assert rows[algo]["mean_cost"] == pytest.approx(np.mean(per_seed), rel=1e-12)
        assert rows[algo]["n_seeds"] == 2


def test_json_and_csv_agree(serial: compare_mod.CompareRun) -> None:
    doc = json.loads((serial.out / "results.json").read_text())
    json_rows = [r for t in doc["tasks"] for r in t["rows"]]
    csv_rows = read_csv_rows(serial.out / "results.csv")
    assert len(csv_rows) == len(json_rows) == 4
    for jr, cr in zip(json_rows, csv_rows, strict=True):
        assert set(cr) == set(CSV_FIELDS)
        for key in CSV_FIELDS:
            assert cr[key] == jr[key], key


def test_outputs_written(serial: compare_mod.CompareRun) -> None:
    out = serial.out
    assert (out / "learning_curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "results.md").read_text()
    header = "| agent | gap % [95% CI] | per-seed gap % | MC gap % [95% CI] | mean cost | 95% CI | J* |"
    assert header in md and "exact optimum" in md
    assert (out / "models/LinearPendulum-v0/ppo_seed1.zip").is_file()
    assert not list(out.rglob("*.tmp")), "temporary files left behind"
    doc = json.loads((out / "results.json").read_text())
    curves = doc["tasks"][0]["curves"]
    assert {c["seed"] for c in curves["ppo"]} == {0, 1}
    assert curves["ppo"][0]["points"][0]["timesteps"] == 0


def test_every_result_records_its_machine_and_package_versions(serial: compare_mod.CompareRun) -> None:
    import platform

    import numpy
    import stable_baselines3
    import torch

    doc = json.loads((serial.out / "results.json").read_text())
    unit = json.loads((serial.out / "units/LinearPendulum-v0/ppo/seed0.json").read_text())
    for env in (doc["environment"], unit["environment"], doc["units"]["LinearPendulum-v0/ars/seed1"]["environment"]):
        # independent of importlib.metadata: the modules' own version strings and the interpreter's
        assert env["packages"]["numpy"] == numpy.__version__
        assert env["packages"]["torch"] == torch.__version__
        assert env["packages"]["stable-baselines3"] == stable_baselines3.__version__
        assert env["python"] == platform.python_version() and env["cpu_count"] == os.cpu_count()
    assert unit["environment"]["threads"]["torch"] == 1  # trained and evaluated with one torch thread
    md = (serial.out / "results.md").read_text()
    # the footer counts the RL units per machine line: 2 algorithms x 2 seeds, all from this process
    assert f"- 4 units: {unit['environment']['cpu']}; Python {platform.python_version()}; numpy " in md


def test_resume_skips_finished_units(serial: compare_mod.CompareRun, zoo: Path,
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    out = serial.out
    before = json.loads((out / "results.json").read_text())
    victim = out / "units/LinearPendulum-v0/ppo/seed1.json"
    victim.unlink()  # as if the run had been interrupted before this unit finished
    ran: list[str] = []
    real = compare_mod.execute_unit

    def spy(spec: compare_mod.UnitSpec, reporter: Any = None) -> compare_mod.UnitOutcome:
        ran.append(spec.key)
        return real(spec, reporter)

    monkeypatch.setattr(compare_mod, "execute_unit", spy)
    run = run_compare(_config(out, zoo_dir=zoo, timesteps=None), progress=False, print_table=False)
    assert ran == ["LinearPendulum-v0/ppo/seed1"]
    assert len(run.skipped) == len(run.units) - 1
    after = json.loads((out / "results.json").read_text())

    def numbers(doc: dict[str, Any]) -> list[dict[str, Any]]:  # everything but the wall time
        return [{k: v for k, v in r.items() if k != "train_wall_time_s"} for r in doc["tasks"][0]["rows"]]

    assert numbers(after) == numbers(before)  # deterministic: the redone unit gives the same numbers
    # a changed configuration is not "finished": the hash differs and the unit is redone
    ran.clear()
    run_compare(_config(out, zoo_dir=zoo, timesteps=None, algos=["ars"], seeds=[0], hyperparams={"delta_std": 1.5}),
                progress=False, print_table=False)
    assert ran == ["LinearPendulum-v0/ars/seed0"]


def test_interrupted_run_keeps_finished_units(tmp_path: Path, zoo: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = compare_mod.execute_unit
    calls = {"n": 0}

    def interrupt_second(spec: compare_mod.UnitSpec, reporter: Any = None) -> compare_mod.UnitOutcome:
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(spec, reporter)

    monkeypatch.setattr(compare_mod, "execute_unit", interrupt_second)
    cfg = _config(tmp_path, zoo_dir=zoo, timesteps=None, algos=[], analytic=True)
    with pytest.raises(KeyboardInterrupt):
        run_compare(cfg, progress=False, print_table=False)
    done = list((tmp_path / "units").rglob("*.json"))
    assert len(done) == 1
    monkeypatch.setattr(compare_mod, "execute_unit", real)
    run = run_compare(cfg, progress=False, print_table=False)
    assert len(run.skipped) == 1 and len(run.results) == 2


def test_atomic_write_leaves_old_file_on_failure(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "r.json"
    atomic_write_text(target, "old")

    def boom(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_text(target, "new")
    assert target.read_text() == "old"
    assert list(tmp_path.iterdir()) == [target]
    mask = os.umask(0)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask  # not mkstemp's 0600


def test_jobs_2_equals_jobs_1(serial: compare_mod.CompareRun, tmp_path: Path, zoo: Path) -> None:
    """Two spawn workers (torch single-threaded) reproduce the in-process numbers exactly."""
    run = run_compare(_config(tmp_path, zoo_dir=zoo, timesteps=None, jobs=2), progress=False, print_table=False)
    assert not run.failed
    for key, res in run.results.items():
        ref = serial.results[key]
        assert res["mean_cost"] == ref["mean_cost"], key
        assert res["costs"] == ref["costs"], key
        assert res["curve"] == ref["curve"], key


def test_ray_backend_runs_a_unit(serial: compare_mod.CompareRun, tmp_path: Path, zoo: Path) -> None:
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        cfg = _config(tmp_path, zoo_dir=zoo, timesteps=None, algos=["ars"], seeds=[0], analytic=False,
                      ray_address="local")
        run = run_compare(cfg, progress=False, print_table=False)
    finally:
        ray.shutdown()
    assert not run.failed, run.failed
    key = "LinearPendulum-v0/ars/seed0"
    assert run.results[key]["mean_cost"] == serial.results[key]["mean_cost"]
    assert (tmp_path / "units/LinearPendulum-v0/ars/seed0.json").is_file()
    assert (tmp_path / "models/LinearPendulum-v0/ars_seed0.zip").is_file()


def test_default_plan_is_lqr_stationary_and_ppo(tmp_path: Path) -> None:
    cfg = CompareConfig(out=tmp_path)
    tasks, out = validate_config(cfg)
    units = plan_units(cfg, tasks, out)
    assert [(u.task, u.agent, u.seed) for u in units] == [
        (TASK, "lqr", None), (TASK, "lqr_stationary", None), (TASK, "ppo", 0)]
    # the zoo's default PPO budget is what the <= 5 minute default run trains
    assert units[2].hyperparams is not None and units[2].hyperparams["n_timesteps"] <= 150_000


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"tasks": ["NoSuchTask-v0"]}, "unknown task"),
    ({"algos": ["dqn"]}, "unknown algorithm"),
    ({"timesteps": 0}, "positive integer"),
    ({"timesteps": -10}, "positive integer"),
    ({"episodes": 0}, "episodes"),
    ({"seeds": [1, 1]}, "distinct"),
])
def test_config_errors(tmp_path: Path, kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(InvalidArgumentError, match=match):
        validate_config(CompareConfig(out=tmp_path, **kwargs))


@pytest.mark.parametrize(("extra", "flag"), [
    (["--env", "NoSuchTask-v0"], "--env"),
    (["--algos", "ppo,dqn"], "--algos"),
    (["--timesteps", "0"], "--timesteps"),
    (["--timesteps", "-5"], "--timesteps"),
    (["--timesteps", "lots"], "--timesteps"),
    (["--seeds", "0"], "--seeds"),
])
def test_cli_errors_are_one_line_exit_2(extra: list[str], flag: str, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    from lqr_gym.cli import main

    code = main(["compare", "--out", str(tmp_path), "--no-progress", *extra])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1, err
    assert err.startswith("lqr-gym compare: error:") and flag in err, err


def test_cli_unwritable_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from lqr_gym.cli import main

    blocker = tmp_path / "a-file"
    blocker.write_text("x")  # a directory cannot be made under a file, even as root
    code = main(["compare", "--out", str(blocker / "results"), "--algos", "none", "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "--out" in err and "cannot write" in err, err


def test_cli_compare_analytic_only_prints_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from lqr_gym.cli import main

    code = main(["compare", "--out", str(tmp_path), "--algos", "none", "--episodes", "4", "--no-progress",
                 "--env-kwargs", "horizon=50"])
    out = capsys.readouterr().out
    assert code == 0
    assert "LQR (exact optimum)" in out and "J*" in out and "gap %" in out and "MC gap" in out
    j_star = LQRAgent.from_env(gym.make(TASK, horizon=50)).expected_cost()
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["tasks"][0]["J_star"] == pytest.approx(j_star, rel=1e-12)


def test_summary_reports_the_exact_gap_with_its_interval_beside_the_mc_gap() -> None:
    """Units carrying per-episode excess costs: the exact gap is mean/J* with a t-interval (over episodes for
    one unit, over seed means for several), next to the Monte Carlo gap; a unit without them shows none."""
    from scipy import stats

    from lqr_gym.rl.results import markdown_tables, summarize

    rng = np.random.default_rng(0)
    j_star = 20.0
    lqr = compare_mod.UnitSpec(TASK, "lqr", None, episodes=50)
    ppo = [compare_mod.UnitSpec(TASK, "ppo", s, episodes=50, hyperparams={}) for s in (0, 1, 2)]
    ars = compare_mod.UnitSpec(TASK, "ars", 0, episodes=50, hyperparams={})

    def unit(costs: np.ndarray, excess: np.ndarray | None, **extra: Any) -> dict[str, Any]:
        lo, hi = stats.t.interval(0.95, costs.size - 1, loc=costs.mean(), scale=stats.sem(costs))
        return {"status": "ok", "label": "x", "mean_cost": float(costs.mean()), "ci_low": float(lo),
                "ci_high": float(hi), "n_episodes": costs.size, "costs": costs.tolist(),
                "excess_costs": None if excess is None else excess.tolist(), "timesteps": 10,
                "train_wall_time_s": 1.0, **extra}

    base = rng.gamma(2.0, 10.0, size=50)
    results = {lqr.key: unit(base, np.zeros(50), expected_cost=j_star)}
    excess = {u.key: rng.gamma(2.0, 0.5 + u.seed, size=50) for u in ppo}  # type: ignore[operator]
    for u in ppo:
        results[u.key] = unit(base + excess[u.key], excess[u.key])
    results[ars.key] = unit(base + 1.0, None)
    summary = summarize([lqr, *ppo, ars], results)
    rows = {r.agent: r for r in summary.rows()}
    assert rows["lqr"].excess_gap == 0.0 and rows["lqr"].excess_gap_ci_high == 0.0
    seed_gaps = [excess[u.key].mean() / j_star for u in ppo]
    lo, hi = stats.t.interval(0.95, 2, loc=np.mean(seed_gaps), scale=stats.sem(seed_gaps))
    r = rows["ppo"]
    assert r.excess_gap == pytest.approx(np.mean(seed_gaps), rel=1e-12)
    assert (r.excess_gap_ci_low, r.excess_gap_ci_high) == (pytest.approx(lo, rel=1e-9), pytest.approx(hi, rel=1e-9))
    assert r.gap == pytest.approx((r.mean_cost - j_star) / j_star, rel=1e-12)  # the MC gap stays beside it
    assert rows["ars"].excess_gap is None and rows["ars"].gap is not None
    one = summarize([lqr, ppo[0]], results).rows()[1]
    e = excess[ppo[0].key] / j_star
    lo1, hi1 = stats.t.interval(0.95, 49, loc=e.mean(), scale=stats.sem(e))
    assert (one.excess_gap_ci_low, one.excess_gap_ci_high) == (pytest.approx(lo1, rel=1e-9),
                                                               pytest.approx(hi1, rel=1e-9))
    md = markdown_tables(summary)
    ppo_line = next(line for line in md.splitlines() if line.startswith("| PPO"))
    assert ppo_line.split(" | ")[1] == f"{100 * r.excess_gap:+.2f}% [{100 * lo:+.2f}%, {100 * hi:+.2f}%]"
    ars_line = next(line for line in md.splitlines() if line.startswith("| ARS"))
    assert ars_line.split(" | ")[1] == "—"


def test_sample_efficiency_curves(serial: compare_mod.CompareRun, tmp_path: Path) -> None:
    """sample_efficiency.png and its data: per checkpoint the exact gap (mean episode excess / J*), mean and
    t-interval over seeds; the last checkpoint agrees with the final evaluation on the same initial states."""
    from scipy import stats

    from lqr_gym.rl.plots import plot_sample_efficiency
    from lqr_gym.rl.results import write_outputs

    assert (serial.out / "sample_efficiency.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # other tests rerun compare in serial.out: write the fixture run's outputs again, as run_compare did
    out = tmp_path / "out"
    write_outputs(out, serial.config, serial.summary, serial.units, serial.results, failed={}, wall_time=0.0)
    assert (out / "sample_efficiency.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = json.loads((out / "results.json").read_text())
    (task,) = doc["tasks"]
    se = task["sample_efficiency"]
    j_star = task["J_star"]
    assert se["J_star"] == j_star and set(se["algos"]) == {"ars", "ppo"}
    for algo, curve in se["algos"].items():
        units = [serial.results[f"LinearPendulum-v0/{algo}/seed{s}"] for s in (0, 1)]
        curves = [u["curve"] for u in units]
        n = min(len(c) for c in curves)
        assert len(curve["timesteps"]) == n == len(curve["gap_mean"]) == len(curve["gap_ci_low"]) >= 2
        assert curve["n_seeds"] == 2 and curve["estimator"] == ["exact"] * n
        assert curve["timesteps"][0] == 0 and curve["timesteps"] == sorted(curve["timesteps"])
        for i in range(n):
            gaps = [c[i]["excess_mean"] / j_star for c in curves]
            lo, hi = (stats.t.interval(0.95, 1, loc=np.mean(gaps), scale=stats.sem(gaps)) if np.ptp(gaps) > 0
                      else (np.mean(gaps), np.mean(gaps)))  # e.g. ARS's zero policy at t = 0, both seeds
            assert curve["gap_mean"][i] == pytest.approx(np.mean(gaps), rel=1e-12)
            assert (curve["gap_ci_low"][i], curve["gap_ci_high"][i]) == (pytest.approx(lo, rel=1e-9),
                                                                         pytest.approx(hi, rel=1e-9))
            assert min(gaps) >= 0.0  # sums of optimal advantages: never negative
        for u in units:  # the final checkpoint is the final policy on the first curve_episodes initial states
            last = u["curve"][-1]
            first = np.asarray(u["excess_costs"][: u["config"]["curve_episodes"]])
            assert last["timesteps"] == u["timesteps"]
            # the same policy on the same starts, but the checkpoint evaluates curve_episodes envs in one batch and
            # the final evaluation all of them: float32 network outputs round differently per batch shape (seen:
            # 1.5e-9 relative on a fresh clone), while a different policy would differ by far more than 1e-7
            assert last["excess_mean"] == pytest.approx(first.mean(), rel=1e-7, abs=1e-12)
            assert last["excess_ci_low"] <= last["excess_mean"] <= last["excess_ci_high"]
    assert se["analytic_gaps"]["lqr_stationary"] == pytest.approx(
        next(r["excess_gap"] for r in task["rows"] if r["agent"] == "lqr_stationary"), rel=1e-12)
    # usable from scripts, on a Summary
    assert plot_sample_efficiency(serial.summary, tmp_path / "se.png")
    assert (tmp_path / "se.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_no_sample_efficiency_without_an_exact_optimum(tmp_path: Path) -> None:
    from lqr_gym.rl.plots import plot_sample_efficiency

    run = run_compare(CompareConfig(tasks=["PendulumBalance-v0"], algos=[], episodes=2, out=tmp_path,
                                    curve_episodes=2), progress=False, print_table=False)
    assert run.summary.tasks[0].sample_efficiency is None
    assert not plot_sample_efficiency(run.summary, tmp_path / "se.png")
    assert not (tmp_path / "sample_efficiency.png").exists()
