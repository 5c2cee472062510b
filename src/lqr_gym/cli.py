"""The ``lqr-gym`` command (entry point ``lqr_gym.cli:main``).

Subcommands live in :mod:`lqr_gym.commands`, one module each, listed in :data:`COMMANDS`; a module exposes
``add_parser(subparsers)`` which adds its parser and sets ``handler``. Adding a command is one line here.

User errors (unknown env id, bad ``--env-kwargs``, unknown agent, invalid values, a system that is not
stabilisable, ...) print ``lqr-gym: error: <message>`` on one line and exit with status 2 — no traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from types import ModuleType
from typing import NoReturn

from lqr_gym import __version__
from lqr_gym.commands import CLIError
from lqr_gym.commands import compare as _compare
from lqr_gym.commands import envs as _envs
from lqr_gym.commands import evaluate as _evaluate
from lqr_gym.commands import solve as _solve
from lqr_gym.commands import train as _train
from lqr_gym.errors import LQRGymError

__all__ = ["COMMANDS", "build_parser", "main"]

COMMANDS: list[ModuleType] = [_envs, _solve, _evaluate, _train, _compare]
"""Subcommand modules, in help order. Each has ``add_parser(subparsers)``."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``lqr-gym evaluate: error: ... (see --help)``), exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    """The full parser with every subcommand of :data:`COMMANDS`."""
    parser = _Parser(
        prog="lqr-gym",
        description="Gymnasium tasks with exactly known optima, and analytic LQR baselines to score RL "
        "agents against.",
    )
    parser.add_argument("--version", action="version", version=f"lqr-gym {__version__}")
    subparsers = parser.add_subparsers(title="commands", metavar="COMMAND", parser_class=_Parser)
    for module in COMMANDS:
        module.add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``lqr-gym`` with ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, argparse errors
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 2)
    handler = getattr(args, "handler", None)
    if handler is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(handler(args) or 0)
    except (CLIError, LQRGymError) as exc:
        message = " ".join(str(exc).split())
        print(f"lqr-gym: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lqr-gym: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and the like: stop quietly
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
