"""``lqr_gym/PendulumBalance-v0``: keep the notes' nonlinear pendulum upright from a small tilt."""

from __future__ import annotations

from typing import Any

import numpy as np

from lqr_gym.costs import QuadraticCost
from lqr_gym.dynamics.pendulum import PendulumModel
from lqr_gym.envs.nonlinear import NonlinearControlEnv
from lqr_gym.envs.pendulum_swingup import MAX_SPEED
from lqr_gym.envs.rendering import draw_pendulum
from lqr_gym.validation import as_positive_float

__all__ = ["PendulumBalanceEnv"]


class PendulumBalanceEnv(NonlinearControlEnv):
    r"""
    ## Description

    The *nonlinear* point-mass pendulum of the notes (2.1.2), discretised by (2.1.3) — the same physics as
    ``LinearPendulum-v0``, whose ``A, B`` are exactly this model's Jacobians at the upright equilibrium —
    started near upright and to be held there. Because ``sin θ ≈ θ`` near upright, LQR on the
    linearisation (notes §2.2) is a strong *local* baseline, but not the exact optimum: the gap between it
    and iLQR/DDP (notes §2.4, §2.5) is the nonlinearity's effect.

    * dynamics ``m l² θ̈ = m g l sin θ + τ`` with ``g = 10``, ``l = 1``, ``m = 1``, ``Δt = 0.05``
      (:class:`~lqr_gym.dynamics.pendulum.PendulumModel`); ``θ = 0`` is upright;
    * horizon ``T = 200`` steps (10 s);
    * cost ``Σ_{t<T} (θ_t² + 0.1 θ̇_t² + 0.01 u_t²) + 100 θ_T² + 10 θ̇_T²`` (the swing-up task's cost),
      ``θ`` wrapped to ``(−π, π]``.

    ## Action Space

    ``Box(-10, 10, (1,), float32)``: torque in N·m (``10 = m g l``, the peak gravity torque). Under the
    documented start distribution the LQR policy (``|u| ≈ |21.8 θ + 6.7 θ̇|``, std ≈ 1.1 at ``t = 0``)
    stays far inside the bound. Clipped actions are counted in ``info``; NaN, inf, complex or non-numeric
    actions raise :class:`~lqr_gym.errors.InvalidArgumentError` / ``ArgumentTypeError`` naming ``action``.

    ## Observation Space

    ``Box([-1, -1, -8], [1, 1, 8], (3,), float64)``: ``[cos θ, sin θ, θ̇]`` as in Gymnasium's
    ``Pendulum-v1`` (``θ = 0`` upright; ``8 = max_speed`` rad/s). ``observe_time=True`` appends ``t/T``
    (bounds ``[0, 1]``). ``env.unwrapped.state`` is the true state ``(θ, θ̇)`` with ``θ`` wrapped to
    ``(−π, π]``; ``env.unwrapped.observation_map`` (an :class:`~lqr_gym.observations.AngleObservation`)
    and ``env.unwrapped.state_from_observation(obs)`` map between the two (``θ = atan2(sin θ, cos θ)``).

    **Speed limit.** As ``Pendulum-v1`` does, the env clamps ``θ̇`` to ``±max_speed`` (default 8 rad/s)
    after every step: part of the env's dynamics, unknown to the model (``env.unwrapped.model``) that the
    planners use. The LQR closed loop from the documented start never comes near it (``|θ̇| ≪ 1``); the
    falling pendulum reaches ``√(4g/l) ≈ 6.3`` rad/s at the bottom.

    ## Rewards

    ``r_t = −(θ_t² + 0.1 θ̇_t² + 0.01 u_t²)``, plus ``−(100 θ_T² + 10 θ̇_T²)`` on the last step: the return is
    exactly minus the cost of ``env.unwrapped.cost`` on the env's (clamped) trajectory. Since ``|θ| ≤ π``,
    ``|θ̇| ≤ 8`` and ``|u| ≤ 10``, every reward lies in ``[−(100π² + 640 + π² + 6.4 + 1), 0]`` ≈ ``[−1644.2, 0]``
    whatever the policy does. ``info`` carries ``t`` (the index of the stage just paid), ``stage_cost``,
    ``terminal_cost``, ``cost``, ``clipped``, ``n_clipped``.

    ## Starting State

    ``x_0 ~ N(0, diag(0.05², 0.05²))`` from ``self.np_random`` (``x0_std`` sets the standard deviation;
    ``θ̇_0`` is clamped to ``±max_speed``); ``reset(options={"x0": x0})`` starts exactly at the state ``x0``
    (``(θ, θ̇)``, not an observation; ``|θ̇_0| > max_speed`` is refused). Reset ``info`` is ``{}``.

    ## Episode End

    ``truncated=True`` after ``horizon`` steps (no registry ``TimeLimit``); never ``terminated``.
    ``step`` before ``reset`` or after the end raises :class:`gymnasium.error.ResetNeeded`.

    ## Arguments

    ```python
    gym.make("lqr_gym/PendulumBalance-v0", horizon=200, action_bound=10.0, x0_std=0.05,
             g=10.0, l=1.0, m=1.0, dt=0.05, friction=0.0, max_speed=8.0, observe_time=False, render_mode=None)
    ```

    ## References

    Notes (2.1.2), (2.1.3), §2.2, §2.4; Gymnasium's ``Pendulum-v1`` for the look.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}  # noqa: RUF012

    def __init__(
        self,
        horizon: int = 200,
        action_bound: float = 10.0,
        x0_std: float = 0.05,
        g: float = 10.0,
        l: float = 1.0,
        m: float = 1.0,
        dt: float = 0.05,
        friction: float = 0.0,
        max_speed: float = MAX_SPEED,
        observe_time: bool = False,
        render_mode: str | None = None,
    ) -> None:
        std = as_positive_float("x0_std", x0_std, allow_zero=True)
        super().__init__(
            PendulumModel(g=g, l=l, mass=m, dt=dt, friction=friction),
            QuadraticCost(Q=np.diag([1.0, 0.1]), R=[[0.01]], Qf=np.diag([100.0, 10.0]), wrap=(0,)),
            horizon=horizon,
            x0_mean=[0.0, 0.0],
            x0_cov=std**2 * np.eye(2),
            action_bound=action_bound,
            angle_indices=(0,),
            state_bound=[np.inf, as_positive_float("max_speed", max_speed)],
            bound_mode="clip",
            observe_time=observe_time,
            render_mode=render_mode,
        )

    def _draw(self, pg: Any, surface: Any) -> None:
        draw_pendulum(pg, surface, float(self.state[0]), float(self.last_u[0]) / self.action_bound)
