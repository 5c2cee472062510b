"""``lqr_gym/PendulumSwingUp-v0``: swing the notes' nonlinear pendulum up from hanging, torque-limited."""

from __future__ import annotations

from typing import Any

import numpy as np

from lqr_gym.costs import QuadraticCost
from lqr_gym.dynamics.pendulum import PendulumModel
from lqr_gym.envs.nonlinear import NonlinearControlEnv
from lqr_gym.envs.rendering import draw_pendulum
from lqr_gym.validation import as_positive_float

__all__ = ["MAX_SPEED", "PendulumSwingUpEnv"]

MAX_SPEED = 8.0
"""Default clamp of the pendulum tasks' angular velocity in rad/s: Gymnasium Pendulum-v1's ``max_speed``."""


class PendulumSwingUpEnv(NonlinearControlEnv):
    r"""
    ## Description

    The swing-up benchmark of DESIGN.md: the point-mass pendulum of the notes (2.1.2), discretised by
    (2.1.3), starts hanging straight down and must be brought to the upright position with a torque that
    is too weak (``|τ| ≤ 3`` against a peak gravity torque ``m g l = 10``) to lift it directly — it has to
    be pumped. The defaults *are* the named benchmark problem:

    * dynamics ``m l² θ̈ = m g l sin θ + τ`` with ``g = 10``, ``l = 1``, ``m = 1``, ``Δt = 0.05``,
      ``θ_{t+1} = θ_t + Δt θ̇_t + ½Δt² θ̈_t``, ``θ̇_{t+1} = θ̇_t + Δt θ̈_t``
      (:class:`~lqr_gym.dynamics.pendulum.PendulumModel`); ``θ = 0`` is upright;
    * horizon ``T = 100`` steps (5 s), start ``x_0 = (π, 0)``;
    * cost ``Σ_{t=0}^{99} (θ_t² + 0.1 θ̇_t² + 0.01 u_t²) + 100 θ_100² + 10 θ̇_100²`` with ``θ`` wrapped to
      ``(−π, π]``.

    The optimum is not known in closed form; the iLQR/DDP agents find a local optimum (DESIGN.md quotes
    a box-constrained L-BFGS-B reference).

    ## Action Space

    ``Box(-3, 3, (1,), float32)``: the torque ``τ`` at the pivot in N·m. Actions outside the box are
    clipped (``info["clipped"]``, ``info["n_clipped"]``); NaN, inf, complex or non-numeric actions raise
    :class:`~lqr_gym.errors.InvalidArgumentError` / ``ArgumentTypeError`` naming ``action``.

    ## Observation Space

    ``Box([-1, -1, -8], [1, 1, 8], (3,), float64)``: ``[cos θ, sin θ, θ̇]`` as in Gymnasium's
    ``Pendulum-v1`` (``θ = 0`` upright, so hanging is ``[−1, 0, 0]``; ``8 = max_speed`` rad/s). With
    ``observe_time=True`` the time fraction ``t/T`` ∈ [0, 1] is appended. ``env.unwrapped.state`` is the
    true state ``(θ, θ̇)`` in rad and rad/s with ``θ`` wrapped to ``(−π, π]`` (the dynamics are 2π-periodic
    in ``θ``, so wrapping changes nothing but the representation — a planner comparing states with a
    nominal trajectory should wrap the angle difference). ``env.unwrapped.observation_map`` (an
    :class:`~lqr_gym.observations.AngleObservation`) and ``env.unwrapped.state_from_observation(obs)`` map
    observations back to states (``θ = atan2(sin θ, cos θ)``); the analytic agents use them.

    **Speed limit.** As ``Pendulum-v1`` does, the env clamps ``θ̇`` to ``±max_speed`` (default 8 rad/s)
    after every step: part of the env's dynamics, unknown to the model (``env.unwrapped.model``) the
    planners use. The benchmark's best known trajectory peaks at ``|θ̇| ≈ 4.8`` rad/s, far inside it.

    ## Rewards

    ``r_t = −(θ_t² + 0.1 θ̇_t² + 0.01 u_t²)`` with ``u_t`` the clipped torque, and on the last step also
    ``−(100 θ_T² + 10 θ̇_T²)``; so the undiscounted return is exactly minus the benchmark cost
    (``env.unwrapped.cost``, a :class:`~lqr_gym.costs.QuadraticCost`) of the env's trajectory. Since
    ``|θ| ≤ π``, ``|θ̇| ≤ 8``, ``|u| ≤ 3``, every reward lies in ``[−(101π² + 646.49), 0]`` ≈ ``[−1643.3, 0]``
    whatever the policy does. ``info`` carries ``t`` (the index of the stage just paid), ``stage_cost``,
    ``terminal_cost``, ``cost`` (their sum), ``clipped`` and ``n_clipped``.

    ## Starting State

    ``x_0 = (π, 0) + ε`` with ``ε ~ N(0, 0.01² I)`` drawn from ``self.np_random`` (``x0_std=0`` removes
    it); ``reset(options={"x0": x0})`` starts exactly at the *state* ``x0 = (θ, θ̇)`` (so
    ``options={"x0": [np.pi, 0]}`` is the benchmark's start; ``|θ̇_0| > max_speed`` is refused). Reset
    ``info`` is ``{}``.

    ## Episode End

    ``truncated=True`` after ``horizon`` steps (the env's own limit: no registry ``TimeLimit``);
    never ``terminated``. ``step`` before ``reset`` or after the end raises
    :class:`gymnasium.error.ResetNeeded`.

    ## Arguments

    ```python
    gym.make("lqr_gym/PendulumSwingUp-v0", horizon=100, action_bound=3.0, x0_std=0.01,
             g=10.0, l=1.0, m=1.0, dt=0.05, friction=0.0, max_speed=8.0, observe_time=False, render_mode=None)
    ```

    ``render_mode`` is ``"rgb_array"`` (500×500 frames) or ``"human"`` (needs ``pip install
    "lqr_gym[render]"``).

    ## References

    Notes (2.1.2), (2.1.3), §2.4 (iLQR), §2.5 (DDP); Gymnasium's ``Pendulum-v1`` for the look.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}  # noqa: RUF012

    def __init__(
        self,
        horizon: int = 100,
        action_bound: float = 3.0,
        x0_std: float = 0.01,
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
            x0_mean=[np.pi, 0.0],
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
