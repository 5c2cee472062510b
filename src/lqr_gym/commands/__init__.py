"""Subcommands of the ``lqr-gym`` command and the helpers they share.

Each subcommand is a module here exposing ``add_parser(subparsers) -> argparse.ArgumentParser``, which adds
its parser and sets ``handler=<function(args) -> int>`` with ``set_defaults``; :mod:`lqr_gym.cli` lists the
modules. A handler reports a user error by raising :class:`CLIError` (or any
:class:`~lqr_gym.errors.LQRGymError`): ``main`` prints it as one line and exits with status 2.

Shared helpers: :func:`add_env_arguments` / :func:`make_env` (``ENV`` and ``--env-kwargs k=v ...``,
values parsed by :func:`parse_env_kwargs` with :func:`ast.literal_eval`, never ``eval``),
:func:`lq_problem`, :func:`console` and the number formatters used by every table.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import os
import re
import sys
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike

from lqr_gym.errors import LQRGymError
from lqr_gym.problems import LQProblem

__all__ = [
    "CLIError",
    "add_env_arguments",
    "console",
    "fmt",
    "fmt_complex",
    "fmt_matrix",
    "fmt_pct",
    "lq_problem",
    "make_env",
    "parse_env_kwargs",
    "resolve_env_id",
]

NAMESPACE = "lqr_gym"
_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_JSON_BOOLS = {"true": True, "false": False}
_BAREWORD = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")


class CLIError(Exception):
    """A user error: printed as ``lqr-gym: error: <message>`` and exit status 2 (no traceback)."""


# --------------------------------------------------------------------------- --env-kwargs
def parse_env_kwargs(pairs: Sequence[str] | None) -> dict[str, Any]:
    """Parse ``["horizon=500", "noise_cov=[[0.01, 0], [0, 0.01]]", ...]`` into a dict.

    Values are Python literals read with :func:`ast.literal_eval` (ints, floats, ``True``/``None``, strings,
    nested lists for matrices) — never ``eval``. JSON's bare ``true``/``false`` are the bools (as in
    ``observe_reference=true``); any other bare word that is not a literal (``render_mode=human``) is taken
    as a string.

    Raises
    ------
    CLIError
        A pair without ``=``, a key that is not an identifier, a repeated key, or a value that is neither a
        literal nor a bare word.
    """
    out: dict[str, Any] = {}
    for pair in pairs or ():
        key, sep, text = pair.partition("=")
        key = key.strip()
        if not sep:
            raise CLIError(f"--env-kwargs: expected key=value, got {pair!r}")
        if not _KEY.match(key):
            raise CLIError(f"--env-kwargs: {key!r} is not a valid keyword name (in {pair!r})")
        if key in out:
            raise CLIError(f"--env-kwargs: {key!r} given twice")
        text = text.strip()
        try:
            value = ast.literal_eval(text)
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
            if _BAREWORD.match(text):
                value = _JSON_BOOLS.get(text, text)
            else:
                raise CLIError(
                    f"--env-kwargs: cannot read the value of {key!r}: {text!r} is not a Python literal "
                    "(use numbers, True/False/None, 'strings' or lists such as [[1, 0.05], [0, 1]])"
                ) from None
        out[key] = value
    return out


def add_env_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the positional ``ENV`` and ``--env-kwargs k=v ...`` arguments."""
    parser.add_argument("env", metavar="ENV",
                        help="task id, e.g. lqr_gym/LinearPendulum-v0 (the lqr_gym/ prefix may be omitted)")
    parser.add_argument(
        "--env-kwargs", nargs="+", default=[], metavar="KEY=VALUE",
        help="keyword arguments for the env, values as Python literals: horizon=500 "
             "'noise_cov=[[0.01, 0], [0, 0.01]]'",
    )


# --------------------------------------------------------------------------- envs
def _lqr_gym_ids() -> list[str]:
    return sorted(env_id for env_id in gym.registry if env_id.startswith(NAMESPACE + "/"))


def resolve_env_id(name: str) -> str:
    """The registered id for ``name`` (``LinearPendulum-v0`` → ``lqr_gym/LinearPendulum-v0``).

    Raises
    ------
    CLIError
        Unknown id (with close matches).
    """
    import lqr_gym  # noqa: F401  # registers the namespace

    if name in gym.registry:
        return name
    candidate = f"{NAMESPACE}/{name}"
    if "/" not in name and candidate in gym.registry:
        return candidate
    full = name if "/" in name else candidate
    known = _lqr_gym_ids()
    close = difflib.get_close_matches(full, known, n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(close)}?" if close else "; run `lqr-gym envs` for the list"
    raise CLIError(f"unknown env id {name!r}{hint}")


def make_env(name: str, env_kwargs: dict[str, Any]) -> tuple[str, gym.Env[Any, Any]]:
    """``(resolved_id, gym.make(resolved_id, **env_kwargs))`` with user errors turned into :class:`CLIError`."""
    env_id = resolve_env_id(name)
    try:
        env = gym.make(env_id, **env_kwargs)
    except (LQRGymError, TypeError) as exc:
        # Gymnasium re-raises a constructor's TypeError with "... was raised from the environment creator
        # for <id> with kwargs (...)" appended; the original (its __cause__) says it without the noise.
        cause = exc.__cause__ if isinstance(exc.__cause__, LQRGymError) else exc
        raise CLIError(f"bad --env-kwargs for {env_id}: {cause}") from None
    except (ValueError, gym.error.Error) as exc:
        raise CLIError(f"cannot make {env_id}: {exc}") from None
    return env_id, env


def lq_problem(env: gym.Env[Any, Any], env_id: str) -> LQProblem:
    """``env.unwrapped.problem`` or a :class:`CLIError` saying the task has no LQ problem."""
    problem = getattr(env.unwrapped, "problem", None)
    if not isinstance(problem, LQProblem):
        raise CLIError(f"{env_id} is not a linear-quadratic task (no env.unwrapped.problem): it has no exact "
                       "LQR solution")
    return problem


# --------------------------------------------------------------------------- output
class _Out:
    """A rich console on the current stdout whose piped output has no trailing spaces (README-friendly)."""

    def __init__(self) -> None:
        from rich.console import Console

        # Piped output (a file, `less`, the README) has no terminal width: rich would fall back to 80 columns
        # and elide the wide tables' cells with "…"; give it room unless the user set COLUMNS.
        piped = not sys.stdout.isatty() and "COLUMNS" not in os.environ
        self._console = Console(file=sys.stdout, highlight=False, soft_wrap=False, width=160 if piped else None)

    def print(self, *objects: Any, **kwargs: Any) -> None:
        c = self._console
        if objects and all(isinstance(o, str) for o in objects):
            # prose wraps at 100 columns whatever the console width (wide tables keep their room)
            kwargs.setdefault("width", min(c.width, 100))
        if c.is_terminal:
            c.print(*objects, **kwargs)
            return
        with c.capture() as cap:
            c.print(*objects, **kwargs)
        sys.stdout.write("".join(line.rstrip() + "\n" for line in cap.get().splitlines()))


def console() -> Any:
    """The output console for tables and notes (``.print`` like rich's), on the *current* stdout."""
    return _Out()


def fmt(x: float, digits: int = 5) -> str:
    """``x`` with ``digits`` significant digits, without exponent for moderate magnitudes."""
    x = float(x)
    if not np.isfinite(x):
        return str(x)
    if x == 0.0:
        return "0"
    mag = abs(x)
    if 1e-4 <= mag < 10 ** (digits + 2):
        decimals = max(0, digits - 1 - int(np.floor(np.log10(mag))))
        return f"{x:.{decimals}f}"
    return f"{x:.{digits - 1}e}"


def fmt_pct(x: float) -> str:
    """A signed percentage: ``+1.23%`` (``+1.235e+07%`` beyond a million percent, so it stays short)."""
    pct = 100.0 * float(x)
    return f"{pct:+.3e}%" if np.isfinite(pct) and abs(pct) >= 1e6 else f"{pct:+.2f}%"


def fmt_matrix(M: ArrayLike, digits: int = 5) -> str:
    """A small matrix as right-aligned rows ``[a  b]``, one line per row, ``digits`` significant digits."""
    arr = np.atleast_2d(np.asarray(M))
    cells = [[_fmt_entry(v, digits) for v in row] for row in arr]
    widths = [max(len(row[j]) for row in cells) for j in range(arr.shape[1])]
    return "\n".join("[" + "  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) + "]" for row in cells)


def fmt_complex(v: complex | float, digits: int = 5) -> str:
    """A real or complex number (``0.9+0.1j``) with ``digits`` significant digits."""
    return _fmt_entry(v, digits)


def _fmt_entry(v: Any, digits: int) -> str:
    re_, im = float(np.real(v)), float(np.imag(v))
    if abs(im) > 1e-12:
        return f"{re_:.{digits}g}{'+' if im >= 0 else '-'}{abs(im):.{digits}g}j"
    return f"{re_:.{digits}g}"
