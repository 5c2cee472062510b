"""``AffinePendulum-v0``: the linear pendulum pushed by a constant disturbance torque, affine dynamics (2.3.5)."""

from __future__ import annotations

from typing import Any

import numpy as np

from lqr_gym.envs.linear_pendulum import PendulumParams
from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv, LinearQuadraticVectorEnv
from lqr_gym.validation import as_scalar

__all__ = ["AffinePendulumEnv", "AffinePendulumVectorEnv"]


class AffinePendulumEnv(LinearQuadraticEnv):
    r"""Balance the linear pendulum against a constant disturbance torque: affine dynamics (2.3.5).

    ## Description

    ``LinearPendulum-v0`` (2.1.3) with a constant torque ``d`` acting on the pendulum besides the motor's
    (a steady wind, or a miscalibrated motor offset), so ``θ̈ = αθ + (τ + d)/(m l²)`` and::

        x_{t+1} = A x_t + B u_t + c,      c = B d      (the offset x^off of (2.3.5))

    The optimal policy is affine, ``u_t = K_t x_t + k_t`` (2.3.7), solved in homogeneous coordinates (2.3.6):
    it settles at a small tilt where gravity and the motor share the work of cancelling ``d`` (with the
    default weights, the motor supplies half of it).

    ## Action Space

    ``Box(-1, 1, (1,), float32)`` in the default RL units: the action ``a`` is the motor torque τ (N·m) divided by
    the action scale ``u_scale = scales.action``, so the Box allows ``|u_phys| ≤ u_scale`` (numbers under Units);
    actions outside are clipped to ``±action_bound`` and counted in ``info``.

    With ``units="physical"``: ``Box(-1, 1, (1,), float32)``: the motor torque ``τ`` (N·m), clipped to
    ``±action_bound``.

    ## Observation Space

    ``Box(-b, b, (2,), float64)`` with ``b = region_halfwidth`` in the default RL units: the physical state divided
    by the state scale ``s = scales.state``, i.e. (θ (rad)/s_1, θ̇ (rad/s)/s_2), plus ``t/T ∈ [0, 1]`` with
    ``observe_time=True``. The Box is the divergence region.

    With ``units="physical"``: ``Box(-region, region, (2,), float64)`` (the divergence region): ``(θ, θ̇)`` (plus
    ``t/T`` if ``observe_time``).

    ## Rewards

    In the default RL units ``r_t = −c_t(x_t, u_t)/c`` with ``c = scales.cost``: the physical cost below divided by
    ``c``, so the optimal expected return is ``−J*`` (``env.unwrapped.optimal_cost``). A state that leaves the
    region ends the episode (``terminated=True``) with the exit penalty ``J*_τ(x_τ)`` in the reward; the union bound
    on the probability that the optimal policy leaves the region or reaches the action Box's edge is
    ``env.unwrapped.exit_probability_bound`` (numbers under Units).

    With ``units="physical"``: ``r_t = −(x_tᵀQx_t + u_tᵀRu_t)`` with ``LinearPendulum-v0``'s weights (``Q = diag(1,
    0.1)/σ₀²``, ``R = 0.01/σ₀²``, ``σ₀ = 0.002``). Holding off the disturbance costs about 0.5 per step, so the
    optimal episode cost (≈ 127) is mostly the price of the disturbance; a policy that ignores it pays far more.

    ## Starting State

    ``θ₀, θ̇₀ ~ N(0, σ₀²)``, ``σ₀ = 0.002``. With ``d = 0.02`` N·m the optimal torque from any 5σ start stays
    below ≈ 0.26 N·m: the unit bound is > 3.8× what the optimum needs.

    ## Episode End

    Truncated after ``horizon`` steps (default 200); ``terminated=True`` (reward includes the exit penalty
    ``J*_τ(x_τ)``) when the state
    leaves the divergence region (see :mod:`lqr_gym.envs.linear_quadratic`).

    ## Arguments

    ``gym.make("lqr_gym/AffinePendulum-v0", disturbance=0.02, g=10.0, l=1.0, m=1.0, dt=0.05, Q=None,
    R=None, Qf=None, horizon=200, x0_mean=None, x0_cov=None, action_bound=1.0, observe_time=False)``.

    ## Units

    ``units="rl"`` (default): observations ``(θ, θ̇)`` divided by the state scale ``s``, actions in ``[−1, 1]``
    times ``u_scale``, costs divided by ``c`` (``env.unwrapped.scales``; automatic rule of
    :func:`lqr_gym.envs.scaling.rl_scales` applied once to the default configuration). These are **the task's
    units**: other kwargs (``horizon``, ``x0_cov``, ``Q``, ...) change the problem, not the units, the region or the
    Boxes, so a model trained on one configuration loads for another; an env warns when its own configuration's
    bound ``exit_probability_bound`` exceeds 10⁻⁹ (:mod:`lqr_gym.envs.linear_quadratic`). Numbers of the default
    configuration (read from ``env.unwrapped``; a test checks them to the printed precision): ``scales.state`` =
    (0.002, 0.005), ``scales.action`` = (0.35), ``scales.cost`` = 8.8, ``optimal_cost`` = 14.5 (J* in physical
    units: 127.3), ``region_halfwidth`` = 6.5, ``exit_probability_bound`` = 1.3e-10. ``units="physical"`` gives the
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
        *,
        disturbance: float = 0.02,
        **kwargs: Any,
    ) -> None:
        d = as_scalar("disturbance", disturbance)
        p = PendulumParams.from_kwargs(type(self).__name__, kwargs)
        _, B = p.matrices()
        self.disturbance = d
        """The constant disturbance torque ``d`` (N·m)."""
        problem = p.problem(offset=np.asarray(B[:, 0] * d))
        super().__init__(problem, **p.env_kwargs())


class AffinePendulumVectorEnv(LinearQuadraticVectorEnv):
    """Native vector version of :class:`AffinePendulumEnv`."""

    env_class = AffinePendulumEnv
