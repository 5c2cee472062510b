r"""The episode contract every lqr_gym env follows, implemented once: :class:`EpisodeEnv`.

The linear tasks (:class:`~lqr_gym.envs.linear_quadratic.LinearQuadraticEnv` and its subclasses), the
nonlinear ones (:class:`~lqr_gym.envs.nonlinear.NonlinearControlEnv`) and ``PendulumTracking-v0``
(:class:`~lqr_gym.envs.pendulum_tracking.PendulumTrackingEnv`) all inherit it. Each keeps its own hot
``step`` loop; the base owns what they share.

Episode
-------
* ``horizon`` ``T`` (``1 ≤ T ≤`` :data:`~lqr_gym.validation.MAX_HORIZON`) stage costs: the episode ends
  with ``truncated=True`` after exactly ``T`` steps. ``t`` (``env.unwrapped.t``) is ``0`` after ``reset``
  and counts the steps taken; it is ``T`` when the episode is over (also before the first ``reset``).
* ``step`` before the first ``reset`` or after the episode ended raises
  :class:`gymnasium.error.ResetNeeded`.
* ``observe_time=True`` appends ``t/T ∈ [0, 1]`` to the observation (the Box gets the entry ``[0, 1]``).
* Observation layout: ``[state part, extra features]``. ``env.unwrapped.extra_features`` counts the entries
  after the state part — a task's own known per-step features (``LinearTracking-v0``'s
  ``observe_reference=True``: the reference ``x*_t, u*_t``), then ``t/T`` with ``observe_time`` — which the
  analytic agents drop (:attr:`lqr_gym.agents.base.BaseAgent.extra_features`).

Actions
-------
The action Box is ``float32``, symmetric, ``[−b, b]`` with ``b = action_bound`` (scalar or ``(m,)``, each
entry in ``[MIN_ACTION_BOUND, 3.4e38]``, :func:`~lqr_gym.validation.as_action_bound`; stored rounded to
``float32`` so the Box and the clipping agree exactly). An action must hold ``m`` finite real numbers
(shape ``(m,)``, or a scalar when ``m = 1``): NaN, inf, complex, string, object, bool or wrongly shaped
actions raise :class:`~lqr_gym.errors.InvalidArgumentError` / :class:`~lqr_gym.errors.ArgumentTypeError`
naming ``action``, and the env does not move. Finite actions outside the Box are clipped to it and counted.

Reset
-----
``reset(seed=..., options=...)``: ``options`` is ``None`` or a dict whose only key is ``"x0"`` (a start
state, validated by the env: shape, finiteness, and inside the observation Box, see below); anything else
raises :class:`~lqr_gym.errors.InvalidArgumentError` naming ``options``. Reset ``info`` is ``{}``.

Info contract
-------------
``info`` of every ``step`` of every env holds:

* ``stage_cost`` — ``c_t(x_t, u_t)`` for the clipped action;
* ``terminal_cost`` — the terminal cost ``c_T(x_T)`` on the last step, else ``0`` (the nonlinear tasks'
  ``bound_mode="terminate"`` reports their exit penalty here);
* ``cost`` — ``= −reward``, the sum of the costs paid this step;
* ``t`` — the index of the stage just paid (``env.unwrapped.t − 1`` after the step);
* ``clipped`` — whether this action was clipped;
* ``n_clipped`` — clipped actions so far this episode.

The exact (linear) tasks add ``exit_cost`` (the exit penalty ``J*_τ(x_τ)``, 0 unless the step left the
divergence region) and ``excess_cost`` (the exact optimal advantage of the action,
:mod:`lqr_gym.envs.linear_quadratic`); ``PendulumTracking-v0`` adds ``theta_error``. The native vector envs
give the same keys as ``(N,)`` arrays with Gymnasium's ``_key`` masks. A test checks this for every
registered id, single and vector.

Start states
------------
A start ``options["x0"]`` must lie in the state set the observation Box describes (the linear tasks'
divergence region, the nonlinear tasks' state box, ``PendulumTracking-v0``'s speed limit); a start outside it
is refused with an :class:`~lqr_gym.errors.InvalidArgumentError` naming ``x0`` — the env would otherwise
return an observation outside its own observation space. The drawn start ``x_0 ~ N(x0_mean, x0_cov)`` is
not checked (a Gaussian has unbounded support): in the rare case it falls outside, the linear envs observe
it clipped into the Box (``env.unwrapped.state`` keeps the true state) and end the episode at the first step
that is still outside, and the nonlinear envs clamp it into their box.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from numpy.typing import ArrayLike, NDArray

from lqr_gym.envs.rendering import RendererOwner
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.validation import as_action_bound, as_bool, as_finite_array, as_horizon

__all__ = ["EXACT_INFO_KEYS", "INFO_KEYS", "EpisodeEnv"]

FloatArray = NDArray[np.float64]

INFO_KEYS: tuple[str, ...] = ("stage_cost", "terminal_cost", "cost", "t", "clipped", "n_clipped")
"""Keys of every env's step ``info`` (module docstring)."""

EXACT_INFO_KEYS: tuple[str, ...] = ("exit_cost", "excess_cost")
"""Further keys of the exact (linear) tasks' step ``info``."""


class EpisodeEnv(RendererOwner, gym.Env[FloatArray, NDArray[np.floating[Any]]]):
    """Base of every lqr_gym env: horizon, time observation, action checks and clipping, reset options, info.

    Subclasses call :meth:`_init_episode` in ``__init__``, :meth:`_reset_options` and :meth:`_begin_episode`
    in ``reset``, and in ``step``: :meth:`_check_running`, then either their own fast path for a float
    ndarray of the right shape or :meth:`_read_action` (the validating slow path), then :meth:`_clip` (or an
    inlined equivalent), and :meth:`_info` for the info dict.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}  # noqa: RUF012

    _T: int
    _t: int
    _n_clipped: int
    observe_time: bool
    extra_features: int
    """Observation entries after the state part (task features, then ``t/T``); set by :meth:`_observation_box`."""

    # ------------------------------------------------------------------ construction
    def _init_episode(
        self, *, horizon: Any, observe_time: Any, action_bound: ArrayLike, m: int, render_mode: str | None
    ) -> None:
        """Validate and store the shared arguments; build the action Box. The episode starts "over"."""
        modes = self.metadata["render_modes"]
        if render_mode is not None and render_mode not in modes:
            raise InvalidArgumentError("render_mode", f"must be None or one of {modes}, got {render_mode!r}")
        self.render_mode = render_mode
        self.observe_time = as_bool("observe_time", observe_time)
        self._T = as_horizon(horizon)
        bound = as_action_bound(action_bound, m)
        self._bound_array: FloatArray = bound
        """Clipping bound ``b`` of each control, ``(m,)`` float64 (float32-representable)."""
        self._bounds: list[float] = bound.tolist()
        self._action_shape: tuple[int, ...] = (m,)
        self.action_space = spaces.Box(low=-bound.astype(np.float32), high=bound.astype(np.float32), dtype=np.float32)
        self._t = self._T  # "episode over" until the first reset
        self._n_clipped = 0

    def _observation_box(
        self, high: ArrayLike, features_high: ArrayLike = ()
    ) -> spaces.Space[FloatArray]:
        """The ``float64`` observation Box ``[−high, high]`` of the state part, then ``[−features_high,
        features_high]`` of the task's extra features (if any), then ``[0, 1]`` for ``t/T`` with
        ``observe_time``; sets :attr:`extra_features` to the number of entries after the state part."""
        f = np.asarray(features_high, dtype=np.float64).reshape(-1)
        h = np.concatenate([np.asarray(high, dtype=np.float64).reshape(-1), f])
        low = -h
        if self.observe_time:
            low, h = np.append(low, 0.0), np.append(h, 1.0)
        self.extra_features = f.size + int(self.observe_time)
        return spaces.Box(low=low, high=h, dtype=np.float64)

    # ------------------------------------------------------------------ public state
    @property
    def horizon(self) -> int:
        """Episode length ``T`` (number of stage costs)."""
        return self._T

    @property
    def t(self) -> int:
        """Time index: ``0`` after ``reset``, ``T`` when the episode is over (or has not started)."""
        return self._t

    @property
    def n_clipped(self) -> int:
        """Clipped actions so far this episode."""
        return self._n_clipped

    # ------------------------------------------------------------------ reset
    @staticmethod
    def _reset_options(options: Any) -> Any:
        """Validate ``reset``'s ``options`` (``None`` or ``{"x0": ...}``); return the raw ``x0`` or ``None``."""
        if options is None:
            return None
        if not isinstance(options, dict):
            raise ArgumentTypeError("options", f"expected a dict or None, got {type(options).__name__}")
        unknown = set(options) - {"x0"}
        if unknown:
            raise InvalidArgumentError("options", f"unknown keys {sorted(unknown)}; only 'x0' is accepted")
        return options.get("x0")

    @staticmethod
    def _check_start(x0: FloatArray, low: ArrayLike, high: ArrayLike, what: str) -> None:
        """Refuse a given start ``(n,)`` (or a batch ``(N, n)``) outside ``[low, high]``, naming ``x0``."""
        lo = np.broadcast_to(np.asarray(low, dtype=np.float64), x0.shape)
        hi = np.broadcast_to(np.asarray(high, dtype=np.float64), x0.shape)
        out = (x0 < lo) | (x0 > hi)
        if np.any(out):
            idx = np.unravel_index(int(np.argmax(out)), x0.shape)
            where = ", ".join(map(str, idx))
            raise InvalidArgumentError(
                "x0", f"x0[{where}] = {x0[idx]:.6g} is outside {what} [{lo[idx]:.6g}, {hi[idx]:.6g}]: "
                "the observation would leave the observation space"
            )

    def _begin_episode(self) -> None:
        """Start the counters of a new episode."""
        self._t = 0
        self._n_clipped = 0

    # ------------------------------------------------------------------ step
    def _check_running(self) -> None:
        if self._t >= self._T:
            raise ResetNeeded("the episode is over (or has not started): call reset() before step()")

    def _read_action(self, action: Any) -> list[float]:
        """The validating slow path: any array-like action as a list of ``m`` finite floats."""
        arr = as_finite_array("action", action)  # refuses NaN/inf, complex, bools, strings, objects
        shape = self._action_shape
        if arr.shape != shape and not (arr.shape == () and shape == (1,)):
            raise InvalidArgumentError("action", f"expected shape {shape}, got {arr.shape}")
        out: list[float] = arr.reshape(-1).tolist()
        return out

    def _action_list(self, action: Any) -> list[float]:
        """``action`` as a list of floats: the fast path for a float ndarray of the right shape, else
        :meth:`_read_action`. Non-finite entries of the fast path are caught by :meth:`_clip`."""
        if type(action) is np.ndarray and action.shape == self._action_shape and action.dtype.kind == "f":
            out: list[float] = action.tolist()
            return out
        return self._read_action(action)

    def _clip(self, u: list[float]) -> bool:
        """Clip ``u`` in place to the Box (refusing NaN/inf), count a clip; return whether it clipped."""
        clipped = False
        for i, ui in enumerate(u):
            if not -math.inf < ui < math.inf:  # False for NaN too
                raise InvalidArgumentError("action", f"contains NaN or inf: {u}")
            b = self._bounds[i]
            if ui > b:
                u[i], clipped = b, True
            elif ui < -b:
                u[i], clipped = -b, True
        if clipped:
            self._n_clipped += 1
        return clipped

    def _info(self, stage: float, terminal: float, cost: float, t: int, clipped: bool) -> dict[str, Any]:
        """The step ``info`` every env gives (module docstring); subclasses add their own keys."""
        return {
            "stage_cost": stage, "terminal_cost": terminal, "cost": cost, "t": t, "clipped": clipped,
            "n_clipped": self._n_clipped,
        }
