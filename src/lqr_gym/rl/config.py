"""What a comparison is: :class:`CompareConfig`, its up-front validation, the unit plan and seed parsing.

:func:`validate_config` refuses, before any work starts and with a typed error naming the flag, everything
that would otherwise fail unit by unit at run time: unknown tasks or algorithms, bad counts, a negative
evaluation seed, ``--env-kwargs`` the task does not take (one env is built and reset per task), and
hyperparameters the algorithm's constructor does not take or of the wrong type (checked by
:func:`plan_units` against the constructor's signature and annotations).
"""

from __future__ import annotations

import inspect
import os
import tempfile
import types
import typing
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl.tasks import analytic_agents_for, resolve_task, task_slug
from lqr_gym.rl.units import DEFAULT_EVAL_SEED, UnitSpec
from lqr_gym.rl.zoo import ALGORITHMS, ZooEntry, algorithm_class, default_zoo_dir, load_zoo_entry, model_kwargs

__all__ = [
    "CompareConfig",
    "check_hyperparams",
    "cost_estimate",
    "parse_seeds",
    "plan_units",
    "task_env_kwargs",
    "validate_config",
]


@dataclass
class CompareConfig:
    """Everything ``lqr-gym compare`` takes (see ``lqr-gym compare --help``).

    Attributes
    ----------
    tasks
        Task ids (``LinearPendulum-v0`` or ``lqr_gym/LinearPendulum-v0``).
    algos
        RL algorithms (subset of :data:`~lqr_gym.rl.zoo.ALGORITHMS`); may be empty (analytic agents only).
    seeds
        Training seeds.
    timesteps
        Training budget overriding the zoo's ``n_timesteps`` (``None``: the zoo's).
    episodes
        Evaluation episodes per agent.
    out
        Results directory.
    jobs
        Worker processes (1: in-process).
    ray_address
        Run units as Ray tasks on this cluster (``"local"`` starts one; an already initialised Ray is used
        as it is).
    tensorboard
        TensorBoard log directory (``None``: no logs).
    env_kwargs, hyperparams
        Task keyword arguments; zoo overrides applied to every algorithm.
    zoo_dir
        Zoo directory (default: the repository's ``agents/``).
    eval_seed
        Seed of the evaluation episodes (``>= 0``).
    evaluator
        ``"batched"`` (one native vector env, default) or ``"sb3"`` (SB3's ``evaluate_policy``, the reference).
    curve_points, curve_episodes
        Learning-curve points after ``t = 0`` and episodes per point.
    analytic
        Include the analytic agents (the reference needs them).
    task_algos
        Per-task algorithm lists replacing ``algos`` for those tasks (keys as given in ``tasks``).
    task_env_kwargs
        Per-task keyword arguments merged over ``env_kwargs`` (e.g. ``observe_time=True`` on a tracking
        task, so that a stationary learned policy can represent the time-varying optimum).
    resume
        Reuse finished units found in ``out`` (``False``: redo and overwrite them).
    """

    tasks: Sequence[str] = ("LinearPendulum-v0",)
    algos: Sequence[str] = ("ppo",)
    seeds: Sequence[int] = (0,)
    timesteps: int | None = None
    episodes: int = 500
    out: str | os.PathLike[str] = "results/compare"
    jobs: int = 1
    ray_address: str | None = None
    tensorboard: str | None = None
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    hyperparams: Mapping[str, Any] = field(default_factory=dict)
    zoo_dir: str | os.PathLike[str] | None = None
    eval_seed: int = DEFAULT_EVAL_SEED
    evaluator: str = "batched"
    curve_points: int = 10
    curve_episodes: int = 20
    analytic: bool = True
    task_algos: Mapping[str, Sequence[str]] = field(default_factory=dict)
    task_env_kwargs: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    resume: bool = True


def task_env_kwargs(config: CompareConfig, given: str, task: str) -> dict[str, Any]:
    """``env_kwargs`` with the per-task ones of ``given`` (the name as given) or ``task`` (the id) merged over."""
    per_task = config.task_env_kwargs.get(given, config.task_env_kwargs.get(task, {}))
    return {**config.env_kwargs, **per_task}


def _check_out_dir(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out, prefix=".write-test.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise InvalidArgumentError("out", f"cannot write to {out}: {reason}") from None


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _check_env_kwargs(task: str, kwargs: Mapping[str, Any], seed: int) -> None:
    """Build and reset one env of ``task`` with ``kwargs``; any failure names ``--env-kwargs``."""
    import gymnasium as gym

    try:
        env = gym.make(task, **dict(kwargs))
    except Exception as exc:
        raise InvalidArgumentError(
            "env_kwargs", f"{task} does not accept {dict(kwargs)!r}: {type(exc).__name__}: {exc}"
        ) from None
    try:
        env.reset(seed=seed)
    except Exception as exc:
        raise InvalidArgumentError(
            "env_kwargs", f"{task} with {dict(kwargs)!r} cannot be reset: {type(exc).__name__}: {exc}"
        ) from None
    finally:
        env.close()


def _check_counts(config: CompareConfig) -> None:
    if config.timesteps is not None and (not _is_int(config.timesteps) or config.timesteps <= 0):
        raise InvalidArgumentError("timesteps", f"must be a positive integer, got {config.timesteps!r}")
    for name, minimum, why in (("episodes", 2, " for a confidence interval"), ("jobs", 1, ""),
                               ("curve_points", 1, ""), ("curve_episodes", 2, "")):
        value = getattr(config, name)
        if not _is_int(value) or value < minimum:
            raise InvalidArgumentError(name, f"must be an integer >= {minimum}{why}, got {value!r}")
    if not _is_int(config.eval_seed) or config.eval_seed < 0:
        raise InvalidArgumentError("eval_seed", f"must be an integer >= 0, got {config.eval_seed!r}")


def _check_seeds(config: CompareConfig, has_algos: bool) -> None:
    seeds = list(config.seeds)
    if has_algos and not seeds:
        raise InvalidArgumentError("seeds", "at least one seed is needed")
    if not all(_is_int(s) for s in seeds):
        raise InvalidArgumentError("seeds", f"seeds must be integers, got {seeds}")
    if len(set(seeds)) != len(seeds):
        raise InvalidArgumentError("seeds", f"seeds must be distinct, got {seeds}")
    if any(s < 0 for s in seeds):
        raise InvalidArgumentError("seeds", f"seeds must be >= 0, got {seeds}")


def validate_config(config: CompareConfig) -> tuple[list[str], Path]:
    """Check ``config`` before any work starts; return the resolved task ids and the results directory.

    Raises
    ------
    InvalidArgumentError
        Unknown task or algorithm, non-positive timesteps / episodes / jobs, no seeds, duplicate or negative
        seeds, a negative evaluation seed, env keyword arguments a task refuses, an unwritable results
        directory. (Hyperparameters are checked by :func:`plan_units`.)
    """
    if not config.tasks:
        raise InvalidArgumentError("env", "no task given")
    tasks = [resolve_task(t) for t in config.tasks]
    all_algos = list(config.algos) + [a for v in config.task_algos.values() for a in v]
    for algo in all_algos:
        if algo not in ALGORITHMS:
            raise InvalidArgumentError(
                "algos", f"unknown algorithm {algo!r}; choose from {', '.join(ALGORITHMS)}"
            )
    _check_counts(config)
    _check_seeds(config, bool(all_algos))
    from lqr_gym.evaluation import EVALUATORS

    if config.evaluator not in EVALUATORS:
        raise InvalidArgumentError(
            "evaluator", f"must be one of {', '.join(EVALUATORS)}, got {config.evaluator!r}"
        )
    if config.tensorboard is not None:
        import importlib.util

        if importlib.util.find_spec("tensorboard") is None:
            raise InvalidArgumentError("tensorboard", "TensorBoard logs need `pip install tensorboard`")
    for given, task in zip(config.tasks, tasks, strict=True):
        _check_env_kwargs(task, task_env_kwargs(config, given, task), config.eval_seed)
    out = Path(config.out)
    _check_out_dir(out)
    return tasks, out


# --------------------------------------------------------------------------- hyperparameters
def _conforms(value: Any, hint: Any) -> bool:
    """Whether ``value`` fits the annotation ``hint`` (shallow; unknown annotations accept anything)."""
    if hint is inspect.Parameter.empty or hint is Any or isinstance(hint, (str, typing.ForwardRef)):
        return True
    origin = typing.get_origin(hint)
    if origin is typing.Union or origin is types.UnionType:
        return any(_conforms(value, a) for a in typing.get_args(hint))
    if hint is None or hint is type(None):
        return value is None
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return _is_int(value)
    if hint is float:
        return _is_int(value) or isinstance(value, float)
    if origin is not None:
        if origin is Callable or origin is typing.Callable or origin.__name__ == "Callable":
            return callable(value)
        if origin is type:
            return isinstance(value, type)
        return isinstance(value, origin) if isinstance(origin, type) else True
    if isinstance(hint, type):
        return isinstance(value, hint)
    return True


def check_hyperparams(entry: ZooEntry, n_actions: int, overridden: Iterable[str] = ()) -> None:
    """Check ``entry``'s hyperparameters against its algorithm's constructor: names, readability and types.

    Parameters
    ----------
    entry
        The zoo entry with overrides applied.
    n_actions
        Action dimension of the task (for action noise).
    overridden
        Keys given by ``--hyperparams`` (errors on them name that flag; the others name ``--zoo``).

    Raises
    ------
    InvalidArgumentError
        For an unknown key, an unreadable value or a value whose type the constructor's annotation refuses.
    """
    over = set(overridden)

    def where(key: str | None) -> str:
        return "hyperparams" if key in over else "zoo"

    try:
        kwargs = model_kwargs(entry, n_actions)
    except InvalidArgumentError as exc:  # unknown key (argument "zoo") or unreadable value (argument = the key)
        blamed = getattr(exc, "argument", None) in over or any(k in str(exc) for k in over)
        raise InvalidArgumentError("hyperparams" if blamed else "zoo", f"{entry.algo}: {exc}") from None
    params = inspect.signature(algorithm_class(entry.algo).__init__).parameters
    for key, value in kwargs.items():
        hint = params[key].annotation if key in params else inspect.Parameter.empty
        if not _conforms(value, hint):
            shown = getattr(hint, "__name__", None) or str(hint)
            raise InvalidArgumentError(
                where(key), f"{entry.algo}: {key}={entry.hyperparams.get(key, value)!r} is not {shown} "
                f"({entry.source})"
            )
    n_envs = entry.hyperparams.get("n_envs", 1)
    if not _is_int(n_envs) or n_envs < 1:
        raise InvalidArgumentError(where("n_envs"), f"{entry.algo}: n_envs must be a positive integer, got {n_envs!r}")
    try:
        entry.normalize_kwargs()
        _ = entry.train_env_kwargs
    except (ValueError, TypeError) as exc:
        key = getattr(exc, "argument", "normalize")
        raise InvalidArgumentError(where(key), f"{entry.algo}: {exc}") from None


def _n_actions(task: str, env_kwargs: Mapping[str, Any]) -> int:
    import gymnasium as gym
    import numpy as np

    env = gym.make(task, **dict(env_kwargs))
    try:
        return int(np.prod(env.action_space.shape or ()))
    finally:
        env.close()


# --------------------------------------------------------------------------- plan
def plan_units(config: CompareConfig, tasks: Sequence[str], out: Path) -> list[UnitSpec]:
    """Every unit of ``config``: the analytic agents of each task, then (algorithm, seed) per task.

    Zoo entries are read and checked here (:func:`check_hyperparams`), so a missing entry or a bad
    hyperparameter fails before any training.
    """
    overrides = dict(config.hyperparams)
    if config.timesteps is not None:
        overrides["n_timesteps"] = config.timesteps
    tb_root = None if config.tensorboard is None else Path(config.tensorboard)
    units: list[UnitSpec] = []
    zoo_dir = config.zoo_dir if config.zoo_dir is not None else default_zoo_dir()
    for given, task in zip(config.tasks, tasks, strict=True):
        algos = config.task_algos.get(given, config.task_algos.get(task, config.algos))
        env_kwargs = task_env_kwargs(config, given, task)
        common: dict[str, Any] = {
            "env_kwargs": env_kwargs, "episodes": config.episodes, "eval_seed": config.eval_seed,
            "evaluator": config.evaluator,
        }
        if config.analytic:
            units.extend(UnitSpec(task, name, None, **common, curve_episodes=config.curve_episodes)
                         for name in analytic_agents_for(task))
        n_actions = _n_actions(task, env_kwargs) if algos else 0
        for algo in algos:
            entry = load_zoo_entry(algo, task, zoo_dir=zoo_dir, overrides=overrides)
            check_hyperparams(entry, n_actions, overridden=config.hyperparams)
            for seed in config.seeds:
                tb = None if tb_root is None else str(tb_root / task_slug(task))
                units.append(UnitSpec(
                    task, algo, int(seed), **common, hyperparams=dict(entry.hyperparams),
                    zoo_source=entry.source, curve_points=config.curve_points,
                    curve_episodes=config.curve_episodes, tensorboard=tb,
                ))
    return units


def cost_estimate(spec: UnitSpec) -> float:
    """A rough run time of ``spec`` in seconds (longest first packs workers better)."""
    if spec.kind != "rl" or spec.hyperparams is None:
        return 0.0
    speed = {"sac": 40.0, "td3": 60.0, "ppo": 800.0, "a2c": 800.0, "ars": 3000.0}.get(spec.agent, 500.0)
    return float(spec.hyperparams["n_timesteps"]) / speed


def parse_seeds(text: str | int | Iterable[int]) -> list[int]:
    """``"3"`` → ``[0, 1, 2]``; ``"0,5,7"`` → ``[0, 5, 7]``; an int N → ``range(N)``.

    Raises
    ------
    InvalidArgumentError
        For a count < 1 or an unreadable list.
    """
    if isinstance(text, int):
        n = text
    elif isinstance(text, str):
        parts = [p.strip() for p in text.split(",") if p.strip()]
        try:
            values = [int(p) for p in parts]
        except ValueError:
            raise InvalidArgumentError(
                "seeds", f"expected a count or a comma list of ints, got {text!r}"
            ) from None
        if len(values) == 1 and "," not in text:
            n = values[0]
        else:
            return values
    else:
        return [int(s) for s in text]
    if n < 1:
        raise InvalidArgumentError("seeds", f"the number of seeds must be >= 1, got {n}")
    return list(range(n))
