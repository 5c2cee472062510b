"""``TimeVaryingPendulum-v0``: a pendulum whose rod is reeled in during the episode, LTV dynamics (2.3.1)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqr_gym.envs.linear_pendulum import PendulumParams, pendulum_defaults, pendulum_matrices
from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv, LinearQuadraticVectorEnv
from lqr_gym.problems import LQProblem
from lqr_gym.validation import as_horizon, as_scalar

__all__ = ["TimeVaryingPendulumEnv", "TimeVaryingPendulumVectorEnv", "reeled_lengths"]


def reeled_lengths(l_start: float, l_end: float, horizon: int) -> NDArray[np.float64]:
    """Rod length at the start of each step, ``l_t = l_start + (l_end − l_start)·t/T``, ``t = 0..T−1``."""
    l0 = as_scalar("l", l_start, minimum=0.0, strict=True)
    l1 = as_scalar("l_end", l_end, minimum=0.0, strict=True)
    T = as_horizon(horizon)
    return np.asarray(l0 + (l1 - l0) * np.arange(T) / T)


class TimeVaryingPendulumEnv(LinearQuadraticEnv):
    r"""Balance a pendulum whose rod is reeled in: linear time-varying dynamics (2.3.1).

    ## Description

    The linear pendulum (2.1.3) with a rod length that shrinks linearly over the episode,
    ``l_t = l + (l_end − l)·t/T`` (1 m → 0.5 m by default), at fixed bob mass ``m``. At each step the
    notes' discretisation is applied with the current length, ``α_t = g/l_t`` and inertia ``m l_t²``::

        A_t = [[1 + ½Δt²α_t, Δt], [α_tΔt, 1]],      B_t = [[½Δt²], [Δt]] / (m l_t²)

    (the effect of the changing inertia on θ̇ itself, ``d(m l² θ̇)/dt``, is not modelled: the rod is reeled
    in slowly and each step uses the instantaneous parameters). The shorter rod is more unstable (α grows
    from 10 to 20) but easier to turn (``B`` grows 4×), so the optimal gains ``K_t`` of (2.3.4) change
    throughout the episode: a policy that does not know the time (``observe_time=False``) cannot be exactly
    optimal.

    ## Action Space

    ``Box(-1, 1, (1,), float32)`` in the default RL units: the action ``a`` is the torque τ (N·m) divided by the
    action scale ``u_scale = scales.action``, so the Box allows ``|u_phys| ≤ u_scale`` (numbers under Units);
    actions outside are clipped to ``±action_bound`` and counted in ``info``.

    With ``units="physical"``: ``Box(-1, 1, (1,), float32)``: the torque ``τ`` (N·m), clipped to ``±action_bound``.

    ## Observation Space

    ``Box(-b, b, (2,), float64)`` with ``b = region_halfwidth`` in the default RL units: the physical state divided
    by the state scale ``s = scales.state``, i.e. (θ (rad)/s_1, θ̇ (rad/s)/s_2), plus ``t/T ∈ [0, 1]`` with
    ``observe_time=True``. The Box is the divergence region.

    With ``units="physical"``: ``Box(-region, region, (2,), float64)`` (the divergence region): ``(θ, θ̇)`` (plus
    ``t/T`` if ``observe_time``, recommended).

    ## Rewards

    In the default RL units ``r_t = −c_t(x_t, u_t)/c`` with ``c = scales.cost``: the physical cost below divided by
    ``c``, so the optimal expected return is ``−J*`` (``env.unwrapped.optimal_cost``). A state that leaves the
    region ends the episode (``terminated=True``) with the exit penalty ``J*_τ(x_τ)`` in the reward; the union bound
    on the probability that the optimal policy leaves the region or reaches the action Box's edge is
    ``env.unwrapped.exit_probability_bound`` (numbers under Units).

    With ``units="physical"``: ``r_t = −(x_tᵀQx_t + u_tᵀRu_t)`` with ``LinearPendulum-v0``'s weights (optimal
    episode cost ≈ 24).

    ## Starting State

    ``θ₀, θ̇₀ ~ N(0, σ₀²)``, ``σ₀ = 0.002``. The optimal torque from any 5σ start stays below ≈ 0.23 N·m:
    the unit bound is > 4× what the optimum needs.

    ## Episode End

    Truncated after ``horizon`` steps (default 200); ``terminated=True`` (reward includes the exit penalty
    ``J*_τ(x_τ)``) when the state
    leaves the divergence region (see :mod:`lqr_gym.envs.linear_quadratic`).

    ## Arguments

    ``gym.make("lqr_gym/TimeVaryingPendulum-v0", l=1.0, l_end=0.5, g=10.0, m=1.0, dt=0.05, Q=None,
    R=None, Qf=None, horizon=200, x0_mean=None, x0_cov=None, action_bound=1.0, observe_time=False)``.

    ## Units

    ``units="rl"`` (default): observations ``(θ, θ̇)`` divided by the state scale ``s``, actions in ``[−1, 1]``
    times ``u_scale``, costs divided by ``c`` (``env.unwrapped.scales``; automatic rule of
    :func:`lqr_gym.envs.scaling.rl_scales` applied once to the default configuration). These are **the task's
    units**: other kwargs (``horizon``, ``x0_cov``, ``Q``, ...) change the problem, not the units, the region or the
    Boxes, so a model trained on one configuration loads for another; an env warns when its own configuration's
    bound ``exit_probability_bound`` exceeds 10⁻⁹ (:mod:`lqr_gym.envs.linear_quadratic`). Numbers of the default
    configuration (read from ``env.unwrapped``; a test checks them to the printed precision): ``scales.state`` =
    (0.002, 0.00273), ``scales.action`` = (0.315), ``scales.cost`` = 6.16, ``optimal_cost`` = 3.9 (J* in physical
    units: 24.03), ``region_halfwidth`` = 6.5, ``exit_probability_bound`` = 3.2e-10. ``units="physical"`` gives the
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
        l_end: float = 0.5,
        **kwargs: Any,
    ) -> None:
        p = PendulumParams.from_kwargs(type(self).__name__, kwargs)
        lengths = reeled_lengths(p.l, l_end, p.horizon)
        self.lengths = lengths
        """Rod length ``l_t`` at the start of each step (m)."""
        mats = [pendulum_matrices(p.g, lt, p.m, p.dt) for lt in lengths]
        A = np.stack([a for a, _ in mats])
        B = np.stack([b for _, b in mats])
        d = pendulum_defaults(2, p.Q, p.R, p.x0_mean, p.x0_cov)
        problem = LQProblem.create(
            A, B, d["Q"], d["R"], horizon=len(lengths), Qf=p.Qf, x0_mean=d["x0_mean"], x0_cov=d["x0_cov"]
        )
        super().__init__(problem, **p.env_kwargs())


class TimeVaryingPendulumVectorEnv(LinearQuadraticVectorEnv):
    """Native vector version of :class:`TimeVaryingPendulumEnv`."""

    env_class = TimeVaryingPendulumEnv
