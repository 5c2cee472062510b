"""Read stable-baselines3 model zips and rl-zoo3 ``vecnormalize.pkl`` files without running their code.

An SB3 model zip (``model.save()``) holds a JSON ``data`` member, ``policy.pth`` (the policy's
``state_dict``) and a few other ``.pth`` files. The JSON is plain for simple values, but every value that
is not JSON-serialisable — the policy class, schedules, ``policy_kwargs`` holding classes (A2C's RMSprop,
``activation_fn=nn.ReLU``), the spaces — is stored as ``{":type:": ..., ":serialized:": <base64 cloudpickle>,
<first-level attributes, JSON or str()>}``. ``Algo.load`` unpickles those blobs, so a crafted file runs
arbitrary code. :func:`load_sb3_model` never does:

1. ``data`` is read with :func:`json.loads` only; every ``":serialized:"`` blob is ignored.
2. The algorithm is the caller's ``algo``, else the ``lqr_gym_algo`` attribute written by
   :func:`lqr_gym.rl.training.save_model`, else inferred from the policy class's JSON attributes
   (``__module__`` and the ``__init__`` qualname) among the policy classes the algorithm registers
   (``policy_aliases``); only those classes can ever be instantiated.
3. ``policy_kwargs`` are taken from the JSON: a plain dict as is, a pickled dict from its first-level
   attributes, where a class appears as its ``str()`` (``"<class 'torch.nn.modules.activation.ReLU'>"``)
   and is mapped back through a whitelist of activation, optimizer and feature-extractor classes. A value
   that cannot be read that way is taken from the caller's fallback (the zoo entry's ``policy_kwargs``),
   or the load is refused.
4. The observation and action spaces are the target env's (checked against the shapes, dtypes and bounds
   recorded in the JSON), or, without an env, rebuilt from the JSON (``Box`` only).
5. The policy is constructed, and ``policy.pth`` loaded with ``torch.load(..., weights_only=True)`` and
   ``load_state_dict(strict=True)``, as SB3's own ``set_parameters`` does.

What cannot be rebuilt this way raises :class:`UnsafeModelError` explaining why; ``trust_pickle=True``
falls back to SB3's ``Algo.load`` after an :class:`UnsafePickleWarning`.

rl-zoo3 stores observation statistics as a pickled ``VecNormalize`` (``<run>/<env>/vecnormalize.pkl``).
:func:`read_vecnormalize` reads it with a whitelisting :class:`pickle.Unpickler`: ``find_class`` resolves
only numpy's array/dtype/scalar reconstructors (checked) and replaces ``VecNormalize``,
``RunningMeanStd``, ``gymnasium.spaces.Box`` and numpy's random-generator state by inert records that run
none of the original classes' code; any other global refuses the file. Only ``obs_rms.mean``,
``obs_rms.var``, ``clip_obs``, ``epsilon`` and ``norm_obs`` are then read and validated. This was chosen
over refusing the file by default because rl-zoo3 writes it for every normalised run (without it the model
cannot be scored at all), and the pickle of a ``VecNormalize`` needs nothing beyond those few globals.
"""

from __future__ import annotations

import importlib
import inspect
import io
import json
import math
import os
import pickle
import re
import warnings
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl.zoo import ALGORITHMS, algorithm_class, allowed_classes

__all__ = [
    "ALGO_ATTR",
    "NORM_ATTR",
    "ObsNormalization",
    "SB3Model",
    "UnsafeModelError",
    "UnsafePickleWarning",
    "infer_algo",
    "load_sb3_model",
    "read_sb3_data",
    "read_vecnormalize",
    "rl_zoo3_vecnormalize_path",
]

#: JSON attributes :func:`lqr_gym.rl.training.save_model` adds to the zip's ``data``.
NORM_ATTR = "lqr_gym_obs_normalization"
ALGO_ATTR = "lqr_gym_algo"

_MAX_DATA_BYTES = 64 << 20  # the JSON ``data`` member
_MAX_PTH_BYTES = 2 << 30  # policy.pth
_MAX_PKL_BYTES = 64 << 20  # vecnormalize.pkl
_METHOD_RE = re.compile(r"^<function ([A-Za-z_][\w.]*)\.(\w+) at 0x[0-9a-fA-F]+>$")
_CLASS_RE = re.compile(r"^<class '([A-Za-z_][\w.]*)'>$")
_SERIALIZED = ":serialized:"
_TRUST_HINT = ("pass --trust-pickle (trust_pickle=True) only if you trust whoever wrote the file: "
               "unpickling it can run any code")


class UnsafeModelError(InvalidArgumentError):
    """A model or statistics file cannot be read without unpickling (or is malformed)."""


class UnsafePickleWarning(UserWarning):
    """Issued when a file is unpickled because the caller passed ``trust_pickle=True``."""


# --------------------------------------------------------------------------- the zip's JSON
def read_sb3_data(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The JSON ``data`` member of an SB3 zip, parsed with :func:`json.loads` only (nothing unpickled).

    Raises
    ------
    UnsafeModelError
        Naming ``agent``: missing file, not a zip, no ``data`` member, oversized or non-JSON ``data``.
    """
    p = Path(path)
    if not p.is_file():
        raise UnsafeModelError("agent", f"no such file: {p}")
    if not zipfile.is_zipfile(p):
        raise UnsafeModelError("agent", f"{p} is not an SB3 model zip")
    try:
        with zipfile.ZipFile(p) as zf:
            names = zf.namelist()
            if "data" not in names:
                raise UnsafeModelError(
                    "agent", f"cannot tell which algorithm saved {p}: it has no 'data' member "
                    f"(not an SB3 model zip; members: {names[:5]})")
            info = zf.getinfo("data")
            if info.file_size > _MAX_DATA_BYTES:
                raise UnsafeModelError("agent", f"{p}: 'data' member of {info.file_size} bytes is too large")
            raw = zf.read("data")
    except (zipfile.BadZipFile, OSError, RuntimeError) as exc:  # RuntimeError: encrypted member
        raise UnsafeModelError("agent", f"cannot read {p}: {exc}") from None
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise UnsafeModelError("agent", f"{p}: 'data' is not JSON ({exc})") from None
    if not isinstance(data, dict):
        raise UnsafeModelError("agent", f"{p}: 'data' is not a JSON object")
    return data


def _read_state_dict(path: Path) -> dict[str, Any]:
    """``policy.pth`` through ``torch.load(weights_only=True)`` (tensors only; no arbitrary unpickling)."""
    import torch

    try:
        with zipfile.ZipFile(path) as zf:
            if "policy.pth" not in zf.namelist():
                raise UnsafeModelError("agent", f"{path} has no policy.pth (no policy weights)")
            info = zf.getinfo("policy.pth")
            if info.file_size > _MAX_PTH_BYTES:
                raise UnsafeModelError("agent", f"{path}: policy.pth of {info.file_size} bytes is too large")
            raw = zf.read("policy.pth")
    except (zipfile.BadZipFile, OSError, RuntimeError) as exc:
        raise UnsafeModelError("agent", f"cannot read {path}: {exc}") from None
    try:
        state = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises UnpicklingError, RuntimeError, ... for foreign content
        raise UnsafeModelError("agent", f"{path}: policy.pth is not a tensors-only state_dict ({exc})") from None
    if not isinstance(state, Mapping) or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items()
    ):
        raise UnsafeModelError("agent", f"{path}: policy.pth is not a state_dict of tensors")
    return dict(state)


# --------------------------------------------------------------------------- algorithm and policy class
def _policy_class_name(data: Mapping[str, Any]) -> tuple[str, str] | None:
    """``(module, qualname)`` of the saved policy class, from its JSON attributes only.

    The qualname is read from the ``str()`` of a function the class defines: its ``__init__`` (SB3's
    policies), else another method (a subclass that overrides only, say, ``make_actor``, as
    :mod:`lqr_gym.rl.policies` does); ``None`` if the methods disagree or there are none. The name only selects
    among the classes ``policy_aliases`` lists, so nothing else can be instantiated.
    """
    entry = data.get("policy_class")
    if not isinstance(entry, Mapping):
        return None
    module = entry.get("__module__")
    if not isinstance(module, str):
        return None
    init = entry.get("__init__")
    if isinstance(init, str):
        match = _METHOD_RE.match(init)
        return (module, match.group(1)) if match and match.group(2) == "__init__" else None
    owners = {m.group(1) for key, value in entry.items()
              if isinstance(key, str) and not key.startswith(":") and isinstance(value, str)
              and (m := _METHOD_RE.match(value)) is not None and m.group(2) == key}
    return (module, owners.pop()) if len(owners) == 1 else None


def _policy_classes(algo: str) -> dict[tuple[str, str], type[Any]]:
    """The policy classes ``algo`` registers (``policy_aliases``), by ``(module, qualname)``."""
    cls = algorithm_class(algo)
    return {(c.__module__, c.__qualname__): c for c in getattr(cls, "policy_aliases", {}).values()}


def infer_algo(data: Mapping[str, Any]) -> str | None:
    """The algorithm of an SB3 zip's ``data``: the ``lqr_gym_algo`` attribute, else from the policy class.

    PPO and A2C share ``ActorCriticPolicy``; PPO is told apart by its ``clip_range``/``n_epochs`` entries.
    ``None`` when it cannot be told.
    """
    algo = data.get(ALGO_ATTR)
    if isinstance(algo, str) and algo in ALGORITHMS:
        return algo
    name = _policy_class_name(data)
    if name is None:
        return None
    candidates = [a for a in ALGORITHMS if name in _policy_classes(a)]
    if set(candidates) == {"ppo", "a2c"}:
        return "ppo" if "clip_range" in data and "n_epochs" in data else "a2c"
    return candidates[0] if len(candidates) == 1 else None


# --------------------------------------------------------------------------- spaces
def _parse_array(text: Any) -> NDArray[np.float64] | None:
    """Numbers of a ``str(np.ndarray)`` (``"[-1. 2.]"``, nested brackets); ``None`` if summarised/odd."""
    if not isinstance(text, str) or "..." in text:
        return None
    try:
        return np.array([float(v) for v in text.replace("[", " ").replace("]", " ").split()], dtype=np.float64)
    except ValueError:
        return None


@dataclass(frozen=True)
class _SavedBox:
    shape: tuple[int, ...]
    dtype: str | None
    low: NDArray[np.float64] | None
    high: NDArray[np.float64] | None


def _saved_box(data: Mapping[str, Any], key: str, path: Path) -> _SavedBox:
    entry = data.get(key)
    if not isinstance(entry, Mapping) or entry.get(":type:") != "<class 'gymnasium.spaces.box.Box'>":
        kind = entry.get(":type:") if isinstance(entry, Mapping) else type(entry).__name__
        raise UnsafeModelError("agent", f"{path}: the {key} is a {kind}, not a gymnasium Box; only Box spaces "
                               f"can be rebuilt without unpickling ({_TRUST_HINT})")
    shape = entry.get("_shape")
    if not isinstance(shape, list) or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                              for s in shape):
        raise UnsafeModelError("agent", f"{path}: the {key}'s shape is not recorded")
    dtype = entry.get("dtype") if isinstance(entry.get("dtype"), str) else None
    n = math.prod(shape)
    low, high = _parse_array(entry.get("low")), _parse_array(entry.get("high"))
    low = low if low is not None and low.size in (1, n) else None
    high = high if high is not None and high.size in (1, n) else None
    return _SavedBox(tuple(shape), dtype, low, high)


def _box_from_json(saved: _SavedBox, key: str, path: Path) -> Any:
    from gymnasium import spaces

    if saved.low is None or saved.high is None or saved.dtype is None:
        raise UnsafeModelError("agent", f"{path}: the {key}'s bounds are not readable from the JSON; pass "
                               "the env to take the spaces from")
    return spaces.Box(np.broadcast_to(saved.low, saved.shape), np.broadcast_to(saved.high, saved.shape),
                      shape=saved.shape, dtype=np.dtype(saved.dtype))


def _env_spaces(env: Any) -> tuple[Any, Any]:
    """``(observation_space, action_space)`` of one env (Gymnasium vector envs: the single-env spaces)."""
    obs = getattr(env, "single_observation_space", None) or getattr(env, "observation_space", None)
    act = getattr(env, "single_action_space", None) or getattr(env, "action_space", None)
    if obs is None or act is None:
        raise InvalidArgumentError("env", f"{type(env).__name__} has no observation/action space")
    return obs, act


def _check_space(space: Any, saved: _SavedBox, key: str, path: Path) -> None:
    """The env's space must be the saved one (as SB3's ``check_for_correct_spaces``)."""
    from gymnasium import spaces

    what = f"{path} was saved for a {key} of shape {saved.shape}"
    if not isinstance(space, spaces.Box) or tuple(space.shape) != saved.shape:
        shape = getattr(space, "shape", None)
        raise InvalidArgumentError("agent", f"{what}, but the env's is {type(space).__name__} {shape}")
    if saved.dtype is not None and np.dtype(space.dtype) != np.dtype(saved.dtype):
        raise InvalidArgumentError("agent", f"{what} and dtype {saved.dtype}, but the env's dtype is {space.dtype}")
    for name, got in (("low", saved.low), ("high", saved.high)):
        want = np.asarray(getattr(space, name), dtype=np.float64)
        if got is not None and not np.allclose(np.broadcast_to(got, want.shape), want, rtol=1e-6, atol=0.0):
            raise InvalidArgumentError(
                "agent", f"{path} was saved for a {key} with {name}={got.tolist()}, but the env's is "
                f"{want.ravel().tolist()} (different units: the task changed since the model was trained?)")


# --------------------------------------------------------------------------- policy kwargs
def _whitelisted_class_strings() -> dict[str, type[Any]]:
    """``str(cls)`` → ``cls`` for the classes a saved ``policy_kwargs`` may name."""
    from stable_baselines3.common import torch_layers

    classes = set(allowed_classes().values()) | {torch_layers.FlattenExtractor}
    return {str(c): c for c in classes}


def _policy_kwargs(
    data: Mapping[str, Any], path: Path, fallback: Mapping[str, Any] | None
) -> dict[str, Any]:
    entry = data.get("policy_kwargs")
    if entry is None:
        return {}
    if not isinstance(entry, Mapping):
        raise UnsafeModelError("agent", f"{path}: policy_kwargs is not a mapping")
    if _SERIALIZED not in entry:
        return dict(entry)
    if entry.get(":type:") != "<class 'dict'>":
        raise UnsafeModelError("agent", f"{path}: policy_kwargs is a pickled {entry.get(':type:')}")
    classes = _whitelisted_class_strings()
    out: dict[str, Any] = {}
    for key, value in entry.items():
        if key.startswith(":"):
            continue
        if not isinstance(value, str):
            out[key] = value  # JSON-serialisable as saved
            continue
        match = _CLASS_RE.match(value)
        if match and value in classes:
            out[key] = classes[value]
        elif fallback is not None and key in fallback:
            out[key] = fallback[key]
        else:
            raise UnsafeModelError(
                "agent", f"{path}: policy_kwargs[{key!r}] = {value!r} cannot be rebuilt without unpickling "
                "(only activation/optimizer classes and SB3's FlattenExtractor are recognised, and the zoo "
                f"entry does not supply it); {_TRUST_HINT}")
    return out


# --------------------------------------------------------------------------- the model
class SB3Model:
    """An SB3 policy rebuilt without unpickling, behind SB3's ``predict`` (what ``model.predict`` calls).

    Attributes
    ----------
    algo
        rl-zoo3 algorithm name (``"ppo"``, ...).
    policy
        The SB3 policy (``ActorCriticPolicy``, ``SACPolicy``, ``ARSLinearPolicy``, ...), weights loaded.
    path
        The file it came from.
    """

    def __init__(self, algo: str, policy: Any, path: Path) -> None:
        self.algo = algo
        self.policy = policy
        self.path = path

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[Any, Any]:
        """``BaseAlgorithm.predict``: ``policy.predict`` (SB3's default is ``deterministic=False``)."""
        return self.policy.predict(observation, state, episode_start, deterministic)

    def get_vec_normalize_env(self) -> None:
        """No training env (statistics come from the zip's JSON or a ``vecnormalize.pkl``)."""
        return None

    def __repr__(self) -> str:
        return f"SB3Model({self.algo}, {type(self.policy).__name__}, {str(self.path)!r})"


def load_sb3_model(
    path: str | os.PathLike[str],
    *,
    env: Any = None,
    algo: str | None = None,
    fallback_policy_kwargs: Callable[[str], Mapping[str, Any] | None] | Mapping[str, Any] | None = None,
    trust_pickle: bool = False,
) -> Any:
    """Load an SB3 model zip without unpickling (see the module docstring); an :class:`SB3Model`.

    Parameters
    ----------
    path
        The zip (plain ``model.save()``, rl-zoo3, or :func:`lqr_gym.rl.training.save_model`).
    env
        The env the model will act in: its spaces are used and checked against the saved ones. ``None``:
        the spaces are rebuilt from the JSON (``Box`` only).
    algo
        The algorithm (rl-zoo3 name), if the file does not tell it.
    fallback_policy_kwargs
        ``policy_kwargs`` for entries the file holds only pickled (typically the zoo entry's); a mapping or
        ``algo -> mapping`` (called only when needed).
    trust_pickle
        Load with SB3's ``Algo.load`` instead (unpickles the file: runs any code in it), after a warning.
        The return value is then the SB3 model.

    Raises
    ------
    UnsafeModelError
        Naming ``agent``: the file cannot be rebuilt without unpickling, or is malformed (the message says
        which and why).
    InvalidArgumentError
        The env's spaces differ from the saved ones, or ``algo`` is unknown or does not match the file.
    """
    p = Path(path)
    data = read_sb3_data(p)
    name = algo if algo is not None else infer_algo(data)
    if name is None:
        raise UnsafeModelError("agent", f"cannot tell which algorithm saved {p}; pass --algo (one of "
                               f"{', '.join(ALGORITHMS)})")
    algorithm_class(name)  # validates the name
    if trust_pickle:
        warnings.warn(f"unpickling {p} with {name.upper()}.load (trust_pickle=True): a crafted SB3 zip runs any "
                      "code it contains", UnsafePickleWarning, stacklevel=2)
        try:
            return algorithm_class(name).load(p, device="cpu")
        except Exception as exc:  # SB3 raises many types for foreign files
            raise InvalidArgumentError("agent", f"cannot load {p} as {name}: {exc}") from exc
    import torch

    cls_name = _policy_class_name(data)
    known = _policy_classes(name)
    if cls_name is None:
        raise UnsafeModelError("agent", f"{p}: the policy class is not identifiable from the JSON (a custom "
                               f"policy class?); {_TRUST_HINT}")
    if cls_name not in known:
        raise UnsafeModelError(
            "agent", f"{p}: policy class {'.'.join(cls_name)} is not one of {name}'s policies "
            f"({', '.join(sorted(c.__qualname__ for c in known.values()))}); wrong --algo, or a custom "
            f"policy ({_TRUST_HINT})")
    policy_class = known[cls_name]
    fallback = fallback_policy_kwargs(name) if callable(fallback_policy_kwargs) else fallback_policy_kwargs
    kwargs = _policy_kwargs(data, p, fallback)
    saved_obs = _saved_box(data, "observation_space", p)
    saved_act = _saved_box(data, "action_space", p)
    if env is not None:
        obs_space, act_space = _env_spaces(env)
        _check_space(obs_space, saved_obs, "observation_space", p)
        _check_space(act_space, saved_act, "action_space", p)
    else:
        obs_space = _box_from_json(saved_obs, "observation_space", p)
        act_space = _box_from_json(saved_act, "action_space", p)
    params = inspect.signature(policy_class.__init__).parameters
    args: list[Any] = [obs_space, act_space]
    if "lr_schedule" in params:
        lr = data.get("learning_rate")
        rate = float(lr) if isinstance(lr, (int, float)) and not isinstance(lr, bool) and lr >= 0 else 0.0

        def lr_schedule(_: float) -> float:
            return rate

        args.append(lr_schedule)
    use_sde = data.get("use_sde")
    if "use_sde" in params and "use_sde" not in kwargs and isinstance(use_sde, bool):
        kwargs["use_sde"] = use_sde  # on-policy algorithms pass it beside policy_kwargs
    unknown = sorted(set(kwargs) - set(params))
    if unknown and not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        raise UnsafeModelError("agent", f"{p}: {policy_class.__qualname__} takes no argument(s) "
                               f"{', '.join(unknown)} (from the saved policy_kwargs)")
    state = _read_state_dict(p)
    try:
        policy = policy_class(*args, **kwargs)
        policy.load_state_dict(state, strict=True)
    except Exception as exc:  # shape mismatch, bad kwargs: torch/SB3 raise RuntimeError/TypeError/ValueError
        raise UnsafeModelError("agent", f"{p}: cannot rebuild {policy_class.__qualname__} from the saved "
                               f"JSON and weights: {exc}") from None
    policy = policy.to(torch.device("cpu"))
    policy.set_training_mode(False)
    if use_sde is True and hasattr(policy, "reset_noise"):
        policy.reset_noise()
    return SB3Model(name, policy, p)


# --------------------------------------------------------------------------- VecNormalize statistics
@dataclass(frozen=True)
class ObsNormalization:
    """``VecNormalize``'s observation statistics: ``clip((obs − mean)/sqrt(var + epsilon), ±clip_obs)``."""

    mean: NDArray[np.float64]
    var: NDArray[np.float64]
    clip_obs: float
    epsilon: float

    @classmethod
    def from_json(cls, value: Any, where: str) -> ObsNormalization:
        """Validate the JSON form ``{"mean": [...], "var": [...], "clip_obs": c, "epsilon": e}``."""
        if not isinstance(value, Mapping):
            raise UnsafeModelError("agent", f"{where}: normalisation statistics are not a JSON object")
        return cls._checked(value.get("mean"), value.get("var"), value.get("clip_obs"), value.get("epsilon"),
                            where)

    @classmethod
    def _checked(cls, mean: Any, var: Any, clip_obs: Any, epsilon: Any, where: str) -> ObsNormalization:
        def array(name: str, v: Any) -> NDArray[np.float64]:
            if isinstance(v, np.ndarray):
                if v.dtype.kind not in "fiu":
                    raise UnsafeModelError("agent", f"{where}: {name} has dtype {v.dtype}")
                arr = v.astype(np.float64)
            elif isinstance(v, list) and all(isinstance(e, (int, float)) and not isinstance(e, bool) for e in v):
                arr = np.asarray(v, dtype=np.float64)
            else:
                raise UnsafeModelError("agent", f"{where}: {name} is not a numeric array")
            if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
                raise UnsafeModelError("agent", f"{where}: {name} must be a finite 1-D array, got {arr.shape}")
            return arr

        def number(name: str, v: Any) -> float:
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not (
                math.isfinite(float(v)) and float(v) > 0
            ):
                raise UnsafeModelError("agent", f"{where}: {name} must be a positive finite number, got {v!r}")
            return float(v)

        mu, s = array("mean", mean), array("var", var)
        if mu.shape != s.shape or np.any(s < 0):
            raise UnsafeModelError("agent", f"{where}: mean {mu.shape} and var {s.shape} must match, var >= 0")
        return cls(mu, s, number("clip_obs", clip_obs), number("epsilon", epsilon))


class _Record:
    """Inert stand-in for an allowed class in a ``vecnormalize.pkl``: keeps the pickled state, runs nothing."""

    def __new__(cls, *args: Any, **kwargs: Any) -> _Record:
        return object.__new__(cls)

    def __setstate__(self, state: Any) -> None:
        if isinstance(state, tuple) and len(state) == 2:  # (dict, slots)
            merged: dict[Any, Any] = {}
            for part in state:
                if isinstance(part, dict):
                    merged.update(part)
            state = merged
        if isinstance(state, dict):
            self.__dict__.update({k: v for k, v in state.items() if isinstance(k, str)})


def _inert(*args: Any, **kwargs: Any) -> _Record:
    return _Record()


_RECORDS = {
    ("stable_baselines3.common.vec_env.vec_normalize", "VecNormalize"),
    ("stable_baselines3.common.running_mean_std", "RunningMeanStd"),
    ("gymnasium.spaces.box", "Box"),
    ("numpy.random._pcg64", "PCG64"),
    ("numpy.random._mt19937", "MT19937"),
    ("numpy.random._generator", "Generator"),
    ("numpy.random.bit_generator", "SeedSequence"),
}
_INERT_FUNCTIONS = {
    ("numpy.random._pickle", "__generator_ctor"),
    ("numpy.random._pickle", "__bit_generator_ctor"),
    ("numpy.random._pickle", "__randomstate_ctor"),
    ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
}
_RECORD_TYPES: dict[tuple[str, str], type[_Record]] = {
    key: type(key[1], (_Record,), {"__module__": __name__, "__qualname__": f"_Record[{key[1]}]"})
    for key in _RECORDS
}


def _numpy_multiarray() -> Any:
    try:
        return importlib.import_module("numpy._core.multiarray")
    except ImportError:  # pragma: no cover - numpy < 2
        return importlib.import_module("numpy.core.multiarray")


def _reconstruct(subtype: Any, shape: Any, dtype: Any) -> Any:
    if subtype is not np.ndarray:
        raise pickle.UnpicklingError(f"array subtype {subtype!r} is not allowed")
    return _numpy_multiarray()._reconstruct(subtype, shape, dtype)


def _dtype(*args: Any) -> np.dtype[Any]:
    if not args or not isinstance(args[0], str):
        raise pickle.UnpicklingError("only dtypes given by a type string are allowed")
    dt = np.dtype(args[0])
    if dt.kind not in "biuf":
        raise pickle.UnpicklingError(f"dtype {dt} is not allowed (numbers and bools only)")
    return np.dtype(*args)


def _scalar(dtype: Any, *args: Any) -> Any:
    if not isinstance(dtype, np.dtype) or dtype.kind not in "biuf":
        raise pickle.UnpicklingError(f"scalar of dtype {dtype!r} is not allowed")
    return _numpy_multiarray().scalar(dtype, *args)


class _StatsUnpickler(pickle.Unpickler):
    """Resolves only numpy arrays/dtypes/scalars (checked) and inert records; refuses every other global."""

    def find_class(self, module: str, name: str) -> Any:
        key = (module, name)
        if key in _RECORD_TYPES:
            return _RECORD_TYPES[key]
        if key in _INERT_FUNCTIONS:
            return _inert
        if module in ("numpy._core.multiarray", "numpy.core.multiarray"):
            if name == "_reconstruct":
                return _reconstruct
            if name == "scalar":
                return _scalar
        if key == ("numpy", "ndarray"):
            return np.ndarray
        if key == ("numpy", "dtype"):
            return _dtype
        raise pickle.UnpicklingError(f"global {module}.{name} is not allowed in a VecNormalize file")


def read_vecnormalize(path: str | os.PathLike[str], *, trust_pickle: bool = False) -> ObsNormalization | None:
    """Observation statistics of a ``VecNormalize.save`` file (rl-zoo3's ``vecnormalize.pkl``), safely.

    Returns ``None`` when the file's ``norm_obs`` is false (observations are not normalised).

    Raises
    ------
    UnsafeModelError
        Naming ``vecnormalize``: missing or oversized file, a global outside the whitelist (the file is
        refused before anything of it runs), or statistics that are not finite arrays.
    """
    p = Path(path)
    where = str(p)
    if not p.is_file():
        raise UnsafeModelError("vecnormalize", f"no such file: {p}")
    if p.stat().st_size > _MAX_PKL_BYTES:
        raise UnsafeModelError("vecnormalize", f"{p} is too large for a VecNormalize file")
    raw = p.read_bytes()
    if trust_pickle:
        warnings.warn(f"unpickling {p} with pickle.load (trust_pickle=True): a crafted file runs any code "
                      "it contains", UnsafePickleWarning, stacklevel=2)
        obj: Any = pickle.loads(raw)  # the caller asked for it
    else:
        try:
            obj = _StatsUnpickler(io.BytesIO(raw)).load()
        except (pickle.UnpicklingError, EOFError, TypeError, ValueError, AttributeError, IndexError,
                KeyError, RecursionError, MemoryError) as exc:
            raise UnsafeModelError(
                "vecnormalize", f"{p} refused: {exc} (only a VecNormalize's own state is read; {_TRUST_HINT})"
            ) from None
        if type(obj) is not _RECORD_TYPES[("stable_baselines3.common.vec_env.vec_normalize", "VecNormalize")]:
            raise UnsafeModelError("vecnormalize", f"{p} does not hold a VecNormalize")
    state = getattr(obj, "__dict__", {})
    norm_obs = state.get("norm_obs")
    if not isinstance(norm_obs, bool):
        raise UnsafeModelError("vecnormalize", f"{where}: norm_obs is missing")
    if not norm_obs:
        return None
    rms = getattr(state.get("obs_rms"), "__dict__", None)
    if not isinstance(rms, dict):
        raise UnsafeModelError("vecnormalize", f"{where}: obs_rms is missing (dict observations?)")
    try:
        return ObsNormalization._checked(rms.get("mean"), rms.get("var"), state.get("clip_obs"),
                                         state.get("epsilon"), where)
    except UnsafeModelError as exc:
        raise UnsafeModelError("vecnormalize", str(exc).partition(": ")[2]) from None


def rl_zoo3_vecnormalize_path(model_path: str | os.PathLike[str]) -> Path | None:
    """rl-zoo3's statistics beside a saved model: ``<run>/<env>.zip`` → ``<run>/<env>/vecnormalize.pkl``."""
    p = Path(model_path)
    candidate = p.parent / p.stem / "vecnormalize.pkl"
    return candidate if candidate.is_file() else None
