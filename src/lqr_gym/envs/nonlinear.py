"""The machinery the four nonlinear envs share (one copy): a :class:`DynamicsModel` plus a :class:`Cost`.

Each task file (``pendulum_balance.py``, ``pendulum_swingup.py``, ``cartpole_balance.py``,
``cartpole_swingup.py``) is a thin subclass that fixes the model, the cost, the horizon, the initial
distribution and the action bound, and documents them.
"""

from __future__ import annotations

from typing import Any, ClassVar, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from lqr_gym.costs import Cost
from lqr_gym.dynamics.base import DynamicsModel, as_positive_float, wrap_angle
from lqr_gym.envs.rendering import Renderer, RendererOwner
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.validation import as_finite_array, as_int, check_psd

__all__ = ["NonlinearControlEnv"]

FloatArray = NDArray[np.float64]

#: Observation bound of coordinates that are unbounded in principle (finite so that the env checkers,
#: which warn about infinite bounds, stay quiet; a state this large means the simulation blew up).
UNBOUNDED = float(np.finfo(np.float32).max)


class NonlinearControlEnv(RendererOwner, gym.Env[FloatArray, NDArray[np.float32]]):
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
        State coordinates that are angles: kept wrapped to ``(−π, π]`` in the state and observation.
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
        observe_time: bool = False,
        render_mode: str | None = None,
    ) -> None:
        if not isinstance(model, DynamicsModel):
            raise ArgumentTypeError("model", f"expected a DynamicsModel, got {type(model).__name__}")
        if not isinstance(cost, Cost):
            raise ArgumentTypeError("cost", f"expected a Cost, got {type(cost).__name__}")
        if (cost.n, cost.k) != (model.n, model.k):
            raise InvalidArgumentError("cost", f"has (n, k)={(cost.n, cost.k)}, model has {(model.n, model.k)}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InvalidArgumentError(
                "render_mode", f"expected None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        if not isinstance(observe_time, (bool, np.bool_)):
            raise ArgumentTypeError("observe_time", f"expected a bool, got {observe_time!r}")
        n, k = model.n, model.k
        self.model = model
        self.cost = cost
        self.horizon = as_int("horizon", horizon, minimum=1)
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
        self.action_bound = as_positive_float("action_bound", action_bound)
        self.angle_indices = tuple(angle_indices)
        self.observe_time = bool(observe_time)
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / model.dt))}

        bound = np.float32(self.action_bound)
        self.action_space = spaces.Box(-bound, bound, shape=(k,), dtype=np.float32)
        high = np.full(n + int(self.observe_time), UNBOUNDED)
        high[list(self.angle_indices)] = np.pi
        low = -high
        if self.observe_time:
            low[-1], high[-1] = 0.0, 1.0
        self.observation_space = spaces.Box(low, high, dtype=np.float64)

        self.state: FloatArray = self._wrap(self.x0_mean.copy())
        self.t = 0
        self.n_clipped = 0
        self.last_u: FloatArray = np.zeros(k)
        self._renderer: Renderer | None = None

    # ------------------------------------------------------------------ helpers
    def _wrap(self, x: FloatArray) -> FloatArray:
        if self.angle_indices:
            idx = list(self.angle_indices)
            x[idx] = wrap_angle(x[idx])
        return x

    def _obs(self) -> FloatArray:
        obs = self.state.copy()
        if self.observe_time:
            obs = np.append(obs, self.t / self.horizon)
        return obs

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Start an episode at ``x0 ~ N(x0_mean, x0_cov)`` (drawn from ``self.np_random``) or ``options["x0"]``."""
        super().reset(seed=seed)
        n = self.model.n
        if options is not None and not isinstance(options, dict):
            raise ArgumentTypeError("options", f"expected a dict or None, got {type(options).__name__}")
        if options and options.get("x0") is not None:
            x0 = as_finite_array("options['x0']", options["x0"], ndim=1)
            if x0.shape != (n,):
                raise InvalidArgumentError("options['x0']", f"expected shape ({n},), got {x0.shape}")
        else:
            x0 = self.x0_mean + self._x0_sqrt @ self.np_random.standard_normal(n)
        self.state = self._wrap(np.array(x0, dtype=np.float64))
        self.t = 0
        self.n_clipped = 0
        self.last_u = np.zeros(self.model.k)
        if self.render_mode == "human":
            self.render()
        return self._obs(), {"t": 0}

    def step(self, action: ArrayLike) -> tuple[FloatArray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Apply the (clipped) action for one ``dt``; reward ``−(stage cost [+ terminal cost on step T])``."""
        if self.t >= self.horizon:
            raise gym.error.ResetNeeded(
                f"the episode ended after horizon={self.horizon} steps; call reset() before step()"
            )
        k = self.model.k
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ArgumentTypeError("action", f"expected {k} real number(s), got {action!r}") from None
        if a.shape not in ((k,), ()) or (a.shape == () and k != 1):
            raise InvalidArgumentError("action", f"expected shape ({k},), got {a.shape}")
        a = a.reshape(k)
        if np.any(np.isnan(a)):
            raise InvalidArgumentError("action", f"contains NaN: {a.tolist()}")
        u = np.clip(a, -self.action_bound, self.action_bound)
        clipped = bool(np.any(u != a))
        self.n_clipped += int(clipped)
        stage = float(self.cost.stage(self.state, u, self.t))
        x_next = self.model.step(self.state, u)
        self.t += 1
        truncated = self.t >= self.horizon
        terminal = float(self.cost.terminal(x_next)) if truncated else 0.0
        self.state = self._wrap(np.array(x_next, dtype=np.float64))
        self.last_u = u
        cost = stage + terminal
        info = {
            "t": self.t,
            "stage_cost": stage,
            "terminal_cost": terminal,
            "cost": cost,
            "clipped": clipped,
            "n_clipped": self.n_clipped,
        }
        if self.render_mode == "human":
            self.render()
        return self._obs(), -cost, False, truncated, info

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

