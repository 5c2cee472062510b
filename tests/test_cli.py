"""The ``lqr-gym`` command: envs, solve, evaluate — output, JSON, and one-line errors with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import lqr_gym
from lqr_gym.agents import LQRAgent
from lqr_gym.cli import COMMANDS, build_parser, main
from lqr_gym.commands import CLIError, fmt, parse_env_kwargs
from lqr_gym.solvers import solve_lqr

PEND = "lqr_gym/LinearPendulum-v0"
LQR_GYM = Path(sys.executable).with_name("lqr-gym")


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def j_star(env_id: str = PEND, **kwargs: Any) -> float:
    return LQRAgent.from_env(gym.make(env_id, **kwargs)).expected_cost()


def assert_one_line_error(code: int, err: str, *needles: str) -> None:
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("lqr-gym"), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], (needle, err)


# --------------------------------------------------------------------------- basics
def test_version_and_command_list(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["--version"], capsys)
    assert code == 0 and out.strip() == f"lqr-gym {lqr_gym.__version__}"
    names = {m.__name__.rsplit(".", 1)[1] for m in COMMANDS}
    assert {"envs", "solve", "evaluate"} <= names
    assert all(callable(getattr(m, "add_parser", None)) for m in COMMANDS)
    help_text = build_parser().format_help()
    assert all(name in help_text for name in ("envs", "solve", "evaluate"))
    code, _, err = run([], capsys)
    assert code == 2 and "usage" in err


def test_envs_lists_registered_tasks_with_their_sizes(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["envs"], capsys)
    assert code == 0 and PEND in out and "exact J*" in out
    code, out, _ = run(["envs", "--json"], capsys)
    rows = {row["id"]: row for row in json.loads(out)}
    assert set(rows) == {task.id for task in lqr_gym.envs.TASKS if task.id in gym.registry}
    for env_id, row in rows.items():
        assert "error" not in row, row
        problem = getattr(gym.make(env_id).unwrapped, "problem", None)
        if problem is not None:
            assert (row["n"], row["m"], row["horizon"]) == (problem.n, problem.m, problem.horizon)
    assert (rows[PEND]["n"], rows[PEND]["m"], rows[PEND]["horizon"]) == (2, 1, 200)


# --------------------------------------------------------------------------- solve
def test_solve_prints_gains_and_j_star(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["solve", PEND], capsys)
    assert code == 0
    for needle in ("K_0", "V_0", "eig(A + B K_0)", "J* = E[J_0(x_0)]", fmt(j_star())):
        assert needle in out, needle
    code, out, _ = run(["solve", "LinearPendulum-v0", "--json", "--env-kwargs", "horizon=40"], capsys)
    data = json.loads(out)
    problem = gym.make(PEND, horizon=40).unwrapped.problem  # type: ignore[attr-defined]
    assert data["env_id"] == PEND and data["horizon"] == 40 and (data["n"], data["m"]) == (2, 1)
    assert data["J_star"] == pytest.approx(j_star(horizon=40), rel=1e-12)
    np.testing.assert_allclose(data["K"], solve_lqr(problem).K[0], rtol=1e-12)
    assert max(abs(complex(*e) if isinstance(e, list) else e) for e in data["eigenvalues"]) == pytest.approx(
        data["spectral_radius"])


def test_solve_infinite_horizon(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["solve", PEND, "--infinite-horizon", "--env-kwargs", "horizon=10"], capsys)
    assert code == 0 and "K_∞" in out and "J* (optimum)" in out
    code, out, _ = run(["solve", PEND, "--infinite-horizon", "--method", "scipy", "--json",
                        "--env-kwargs", "horizon=10"], capsys)
    data = json.loads(out)
    assert data["spectral_radius"] < 1 and data["J"] >= data["J_star"] and data["method"] == "scipy"
    agent = LQRAgent.from_env(gym.make(PEND, horizon=10), infinite_horizon=True)
    assert data["J"] == pytest.approx(agent.expected_cost(), rel=1e-10)


def test_solve_errors_are_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    # a system that is not stabilisable: finite horizon fine, infinite horizon refused naming the mode
    kw = ["--env-kwargs", "A=[[2.0, 0], [0, 0.5]]", "B=[[0], [1]]", "Q=[[1, 0], [0, 1]]", "R=[[1]]", "horizon=5"]
    code, out, _ = run(["solve", "lqr_gym/LinearQuadratic-v0", *kw], capsys)
    assert code == 0 and "J*" in out
    code, _, err = run(["solve", "lqr_gym/LinearQuadratic-v0", "--infinite-horizon", *kw], capsys)
    assert_one_line_error(code, err, "not stabilisable", "λ=2")
    code, _, err = run(["solve", "lqr_gym/LinearPendulum-v0", "--method", "scipy"], capsys)
    assert_one_line_error(code, err, "method")
    if "lqr_gym/TimeVaryingPendulum-v0" in gym.registry:
        code, _, err = run(["solve", "lqr_gym/TimeVaryingPendulum-v0", "--infinite-horizon"], capsys)
        assert_one_line_error(code, err, "time-invariant")
    code, _, err = run(["solve", "CartPole-v1"], capsys)
    assert_one_line_error(code, err, "not a linear-quadratic task")


# --------------------------------------------------------------------------- evaluate
def test_evaluate_table_shows_j_star_ci_and_gap(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["evaluate", PEND, "--episodes", "20", "--seed", "0", "--env-kwargs", "horizon=30",
                        "--no-progress"], capsys)
    assert code == 0, out
    for needle in ("agent lqr", "20 episodes", "mean cost J", "95% CI", "optimum J*", fmt(j_star(horizon=30)),
                   "MC gap (J − J*)/J*", "gap (exact)", "inside the 95% CI"):
        assert needle in out, needle
    assert max(len(line) for line in out.splitlines()) <= 100  # fits a README / terminal


def test_evaluate_json_matches_the_library(capsys: pytest.CaptureFixture[str]) -> None:
    from lqr_gym.evaluation import evaluate

    code, out, _ = run(["evaluate", PEND, "--agent", "lqr-inf", "--episodes", "12", "--seed", "4", "--json",
                        "--costs", "--env-kwargs", "horizon=25"], capsys)
    assert code == 0
    data = json.loads(out)
    agent = LQRAgent.from_env(gym.make(PEND, horizon=25), infinite_horizon=True)
    ref = evaluate(agent, PEND, env_kwargs={"horizon": 25}, n_episodes=12, seed=4)
    assert data["agent"] == "lqr-inf" and data["n_episodes"] == 12 and data["seed"] == 4
    np.testing.assert_allclose(data["costs"], ref.costs, rtol=0, atol=0)
    assert data["mean_cost"] == pytest.approx(ref.mean_cost)
    assert data["j_star"] == pytest.approx(j_star(horizon=25), rel=1e-12)
    assert data["agent_expected_cost"] == pytest.approx(agent.expected_cost(), rel=1e-12)
    assert data["gap"]["gap"] == pytest.approx(ref.gap(data["j_star"]).value)
    assert data["j_star_in_ci"] is True
    assert data["evaluator"] == "batched"
    exact = ref.excess_gap(data["j_star"])
    assert data["exact_gap"] == (None if exact is None else pytest.approx(exact.to_dict()))
    # the reference path: SB3's evaluate_policy on the same per-episode seeds
    code, out, _ = run(["evaluate", PEND, "--agent", "lqr-inf", "--episodes", "12", "--seed", "4", "--json",
                        "--costs", "--env-kwargs", "horizon=25", "--evaluator", "sb3", "--n-envs", "3"], capsys)
    assert code == 0
    sb3 = json.loads(out)
    assert sb3["evaluator"] == "sb3" and sb3["costs"] == [round(c, 6) for c in data["costs"]]
    code, _, err = run(["evaluate", PEND, "--episodes", "4", "--n-envs", "2"], capsys)
    assert code != 0 and "--evaluator sb3" in err


def test_evaluate_a_saved_agent_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    agent = LQRAgent.from_env(gym.make(PEND, horizon=15))
    path = agent.save(tmp_path / "pendulum_lqr")
    code, out, _ = run(["evaluate", PEND, "--agent", str(path), "--episodes", "6", "--json",
                        "--env-kwargs", "horizon=15"], capsys)
    assert code == 0
    data = json.loads(out)
    assert data["agent"] == "pendulum_lqr.npz"
    assert data["agent_expected_cost"] == pytest.approx(agent.expected_cost(), rel=1e-12)
    # no suffix guessing (issue 11): the stem is refused, with the file it may have meant
    code, _, err = run(["evaluate", PEND, "--agent", str(tmp_path / "pendulum_lqr"), "--episodes", "6"], capsys)
    assert_one_line_error(code, err, "did you mean", "pendulum_lqr.npz")
    # the same file on an env with another horizon is refused with a clear message
    code, _, err = run(["evaluate", PEND, "--agent", str(path), "--episodes", "4"], capsys)
    assert_one_line_error(code, err, "horizon T=15")


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["evaluate", "lqr_gym/NoSuchTask-v0"], ("unknown env id",)),
        (["evaluate", "LinearPendulm-v0"], ("did you mean", PEND)),
        (["evaluate", PEND, "--agent", "ppo-from-nowhere"], ("unknown agent", "lqr, lqr-inf")),
        (["evaluate", PEND, "--agent", "missing.npz"], ("agent file not found",)),
        (["evaluate", PEND, "--env-kwargs", "horizon=[1,"], ("--env-kwargs", "horizon")),
        (["evaluate", PEND, "--env-kwargs", "bogus=1"], ("bad --env-kwargs", "bogus")),
        (["evaluate", PEND, "--env-kwargs", "horizon=0"], ("bad --env-kwargs", "horizon")),
        (["evaluate", PEND, "--env-kwargs", "horizon"], ("expected key=value",)),
        (["evaluate", PEND, "--episodes", "1"], ("--episodes",)),
        (["evaluate", PEND, "--episodes", "abc"], ("invalid int value",)),
        (["evaluate", "CartPole-v1", "--agent", "lqr"], ("needs a linear-quadratic task", "CartPole-v1")),
        (["solve"], ("ENV",)),
        (["frobnicate"], ("invalid choice",)),
    ],
    ids=["unknown-id", "typo", "unknown-agent", "missing-file", "bad-literal", "unknown-kwarg", "bad-value",
         "no-equals", "one-episode", "not-an-int", "nonlinear-task", "missing-env", "unknown-command"],
)
def test_bad_input_exits_2_with_one_line(argv: list[str], needles: tuple[str, ...],
                                         capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(argv, capsys)
    assert_one_line_error(code, err, *needles)
    assert out == ""


def test_corrupted_agent_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip at all")
    code, _, err = run(["evaluate", PEND, "--agent", str(bad)], capsys)
    assert_one_line_error(code, err, "path", "not an lqr_gym agent file")


# --------------------------------------------------------------------------- --env-kwargs
def test_env_kwargs_are_python_literals() -> None:
    parsed = parse_env_kwargs(["horizon=500", "noise=0.01", "A=[[1, 0.05], [0, 1]]", "offset=-0.5",
                               "flag=True", "x0=None", "name='abc'", "mode=human", "big=1e-3"])
    assert parsed == {"horizon": 500, "noise": 0.01, "A": [[1, 0.05], [0, 1]], "offset": -0.5, "flag": True,
                      "x0": None, "name": "abc", "mode": "human", "big": 1e-3}
    assert isinstance(parsed["horizon"], int)
    assert parse_env_kwargs([]) == {} and parse_env_kwargs(None) == {}
    for bad in (["a=1", "a=2"], ["1a=3"], ["noequals"], ["x=[1, 2"], ["x=1 + "]):
        with pytest.raises(CLIError):
            parse_env_kwargs(bad)


def test_env_kwargs_never_evaluate_code(tmp_path: Path) -> None:
    target = tmp_path / "pwned"
    for text in (f"x=__import__('pathlib').Path('{target}').touch()", f"x=open('{target}', 'w')",
                 "x=(lambda: 1)()", "x=[i for i in range(3)]"):
        with pytest.raises(CLIError, match="not a Python literal"):
            parse_env_kwargs([text])
    assert not target.exists()


# --------------------------------------------------------------------------- the installed command
def test_installed_command_runs(tmp_path: Path) -> None:
    if not LQR_GYM.exists():
        pytest.skip(f"{LQR_GYM} not installed")
    done = subprocess.run([str(LQR_GYM), "solve", PEND], capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert "J* = E[J_0(x_0)]" in done.stdout and fmt(j_star()) in done.stdout
    bad = subprocess.run([str(LQR_GYM), "solve", "NoSuchEnv-v0"], capture_output=True, text=True, timeout=120,
                         check=False)
    assert_one_line_error(bad.returncode, bad.stderr, "unknown env id")


@pytest.mark.parametrize(("env_id", "agent", "exact"), [
    ("lqr_gym/LinearTracking-v0", "tracking", True),
    ("lqr_gym/LinearTracking-v0", "lqr", True),
    ("lqr_gym/PendulumSwingUp-v0", "ilqr", False),
    ("lqr_gym/LinearPendulum-v0", "ilqr", True),
    ("lqr_gym/StochasticPendulum-v0", "ddp", True),
])
def test_evaluate_named_analytic_agents(env_id: str, agent: str, exact: bool,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    """Every analytic agent is reachable from the command line; on exact tasks it is the optimum."""
    code, out, _ = run(["evaluate", env_id, "--agent", agent, "--episodes", "4", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert data["agent"] == agent and data["n_episodes"] == 4
    if exact:
        assert data["agent_expected_cost"] == pytest.approx(data["j_star"], rel=1e-9)
    else:  # a nonlinear task: no J*, and the iLQR agent's expected cost has no closed form (not its plan's cost)
        assert data["j_star"] is None
        assert data["agent_expected_cost"] is None
