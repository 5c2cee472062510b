"""Every typed error survives being rebuilt from its message: ``type(e)(str(e))``, copy, pickle, ``gym.make``.

Gymnasium's ``make`` re-raises a constructor's ``TypeError`` as ``type(e)(f"{e} was raised from ...")``; before
the fix an :class:`~lqr_gym.errors.ArgumentTypeError` then died with "missing 1 required positional argument"
and the user never saw what was wrong. These tests go through the public entry points (``gym.make``, the
``lqr-gym`` command in-process and as an installed program), not only through direct construction.
"""

from __future__ import annotations

import copy
import pickle
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import lqr_gym  # noqa: F401  # registers the tasks
from lqr_gym import errors
from lqr_gym.agents import LQRAgent
from lqr_gym.cli import main

LQR_GYM = Path(sys.executable).with_name("lqr-gym")


def _error_classes() -> list[type[BaseException]]:
    """Every exception class lqr_gym.errors exports (new ones are picked up automatically)."""
    out = [getattr(errors, name) for name in errors.__all__]
    assert all(isinstance(c, type) and issubclass(c, BaseException) for c in out)
    return out


def _instance(cls: type[BaseException]) -> BaseException:
    """A representative instance, built the way lqr_gym raises that class."""
    if issubclass(cls, errors.NotStabilisableError):
        return cls("A, B", "system is not stabilisable", eigenvalue=1.5 + 0j, left_eigenvector=np.array([0.0, 1.0]))
    if issubclass(cls, (errors.InvalidArgumentError, errors.ArgumentTypeError)):
        return cls("horizon", "expected an integer, got '5'")
    return cls("the backward pass met a non-positive-definite Quu at t=3")


def _same(a: BaseException, b: BaseException) -> None:
    assert type(a) is type(b)
    assert str(a) == str(b)
    assert getattr(a, "argument", None) == getattr(b, "argument", None)


@pytest.mark.parametrize("cls", _error_classes(), ids=lambda c: c.__name__)
def test_rebuilt_from_its_message(cls: type[BaseException]) -> None:
    e = _instance(cls)
    rebuilt = type(e)(str(e))
    _same(e, rebuilt)
    # Gymnasium's re-raise appends text; the message is kept whole and the argument still found.
    longer = type(e)(f"{e} was raised from the environment creator for X-v0 with kwargs ({{}})")
    assert str(longer).startswith(str(e))
    assert getattr(longer, "argument", None) == getattr(e, "argument", None)


@pytest.mark.parametrize("cls", _error_classes(), ids=lambda c: c.__name__)
def test_copy_and_pickle_keep_message_and_attributes(cls: type[BaseException]) -> None:
    e = _instance(cls)
    for other in (copy.copy(e), copy.deepcopy(e), pickle.loads(pickle.dumps(e))):
        _same(e, other)
        if isinstance(e, errors.NotStabilisableError):
            assert isinstance(other, errors.NotStabilisableError)
            assert other.eigenvalue == e.eigenvalue
            np.testing.assert_array_equal(np.asarray(other.left_eigenvector), np.asarray(e.left_eigenvector))


def test_argument_errors_keep_their_parts() -> None:
    e = errors.ArgumentTypeError("observe_time", "expected a bool")
    assert (e.argument, str(e)) == ("observe_time", "observe_time: expected a bool")
    assert isinstance(e, TypeError) and isinstance(e, errors.LQRGymError)
    assert errors.InvalidArgumentError(argument="x", message="bad").argument == "x"
    # a message without an "argument: " prefix is kept as it is
    plain = errors.InvalidArgumentError("something odd happened")
    assert (plain.argument, str(plain)) == ("", "something odd happened")


# --------------------------------------------------------------------------- through gym.make
_B, _Q, _R = [[0.0], [1.0]], [[1.0, 0.0], [0.0, 1.0]], [[1.0]]
GYM_CASES: list[tuple[str, dict[str, Any], type[BaseException], str]] = [
    ("LinearPendulum-v0", {"horizon": "5"}, errors.ArgumentTypeError, "horizon"),
    ("LinearPendulum-v0", {"horizon": 2.5}, errors.ArgumentTypeError, "horizon"),
    ("LinearPendulum-v0", {"observe_time": "yes"}, errors.ArgumentTypeError, "observe_time"),
    ("LinearPendulum-v0", {"horizon": 0}, errors.InvalidArgumentError, "horizon"),
    ("LinearQuadratic-v0", {"A": "abc", "B": _B, "Q": _Q, "R": _R}, errors.ArgumentTypeError, "A"),
    ("LinearQuadratic-v0", {"A": True, "B": _B, "Q": _Q, "R": _R}, errors.ArgumentTypeError, "A"),
    ("LinearQuadratic-v0", {"A": [[1.0, np.nan], [0.0, 1.0]], "B": _B, "Q": _Q, "R": _R},
     errors.InvalidArgumentError, "A"),
    ("PendulumSwingUp-v0", {"horizon": "5"}, errors.ArgumentTypeError, "horizon"),
    ("PendulumSwingUp-v0", {"observe_time": "yes"}, errors.ArgumentTypeError, "observe_time"),
]


@pytest.mark.parametrize(("task", "kwargs", "cls", "argument"), GYM_CASES,
                         ids=[f"{t}-{next(iter(k))}={k[next(iter(k))]!r}" for t, k, _, _ in GYM_CASES])
def test_gym_make_keeps_the_typed_error(task: str, kwargs: dict[str, Any], cls: type[BaseException],
                                        argument: str) -> None:
    with pytest.raises(cls) as info:
        gym.make(f"lqr_gym/{task}", **kwargs)
    e = info.value
    assert isinstance(e, errors.LQRGymError)
    assert e.argument == argument  # type: ignore[attr-defined]
    assert str(e).startswith(f"{argument}: ")
    assert "missing 1 required positional argument" not in str(e)
    if e.__cause__ is not None:  # Gymnasium's re-raise: the original, intact, is the cause
        assert type(e.__cause__) is cls and str(e).startswith(str(e.__cause__))


def test_not_stabilisable_error_through_an_env() -> None:
    env = gym.make("lqr_gym/BrokenMotorPendulums-v0")
    with pytest.raises(errors.NotStabilisableError) as info:
        LQRAgent.from_env(env, infinite_horizon=True)
    e = info.value
    assert abs(e.eigenvalue) >= 1  # type: ignore[arg-type]
    again = pickle.loads(pickle.dumps(e))
    assert str(again) == str(e) and again.eigenvalue == e.eigenvalue and again.argument == e.argument


# --------------------------------------------------------------------------- through the CLI
CLI_CASES: list[tuple[list[str], str]] = [
    (["evaluate", "LinearPendulum-v0", "--env-kwargs", "horizon=abc"], "horizon: expected an integer, got 'abc'"),
    (["evaluate", "LinearPendulum-v0", "--env-kwargs", "horizon='5'"], "horizon: expected an integer, got '5'"),
    (["evaluate", "LinearPendulum-v0", "--env-kwargs", "observe_time=yes"], "observe_time: expected"),
    (["evaluate", "LinearPendulum-v0", "--env-kwargs", "horizon=0"], "horizon: must be >= 1"),
    (["solve", "LinearQuadratic-v0", "--env-kwargs", "A=abc", f"B={_B}", f"Q={_Q}", f"R={_R}"], "A: expected"),
    (["solve", "PendulumSwingUp-v0", "--env-kwargs", "observe_time=yes"], "observe_time: expected"),
    (["solve", "BrokenMotorPendulums-v0", "--infinite-horizon"], "not stabilisable"),
]


@pytest.mark.parametrize(("argv", "needle"), CLI_CASES, ids=[" ".join(a[:4]) for a, _ in CLI_CASES])
def test_cli_reports_the_typed_error(argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("lqr-gym: error: "), err
    assert needle in lines[0], err
    assert "missing 1 required positional argument" not in err and "Traceback" not in err
    # the CLI shows the constructor's own message, not Gymnasium's "was raised from the environment creator"
    assert "was raised from" not in err


def test_installed_command_reports_the_typed_error() -> None:
    if not LQR_GYM.exists():  # pragma: no cover - the venv always has it
        pytest.fail(f"the lqr-gym console script is not installed next to {sys.executable}")
    proc = subprocess.run([str(LQR_GYM), "evaluate", "LinearPendulum-v0", "--env-kwargs", "horizon=abc"],
                          capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 2, proc
    assert proc.stderr.strip() == "lqr-gym: error: bad --env-kwargs for lqr_gym/LinearPendulum-v0: horizon: " \
                                  "expected an integer, got 'abc'"


# --------------------------------------------------------------------------- CLI messages
@pytest.mark.parametrize(("task", "agent", "cause"), [
    ("TimeVaryingPendulum-v0", "ilqr", "TimeVaryingPendulum-v0 has time-varying dynamics"),
    ("TimeVaryingPendulum-v0", "ddp", "TimeVaryingPendulum-v0 has time-varying dynamics"),
    ("LinearPendulum-v0", "tracking", "no tracking reference"),
    ("LinearPendulum-v0", "replay", "no tracking reference"),
    ("PendulumTracking-v0", "lqr", "is a tracking task"),
])
def test_cli_says_why_an_agent_does_not_fit_the_task(task: str, agent: str, cause: str,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["evaluate", task, "--agent", agent, "-n", "2"])
    _, err = capsys.readouterr()
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert cause in err, err
    # the old message blamed a missing LQ problem (LinearPendulum has one) and asked for a linear task
    assert "has no LQ problem" not in err and "needs a linear-quadratic task" not in err


def test_help_shows_single_percent_signs(capsys: pytest.CaptureFixture[str]) -> None:
    for command in ("evaluate", "compare", "solve", "train", "envs"):
        assert main([command, "--help"]) == 0
        out, _ = capsys.readouterr()
        assert "%%" not in out, command
    main(["evaluate", "--help"])
    assert "95% Student-t CI" in " ".join(capsys.readouterr()[0].split())


@pytest.mark.parametrize("columns", ["80", "60"])
def test_huge_costs_keep_the_table_row_labels(tmp_path: Path, columns: str, capsys: pytest.CaptureFixture[str],
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    from lqr_gym.agents.base import LinearFeedbackAgent

    # u = +K x pushes the inverted pendulum over: costs ~1e29 and a gap of ~1e29 %
    path = LinearFeedbackAgent(np.array([[30.0, 3.0]]), action_dtype="float32").save(tmp_path / "bad")
    monkeypatch.setenv("COLUMNS", columns)
    code = main(["evaluate", "LinearPendulum-v0", "--agent", str(path), "-n", "3"])
    out, err = capsys.readouterr()
    assert code == 0, err
    for label in ("mean cost J", "optimum J*", "gap (J − J*)/J*"):
        assert label in out, out
    assert "…" not in out, out  # nothing truncated with an ellipsis
