"""The agent zoo: per-algorithm, per-task hyperparameters in rl-zoo3's YAML format.

The zoo is the top-level ``agents/`` directory of the repository, one file per algorithm
(``agents/ppo.yml``, ``agents/ars.yml``, ...), each a mapping from a Gymnasium id to the hyperparameters
rl-zoo3 understands::

    lqr_gym/LinearPendulum-v0:
      n_timesteps: !!float 1e5
      policy: MlpPolicy
      normalize: "dict(norm_obs=True, norm_reward=True)"
      n_envs: 8
      gamma: 0.999
      policy_kwargs: "dict(net_arch=[64, 64])"

A ``default`` entry, as in rl-zoo3, is used for ids without their own entry. The same files work with
rl-zoo3 itself::

    python -m rl_zoo3.train --algo ppo --env lqr_gym/LinearPendulum-v0 --gym-packages lqr_gym \\
        --conf-file agents/ppo.yml

This module reads an entry into a :class:`ZooEntry` whose ``hyperparams`` stay plain YAML/JSON values (so a
result file records exactly what was used and a hash of them identifies a unit of work), and turns them
into SB3 constructor keyword arguments with :func:`model_kwargs` the way rl-zoo3's ``ExperimentManager``
does: ``lin_<x>`` schedules, ``policy_kwargs`` strings, ``noise_type``/``noise_std`` action noise,
``train_freq`` lists, ``normalize`` (a ``VecNormalize`` on the training env).
"""

from __future__ import annotations

import ast
import copy
import importlib
import inspect
import os
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError

__all__ = [
    "ALGORITHMS",
    "ZOO_ENV_VAR",
    "ZooEntry",
    "algorithm_class",
    "allowed_classes",
    "ars_candidates",
    "default_zoo_dir",
    "load_zoo_entry",
    "model_kwargs",
    "parse_hyperparam_overrides",
    "parse_zoo_value",
    "with_candidate_count",
]

#: Algorithms the comparison knows, by rl-zoo3's names, with their ``module:Class``.
ALGORITHMS: dict[str, str] = {
    "ppo": "stable_baselines3:PPO",
    "a2c": "stable_baselines3:A2C",
    "sac": "stable_baselines3:SAC",
    "td3": "stable_baselines3:TD3",
    "ars": "sb3_contrib:ARS",
    "ce": "lqr_gym.agents.certainty_equivalent:CertaintyEquivalentModel",  # model-based baseline, SB3 surface
}

#: Environment variable naming the zoo directory (overrides the repository's ``agents/``).
ZOO_ENV_VAR = "LQR_GYM_ZOO"

# Keys that rl-zoo3 consumes itself (never passed to the model constructor).
_ZOO_KEYS = {"n_timesteps", "policy", "n_envs", "normalize", "noise_type", "noise_std", "env_kwargs",
             "vec_env_wrapper", "callback"}
# rl-zoo3 keys this package does not support: they would change the observations or the training loop.
_UNSUPPORTED = {
    "env_wrapper", "frame_stack", "monitor_kwargs",
    "replay_buffer_class", "replay_buffer_kwargs",
}
#: ``VecEnv`` wrappers a zoo entry's ``vec_env_wrapper`` may name (rl-zoo3's key and format). Only wrappers that
#: leave the task unchanged: :class:`~lqr_gym.rl.common_starts.CommonStarts` changes which start states ARS's
#: candidates are scored on, never the observations, rewards or start distribution.
_COMMON_STARTS = "lqr_gym.rl.common_starts.CommonStarts"
_ALLOWED_VEC_ENV_WRAPPERS = (_COMMON_STARTS,)
#: Callbacks a zoo entry's ``callback`` may name (rl-zoo3's key and format), with the keyword arguments each
#: accepts: :class:`~lqr_gym.rl.training.KeepBest` (model selection on held-out episodes) only.
_KEEP_BEST = "lqr_gym.rl.training.KeepBest"
_ALLOWED_CALLBACKS = {_KEEP_BEST: ("eval_freq", "n_eval_episodes", "seed")}
_SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf", "delta_std")


def keep_best_count(name: str, value: Any, minimum: int = 1) -> int:
    """``value`` as one of KeepBest's integer keywords: an ``int`` (not a bool or float) of at least ``minimum``
    (1 for ``eval_freq`` and ``n_eval_episodes``, 0 for ``seed``).

    Raises
    ------
    InvalidArgumentError
        Naming ``name``, for anything else.
    """
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        kind = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
        raise InvalidArgumentError(name, f"must be {kind}, got {value!r}")
    return value


def algorithm_class(algo: str) -> type[Any]:
    """The SB3 / sb3-contrib class of ``algo`` (``"ppo"``, ``"a2c"``, ``"sac"``, ``"td3"``, ``"ars"``).

    Raises
    ------
    InvalidArgumentError
        For an unknown name (the message lists the known ones).
    """
    if algo not in ALGORITHMS:
        raise InvalidArgumentError(
            "algo", f"unknown algorithm {algo!r}; choose from {', '.join(ALGORITHMS)}"
        )
    module, name = ALGORITHMS[algo].split(":")
    cls: type[Any] = getattr(importlib.import_module(module), name)
    if algo in ("ppo", "a2c", "sac", "td3"):
        importlib.import_module("lqr_gym.rl.policies")  # registers the "BiasFreeMlpPolicy" alias
    return cls


def default_zoo_dir() -> Path:
    """The zoo directory: ``$LQR_GYM_ZOO`` if set, else the checkout's ``agents/``, else the packaged copy.

    * In a source checkout (``src/lqr_gym/rl/zoo.py`` with ``agents/`` beside ``src/``): the top-level
      ``agents/``, the one place people read and edit the zoo.
    * In an installed wheel (``pip install lqr_gym[rl]``): ``lqr_gym/zoo/``, the copy of ``agents/*.yml`` that
      setup.py's ``build_py`` hook puts in every wheel, found with :mod:`importlib.resources`.
    """
    env = os.environ.get(ZOO_ENV_VAR)
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    root = here.parents[3]  # src/lqr_gym/rl/zoo.py -> repository root
    if here.parents[2].name == "src" and (root / "agents").is_dir():
        return root / "agents"
    from importlib.resources import files

    return Path(str(files("lqr_gym") / "zoo"))


@dataclass(frozen=True)
class ZooEntry:
    """One algorithm's hyperparameters for one task, as read from the zoo (plain YAML values).

    Attributes
    ----------
    algo, env_id
        rl-zoo3 algorithm name and Gymnasium id.
    hyperparams
        The entry with overrides applied, rl-zoo3 keys included (``n_timesteps``, ``policy``, ``n_envs``,
        ``normalize``, ...): JSON-serialisable, recorded in every result.
    source
        ``"<file>:<key>"`` the entry came from (``<key>`` is the id or ``default``).
    """

    algo: str
    env_id: str
    hyperparams: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""

    @property
    def n_timesteps(self) -> int:
        """Training budget in environment steps."""
        return int(float(self.hyperparams["n_timesteps"]))

    @property
    def n_envs(self) -> int:
        """Number of parallel training environments (rl-zoo3 trains ARS on one)."""
        return int(self.hyperparams.get("n_envs", 1))

    @property
    def policy(self) -> str:
        """SB3 policy name (``MlpPolicy``, ``LinearPolicy`` for ARS, ...)."""
        return str(self.hyperparams.get("policy", "MlpPolicy"))

    @property
    def train_env_kwargs(self) -> dict[str, Any]:
        """``env_kwargs`` of the entry: keyword arguments of the *training* env only.

        rl-zoo3 passes them to its training (and evaluation) envs; here they shape training only (e.g. a
        shorter ``horizon``: an unstable system diverges over long episodes and early, random policies
        learn nothing from them), while every score is taken on the comparison's task as it is.
        """
        value = self.hyperparams.get("env_kwargs") or {}
        if not isinstance(value, Mapping):
            raise InvalidArgumentError("env_kwargs", f"{self.source}: must be a mapping, got {value!r}")
        return dict(value)

    def vec_env_wrapper(self) -> Callable[[Any], Any] | None:
        """The entry's ``vec_env_wrapper`` as a function ``VecEnv -> VecEnv`` (``None`` without one).

        rl-zoo3's format: a dotted class name, ``{name: kwargs}``, or a list of these (applied in order, before
        ``VecNormalize``). Only the names in ``_ALLOWED_VEC_ENV_WRAPPERS`` are accepted; ``CommonStarts`` needs
        ``algo == "ars"`` and ``candidates_per_iteration == 2 * n_delta``.

        Raises
        ------
        InvalidArgumentError
            Naming ``vec_env_wrapper``, for any other wrapper, a malformed value or a mismatched count.
        """
        specs = _vec_env_wrapper_specs(self)
        if not specs:
            return None

        def wrap(venv: Any) -> Any:
            for name, kwargs in specs:
                module, _, cls_name = name.rpartition(".")
                venv = getattr(importlib.import_module(module), cls_name)(venv, **kwargs)
            return venv

        return wrap

    def keep_best_kwargs(self) -> dict[str, Any] | None:
        """Keyword arguments of the entry's :class:`~lqr_gym.rl.training.KeepBest` callback, or ``None``.

        rl-zoo3's ``callback`` key, in its format (a dotted class name, ``{name: kwargs}`` or a list of these);
        ``KeepBest`` is the only callback accepted, with ``eval_freq``, ``n_eval_episodes`` and ``seed``, and
        not with ``normalize`` (the checkpoint's ``VecNormalize`` statistics are not kept with it).

        Raises
        ------
        InvalidArgumentError
            Naming ``callback``, for any other callback or keyword, a malformed value or ``normalize``.
        """
        specs = _class_specs(self, "callback", _ALLOWED_CALLBACKS)
        if not specs:
            return None
        if len(specs) > 1:
            raise InvalidArgumentError("callback", f"{self.source}: KeepBest is named {len(specs)} times")
        name, kwargs = specs[0]
        unknown = sorted(set(kwargs) - set(_ALLOWED_CALLBACKS[name]))
        if unknown:
            raise InvalidArgumentError("callback", f"{self.source}: {name} takes "
                                       f"{', '.join(_ALLOWED_CALLBACKS[name])}, not {', '.join(unknown)}")
        if self.normalize_kwargs() is not None:
            raise InvalidArgumentError("callback", f"{self.source}: KeepBest cannot be combined with normalize "
                                       "(the VecNormalize statistics of the kept checkpoint are not kept)")
        if "eval_freq" not in kwargs:
            raise InvalidArgumentError("callback", f"{self.source}: KeepBest needs eval_freq")
        for key, minimum in (("eval_freq", 1), ("n_eval_episodes", 1), ("seed", 0)):
            if key in kwargs:
                try:
                    keep_best_count(key, kwargs[key], minimum)
                except InvalidArgumentError as exc:
                    raise InvalidArgumentError("callback", f"{self.source}: KeepBest's {exc}") from None
        return kwargs

    def normalize_kwargs(self) -> dict[str, Any] | None:
        """``VecNormalize`` keyword arguments, or ``None`` without normalisation (rl-zoo3 semantics)."""
        value = self.hyperparams.get("normalize", False)
        if value is False or value is None:
            return None
        if value is True:
            kwargs: dict[str, Any] = {}
        elif isinstance(value, str):
            kwargs = dict(parse_zoo_value("normalize", value))
        elif isinstance(value, Mapping):
            kwargs = dict(value)
        else:
            raise InvalidArgumentError(
                "normalize", f"expected a bool, dict or 'dict(...)' string, got {value!r}"
            )
        if "gamma" in self.hyperparams and "gamma" not in kwargs:
            kwargs["gamma"] = float(self.hyperparams["gamma"])
        return kwargs


#: The classes a zoo string may name, by every spelling rl-zoo3 files use (``nn.X``, ``th.nn.X``,
#: ``torch.nn.X``; ``th.optim.X``, ``torch.optim.X``, ``optim.X``). Names, not objects: torch is imported
#: only when a string actually names one.
_ALLOWED_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus", "SELU",
                        "Identity", "Mish", "Hardtanh")
_ALLOWED_OPTIMIZERS = ("Adam", "AdamW", "RMSprop", "SGD")
_MAX_VALUE_CHARS = 10_000


def allowed_classes() -> dict[str, type[Any]]:
    """Dotted name → class for every class a zoo value may name (activations and optimizers only)."""
    import torch

    out: dict[str, type[Any]] = {}
    for name in _ALLOWED_ACTIVATIONS:
        cls = getattr(torch.nn, name)
        for prefix in ("nn.", "th.nn.", "torch.nn."):
            out[prefix + name] = cls
    for name in _ALLOWED_OPTIMIZERS:
        cls = getattr(torch.optim, name)
        for prefix in ("optim.", "th.optim.", "torch.optim."):
            out[prefix + name] = cls
    return out


def _dotted(node: ast.AST) -> str | None:
    """``a.b.c`` for a chain of attribute accesses on a plain name, else ``None``."""
    parts: list[str] = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    parts.append(node.id)
    return ".".join(reversed(parts))


def _literal(key: str, text: str, node: ast.AST) -> Any:
    """Value of one whitelisted node (see :func:`parse_zoo_value`); anything else raises."""
    if isinstance(node, ast.Constant) and (node.value is None or isinstance(node.value, (bool, int, float, str))):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        value = node.operand.value if isinstance(node.operand, ast.Constant) else None
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return -value if isinstance(node.op, ast.USub) else value
    if isinstance(node, ast.List):
        return [_literal(key, text, e) for e in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(_literal(key, text, e) for e in node.elts)
    if isinstance(node, ast.Dict):
        out: dict[Any, Any] = {}
        for k_node, v_node in zip(node.keys, node.values, strict=True):
            if k_node is None:  # {**x}
                break
            dict_key = _literal(key, text, k_node)
            if not isinstance(dict_key, (str, int, float, bool)):
                break
            out[dict_key] = _literal(key, text, v_node)
        else:
            return out
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict"
            and not node.args and all(kw.arg is not None for kw in node.keywords)):
        return {kw.arg: _literal(key, text, kw.value) for kw in node.keywords}
    if isinstance(node, (ast.Attribute, ast.Name)):
        name = _dotted(node)
        classes = allowed_classes()
        if name in classes:
            return classes[name]
        raise InvalidArgumentError(
            key, f"{text!r}: {name or ast.unparse(node)!r} is not an allowed name (allowed: literals, dict(...), "
            f"lists, tuples and the classes nn.X / th.nn.X for X in {', '.join(_ALLOWED_ACTIVATIONS)}, "
            f"th.optim.X for X in {', '.join(_ALLOWED_OPTIMIZERS)})"
        )
    raise InvalidArgumentError(
        key, f"{text!r}: {ast.unparse(node)!r} is not allowed in a zoo value (only literals, dict(...), lists, "
        "tuples and named activation/optimizer classes; nothing is evaluated)"
    )


def parse_zoo_value(key: str, text: str) -> Any:
    """Read an rl-zoo3 string such as ``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"`` — without eval.

    The string is parsed with :mod:`ast` and only these nodes are accepted: literals (numbers, strings,
    bools, ``None``, negated numbers), lists, tuples, ``{...}`` dicts, ``dict(k=v, ...)`` calls with keyword
    arguments only, and the dotted names of :func:`allowed_classes` (activation and optimizer classes).
    Nothing is ever evaluated, so a string like ``"dict(net_arch=[th.os.system('...')])"`` is refused
    before anything runs.

    Raises
    ------
    InvalidArgumentError
        Naming ``key``, for a syntax error or any node outside the whitelist.
    """
    if not isinstance(text, str):
        raise ArgumentTypeError(key, f"expected a string, got {type(text).__name__}")
    if len(text) > _MAX_VALUE_CHARS:
        raise InvalidArgumentError(key, f"a zoo value of {len(text)} characters (limit {_MAX_VALUE_CHARS})")
    try:
        tree = ast.parse(text.strip(), mode="eval")
        return _literal(key, text, tree.body)
    except SyntaxError as exc:
        raise InvalidArgumentError(key, f"cannot read {text!r}: {exc.msg}") from None
    except RecursionError:
        raise InvalidArgumentError(key, "too deeply nested") from None


def _read_yaml(path: Path) -> dict[str, Any]:
    import yaml

    try:
        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f)
    except FileNotFoundError:
        raise InvalidArgumentError(
            "zoo", f"no hyperparameter file {path} (set --zoo DIR or ${ZOO_ENV_VAR})"
        ) from None
    except yaml.YAMLError as exc:
        raise InvalidArgumentError("zoo", f"{path} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise InvalidArgumentError("zoo", f"{path} must map env ids to hyperparameters")
    return data


def load_zoo_entry(
    algo: str,
    env_id: str,
    *,
    zoo_dir: str | os.PathLike[str] | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> ZooEntry:
    """Read ``algo``'s hyperparameters for ``env_id`` from ``<zoo_dir>/<algo>.yml``.

    Parameters
    ----------
    algo
        rl-zoo3 algorithm name (see :data:`ALGORITHMS`).
    env_id
        Gymnasium id (``lqr_gym/LinearPendulum-v0``); falls back to the file's ``default`` entry.
    zoo_dir
        Directory of the YAML files (default :func:`default_zoo_dir`).
    overrides
        Values replacing the file's (``n_timesteps`` from ``--timesteps``, ``--hyperparams k=v``). An
        ``n_delta`` override without a ``vec_env_wrapper`` one sets a ``CommonStarts`` wrapper's count to
        ``2 * n_delta`` (:func:`with_candidate_count`).

    Raises
    ------
    InvalidArgumentError
        Unknown algorithm, missing file or entry, an unsupported rl-zoo3 key, or a non-positive
        ``n_timesteps``.
    """
    algorithm_class(algo)  # validates the name
    directory = Path(zoo_dir) if zoo_dir is not None else default_zoo_dir()
    path = directory / f"{algo}.yml"
    data = _read_yaml(path)
    if env_id in data:
        key = env_id
    elif "default" in data:
        key = "default"
    else:
        raise InvalidArgumentError("zoo", f"no {algo} hyperparameters for {env_id} (nor 'default') in {path}")
    entry = data[key]
    if not isinstance(entry, dict):
        raise InvalidArgumentError("zoo", f"{path}:{key} must be a mapping")
    hyperparams = copy.deepcopy(entry)
    if overrides:
        hyperparams.update(overrides)
        if "n_delta" in overrides and "vec_env_wrapper" not in overrides:
            hyperparams = with_candidate_count(hyperparams)  # --hyperparams n_delta=K keeps CommonStarts in step
    bad = sorted(set(hyperparams) & _UNSUPPORTED)
    if bad:
        raise InvalidArgumentError("zoo", f"{path}:{key}: rl-zoo3 key(s) {', '.join(bad)} not supported here")
    if "n_timesteps" not in hyperparams:
        raise InvalidArgumentError("zoo", f"{path}:{key} has no n_timesteps")
    n = float(hyperparams["n_timesteps"])
    if not n > 0 or n != int(n):
        raise InvalidArgumentError(
            "timesteps", f"must be a positive integer, got {hyperparams['n_timesteps']!r}"
        )
    hyperparams["n_timesteps"] = int(n)
    entry = ZooEntry(algo=algo, env_id=env_id, hyperparams=hyperparams, source=f"{path}:{key}")
    _vec_env_wrapper_specs(entry)  # a bad wrapper or callback fails on reading, before any training
    entry.keep_best_kwargs()
    return entry


def _class_specs(entry: ZooEntry, key: str, allowed: Collection[str]) -> list[tuple[str, dict[str, Any]]]:
    """``(dotted name, kwargs)`` of each class in ``entry``'s ``key`` (rl-zoo3's format: a dotted class name,
    ``{name: kwargs}`` or a list of these), each name one of ``allowed``."""
    value = entry.hyperparams.get(key)
    if value is None:
        return []
    items = value if isinstance(value, list) else [value]
    specs: list[tuple[str, dict[str, Any]]] = []
    for item in items:
        if isinstance(item, str):
            name, kwargs = item, {}
        elif isinstance(item, Mapping) and len(item) == 1:
            name, raw = next(iter(item.items()))
            if raw is not None and not isinstance(raw, Mapping):
                raise InvalidArgumentError(key, f"{entry.source}: kwargs of {name!r} must be a mapping, got {raw!r}")
            kwargs = dict(raw or {})
        else:
            raise InvalidArgumentError(key, f"{entry.source}: expected a class name, a {{name: kwargs}} mapping "
                                       f"or a list of them, got {item!r}")
        if name not in allowed:
            raise InvalidArgumentError(key, f"{entry.source}: {name!r} is not supported here "
                                       f"(allowed: {', '.join(allowed)})")
        specs.append((name, kwargs))
    return specs


def _vec_env_wrapper_specs(entry: ZooEntry) -> list[tuple[str, dict[str, Any]]]:
    """``(dotted name, kwargs)`` of each wrapper in ``entry``'s ``vec_env_wrapper``, checked (see
    :meth:`ZooEntry.vec_env_wrapper`)."""
    specs = _class_specs(entry, "vec_env_wrapper", _ALLOWED_VEC_ENV_WRAPPERS)
    for name, kwargs in specs:
        if name == _COMMON_STARTS:
            if entry.algo != "ars":
                raise InvalidArgumentError("vec_env_wrapper", f"{entry.source}: CommonStarts is for ARS only "
                                           f"(it counts ARS's candidate evaluations), not {entry.algo}")
            if entry.n_envs != 1:
                raise InvalidArgumentError("vec_env_wrapper", f"{entry.source}: CommonStarts needs n_envs: 1, "
                                           f"got n_envs: {entry.n_envs} (with n_envs > 1 rl-zoo3 scores ARS's "
                                           "candidates in AsyncEval workers, which this wrapper does not reach, "
                                           "so the entry would train differently there)")
            expected = ars_candidates(entry.hyperparams)
            given = kwargs.get("candidates_per_iteration")
            if given != expected:
                raise InvalidArgumentError("vec_env_wrapper", f"{entry.source}: CommonStarts needs "
                                           f"candidates_per_iteration = 2 * n_delta = {expected}, got {given!r}")
    return specs


def ars_candidates(hyperparams: Mapping[str, Any]) -> int:
    """``2 * n_delta``: the policies ARS scores per iteration (sb3-contrib's default ``n_delta`` is 8)."""
    return 2 * int(hyperparams.get("n_delta", 8))


def with_candidate_count(hyperparams: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of ``hyperparams`` whose ``CommonStarts`` wrapper counts ``2 * n_delta`` candidates.

    For a tuner that samples ``n_delta`` around an entry with ``vec_env_wrapper``: the wrapper's
    ``candidates_per_iteration`` follows the sampled ``n_delta`` (other wrappers and values are kept).
    """
    out = dict(hyperparams)
    value = out.get("vec_env_wrapper")
    if value is None:
        return out
    count = ars_candidates(out)
    items = value if isinstance(value, list) else [value]
    fixed: list[Any] = []
    for item in items:
        if isinstance(item, str) and item.endswith(".CommonStarts"):
            item = {item: {"candidates_per_iteration": count}}
        elif isinstance(item, Mapping) and len(item) == 1:
            name, kwargs = next(iter(item.items()))
            if str(name).endswith(".CommonStarts"):
                item = {name: {**dict(kwargs or {}), "candidates_per_iteration": count}}
        fixed.append(item)
    out["vec_env_wrapper"] = fixed if isinstance(value, list) else fixed[0]
    return out


def _linear_schedule(initial: float) -> Callable[[float], float]:
    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    return schedule


def model_kwargs(entry: ZooEntry, n_actions: int) -> dict[str, Any]:
    """SB3 constructor keyword arguments of ``entry`` (everything but ``policy`` and ``env``).

    Follows rl-zoo3's pre-processing: ``"lin_<x>"`` → linear schedule from ``x``; ``policy_kwargs`` strings
    parsed by :func:`parse_zoo_value` (a whitelist; never ``eval``); ``noise_type`` (``normal`` or
    ``ornstein-uhlenbeck``) with ``noise_std`` → ``action_noise``; ``train_freq`` lists → tuples.

    Raises
    ------
    InvalidArgumentError
        For a key the algorithm's constructor does not take, or an unreadable value.
    """
    import numpy as np

    cls = algorithm_class(entry.algo)
    hp = {k: copy.deepcopy(v) for k, v in entry.hyperparams.items() if k not in _ZOO_KEYS}
    for key in _SCHEDULE_KEYS:
        value = hp.get(key)
        if isinstance(value, str):
            kind, _, initial = value.partition("_")
            if kind != "lin":
                raise InvalidArgumentError(key, f"only 'lin_<value>' schedules are supported, got {value!r}")
            hp[key] = _linear_schedule(float(initial))
    if isinstance(hp.get("policy_kwargs"), str):
        hp["policy_kwargs"] = parse_zoo_value("policy_kwargs", hp["policy_kwargs"])
    if isinstance(hp.get("train_freq"), list):
        hp["train_freq"] = tuple(hp["train_freq"])
    noise_type = entry.hyperparams.get("noise_type")
    if noise_type is not None:
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        sigma = float(entry.hyperparams.get("noise_std", 0.1)) * np.ones(n_actions)
        if "normal" in noise_type:
            hp["action_noise"] = NormalActionNoise(mean=np.zeros(n_actions), sigma=sigma)
        elif "ornstein-uhlenbeck" in noise_type:
            hp["action_noise"] = OrnsteinUhlenbeckActionNoise(mean=np.zeros(n_actions), sigma=sigma)
        else:
            raise InvalidArgumentError("noise_type", f"unknown action noise {noise_type!r}")
    accepted = set(inspect.signature(cls.__init__).parameters) - {"self", "policy", "env"}
    unknown = sorted(set(hp) - accepted)
    if unknown:
        raise InvalidArgumentError(
            "zoo", f"{entry.source}: {cls.__name__} takes no hyperparameter(s) {', '.join(unknown)}"
        )
    return hp


def parse_hyperparam_overrides(items: list[str] | None) -> dict[str, Any]:
    """Parse ``KEY=VALUE`` strings (values read as YAML: numbers, bools, strings, lists).

    Raises
    ------
    InvalidArgumentError
        For an item without ``=``.
    """
    import yaml

    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InvalidArgumentError("hyperparams", f"expected KEY=VALUE, got {item!r}")
        parsed = yaml.safe_load(value)
        if isinstance(parsed, str):  # YAML 1.1 reads "3e-4" as a string
            try:
                parsed = float(parsed)
            except ValueError:
                pass
        out[key.strip()] = parsed
    return out
