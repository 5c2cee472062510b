"""``LinearPendulum-v0``: the inverted pendulum linearised at upright, (2.1.3).

The pieces the pendulum family shares (:func:`pendulum_matrices`, the default weights, :class:`PendulumParams`)
live in :mod:`lqr_gym.envs.pendulum_params` and are re-exported here.
"""

from __future__ import annotations

from typing import Any

from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv, LinearQuadraticVectorEnv
from lqr_gym.envs.pendulum_params import (
    PENDULUM_Q,
    PENDULUM_R,
    PENDULUM_X0_STD,
    PendulumParams,
    linear_pendulum_problem,
    pendulum_defaults,
    pendulum_matrices,
)

__all__ = [
    "PENDULUM_Q",
    "PENDULUM_R",
    "PENDULUM_X0_STD",
    "LinearPendulumEnv",
    "LinearPendulumVectorEnv",
    "PendulumParams",
    "linear_pendulum_problem",
    "pendulum_defaults",
    "pendulum_matrices",
]


class LinearPendulumEnv(LinearQuadraticEnv):
    r"""Balance an inverted pendulum with the linearised dynamics of the notes (2.1.3).

    ## Description

    A point mass ``m`` on a massless rod of length ``l``, torque-actuated at the pivot, near the upright
    position (``θ = 0`` up). The notes' pendulum (2.1.2) ``m l² θ̈ = m g l sin θ + τ`` linearised
    (``sin θ ≈ θ``) and discretised with (2.1.3)::

        x = (θ, θ̇),  A = [[1 + ½Δt²α, Δt], [αΔt, 1]],  B = [[½Δt²], [Δt]] / (m l²),  α = g/l

    with ``g = 10``, ``l = 1``, ``m l² = 1``, ``Δt = 0.05`` by default. Upright is unstable (``A`` has the
    eigenvalue 1.164); the optimal policy is the finite-horizon LQR ``u_t = K_t x_t`` (2.2.11).

    ## Action Space

    ``Box(-1, 1, (1,), float32)`` in the default RL units: the action ``a`` is the torque τ (N·m) divided by the
    action scale ``u_scale = scales.action``, so the Box allows ``|u_phys| ≤ u_scale`` (numbers under Units);
    actions outside are clipped to ``±action_bound`` and counted in ``info``.

    With ``units="physical"``: ``Box(-1, 1, (1,), float32)``: the torque ``τ`` in N·m, clipped to ``±action_bound``
    (default 1).

    ## Observation Space

    ``Box(-b, b, (2,), float64)`` with ``b = region_halfwidth`` in the default RL units: the physical state divided
    by the state scale ``s = scales.state``, i.e. (θ (rad)/s_1, θ̇ (rad/s)/s_2), plus ``t/T ∈ [0, 1]`` with
    ``observe_time=True``. The Box is the divergence region.

    With ``units="physical"``: ``Box(-region, region, (2,), float64)`` (the divergence region): ``(θ, θ̇)`` in rad,
    rad/s (plus ``t/T`` if ``observe_time``).

    ## Rewards

    In the default RL units ``r_t = −c_t(x_t, u_t)/c`` with ``c = scales.cost``: the physical cost below divided by
    ``c``, so the optimal expected return is ``−J*`` (``env.unwrapped.optimal_cost``). A state that leaves the
    region ends the episode (``terminated=True``) with the exit penalty ``J*_τ(x_τ)`` in the reward; the union bound
    on the probability that the optimal policy leaves the region or reaches the action Box's edge is
    ``env.unwrapped.exit_probability_bound`` (numbers under Units).

    With ``units="physical"``: ``r_t = −(x_tᵀQx_t + u_tᵀRu_t)`` (2.1.1) with ``Q = diag(1, 0.1)/σ₀²``, ``R =
    0.01/σ₀²``, ``σ₀ = 0.002``: Pendulum-v1-like weights measured in units of the initial spread, so the optimal
    episode cost is ≈ 24 whatever ``σ₀`` is. Optional terminal cost ``x_TᵀQf x_T`` in the last reward (default none,
    as in §2.2).

    ## Starting State

    ``θ₀, θ̇₀ ~ N(0, σ₀²)`` independently, ``σ₀ = 0.002`` rad (rad/s). The optimal torque from a 5σ start is
    at most ≈ 0.23 N·m, so the unit bound is > 4× what the optimum ever needs (a test checks this). A
    torque of 1 N·m against gravity's ``m g l θ = 10θ`` can hold ``|θ| < 0.1`` rad: the task is the
    small-angle regime where the linearisation is accurate.

    ## Episode End

    Truncated after ``horizon`` steps (default 200, i.e. 10 s); ``terminated=True`` (reward includes the exit
    penalty ``J*_τ(x_τ)``) when the state
    leaves the divergence region (see :mod:`lqr_gym.envs.linear_quadratic`).

    ## Arguments

    ``gym.make("lqr_gym/LinearPendulum-v0", g=10.0, l=1.0, m=1.0, dt=0.05, Q=None, R=None, Qf=None,
    horizon=200, x0_mean=None, x0_cov=None, action_bound=1.0, observe_time=False)``; ``Q``, ``R``,
    ``Qf`` in the standard form, ``x0_mean``/``x0_cov`` override the initial distribution.

    ## Units

    ``units="rl"`` (default): observations ``(θ, θ̇)`` divided by the state scale ``s``, actions in ``[−1, 1]``
    times ``u_scale``, costs divided by ``c`` (``env.unwrapped.scales``; automatic rule of
    :func:`lqr_gym.envs.scaling.rl_scales` applied once to the default configuration). These are **the task's
    units**: other kwargs (``horizon``, ``x0_cov``, ``Q``, ...) change the problem, not the units, the region or the
    Boxes, so a model trained on one configuration loads for another; an env warns when its own configuration's
    bound ``exit_probability_bound`` exceeds 10⁻⁹ (:mod:`lqr_gym.envs.linear_quadratic`). Numbers of the default
    configuration (read from ``env.unwrapped``; a test checks them to the printed precision): ``scales.state`` =
    (0.002, 0.00275), ``scales.action`` = (0.319), ``scales.cost`` = 6.27, ``optimal_cost`` = 3.85 (J* in physical
    units: 24.17), ``region_halfwidth`` = 6.5, ``exit_probability_bound`` = 3.1e-10. ``units="physical"`` gives the
    task in the physical units described above (same region, ``env.unwrapped.physical_problem``);
    ``scales=Scales(...)`` and ``region=b`` override.

    ## Version History

    * v0: initial version.
    """

    fixed_units = True
    """The task's units are those of its default configuration (:func:`~lqr_gym.envs.linear_quadratic.task_units`)."""

    pendulum_angles = (0,)

    def __init__(
        self,
        **kwargs: Any,
    ) -> None:
        params = PendulumParams.from_kwargs(type(self).__name__, kwargs)
        super().__init__(params.problem(), **params.env_kwargs())


class LinearPendulumVectorEnv(LinearQuadraticVectorEnv):
    """Native vector version of :class:`LinearPendulumEnv` (``gym.make_vec("lqr_gym/LinearPendulum-v0")``)."""

    env_class = LinearPendulumEnv
