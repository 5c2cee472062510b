"""The machinery the four nonlinear envs share (one copy): a :class:`DynamicsModel` plus a :class:`Cost`.

Each task file (``pendulum_balance.py``, ``pendulum_swingup.py``, ``cartpole_balance.py``,
``cartpole_swingup.py``) is a thin subclass that fixes the model, the cost, the horizon, the initial
distribution, the action bound and the state region, and documents them.

The episode, action, reset and info contract is every env's, implemented once in
:class:`~lqr_gym.envs.episode.EpisodeEnv` (see :mod:`lqr_gym.envs.episode`). Here ``action_bound`` is one
scalar for every control, and with ``bound_mode="terminate"`` the exit penalty is reported in
``info["terminal_cost"]``.

Observations are :class:`~lqr_gym.observations.AngleObservation` of the state (each angle as
``(cos θ, sin θ)``, ``env.unwrapped.observation_map``), every coordinate finitely bounded: the non-angle
state coordinates live in a documented box ``|x_i| ≤ state_bound_i``, kept either by clamping (``"clip"``,
as Pendulum-v1 clamps θ̇) or by ending the episode (``"terminate"``, as CartPole does).
"""

from __future__ import annotations

from typing import Any, ClassVar, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from lqr_gym.costs import Cost
from lqr_gym.dynamics.base import DynamicsModel, wrap_angle
from lqr_gym.envs.episode import EpisodeEnv
from lqr_gym.envs.rendering import Renderer
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.observations import AngleObservation, ObservationMapMixin
from lqr_gym.validation import as_finite_array, as_positive_float, check_psd

__all__ = ["BOUND_MODES", "NonlinearControlEnv"]

FloatArray = NDArray[np.float64]
_F32_MAX = float(np.finfo(np.float32).max)

BOUND_MODES = ("clip", "terminate")
"""How an env keeps its state in the box ``|x_i| ≤ state_bound_i``: clamp it, or end the episode."""


class NonlinearControlEnv(ObservationMapMixin, EpisodeEnv):
    """A finite-horizon control task ``x_{t+1} = f(x_t, u_t)`` with reward ``−c_t(x_t, u_t)``.

    Parameters
    ----------
    model
        The dynamics (``env.unwrapped.model``).
    cost
        The task cost (``env.unwrapped.cost``); reward is exactly ``−cost.stage(x_t, u_t, t)``, and on the
        last step also ``−cost.terminal(x_T)``.
    horizon
        Number of steps T (T stage costs); ``truncated`` is True on step T.
    x0_mean, x0_cov
        Initial-state distribution ``N(x0_mean, x0_cov)`` of :meth:`reset` (``options={"x0": ...}``
        overrides it).
    action_bound
        Actions are clipped to ``[−action_bound, action_bound]`` (physical units); clips are counted.
    angle_indices
        State coordinates that are angles: kept wrapped to ``(−π, π]`` in the state, observed as
        ``(cos θ, sin θ)``.
    state_bound
        ``(n,)`` positive bounds of the non-angle coordinates (the angles' entries are ignored: use
        ``np.inf``); the observation Box is ``±state_bound`` there and ``[−1, 1]`` for cos and sin.
    bound_mode
        ``"clip"``: after each step the non-angle coordinates are clamped to ``±state_bound`` (part of the
        env's dynamics, so ``env.unwrapped.state`` is clamped too; a planner's model does not know it).
        ``"terminate"``: a step that leaves the box ends the episode with ``terminated=True`` and the
        penalty :attr:`exit_penalty` added to its cost (the observation returned is clamped into the Box;
        ``env.unwrapped.state`` is the true state).
    observe_time
        Append ``t/T`` to the observation.
    render_mode
        ``None``, ``"human"`` or ``"rgb_array"``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}  # noqa: RUF012
    #: Frame size (width, height) in pixels; subclasses override.
    frame_size: ClassVar[tuple[int, int]] = (500, 500)

    def __init__(
        self,
        model: DynamicsModel,
        cost: Cost,
        *,
        horizon: int,
        x0_mean: ArrayLike,
        x0_cov: ArrayLike,
        action_bound: float,
        angle_indices: tuple[int, ...],
        state_bound: ArrayLike,
        bound_mode: str = "clip",
        observe_time: bool = False,
        render_mode: str | None = None,
    ) -> None:
        if not isinstance(model, DynamicsModel):
            raise ArgumentTypeError("model", f"expected a DynamicsModel, got {type(model).__name__}")
        if not isinstance(cost, Cost):
            raise ArgumentTypeError("cost", f"expected a Cost, got {type(cost).__name__}")
        if (cost.n, cost.m) != (model.n, model.m):
            raise InvalidArgumentError("cost", f"has (n, m)={(cost.n, cost.m)}, model has {(model.n, model.m)}")
        n, m = model.n, model.m
        self._init_episode(
            horizon=horizon, observe_time=observe_time, render_mode=render_mode, m=m,
            action_bound=as_positive_float("action_bound", action_bound),
        )
        self.model = model
        self.cost = cost
        mean = as_finite_array("x0_mean", x0_mean, ndim=1)
        if mean.shape != (n,):
            raise InvalidArgumentError("x0_mean", f"expected shape ({n},), got {mean.shape}")
        cov = as_finite_array("x0_cov", x0_cov, ndim=2)
        if cov.shape != (n, n):
            raise InvalidArgumentError("x0_cov", f"expected shape ({n}, {n}), got {cov.shape}")
        check_psd("x0_cov", cov)
        cov = 0.5 * (cov + cov.T)
        self.x0_mean = mean
        self.x0_cov = cov
        self.x0_mean.flags.writeable = False
        self.x0_cov.flags.writeable = False
        # a PSD square root for sampling (eigh copes with a singular or zero covariance)
        w, V = np.linalg.eigh(cov)
        self._x0_sqrt = V * np.sqrt(np.clip(w, 0.0, None))
        self.action_bound: float = self._bounds[0]
        """The torque/force limit (one scalar for every control, float32-representable)."""
        self.angle_indices = tuple(angle_indices)
        self.observation_map = AngleObservation(n, self.angle_indices)
        """The observation ↔ state map (:class:`~lqr_gym.observations.AngleObservation`)."""
        if bound_mode not in BOUND_MODES:
            raise InvalidArgumentError("bound_mode", f"expected one of {BOUND_MODES}, got {bound_mode!r}")
        self.bound_mode = bound_mode
        sb = np.array(np.broadcast_to(np.asarray(state_bound, dtype=np.float64), (n,)))
        self._plain = [i for i in range(n) if i not in self.angle_indices]
        if not np.all((sb[self._plain] > 0) & (sb[self._plain] <= _F32_MAX)):
            raise InvalidArgumentError("state_bound", f"must be > 0 and finite in float32, got {sb.tolist()}")
        sb[list(self.angle_indices)] = np.inf
        sb.flags.writeable = False
        self.state_bound: FloatArray = sb
        """Bounds ``(n,)`` of the non-angle state coordinates (``inf`` at the angles)."""
        self._lo, self._hi = -sb[self._plain], sb[self._plain]
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / model.dt))}

        box = self._observation_box(self.observation_map.observation_bounds(sb))
        assert isinstance(box, spaces.Box)
        self.observation_space = box
        self._obs_low, self._obs_high = box.low, box.high
        self.exit_penalty_rate, self.exit_penalty_terminal = self._max_costs()

        self.state: FloatArray = self._wrap(self.x0_mean.copy())
        self.last_u: FloatArray = np.zeros(m)
        self._renderer: Renderer | None = None

    # ------------------------------------------------------------------ helpers
    def _wrap(self, x: FloatArray) -> FloatArray:
        if self.angle_indices:
            idx = list(self.angle_indices)
            x[idx] = wrap_angle(x[idx])
        return x

    def _max_costs(self) -> tuple[float, float]:
        """Upper bounds ``(c̄, c̄_f)`` of the stage and terminal costs over the state box and the action box.

        For a :class:`~lqr_gym.costs.QuadraticCost` with goal ``g`` and wrapped angles, ``|d_i| ≤ h_i`` with
        ``h_i = π`` at an angle and ``state_bound_i + |g_i|`` elsewhere, so ``dᵀQd ≤ hᵀ|Q|h`` (entrywise
        absolute value; equality for the diagonal weights of these tasks) and ``uᵀRu ≤ bᵀ|R|b``. Only used
        by ``bound_mode="terminate"``; ``(0, 0)`` for other costs in ``"clip"`` mode.
        """
        from lqr_gym.costs import QuadraticCost

        cost = self.cost
        if not isinstance(cost, QuadraticCost):
            if self.bound_mode == "terminate":
                raise InvalidArgumentError("cost", "bound_mode='terminate' needs a QuadraticCost (for the penalty)")
            return 0.0, 0.0
        goal = np.asarray(cost.x_goal, dtype=np.float64)
        h = np.where(np.isinf(self.state_bound), np.pi, self.state_bound + np.abs(goal))
        b = np.full(self.model.m, self.action_bound)
        stage = float(h @ np.abs(cost.Q) @ h + b @ np.abs(cost.R) @ b)
        terminal = float(h @ np.abs(cost.Qf) @ h)
        return stage, terminal

    def exit_penalty(self, t: int) -> float:
        """Penalty of leaving the state box on the step that paid stage ``t``: ``(T − 1 − t)·c̄ + c̄_f``.

        ``c̄, c̄_f`` (:meth:`_max_costs`) bound every stage and terminal cost inside the box, so the penalty is
        at least the cost any policy staying inside would still have paid: ending the episode never pays.
        """
        return (self.horizon - 1 - t) * self.exit_penalty_rate + self.exit_penalty_terminal


    def _in_box(self, x: FloatArray) -> bool:
        xp = x[self._plain]
        return bool(np.all((xp >= self._lo) & (xp <= self._hi)))

    def _clamp(self, x: FloatArray) -> FloatArray:
        x[self._plain] = np.clip(x[self._plain], self._lo, self._hi)
        return x

    def _obs(self) -> FloatArray:
        obs = self.observation_map.observation_from_state(self.state)
        if self.observe_time:
            obs = np.append(obs, self._t / self._T)
        # the clamp only bites on a "terminate" exit step (NaN, from a simulation that blew up, reads as 0)
        return np.clip(np.nan_to_num(obs, nan=0.0), self._obs_low, self._obs_high)

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Start an episode at ``x0 ~ N(x0_mean, x0_cov)`` (drawn from ``self.np_random``) or ``options["x0"]``.

        A drawn ``x0`` is clamped into the state box; an ``options["x0"]`` outside it is refused. The info
        dict is empty (the linear envs' contract).

        Raises
        ------
        InvalidArgumentError
            Naming ``options`` for keys other than ``"x0"``, ``options['x0']`` for a wrong shape, NaN/inf or a
            state outside the box.
        """
        super().reset(seed=seed)
        n = self.model.n
        x0 = self._reset_options(options)
        if x0 is not None:
            x0 = as_finite_array("x0", x0, ndim=1)
            if x0.shape != (n,):
                raise InvalidArgumentError("x0", f"expected shape ({n},), got {x0.shape}")
            self._check_start(x0, -self.state_bound, self.state_bound, "the state box")
        if x0 is None:
            x0 = self._clamp(self.x0_mean + self._x0_sqrt @ self.np_random.standard_normal(n))
        self.state = self._wrap(np.array(x0, dtype=np.float64))
        self._begin_episode()
        self.last_u = np.zeros(self.model.m)
        if self.render_mode == "human":
            self.render()
        return self._obs(), {}

    def step(self, action: ArrayLike) -> tuple[FloatArray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Apply the (clipped) action for one ``dt``; reward ``−(stage cost [+ terminal cost on step T])``.

        Raises
        ------
        InvalidArgumentError, ArgumentTypeError
            Naming ``action``: wrong shape, NaN or inf, complex, strings or other non-real values.
        gymnasium.error.ResetNeeded
            When the episode is over (or was never started).
        """
        self._check_running()
        ul = self._read_action(action)
        clipped = self._clip(ul)
        u = np.array(ul)
        t = self._t
        stage = float(self.cost.stage(self.state, u, t))
        x_next = self._wrap(np.array(self.model.step(self.state, u), dtype=np.float64))
        terminated = False
        penalty = 0.0
        if self.bound_mode == "clip":
            x_next = self._clamp(x_next)
        elif not self._in_box(x_next):
            # NaN (a blown-up simulation) is outside too; the penalty keeps the reward finite
            terminated = True
            penalty = self.exit_penalty(t)
        truncated = t + 1 >= self._T and not terminated
        terminal = float(self.cost.terminal(x_next)) if truncated else penalty
        self._t = t + 1
        self.state = x_next
        self.last_u = u
        cost = stage + terminal
        info = self._info(stage, terminal, cost, t, clipped)
        obs = self._obs()
        if terminated:
            self._t = self._T  # the episode is over: the next step() raises ResetNeeded
        if self.render_mode == "human":
            self.render()
        return obs, -cost, terminated, truncated, info

    # ------------------------------------------------------------------ rendering
    def _draw(self, pg: Any, surface: Any) -> None:  # pragma: no cover - subclasses implement
        raise NotImplementedError

    def render(self) -> NDArray[np.uint8] | None:
        """Draw the current state: a frame ``(H, W, 3)`` uint8 in ``"rgb_array"`` mode, a window in ``"human"``."""
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render() without a render mode; make the env with "
                'render_mode="rgb_array" or render_mode="human".'
            )
            return None
        if self._renderer is None:
            w, h = self.frame_size
            name = type(self).__name__ if self.spec is None else self.spec.id
            self._renderer = Renderer(self.render_mode, w, h, int(self.metadata["render_fps"]), name)
        return self._renderer.frame(self._draw, f"t = {self.t}/{self.horizon}")

