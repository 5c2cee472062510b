"""The agent interface: SB3's ``PolicyPredictor`` protocol, the time-index plumbing and safe save/load.

Every lqr_gym agent subclasses :class:`BaseAgent` and only implements :meth:`BaseAgent._act`, a batched
``(x (N, n), t (N,) or None) -> u (N, m)`` map. The base does everything else, once:

* **Shapes.** :meth:`~BaseAgent.predict` takes one observation ``(n,)`` or a batch ``(n_envs, n)``
  (``n + e`` entries when the env appends ``e = extra_features`` entries after the state — ``t/T`` with
  ``observe_time=True``, ``LinearTracking-v0``'s reference with ``observe_reference=True`` — which are
  dropped) and returns ``(m,)`` or ``(n_envs, m)`` actions in the agent's fixed ``action_dtype``. Anything
  else — wrong width, 3-D arrays, NaN/inf, dict observations — raises
  :class:`~lqr_gym.errors.InvalidArgumentError` (or :class:`~lqr_gym.errors.ArgumentTypeError`) naming
  ``observation``.
* **Time.** Time-varying agents (``horizon`` is an int) keep one step counter per env in the recurrent
  ``state`` that SB3's ``evaluate_policy`` already threads through ``predict``: the returned state is the
  1-tuple ``(t,)`` with ``t`` an ``int64`` array of shape ``(n_envs,)`` holding the time index of the *next*
  call (a bare int array is accepted as input too). ``state=None`` starts every env at ``t = 0``; entries
  where ``episode_start`` is true restart at 0 (``evaluate_policy`` passes ``episode_start = dones``). A
  time index ``t >= horizon`` **raises** (``InvalidArgumentError`` naming ``state``) rather than silently
  reusing a gain: it means the env's episode is longer than the horizon the agent was solved for, or the
  caller dropped ``episode_start``. (``evaluate_policy`` never triggers it: it raises ``episode_start``
  for every env at every episode end, and keeps it raised for envs that have finished their quota.)
  Stationary agents (``horizon=None``) need no counter and return ``state=None``, like SB3's feed-forward
  policies.
* **Files.** :meth:`~BaseAgent.save` writes ONE ``.npz`` (arrays + a JSON header, see
  :mod:`lqr_gym.agents.io`), never pickle; :meth:`BaseAgent.load` dispatches on the class name stored in
  the header to a *registered* class (every concrete class defined inside ``lqr_gym`` registers itself by
  name; others opt in with ``class MyAgent(BaseAgent, register=True)``), checks every array's dtype,
  finiteness and (through the class's constructor) shape, and refuses anything else with
  ``InvalidArgumentError`` naming ``path``. Loading cannot run code.

Extending
---------
A new agent implements ``_act``, and for saving ``_state_arrays`` / ``_state_metadata`` / ``_from_state``.
Agents whose closed loop is linear-affine in the state — LQR, affine/stochastic/tracking LQR, open-loop
replay (``K = 0``), and iLQR/DDP's ``u = ū_t + k_t + K_t (x − x̄_t)`` (i.e. feedforward
``ū_t + k_t − K_t x̄_t``) — should subclass :class:`LinearFeedbackAgent` instead, which already
implements all of that, and the exact analytic cost on an LQ problem
(:meth:`LinearFeedbackAgent.expected_cost`).
"""

from __future__ import annotations

import abc
import json
import math
import sys
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from lqr_gym.agents import io
from lqr_gym.errors import (
    ArgumentTypeError,
    InvalidArgumentError,
    LQRGymError,
    ModelSerializationError,
    StatelessPredictWarning,
)
from lqr_gym.problems import LQProblem
from lqr_gym.solvers import LQSolution, evaluate_linear_policy, expected_cost
from lqr_gym.validation import as_finite_array, as_int

__all__ = [
    "AgentState",
    "BaseAgent",
    "EnvInfo",
    "LinearFeedbackAgent",
    "TransformedObservationError",
    "check_untransformed",
    "read_env",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
AgentState = tuple[NDArray[Any], ...]
"""The recurrent state of a time-varying agent: ``(t,)`` with ``t`` an ``int64`` array ``(n_envs,)``."""
_A = TypeVar("_A", bound="BaseAgent")
_ACTION_DTYPES = {"float32": np.dtype(np.float32), "float64": np.dtype(np.float64)}
_DTYPE_MAX = {"float32": float(np.finfo(np.float32).max), "float64": float(np.finfo(np.float64).max)}


def _action_dtype(value: DTypeLike) -> np.dtype[Any]:
    try:
        dt = np.dtype(value)
    except TypeError:
        raise ArgumentTypeError("action_dtype", f"expected float32 or float64, got {value!r}") from None
    if dt.name not in _ACTION_DTYPES:
        raise InvalidArgumentError("action_dtype", f"expected float32 or float64, got {dt.name}")
    return dt


# --------------------------------------------------------------------------- reading envs
@dataclass(frozen=True)
class EnvInfo:
    """What an agent needs to know about an env (see :func:`read_env`).

    Attributes
    ----------
    problem
        ``env.unwrapped.problem`` (the LQ problem) or ``None`` for envs without one (nonlinear tasks).
    observe_time
        Whether observations carry ``t/T`` as their last entry.
    extra_features
        How many observation entries follow the state (the task's features, then ``t/T``; ``env.unwrapped.
        extra_features``, or ``1`` with ``observe_time`` for an env that does not say).
    action_dtype
        The action space's dtype if it is float32/float64, else float64.
    action_bound
        ``env.unwrapped.action_bound`` if present.
    unwrapped
        The base env (for a vector env: its first sub-env, when reachable in-process; else ``None``).
    """

    problem: LQProblem | None
    observe_time: bool
    action_dtype: np.dtype[Any]
    action_bound: Any
    unwrapped: Any
    extra_features: int = 0

    @property
    def agent_kwargs(self) -> dict[str, Any]:
        """How an agent must read this env's observations and write its actions: ``observe_time``,
        ``extra_features`` and ``action_dtype``, the keywords every agent constructor takes."""
        return {"observe_time": self.observe_time, "extra_features": self.extra_features,
                "action_dtype": self.action_dtype}


class TransformedObservationError(InvalidArgumentError):
    """An analytic agent was built from an env whose observations (or action units) a wrapper changes.

    The analytic agents read the *problem* from ``env.unwrapped`` and act on states in its units; a wrapper
    that normalises, rescales or transforms observations (``VecNormalize``, ``NormalizeObservation``, any
    ``ObservationWrapper``) or rescales actions would feed them other numbers, silently. Attribute
    ``wrapper`` names it.
    """

    def __init__(self, argument: str, message: str, wrapper: str = "") -> None:
        self.wrapper = wrapper
        super().__init__(argument, message)


_SB3_OBS_WRAPPERS = ("VecFrameStack", "VecTransposeImage", "VecExtractDictObs")


def _gym_wrapper_problem(env: Any) -> str | None:
    """Name of the first Gymnasium wrapper of a single env that changes observations or action units."""
    import gymnasium as gym
    from gymnasium.wrappers import ClipAction

    e = env
    while isinstance(e, gym.Wrapper):
        if isinstance(e, gym.ObservationWrapper):
            return type(e).__name__
        if isinstance(e, gym.ActionWrapper) and not isinstance(e, ClipAction):
            return type(e).__name__
        e = e.env
    return None


def _transforming_wrapper(env: Any) -> str | None:
    """Name of a wrapper between ``env`` and its base env that changes what an analytic agent sees.

    Walks Gymnasium's single-env and vector wrappers (and the first sub-env of a ``SyncVectorEnv``) and
    stable-baselines3's ``VecEnvWrapper`` chain (``VecNormalize`` with ``norm_obs``, frame stacking, ...; the
    first sub-env of a ``DummyVecEnv``, and ``env_is_wrapped`` across processes for other ``VecEnv``).
    ``ClipAction`` is harmless (the envs clip to the same box) and allowed.
    """
    import gymnasium as gym

    name = _gym_wrapper_problem(env)
    if name is not None:
        return name
    e = env
    vector_wrapper = getattr(gym.vector, "VectorWrapper", None)
    if vector_wrapper is not None:
        from gymnasium.vector import VectorActionWrapper, VectorObservationWrapper
        from gymnasium.wrappers.vector import ClipAction as VectorClipAction

        while isinstance(e, vector_wrapper):
            if isinstance(e, VectorObservationWrapper):
                return f"{type(e).__name__} (gymnasium.wrappers.vector)"
            if isinstance(e, VectorActionWrapper) and not isinstance(e, VectorClipAction):
                return f"{type(e).__name__} (gymnasium.wrappers.vector)"
            e = e.env
    subs = getattr(e, "envs", None)
    if isinstance(subs, (list, tuple)) and subs and isinstance(e, gym.vector.VectorEnv):
        name = _gym_wrapper_problem(subs[0])
        if name is not None:
            return f"{name} (inside the vector env's sub-envs)"
    if "stable_baselines3.common.vec_env" in sys.modules:  # else env cannot be an SB3 VecEnv
        from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper, VecNormalize

        while isinstance(e, VecEnvWrapper):
            if isinstance(e, VecNormalize) and e.norm_obs:
                return "VecNormalize (norm_obs=True)"
            if type(e).__name__ in _SB3_OBS_WRAPPERS:
                return type(e).__name__
            e = e.venv
        if isinstance(e, DummyVecEnv) and e.envs:
            name = _gym_wrapper_problem(e.envs[0])
            if name is not None:
                return f"{name} (inside the VecEnv's sub-envs)"
        elif isinstance(e, VecEnv):
            for cls in (gym.ObservationWrapper, gym.ActionWrapper):
                try:
                    wrapped = bool(e.env_is_wrapped(cls, indices=[0])[0])
                except Exception:  # a custom VecEnv without the method: nothing more to learn
                    wrapped = False
                if wrapped:
                    return f"a gymnasium {cls.__name__} (inside the VecEnv's sub-envs)"
    return None


def check_untransformed(env: Any) -> None:
    """Raise :class:`TransformedObservationError` if a wrapper changes ``env``'s observations or actions.

    Called by :func:`read_env`, i.e. by every analytic agent's ``from_env``: an LQR agent built from a
    ``VecNormalize``-d env would otherwise act on normalised observations as if they were states (it scored
    5e5 against J* = 24).
    """
    name = _transforming_wrapper(env)
    if name is not None:
        raise TransformedObservationError(
            "env",
            f"is wrapped by {name}, which changes the observations (or action units) the agent would act "
            "on; analytic agents act on the task's own states: pass the unwrapped env (e.g. the env before "
            "VecNormalize / NormalizeObservation, or gym.make(id)) to from_env, and evaluate the agent on "
            "that env",
            wrapper=name,
        )


def read_env(env: Any) -> EnvInfo:
    """Read problem, ``observe_time``, action dtype and bound from a Gymnasium env, vector env or SB3 VecEnv.

    Works through wrappers (``env.unwrapped``), Gymnasium vector envs whose ``unwrapped`` carries the
    attributes, and stable-baselines3 ``VecEnv`` (via ``get_attr``, i.e. also across processes).

    Raises
    ------
    TransformedObservationError
        If a wrapper normalises, rescales or transforms the observations or rescales the actions
        (:func:`check_untransformed`).
    """
    if env is None:
        raise ArgumentTypeError("env", "expected a Gymnasium env or a vector env, got None")
    check_untransformed(env)
    space = getattr(env, "single_action_space", None) or getattr(env, "action_space", None)
    dtype = np.dtype(np.float64)
    if space is not None and getattr(space, "dtype", None) is not None:
        try:
            dtype = _action_dtype(space.dtype)
        except LQRGymError:
            dtype = np.dtype(np.float64)
    base = getattr(env, "unwrapped", None)
    if base is not None and (hasattr(base, "problem") or hasattr(base, "observe_time")):
        observe_time = bool(getattr(base, "observe_time", False))
        return EnvInfo(
            problem=getattr(base, "problem", None),
            observe_time=observe_time,
            action_dtype=dtype,
            action_bound=getattr(base, "action_bound", None),
            unwrapped=base,
            extra_features=int(getattr(base, "extra_features", int(observe_time))),
        )
    if hasattr(env, "get_attr") or hasattr(base, "get_attr"):  # a vector env: ask its first sub-env
        observe_time = bool(env_attribute(env, "observe_time"))
        extra = env_attribute(env, "extra_features")
        return EnvInfo(
            problem=env_attribute(env, "problem"),
            observe_time=observe_time,
            action_dtype=dtype,
            action_bound=env_attribute(env, "action_bound"),
            unwrapped=None,
            extra_features=int(observe_time) if extra is None else int(extra),
        )
    return EnvInfo(problem=None, observe_time=False, action_dtype=dtype, action_bound=None, unwrapped=base)


def env_attribute(env: Any, name: str, base: Any = None) -> Any:
    """``name`` from ``base`` (an unwrapped env), else from the first sub-env of a vector env; ``None`` if absent.

    Handles both vector APIs: stable-baselines3's ``VecEnv`` (``has_attr`` first — a ``get_attr`` of a missing
    attribute kills a ``SubprocVecEnv`` worker — then ``get_attr(name, indices=[0])``) and Gymnasium's
    ``VectorEnv`` (``get_attr(name)``, which takes no indices).
    """
    if base is not None and hasattr(base, name):
        return getattr(base, name)
    if not hasattr(env, "get_attr"):  # a Gymnasium vector wrapper (e.g. ClipAction) without get_attr
        env = getattr(env, "unwrapped", env)
    has = getattr(env, "has_attr", None)
    if has is not None:  # stable-baselines3 VecEnv
        try:
            return env.get_attr(name, indices=[0])[0] if has(name) else None
        except AttributeError:
            return None
    getter = getattr(env, "get_attr", None)
    if getter is None:
        return None
    try:
        return getter(name)[0]  # Gymnasium VectorEnv
    except (AttributeError, TypeError, IndexError):
        return None


# --------------------------------------------------------------------------- the interface
class BaseAgent(abc.ABC):
    """Abstract agent satisfying stable-baselines3's ``PolicyPredictor`` protocol (see module docstring).

    Parameters
    ----------
    observation_dim
        ``n``: length of the state the policy acts on (without the ``t/T`` feature).
    action_dim
        ``m``.
    horizon
        ``T`` for a time-varying policy (valid time indices ``0 .. T-1``), ``None`` for a stationary one.
    observe_time
        The observations' last entry is ``t/T`` (shorthand for ``extra_features=1`` when that is not given).
    action_dtype
        ``float32`` or ``float64``: the dtype of every action :meth:`predict` returns.
    extra_features
        ``e``: observations hold ``n + e`` entries, the state then ``e`` entries the agent drops (the env's
        ``env.unwrapped.extra_features``: a task's own features such as ``LinearTracking-v0``'s reference,
        then ``t/T``). Default ``1`` with ``observe_time``, else ``0``; at least ``1`` with ``observe_time``.
    """

    _REGISTRY: ClassVar[dict[str, type[BaseAgent]]] = {}
    _integer_arrays: ClassVar[frozenset[str]] = frozenset()
    """Names of saved arrays that are integer (``int64``); every other saved array must be ``float64``."""

    def __init_subclass__(cls, *, register: bool | None = None, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if register is None:
            register = cls.__module__ == "lqr_gym" or cls.__module__.startswith("lqr_gym.")
        if not register:
            return
        name = cls.__name__
        existing = BaseAgent._REGISTRY.get(name)
        if existing is not None and (existing.__module__, existing.__qualname__) != (
            cls.__module__, cls.__qualname__
        ):
            raise TypeError(
                f"an agent class named {name!r} is already registered "
                f"({existing.__module__}.{existing.__qualname__}); agent files identify classes by name, "
                "so names must be unique"
            )
        BaseAgent._REGISTRY[name] = cls

    def __init__(
        self,
        *,
        observation_dim: int,
        action_dim: int,
        horizon: int | None = None,
        observe_time: bool = False,
        action_dtype: DTypeLike = np.float64,
        extra_features: int | None = None,
    ) -> None:
        self.observation_dim = as_int("observation_dim", observation_dim, minimum=1)
        self.action_dim = as_int("action_dim", action_dim, minimum=1)
        self.horizon = None if horizon is None else as_int("horizon", horizon, minimum=1)
        if not isinstance(observe_time, (bool, np.bool_)):
            raise ArgumentTypeError("observe_time", f"expected a bool, got {observe_time!r}")
        self.observe_time = bool(observe_time)
        self.extra_features: int = (
            int(self.observe_time) if extra_features is None
            else as_int("extra_features", extra_features, minimum=int(self.observe_time))
        )
        """Observation entries after the state (dropped): ``t/T``, a task's reference, ..."""
        self.action_dtype = _action_dtype(action_dtype)

    # ------------------------------------------------------------------ properties
    @property
    def observation_width(self) -> int:
        """Length of one observation ``predict`` accepts: ``n + extra_features``."""
        return self.observation_dim + self.extra_features

    @property
    def is_time_varying(self) -> bool:
        """True when the policy depends on the time index (and keeps it in ``state``)."""
        return self.horizon is not None

    @classmethod
    def registered(cls) -> dict[str, type[BaseAgent]]:
        """Name → class of every agent class :meth:`load` can produce."""
        from lqr_gym.agents import import_all

        import_all()
        return dict(BaseAgent._REGISTRY)

    # ------------------------------------------------------------------ the policy
    @abc.abstractmethod
    def _act(self, x: FloatArray, t: IntArray | None) -> FloatArray:
        """``(N, m)`` actions for ``x`` ``(N, n)`` at time indices ``t`` ``(N,)`` (``None``: stationary)."""

    def predict(
        self,
        observation: ArrayLike | dict[str, NDArray[Any]],
        state: AgentState | NDArray[Any] | None = None,
        episode_start: ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[Any], AgentState | None]:
        """SB3 ``PolicyPredictor.predict``: actions for one observation or a batch, and the next state.

        Parameters
        ----------
        observation
            ``(n,)`` or ``(n_envs, n)`` (``n + extra_features`` entries, e.g. ``n + 1`` with ``observe_time``).
        state
            ``None`` (every env at ``t = 0``) or the state returned by the previous call: ``(t,)``,
            ``t`` an integer array ``(n_envs,)``. Ignored by stationary agents.
        episode_start
            Bool ``(n_envs,)`` (or a scalar for one observation): where true, that env's time index
            restarts at 0 before acting. ``evaluate_policy`` passes its ``dones`` here.
        deterministic
            Ignored: these policies are deterministic.

        Returns
        -------
        (action, state)
            ``(m,)`` or ``(n_envs, m)`` in ``action_dtype``; ``(t + 1,)`` if time-varying, else ``None``.

        Raises
        ------
        InvalidArgumentError
            Naming ``observation`` (wrong shape, NaN/inf, or so large that the action is not finite in
            ``action_dtype`` — e.g. ``[1e300, 1e300]``: an action of ±inf is never returned, nor silently
            clipped), ``state`` (wrong shape, negative, or a time index ``>= horizon``) or ``episode_start``
            (wrong shape, or values other than bools / exactly 0 or 1).
        ArgumentTypeError
            Naming ``observation`` (dicts, strings, bools, timedeltas, masked arrays) or ``episode_start``
            (not bools or numbers, e.g. the string ``"False"``).
        """
        del deterministic
        x, batched = self._read_observation(observation)
        t = None
        if self.horizon is not None:
            t = self._time_index(state, episode_start, x.shape[0])
            self._note_stateless_call(state is None and episode_start is None)
        u = np.asarray(self._act(x, t), dtype=np.float64)
        if u.shape != (x.shape[0], self.action_dim):  # pragma: no cover - a subclass bug
            raise RuntimeError(f"{type(self).__name__}._act returned shape {u.shape}, "
                               f"expected {(x.shape[0], self.action_dim)}")
        if not float(np.max(np.abs(u))) <= _DTYPE_MAX[self.action_dtype.name]:  # also catches NaN
            raise InvalidArgumentError(
                "observation", f"the action for this observation is not finite in {self.action_dtype.name} "
                f"(|u| overflows): the observation is far outside anything the policy can act on "
                f"(max |x| = {float(np.max(np.abs(x))):.3g})"
            )
        action = u.astype(self.action_dtype, copy=False)
        if not batched:
            action = action[0]
        return action, (None if t is None else (t + 1,))

    def _note_stateless_call(self, stateless: bool) -> None:
        """Warn once (:class:`~lqr_gym.errors.StatelessPredictWarning`) on a second stateless call in a row."""
        calls = getattr(self, "_stateless_calls", 0) + 1 if stateless else 0
        self._stateless_calls = calls
        if calls == 2 and not getattr(self, "_warned_stateless", False):
            self._warned_stateless = True
            warnings.warn(
                f"{type(self).__name__} is time-varying (horizon {self.horizon}) and predict() was called "
                "twice in a row with state=None: each such call acts as at t = 0 (the first gain). Pass back "
                "the state predict() returns, as evaluate_policy does, or agent.initial_state(n_envs) to "
                "ask for t = 0 explicitly", StatelessPredictWarning, stacklevel=3,
            )

    def initial_state(self, n_envs: int = 1) -> AgentState | None:
        """The state ``predict`` starts from: ``(zeros(n_envs),)``, or ``None`` for a stationary agent."""
        n = as_int("n_envs", n_envs, minimum=1)
        return None if self.horizon is None else (np.zeros(n, dtype=np.int64),)

    def _read_observation(self, observation: Any) -> tuple[FloatArray, bool]:
        w = self.observation_width
        obs: FloatArray
        if (
            type(observation) is np.ndarray
            and observation.dtype.kind == "f"
            and 1 <= observation.ndim <= 2
            and observation.shape[-1] == w
            and observation.size
            and math.isfinite(float(observation.sum()))  # NaN/inf propagate through the sum
        ):
            obs = observation  # fast path: the common case inside evaluate_policy
        else:
            if isinstance(observation, Mapping):
                raise ArgumentTypeError("observation", "dict observations are not supported by lqr_gym agents")
            obs = as_finite_array("observation", observation, ndim=(1, 2))
            if obs.shape[-1] != w or obs.shape[0] == 0:
                hint = ""
                if obs.shape[-1] > w:
                    hint = (" — does the env append t/T (observe_time=True) or other features (e.g. "
                            "observe_reference=True)? Build the agent with from_env(env)")
                elif obs.shape[-1] < w and self.extra_features == 1 and self.observe_time:
                    hint = " — the agent expects the t/T feature (observe_time=True); the env does not append it"
                elif obs.shape[-1] < w and self.extra_features:
                    hint = (f" — the agent expects {self.extra_features} entries after the state "
                            "(env.unwrapped.extra_features); the env does not append them")
                raise InvalidArgumentError(
                    "observation", f"expected shape ({w},) or (n_envs, {w}), got {obs.shape}{hint}"
                )
        batched = obs.ndim == 2
        x = obs.reshape(-1, w)
        if self.extra_features:
            x = x[:, : self.observation_dim]
        return x, batched

    def _time_index(self, state: Any, episode_start: Any, n_envs: int) -> IntArray:
        T = self.horizon
        assert T is not None
        if state is None:
            t = np.zeros(n_envs, dtype=np.int64)
        else:
            if isinstance(state, (tuple, list)):
                if len(state) != 1:
                    raise InvalidArgumentError(
                        "state", f"expected (t,) holding one time-index array, got a sequence of {len(state)}"
                    )
                state = state[0]
            arr = np.asarray(state)
            if arr.dtype.kind not in "iu":
                raise InvalidArgumentError(
                    "state", f"expected integer time indices (as predict returns them), got dtype {arr.dtype}"
                )
            arr = arr.reshape(1) if arr.ndim == 0 else arr
            if arr.shape != (n_envs,):
                raise InvalidArgumentError(
                    "state", f"expected {n_envs} time indices (one per observation), got shape {arr.shape}"
                )
            t = arr.astype(np.int64)  # always a copy: never mutate the caller's array
        if episode_start is not None:
            es = np.asarray(episode_start)
            if es.ndim == 0:
                es = np.broadcast_to(es, (n_envs,))
            if es.shape != (n_envs,):
                raise InvalidArgumentError(
                    "episode_start", f"expected shape ({n_envs},) (one flag per observation), got {es.shape}"
                )
            if es.dtype != np.bool_:
                # Only bools or numbers that are exactly 0/1 (SB3 passes bool dones; some callers use 0/1
                # floats). "False", NaN or 0.5 must not silently restart the episode.
                if es.dtype.kind not in "iuf":
                    raise ArgumentTypeError(
                        "episode_start", f"expected bools (or 0/1), got dtype {es.dtype}: {es.tolist()!r}"
                    )
                if not np.all((es == 0) | (es == 1)):
                    raise InvalidArgumentError(
                        "episode_start", f"expected bools (or 0/1), got {es.tolist()!r}"
                    )
                es = es == 1
            if es.any():
                t[es] = 0
        lo, hi = int(t.min()), int(t.max())
        if lo < 0:
            raise InvalidArgumentError("state", f"time indices must be >= 0, got {t.tolist()}")
        if hi >= T:
            raise InvalidArgumentError(
                "state",
                f"time index t={hi} is past the agent's horizon T={T} (valid: 0..{T - 1}); the "
                "episode is longer than the horizon the agent was built for, or episode_start was not passed "
                "(pass episode_start=dones, as evaluate_policy does, or build the agent for the env's "
                "horizon)",
            )
        return t

    # ------------------------------------------------------------------ save / load
    def _state_arrays(self) -> dict[str, NDArray[Any]]:
        """Arrays to save (float64, or int64 for names in ``_integer_arrays``)."""
        raise NotImplementedError(f"{type(self).__name__} does not support save()")

    def _state_metadata(self) -> dict[str, Any]:
        """JSON-serialisable constructor metadata to save."""
        return {}

    @classmethod
    def _from_state(
        cls: type[_A], arrays: dict[str, NDArray[Any]], metadata: dict[str, Any], **common: Any
    ) -> _A:
        """Rebuild an agent from saved arrays and metadata (``common``: ``observe_time``, ``extra_features``,
        ``action_dtype``).

        Must validate through the constructor (shapes, consistency) and raise an lqr_gym error if invalid.
        """
        raise NotImplementedError(f"{cls.__name__} does not support load()")

    def save(self, path: io.PathLike) -> Path:
        """Write the agent to ONE ``.npz`` file (``.npz`` appended if missing); return the path written.

        The file holds the agent's arrays and a JSON header (format marker ``"lqr_gym.agent"``, format
        version, class name, lqr_gym version, constructor metadata) — no pickle.
        """
        from lqr_gym import __version__

        arrays = self._state_arrays()
        for name, arr in arrays.items():
            want = np.int64 if name in self._integer_arrays else np.float64
            arrays[name] = np.asarray(arr, dtype=want)
        metadata = {
            "agent": {"observe_time": self.observe_time, "extra_features": self.extra_features,
                      "action_dtype": self.action_dtype.name},
            "params": self._state_metadata(),
        }
        json.dumps(metadata)  # fail early, before touching the file system
        return io.write_agent_file(path, arrays, cls_name=type(self).__name__, metadata=metadata,
                                   version=__version__)

    @classmethod
    def load(cls: type[_A], path: io.PathLike) -> _A:
        """Load an agent saved by :meth:`save`; ``path`` may omit the ``.npz`` suffix.

        Called on a subclass (``LQRAgent.load``) it also checks the file holds that class (or a subclass).

        Raises
        ------
        InvalidArgumentError
            Naming ``path``: missing, corrupted, truncated or foreign file; wrong format marker or version;
            an unregistered class; arrays with the wrong dtype, NaN/inf, wrong or inconsistent shapes.
        ModelSerializationError
            Naming ``path`` (a subclass of :class:`InvalidArgumentError`): the file names a dynamics model class
            that is not defined (:func:`lqr_gym.dynamics.base.model_class`), or parameters it refuses.
        """
        arrays, header, resolved = io.read_agent_file(path)
        name = header["class"]
        target = BaseAgent._REGISTRY.get(name)
        if target is None:  # the agent modules are imported on demand (lqr_gym.agents): maybe not yet
            from lqr_gym.agents import import_all

            import_all()
            target = BaseAgent._REGISTRY.get(name)
        where = repr(str(resolved))
        if target is None:
            raise InvalidArgumentError(
                "path",
                f"{where} holds an agent of unknown class {name!r} (known: {sorted(BaseAgent._REGISTRY)})",
            )
        if not issubclass(target, cls):
            raise InvalidArgumentError("path", f"{where} holds a {name}, not a {cls.__name__}")
        for key, arr in arrays.items():
            want = np.dtype(np.int64) if key in target._integer_arrays else np.dtype(np.float64)
            if arr.dtype != want:
                raise InvalidArgumentError(
                    "path", f"{where}: array {key!r} has dtype {arr.dtype}, expected {want}"
                )
            if want.kind == "f" and not np.all(np.isfinite(arr)):
                raise InvalidArgumentError("path", f"{where}: array {key!r} contains NaN or inf")
        meta = header["metadata"]
        agent_meta, params = meta.get("agent"), meta.get("params")
        if not isinstance(agent_meta, dict) or not isinstance(params, dict):
            raise InvalidArgumentError("path", f"{where}: header metadata lacks 'agent'/'params' objects")
        observe_time = agent_meta.get("observe_time")
        action_dtype = agent_meta.get("action_dtype")
        # Files written before extra_features existed: t/T was the only possible extra entry.
        extra = agent_meta.get("extra_features", int(observe_time) if isinstance(observe_time, bool) else None)
        if (
            not isinstance(observe_time, bool) or action_dtype not in _ACTION_DTYPES
            or isinstance(extra, bool) or not isinstance(extra, int) or extra < int(observe_time)
        ):
            raise InvalidArgumentError("path", f"{where}: bad observe_time/extra_features/action_dtype in the header")
        try:
            agent = target._from_state(arrays, params, observe_time=observe_time, extra_features=extra,
                                       action_dtype=action_dtype)
        except ModelSerializationError as exc:  # e.g. an unknown model class: keep the specific type
            raise ModelSerializationError("path", f"{where} is not a loadable {name} file: {exc}") from None
        except (LQRGymError, ValueError, TypeError, KeyError, IndexError) as exc:
            raise InvalidArgumentError("path", f"{where} is not a valid {name} file: {exc}") from None
        return agent


def _meta(params: Mapping[str, Any], key: str, kind: type | tuple[type, ...]) -> Any:
    """Fetch ``params[key]`` and check its JSON type (bools are not ints)."""
    if key not in params:
        raise InvalidArgumentError("metadata", f"missing {key!r}")
    value = params[key]
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if (isinstance(value, bool) and bool not in kinds) or not isinstance(value, kinds):
        raise InvalidArgumentError("metadata", f"{key!r} has the wrong type ({type(value).__name__})")
    return value


# --------------------------------------------------------------------------- linear feedback
class LinearFeedbackAgent(BaseAgent):
    """The linear-affine policy ``u_t = K_t x_t + k_t`` of (2.7.1)/(2.7.24), stationary or time-varying.

    The common base of every agent whose closed loop is linear-affine in the state: the LQR family
    ((2.2.11), (2.3.4), (2.3.7), (2.5.8), tracking (2.3.10)), stationary DARE policies (2.2.15), open-loop
    replay (``K = 0``, ``k_t = u_t``) and iLQR/DDP's closed loop ``u = ū_t + k_t + K_t (x − x̄_t)``, which is
    this form with feedforward ``ū_t + k_t − K_t x̄_t``.

    Parameters
    ----------
    K
        ``(m, n)`` for a stationary policy or ``(T, m, n)`` for a time-varying one.
    k
        Feedforward ``(m,)`` or ``(T, m)``; default zero. If either ``K`` or ``k`` is a stack, the policy is
        time-varying with that ``T`` (the other is repeated).
    problem
        Optional LQ problem the policy is for; enables :meth:`expected_cost` without an argument and is
        saved with the agent.
    observe_time, action_dtype, extra_features
        See :class:`BaseAgent`.
    """

    def __init__(
        self,
        K: ArrayLike,
        k: ArrayLike | None = None,
        *,
        problem: LQProblem | None = None,
        observe_time: bool = False,
        action_dtype: DTypeLike = np.float64,
        extra_features: int | None = None,
    ) -> None:
        K_arr = as_finite_array("K", K, ndim=(2, 3))
        m, n = K_arr.shape[-2:]
        if m < 1 or n < 1:
            raise InvalidArgumentError(
                "K", f"expected shape (m, n) or (T, m, n) with m, n >= 1, got {K_arr.shape}"
            )
        k_arr = np.zeros(m) if k is None else as_finite_array("k", k, ndim=(1, 2))
        if k_arr.shape[-1] != m:
            raise InvalidArgumentError(
                "k", f"expected shape ({m},) or (T, {m}) to match K, got {k_arr.shape}"
            )
        T: int | None = None
        if K_arr.ndim == 3:
            T = K_arr.shape[0]
        if k_arr.ndim == 2:
            if T is not None and k_arr.shape[0] != T:
                raise InvalidArgumentError("k", f"has {k_arr.shape[0]} time steps but K has {T}")
            T = k_arr.shape[0]
        if T is not None:
            if T < 1:
                raise InvalidArgumentError("K", "a time-varying policy needs at least one time step")
            K_arr = np.array(np.broadcast_to(K_arr, (T, m, n)))
            k_arr = np.array(np.broadcast_to(k_arr, (T, m)))
        if problem is not None:
            if not isinstance(problem, LQProblem):
                raise ArgumentTypeError("problem", f"expected an LQProblem, got {type(problem).__name__}")
            if (problem.n, problem.m) != (n, m):
                raise InvalidArgumentError(
                    "problem", f"has (n, m) = ({problem.n}, {problem.m}) but the gains are for ({n}, {m})"
                )
            if T is not None and problem.horizon != T:
                raise InvalidArgumentError(
                    "problem", f"has horizon {problem.horizon} but the time-varying gains have T={T}"
                )
        super().__init__(observation_dim=n, action_dim=m, horizon=T, observe_time=observe_time,
                         action_dtype=action_dtype, extra_features=extra_features)
        K_arr.setflags(write=False)
        k_arr.setflags(write=False)
        self.K: FloatArray = K_arr
        self.k: FloatArray = k_arr
        self.problem: LQProblem | None = problem

    @property
    def is_stationary(self) -> bool:
        """True for ``u = K x + k`` with constant gains."""
        return self.horizon is None

    def gain(self, t: int = 0) -> tuple[FloatArray, FloatArray]:
        """``(K_t, k_t)`` (the constant pair for a stationary policy)."""
        if self.horizon is None:
            return self.K, self.k
        ti = as_int("t", t, minimum=0)
        if ti >= self.horizon:
            raise InvalidArgumentError("t", f"must be < horizon T={self.horizon}, got {ti}")
        return self.K[ti], self.k[ti]

    def _act(self, x: FloatArray, t: IntArray | None) -> FloatArray:
        # einsum (not BLAS matmul) so each row's action is bit-identical whatever the batch size.
        if t is None:
            return np.einsum("ki,ni->nk", self.K, x) + self.k
        t0 = int(t[0])
        if t.shape[0] == 1 or not (t != t0).any():  # every env at the same step (the usual lockstep case)
            return np.einsum("ki,ni->nk", self.K[t0], x) + self.k[t0]
        return np.einsum("nki,ni->nk", self.K[t], x) + self.k[t]

    # ------------------------------------------------------------------ analytic cost
    def _problem(self, problem: LQProblem | None) -> LQProblem:
        p = self.problem if problem is None else problem
        if p is None:
            raise InvalidArgumentError("problem", "this agent carries no LQ problem; pass one")
        if not isinstance(p, LQProblem):
            raise ArgumentTypeError("problem", f"expected an LQProblem, got {type(p).__name__}")
        return p

    def policy_value(self, problem: LQProblem | None = None) -> LQSolution:
        """Exact value ``J_t(x) = ½xᵀV_tx + G_tᵀx + W_t`` of this policy on ``problem`` (2.7.15)–(2.7.17).

        Through :func:`lqr_gym.solvers.evaluate_linear_policy` (process noise adds the trace term of (2.5.8)).
        """
        return evaluate_linear_policy(self._problem(problem), self.K, self.k)

    def expected_cost(self, problem: LQProblem | None = None) -> float:
        """Analytic expected total cost of this policy over ``problem``'s horizon from its x0 distribution.

        ``E[J_0(x_0)]`` of (2.5.7) for the value from :meth:`policy_value` — nothing is simulated.
        Default problem: the one the agent carries.
        """
        p = self._problem(problem)
        return expected_cost(p, self.policy_value(p))

    # ------------------------------------------------------------------ save / load
    def _state_arrays(self) -> dict[str, NDArray[Any]]:
        arrays: dict[str, NDArray[Any]] = {"K": np.array(self.K), "k": np.array(self.k)}
        if self.problem is not None:
            parr, _ = io.problem_to_arrays(self.problem)
            arrays.update(parr)
        return arrays

    def _state_metadata(self) -> dict[str, Any]:
        meta: dict[str, Any] = {"has_problem": self.problem is not None}
        if self.problem is not None:
            meta["problem_horizon"] = self.problem.horizon
            meta["problem_time_invariant"] = self.problem.time_invariant
        return meta

    _time_axis_arrays: ClassVar[Mapping[str, int]] = {"K": 3, "k": 2}
    """Saved arrays whose first axis is the time axis when they have this many dimensions."""

    @classmethod
    def _load_problem(cls, arrays: Mapping[str, NDArray[Any]], params: Mapping[str, Any]) -> LQProblem | None:
        """The saved problem, or ``None``; its declared horizon is checked against the arrays first.

        A time-varying policy stores one gain per stage, so its stage count must equal ``problem_horizon``
        (checked here, before a problem of that horizon is built or solved). A horizon no stored array
        confirms (a stationary policy of a time-invariant problem) may expand the one stored stage by at
        most :data:`lqr_gym.agents.io.MAX_DECLARED_BYTES`; see :func:`lqr_gym.agents.io.problem_from_arrays`.
        """
        if not _meta(params, "has_problem", bool):
            if any(key.startswith("problem.") for key in arrays):
                raise InvalidArgumentError("arrays", "problem arrays present but has_problem is false")
            return None
        horizon = _meta(params, "problem_horizon", int)
        time_invariant = _meta(params, "problem_time_invariant", bool)
        backed = False  # is the horizon confirmed by a stored per-stage array?
        for name, ndim in cls._time_axis_arrays.items():
            arr = arrays.get(name)
            if arr is not None and arr.ndim == ndim:
                if arr.shape[0] != horizon:
                    raise InvalidArgumentError(
                        "problem_horizon", f"is {horizon!r} but the saved {name!r} has {arr.shape[0]} stages"
                    )
                backed = True
        limit = io.MAX_FILE_BYTES if backed else io.MAX_DECLARED_BYTES
        return io.problem_from_arrays(arrays, horizon=horizon, time_invariant=time_invariant,
                                      max_expansion_bytes=limit)

    @staticmethod
    def _check_keys(arrays: Mapping[str, NDArray[Any]], required: Sequence[str], has_problem: bool) -> None:
        allowed = set(required)
        if has_problem:
            allowed |= {"problem." + f for f in io.PROBLEM_FIELDS}
        missing = sorted(set(required) - set(arrays))
        extra = sorted(set(arrays) - allowed)
        if missing or extra:
            raise InvalidArgumentError("arrays", f"missing arrays {missing}, unexpected arrays {extra}")

    @classmethod
    def _from_state(
        cls, arrays: dict[str, NDArray[Any]], metadata: dict[str, Any], **common: Any
    ) -> LinearFeedbackAgent:
        problem = cls._load_problem(arrays, metadata)
        cls._check_keys(arrays, ("K", "k"), problem is not None)
        return cls(arrays["K"], arrays["k"], problem=problem, **common)

    def __repr__(self) -> str:
        kind = "stationary" if self.horizon is None else f"T={self.horizon}"
        return f"{type(self).__name__}(n={self.observation_dim}, m={self.action_dim}, {kind})"
