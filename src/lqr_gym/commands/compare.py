"""``lqr-gym compare``: train RL baselines on a task and score them beside the analytic optimum.

With no arguments: ``LinearPendulum-v0``, the exact LQR optimum, the stationary LQR policy and PPO (one
seed, the zoo's budget), a table on stdout, ``results.json``/``results.csv``/``learning_curves.png`` in
``--out``. See :mod:`lqr_gym.rl.compare` for the results directory, resume and the backends.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from lqr_gym.errors import InvalidArgumentError

__all__ = ["add_parser", "main", "parse_env_kwargs", "parse_timesteps"]

NAME = "compare"


def parse_timesteps(text: str | None) -> int | None:
    """``"20000"``, ``"2e4"`` → 20000; ``None`` → ``None``.

    Raises
    ------
    InvalidArgumentError
        For a non-integer or non-positive value.
    """
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        raise InvalidArgumentError("timesteps", f"must be a positive integer, got {text!r}") from None
    if not value > 0 or value != int(value):
        raise InvalidArgumentError("timesteps", f"must be a positive integer, got {text!r}")
    return int(value)


def parse_env_kwargs(items: list[str] | None) -> dict[str, Any]:
    """``--env-kwargs`` as ``KEY=VALUE`` pairs (Python literals, the CLI's shared parser) or one JSON object.

    Raises
    ------
    InvalidArgumentError
        For unreadable JSON or a bad pair.
    """
    from lqr_gym.commands import CLIError
    from lqr_gym.commands import parse_env_kwargs as parse_pairs

    if not items:
        return {}
    if len(items) == 1 and items[0].lstrip().startswith("{"):
        try:
            value = json.loads(items[0])
        except json.JSONDecodeError as exc:
            raise InvalidArgumentError("env_kwargs", f"not a JSON object: {exc}") from None
        if not isinstance(value, dict):
            raise InvalidArgumentError("env_kwargs", "must be a JSON object")
        return value
    try:
        return parse_pairs(items)
    except CLIError as exc:
        raise InvalidArgumentError("env_kwargs", str(exc).removeprefix("--env-kwargs: ")) from None


def _split(values: list[str] | None) -> list[str]:
    out: list[str] = []
    for v in values or []:
        out.extend(p.strip() for p in v.split(",") if p.strip())
    return out


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``compare`` on the CLI's subparsers."""
    from lqr_gym.agents.registry import NAMED_AGENTS
    from lqr_gym.rl.zoo import ALGORITHMS

    analytic = ", ".join(NAMED_AGENTS)
    p: argparse.ArgumentParser = subparsers.add_parser(
        NAME,
        help="train RL baselines and compare them with the analytic optimum (gap table)",
        description=(
            "Train RL baselines (stable-baselines3 / sb3-contrib) on lqr_gym tasks and score them with SB3's "
            "evaluate_policy beside the analytic agents on the same seeds and initial states. Prints the "
            "gap table (gap = (J - J*)/J*) and writes results.json, results.csv, results.md and "
            "learning_curves.png (and sample_efficiency.png on tasks with an exact optimum) to --out. The "
            f"analytic agents ({analytic}: lqr_gym.agents.registry) run on the tasks they apply to. An "
            "interrupted run resumes: rerun the same command. One run at a time per --out (a second one is "
            "refused while the first holds OUT/.lock)."
        ),
    )
    p.add_argument("--env", action="append", metavar="ID",
                   help="task id(s), repeatable or comma-separated (default: LinearPendulum-v0)")
    p.add_argument("--env-kwargs", nargs="+", metavar="KEY=VALUE",
                   help="task keyword arguments (Python literals, e.g. horizon=500) or one JSON object")
    p.add_argument("--algos", default="ppo", metavar="A,B",
                   help=f"RL algorithms: {','.join(ALGORITHMS)} (comma-separated; 'none' for analytic only)")
    p.add_argument("--timesteps", metavar="N", help="training budget per run (default: the zoo's n_timesteps)")
    p.add_argument("--seeds", default="1", metavar="N|S1,S2",
                   help="number of training seeds (0..N-1) or a comma-separated list (default 1)")
    p.add_argument("--episodes", type=int, default=500, metavar="N",
                   help="evaluation episodes per agent (default 500: episode costs are ~chi-square, so 100 "
                        "episodes leave ~±25%% Monte Carlo error on J; the paired gap removes most of it)")
    p.add_argument("--out", default="results/compare", metavar="DIR",
                   help="results directory (default results/compare); reused to resume")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    p.add_argument("--ray-address", metavar="ADDR",
                   help="run each unit as a Ray task on this cluster ('local' starts one)")
    p.add_argument("--tensorboard", nargs="?", const="", default=None, metavar="DIR",
                   help="write SB3 TensorBoard logs (default DIR: OUT/tensorboard)")
    p.add_argument("--zoo", metavar="DIR", help="hyperparameter directory (default: the repository's agents/)")
    p.add_argument("--hyperparams", nargs="+", metavar="KEY=VALUE",
                   help="override zoo hyperparameters for every algorithm")
    p.add_argument("--eval-seed", type=int, default=None, metavar="S",
                   help="seed of the evaluation episodes shared by all agents (>= 0)")
    p.add_argument("--evaluator", choices=("batched", "sb3"), default="batched",
                   help="batched: all episodes in one native vector env (default); sb3: stable-baselines3's "
                        "evaluate_policy, the reference path (same seeds, same per-episode costs)")
    p.add_argument("--curve-points", type=int, default=10, metavar="N",
                   help="learning-curve evaluations per run (default 10)")
    p.add_argument("--curve-episodes", type=int, default=20, metavar="N",
                   help="episodes per learning-curve evaluation (default 20)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(handler=main)
    return p


def build_config(args: argparse.Namespace) -> Any:
    """The :class:`~lqr_gym.rl.compare.CompareConfig` of parsed arguments."""
    from pathlib import Path

    from lqr_gym.rl.compare import DEFAULT_EVAL_SEED, CompareConfig, parse_seeds
    from lqr_gym.rl.zoo import parse_hyperparam_overrides

    algos = [a.lower() for a in _split([args.algos])]
    if algos in (["none"], []):
        algos = []
    tasks = _split(args.env) or ["LinearPendulum-v0"]
    tensorboard = None
    if args.tensorboard is not None:
        tensorboard = args.tensorboard or str(Path(args.out) / "tensorboard")
    return CompareConfig(
        tasks=tasks,
        algos=algos,
        seeds=parse_seeds(args.seeds),
        timesteps=parse_timesteps(args.timesteps),
        episodes=args.episodes,
        out=args.out,
        jobs=args.jobs,
        ray_address=args.ray_address,
        tensorboard=tensorboard,
        env_kwargs=parse_env_kwargs(args.env_kwargs),
        hyperparams=parse_hyperparam_overrides(args.hyperparams),
        zoo_dir=args.zoo,
        eval_seed=DEFAULT_EVAL_SEED if args.eval_seed is None else args.eval_seed,
        evaluator=args.evaluator,
        curve_points=args.curve_points,
        curve_episodes=args.curve_episodes,
    )


def error_line(command: str, exc: BaseException) -> str:
    """One-line message for a refused input: ``lqr-gym compare: error: --timesteps: must be ...``."""
    text = " ".join(str(exc).split())
    argument = getattr(exc, "argument", None)
    if isinstance(argument, str) and argument.isidentifier() and text.startswith(f"{argument}: "):
        text = f"--{argument.replace('_', '-')}: {text[len(argument) + 2:]}"
    return f"lqr-gym {command}: error: {text}"


def main(args: argparse.Namespace) -> int:
    """Run the comparison; exit code 0 (done), 1 (some unit failed), 2 (bad arguments), 130 (interrupted)."""
    from lqr_gym.rl.compare import run_compare

    try:
        config = build_config(args)
        run = run_compare(config, progress=not args.no_progress)
    except InvalidArgumentError as exc:
        print(error_line(NAME, exc), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"lqr-gym {NAME}: interrupted; finished units are saved in {args.out} — rerun to resume",
              file=sys.stderr)
        return 130
    return 1 if run.failed else 0
