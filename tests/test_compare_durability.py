"""``compare`` durability and structure: content digests, malformed units, the --out lock, workers dying with
the driver, up-front validation, the umask read, and an acyclic rl/ import graph."""

from __future__ import annotations

import ast
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

import lqr_gym  # noqa: F401
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl import compare as compare_mod
from lqr_gym.rl.compare import CompareConfig, UnitFileWarning, run_compare, validate_config
from lqr_gym.rl.config import check_hyperparams, plan_units
from lqr_gym.rl.store import OutDirLock, content_digest
from lqr_gym.rl.units import check_unit_result

SRC = Path(__file__).resolve().parents[1] / "src"
RL = SRC / "lqr_gym" / "rl"
LQR_KEY = "LinearPendulum-v0/lqr"


def _analytic(out: Path, **kw: Any) -> CompareConfig:
    base: dict[str, Any] = dict(tasks=["LinearPendulum-v0"], algos=[], episodes=4, out=out, curve_episodes=2,
                                env_kwargs={"horizon": 30})
    base.update(kw)
    return CompareConfig(**base)


def _spy(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    ran: list[str] = []
    real = compare_mod.execute_unit

    def spy(spec: Any, reporter: Any = None) -> Any:
        ran.append(spec.key)
        return real(spec, reporter)

    monkeypatch.setattr(compare_mod, "execute_unit", spy)
    return ran


def _run(cfg: CompareConfig) -> compare_mod.CompareRun:
    return run_compare(cfg, progress=False, print_table=False)


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", "")}


# --------------------------------------------------------------------------- content digest
def test_an_edited_unit_is_recomputed_with_a_warning(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    first = _run(_analytic(tmp_path))
    unit = tmp_path / "units" / f"{LQR_KEY}.json"
    data = json.loads(unit.read_text())
    assert data["content_digest"] == content_digest(data)  # independent recomputation of what was stored
    true_cost = data["mean_cost"]
    data["mean_cost"] = 0.5 * true_cost  # config hash untouched: the old store reused this silently
    unit.write_text(json.dumps(data))
    ran = _spy(monkeypatch)
    with pytest.warns(UnitFileWarning, match="content digest mismatch"):
        run = _run(_analytic(tmp_path))
    assert ran == [LQR_KEY]
    assert LQR_KEY in run.recomputed and LQR_KEY not in run.skipped
    assert run.results[LQR_KEY]["mean_cost"] == true_cost == first.results[LQR_KEY]["mean_cost"]
    assert json.loads(unit.read_text())["mean_cost"] == true_cost  # the file is repaired
    ran.clear()
    run = _run(_analytic(tmp_path))  # and now trusted again
    assert ran == [] and not run.recomputed


def test_a_unit_without_digest_or_with_an_altered_model_is_recomputed(tmp_path: Path,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    _run(_analytic(tmp_path))
    unit = tmp_path / "units" / f"{LQR_KEY}.json"
    data = json.loads(unit.read_text())
    del data["content_digest"]
    unit.write_text(json.dumps(data))
    ran = _spy(monkeypatch)
    with pytest.warns(UnitFileWarning, match="no content digest"):
        _run(_analytic(tmp_path))
    assert ran == [LQR_KEY]
    # a unit that names a model: the model's SHA-256 is part of what is verified
    from lqr_gym.rl.store import ResultStore

    store = ResultStore(tmp_path)
    store.save("units/x.json", {"config_hash": "h", "model": "models/x.zip"}, {"models/x.zip": b"weights"})
    assert store.load("units/x.json", "h") is not None
    (tmp_path / "models/x.zip").write_bytes(b"weightz")
    with pytest.warns(UnitFileWarning, match="does not match the recorded SHA-256"):
        assert store.load("units/x.json", "h") is None
    # an absent model (a fresh clone of committed results) keeps the unit: its numbers are digest-verified
    (tmp_path / "models/x.zip").unlink()
    reused = store.load("units/x.json", "h")
    assert reused is not None and reused["model_available"] is False


# --------------------------------------------------------------------------- malformed units
def test_a_malformed_unit_file_is_recomputed_and_the_others_kept(tmp_path: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    _run(_analytic(tmp_path))
    unit = tmp_path / "units" / f"{LQR_KEY}.json"
    data = json.loads(unit.read_text())
    data["costs"] = ["abc"] * len(data["costs"])  # well-formed JSON, a valid digest, a bad schema
    data["content_digest"] = content_digest(data)
    unit.write_text(json.dumps(data))
    ran = _spy(monkeypatch)
    with pytest.warns(UnitFileWarning, match="malformed unit result"):
        run = _run(_analytic(tmp_path))
    assert ran == [LQR_KEY] and run.skipped == ["LinearPendulum-v0/lqr_stationary"]
    assert not run.failed
    # not JSON at all: the same
    unit.write_text("{not json")
    ran.clear()
    with pytest.warns(UnitFileWarning, match="not JSON"):
        _run(_analytic(tmp_path))
    assert ran == [LQR_KEY]


def test_a_malformed_outcome_fails_that_unit_only(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = compare_mod.execute_unit

    def broken(spec: Any, reporter: Any = None) -> Any:
        outcome = real(spec, reporter)
        if spec.agent == "lqr_stationary":
            outcome.result["mean_cost"] = "abc"
        return outcome

    monkeypatch.setattr(compare_mod, "execute_unit", broken)
    run = _run(_analytic(tmp_path))
    bad = "LinearPendulum-v0/lqr_stationary"
    assert set(run.failed) == {bad} and "malformed unit result: mean_cost" in run.failed[bad]
    assert LQR_KEY in run.results and not (tmp_path / "units" / f"{bad}.json").exists()
    doc = json.loads((tmp_path / "results.json").read_text())
    assert [r["agent"] for r in doc["tasks"][0]["rows"]] == ["lqr"] and bad in doc["failed"]


@pytest.mark.parametrize(("field", "value"), [
    ("status", "done"), ("mean_cost", None), ("n_episodes", 0), ("costs", [1.0]), ("excess_costs", [0.0]),
    ("timesteps", -1), ("curve", [{"timesteps": "0", "mean_cost": 1.0, "ci_low": 1.0, "ci_high": 1.0}]),
])
def test_check_unit_result_names_the_bad_field(field: str, value: Any) -> None:
    good = {"status": "ok", "label": "x", "mean_cost": 1.0, "ci_low": 0.5, "ci_high": 1.5, "n_episodes": 2,
            "costs": [1.0, 1.0], "excess_costs": None, "timesteps": 0, "train_wall_time_s": 0.1, "curve": []}
    assert check_unit_result(good) is None
    reason = check_unit_result({**good, field: value})
    assert reason is not None and field in reason


# --------------------------------------------------------------------------- lock
def test_a_second_run_on_the_same_out_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from pathlib import Path; from lqr_gym.rl.store import OutDirLock;"
         " lock = OutDirLock(Path(sys.argv[1])); lock.acquire(); print('locked', flush=True); time.sleep(120)",
         str(tmp_path)], stdout=subprocess.PIPE, text=True, env=_env())
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
        with pytest.raises(InvalidArgumentError, match=f"in use by another lqr-gym compare \\(pid {holder.pid}\\)"):
            _run(_analytic(tmp_path))
        from lqr_gym.cli import main

        code = main(["compare", "--out", str(tmp_path), "--algos", "none", "--no-progress", "--episodes", "4"])
        err = capsys.readouterr().err.strip()
        assert code == 2 and len(err.splitlines()) == 1 and "--out" in err and "in use" in err, err
        assert not (tmp_path / "units").exists()  # nothing was computed
    finally:
        holder.kill()
        holder.wait()
    run = _run(_analytic(tmp_path))  # the holder died: its lock went with it (the .lock file stays)
    assert not run.failed and len(run.results) == 2
    with OutDirLock(tmp_path):  # released at the end of the run
        pass


# --------------------------------------------------------------------------- workers die with the driver
def _children() -> dict[int, list[int]]:
    tree: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        tree.setdefault(ppid, []).append(int(entry))
    return tree


def _descendants(pid: int) -> set[int]:
    tree, out, todo = _children(), set(), [pid]
    while todo:
        for c in tree.get(todo.pop(), []):
            if c not in out:
                out.add(c)
                todo.append(c)
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has exited


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigkill_of_the_driver_takes_the_workers_with_it(tmp_path: Path) -> None:
    zoo = tmp_path / "zoo"
    zoo.mkdir()
    (zoo / "ars.yml").write_text("default:\n  n_timesteps: 100000000\n  policy: LinearPolicy\n  n_delta: 1\n")
    cli = Path(sys.executable).with_name("lqr-gym")
    driver = subprocess.Popen(
        [str(cli), "compare", "--out", str(tmp_path / "out"), "--zoo", str(zoo), "--algos", "ars", "--seeds", "2",
         "--jobs", "2", "--episodes", "4", "--curve-points", "1", "--curve-episodes", "2"],  # progress on: manager
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_env())
    try:
        deadline = time.monotonic() + 120
        kids: set[int] = set()
        while time.monotonic() < deadline:  # 2 workers + resource tracker + progress manager
            kids = _descendants(driver.pid)
            if len(kids) >= 4 and driver.poll() is None:
                break
            time.sleep(0.2)
        assert len(kids) >= 4, f"workers never started (descendants {kids}, rc {driver.poll()})"
        time.sleep(3.0)  # let the workers get into training
        kids = _descendants(driver.pid)
        assert all(_alive(p) for p in kids)
        os.kill(driver.pid, signal.SIGKILL)
        driver.wait()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_alive(p) for p in kids):
            time.sleep(0.1)
        survivors = [p for p in kids if _alive(p)]
        assert not survivors, [Path(f"/proc/{p}/cmdline").read_bytes() for p in survivors]
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.wait()


# --------------------------------------------------------------------------- up-front validation
@pytest.mark.parametrize(("kwargs", "argument", "match"), [
    ({"env_kwargs": {"horizon": "abc"}}, "env_kwargs", "LinearPendulum-v0"),
    ({"env_kwargs": {"no_such_kwarg": 1}}, "env_kwargs", "no_such_kwarg"),
    ({"task_env_kwargs": {"LinearPendulum-v0": {"horizon": -3}}}, "env_kwargs", "horizon"),
    ({"eval_seed": -1}, "eval_seed", ">= 0"),
    ({"eval_seed": 1.5}, "eval_seed", "integer"),
])
def test_bad_protocol_is_refused_before_any_unit(tmp_path: Path, kwargs: dict[str, Any], argument: str,
                                                 match: str, monkeypatch: pytest.MonkeyPatch) -> None:
    ran = _spy(monkeypatch)
    with pytest.raises(InvalidArgumentError, match=match) as info:
        _run(_analytic(tmp_path, **kwargs))
    assert info.value.argument == argument and ran == []


@pytest.mark.parametrize(("hyperparams", "match"), [
    ({"n_steps": "abc"}, "n_steps='abc' is not int"),
    ({"gamma": "high"}, "gamma='high' is not float"),
    ({"n_epochs": 1.5}, "n_epochs=1.5 is not int"),
    ({"no_such_param": 1}, "no_such_param"),
    ({"learning_rate": "cos_0.1"}, "lin_"),
])
def test_bad_hyperparams_are_refused_before_any_unit(tmp_path: Path, hyperparams: dict[str, Any], match: str,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    ran = _spy(monkeypatch)
    with pytest.raises(InvalidArgumentError, match=match) as info:
        _run(_analytic(tmp_path, algos=["ppo"], hyperparams=hyperparams))
    assert info.value.argument == "hyperparams" and ran == []


@pytest.mark.parametrize(("extra", "flag"), [
    (["--env-kwargs", "horizon=abc"], "--env-kwargs"),
    (["--env-kwargs", "bogus=1"], "--env-kwargs"),
    (["--hyperparams", "n_steps=abc"], "--hyperparams"),
    (["--eval-seed", "-1"], "--eval-seed"),
])
def test_cli_protocol_errors_name_the_flag(extra: list[str], flag: str, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    from lqr_gym.cli import main

    code = main(["compare", "--out", str(tmp_path), "--no-progress", *extra])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith(f"lqr-gym compare: error: {flag}:"), err
    assert not (tmp_path / "units").exists()


def test_every_zoo_entry_passes_the_hyperparameter_check(tmp_path: Path) -> None:
    """The signature check refuses nothing the repository's zoo uses (every algorithm x every exact task)."""
    import yaml

    from lqr_gym.envs.registration import TASKS
    from lqr_gym.rl.zoo import ALGORITHMS, default_zoo_dir, load_zoo_entry

    checked = 0
    for algo in ALGORITHMS:
        path = default_zoo_dir() / f"{algo}.yml"
        if not path.is_file():
            continue
        ids = [k for k in yaml.safe_load(path.read_text()) if k != "default"]
        for env_id in [*ids, TASKS[0].id]:
            check_hyperparams(load_zoo_entry(algo, env_id), 1)
            checked += 1
    assert checked >= len(ALGORITHMS)
    cfg = CompareConfig(out=tmp_path, algos=list(ALGORITHMS))
    assert len(plan_units(cfg, *validate_config(cfg))) > len(ALGORITHMS)


# --------------------------------------------------------------------------- umask
def test_the_umask_is_read_without_toggling_it(tmp_path: Path) -> None:
    """Importing the compare modules and writing a file never calls os.umask (Linux: /proc/self/status)."""
    code = (
        "import os, sys\n"
        "os.umask(0o027)\n"
        "def trap(*a):\n    raise AssertionError('os.umask called')\n"
        "os.umask = trap\n"
        "import lqr_gym.rl.compare, lqr_gym.rl.results, lqr_gym.rl.plots\n"
        "from lqr_gym.rl.store import atomic_write_text, current_umask\n"
        "atomic_write_text(sys.argv[1], 'x')\n"
        "print(oct(current_umask()), oct(os.stat(sys.argv[1]).st_mode & 0o777))\n"
    )
    target = tmp_path / "f.txt"
    done = subprocess.run([sys.executable, "-c", code, str(target)], capture_output=True, text=True, env=_env(),
                          check=False, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == [oct(0o027), oct(0o666 & ~0o027)]


# --------------------------------------------------------------------------- structure
def _rl_imports(path: Path) -> set[str]:
    """Every lqr_gym.rl module ``path`` imports, at module level or inside functions."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.module == "lqr_gym.rl":
                names.update(f"lqr_gym.rl.{a.name}" for a in node.names)
            elif node.module.startswith("lqr_gym.rl."):
                names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names if a.name.startswith("lqr_gym.rl."))
    return names


def test_the_rl_import_graph_has_no_cycle() -> None:
    modules = {f"lqr_gym.rl.{p.stem}": p for p in RL.glob("*.py") if p.stem != "__init__"}
    graph = {m: _rl_imports(p) & set(modules) for m, p in modules.items()}
    assert graph["lqr_gym.rl.plots"] <= {"lqr_gym.rl.store"}
    assert "lqr_gym.rl.compare" not in set().union(*(graph[m] for m in graph if m != "lqr_gym.rl.compare"))
    state: dict[str, int] = {}

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for n in sorted(graph[m]):
            assert state.get(n) != 1, f"import cycle: {' -> '.join([*stack, m, n])}"
            if n not in state:
                visit(n, [*stack, m])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])


@pytest.mark.parametrize("module", sorted(p.stem for p in RL.glob("*.py") if p.stem != "__init__"))
def test_each_rl_module_imports_alone(module: str) -> None:
    done = subprocess.run([sys.executable, "-c", f"import lqr_gym.rl.{module}"], capture_output=True, text=True,
                          env=_env(), check=False, timeout=120)
    assert done.returncode == 0, done.stderr
