"""``lqr-gym train ENV --algo A``: train one SB3 model with the zoo's hyperparameters and save it as a zip.

The zip is self-contained (observation-normalisation statistics inside, see
:func:`lqr_gym.rl.training.save_model`); score it beside ``J*`` with
``lqr-gym evaluate ENV --agent PATH.zip``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from lqr_gym.errors import InvalidArgumentError

__all__ = ["add_parser", "main"]

NAME = "train"


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``train`` on the CLI's subparsers."""
    from lqr_gym.commands import add_env_arguments

    p: argparse.ArgumentParser = subparsers.add_parser(
        NAME,
        help="train an RL baseline (SB3 / sb3-contrib) with the zoo's hyperparameters; save a zip",
        description=(
            "Train ppo, a2c, sac, td3 or ars on an lqr_gym task with the hyperparameters of the agent zoo "
            "(agents/<algo>.yml, rl-zoo3 format) and save an SB3 zip. Evaluate it with "
            "`lqr-gym evaluate ENV --agent PATH.zip`."
        ),
    )
    add_env_arguments(p)
    p.add_argument("--algo", required=True, metavar="A", help="ppo, a2c, sac, td3 or ars")
    p.add_argument("--timesteps", metavar="N", help="training budget (default: the zoo's n_timesteps)")
    p.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    p.add_argument("--out", metavar="PATH.zip",
                   help="where to save the model (default: models/<task>_<algo>_seed<seed>.zip)")
    p.add_argument("--zoo", metavar="DIR", help="hyperparameter directory (default: the repository's agents/)")
    p.add_argument("--hyperparams", nargs="+", metavar="KEY=VALUE", help="override zoo hyperparameters")
    p.add_argument("--episodes", type=int, default=20, metavar="N",
                   help="episodes of the evaluation at the start and end of training (default 20)")
    p.add_argument("--tensorboard", metavar="DIR", help="write SB3 TensorBoard logs to DIR")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=main)
    return p


def main(args: argparse.Namespace) -> int:
    """Train, save, print where; exit 2 with one line on a bad argument."""
    from lqr_gym.commands.compare import error_line, parse_env_kwargs, parse_timesteps

    try:
        return _train(args, parse_env_kwargs(args.env_kwargs), parse_timesteps(args.timesteps))
    except InvalidArgumentError as exc:
        print(error_line(NAME, exc), file=sys.stderr)
        return 2


def _train(args: argparse.Namespace, env_kwargs: dict[str, Any], timesteps: int | None) -> int:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from lqr_gym.rl.compare import atomic_write_bytes, resolve_task, task_slug
    from lqr_gym.rl.training import EvalProtocol, save_model, train_model
    from lqr_gym.rl.zoo import load_zoo_entry, parse_hyperparam_overrides

    env_id = resolve_task(args.env)
    if args.seed < 0:
        raise InvalidArgumentError("seed", f"must be >= 0, got {args.seed}")
    if args.episodes < 2:
        raise InvalidArgumentError("episodes", f"must be >= 2, got {args.episodes}")
    overrides = parse_hyperparam_overrides(args.hyperparams)
    if timesteps is not None:
        overrides["n_timesteps"] = timesteps
    entry = load_zoo_entry(args.algo.lower(), env_id, zoo_dir=args.zoo, overrides=overrides)
    out = Path(args.out) if args.out else Path("models") / f"{task_slug(env_id)}_{entry.algo}_seed{args.seed}.zip"
    if out.suffix != ".zip":
        out = out.with_name(out.name + ".zip")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidArgumentError("out", f"cannot write to {out.parent}: {exc.strerror or exc}") from None
    protocol = EvalProtocol(env_id, env_kwargs, args.episodes)
    console = Console(stderr=True)
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=console, disable=args.no_progress) as progress:
        bar = progress.add_task(f"{entry.algo} on {env_id}", total=entry.n_timesteps)

        def report(phase: str, done: int, total: int) -> None:
            progress.update(bar, completed=done, total=total, description=f"{entry.algo} on {env_id} [{phase}]")

        trained = train_model(entry, seed=args.seed, protocol=protocol, curve_points=1,
                              curve_episodes=args.episodes, tensorboard_log=args.tensorboard, reporter=report)
    import io

    buf = io.BytesIO()
    save_model(trained.model, buf)
    atomic_write_bytes(out, buf.getvalue())
    first, last = trained.curve[0], trained.curve[-1]
    print(f"trained {entry.algo} on {env_id}: {trained.timesteps:,} steps in {trained.train_wall_time:.1f} s "
          f"(hyperparameters: {entry.source})")
    print(f"cost over {args.episodes} evaluation episodes: {first.mean_cost:.6g} untrained -> "
          f"{last.mean_cost:.6g} trained")
    if trained.selection is not None:
        sel = trained.selection
        print(f"kept the checkpoint at {sel['selected_timesteps']:,} steps (KeepBest: best of the scores on "
              f"{sel['selection_episodes_per_score']} held-out selection episodes; {sel['selection_env_steps']:,} "
              "selection env steps besides the budget)")
    print(f"saved {out}; score it beside J* with: lqr-gym evaluate {env_id} --agent {out}")
    return 0
