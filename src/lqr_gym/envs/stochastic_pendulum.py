"""``StochasticPendulum-v0``: the linear pendulum kicked by random torques, Gaussian process noise (2.5.2)."""

from __future__ import annotations

from typing import Any

from numpy.typing import ArrayLike

from lqr_gym.envs.linear_pendulum import PendulumParams
from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv, LinearQuadraticVectorEnv
from lqr_gym.validation import as_scalar

__all__ = ["StochasticPendulumEnv", "StochasticPendulumVectorEnv"]


class StochasticPendulumEnv(LinearQuadraticEnv):
    r"""Balance the linear pendulum under random torque kicks: Gaussian process noise (2.5.2).

    ## Description

    ``LinearPendulum-v0`` (2.1.3) with a random disturbance torque ``w_t ~ N(0, s²)`` acting during each
    step, so ``x_{t+1} = A x_t + B (u_t + w_t)``, i.e. (2.5.2) with::

        ε_t ~ N(0, Σ),      Σ = s² B Bᵀ      (rank one: the kicks act through the actuator's channel)

    unless ``noise_cov`` is given directly. The optimal policy is the deterministic LQR policy — noise
    does not change it — and the optimal expected cost gains the trace terms ``Σ_t tr(V_{t+1} Σ)`` (2.5.8).
    ``ε_t`` is drawn from the env's ``np_random`` (in blocks, right after ``x_0`` at reset).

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

    With ``units="physical"``: ``r_t = −(x_tᵀQx_t + u_tᵀRu_t)`` with ``LinearPendulum-v0``'s weights. With the
    default ``s = 0.01`` N·m the noise roughly doubles the optimal expected cost (≈ 46 against ≈ 24 without noise).

    ## Starting State

    ``θ₀, θ̇₀ ~ N(0, σ₀²)``, ``σ₀ = 0.002``. The optimal torque stays far inside the unit bound: its largest
    magnitude over an episode is set mostly by ``x_0`` (≈ 0.04 N·m on average) and stayed below 0.25 N·m in
    each of 2·10⁴ simulated episodes (the noise is unbounded, so here "never saturates" is statistical).

    ## Episode End

    Truncated after ``horizon`` steps (default 200); ``terminated=True`` (reward includes the exit penalty
    ``J*_τ(x_τ)``) when the state
    leaves the divergence region (see :mod:`lqr_gym.envs.linear_quadratic`).

    ## Arguments

    ``gym.make("lqr_gym/StochasticPendulum-v0", torque_noise_std=0.01, noise_cov=None, g=10.0, l=1.0,
    m=1.0, dt=0.05, Q=None, R=None, Qf=None, horizon=200, x0_mean=None, x0_cov=None, action_bound=1.0,
    observe_time=False)``. ``noise_cov`` (any PSD ``(2, 2)`` matrix) replaces ``s² B Bᵀ``.

    ## Units

    ``units="rl"`` (default): observations ``(θ, θ̇)`` divided by the state scale ``s``, actions in ``[−1, 1]``
    times ``u_scale``, costs divided by ``c`` (``env.unwrapped.scales``; automatic rule of
    :func:`lqr_gym.envs.scaling.rl_scales` applied once to the default configuration). These are **the task's
    units**: other kwargs (``horizon``, ``x0_cov``, ``Q``, ...) change the problem, not the units, the region or the
    Boxes, so a model trained on one configuration loads for another; an env warns when its own configuration's
    bound ``exit_probability_bound`` exceeds 10⁻⁹ (:mod:`lqr_gym.envs.linear_quadratic`). Numbers of the default
    configuration (read from ``env.unwrapped``; a test checks them to the printed precision): ``scales.state`` =
    (0.002, 0.00282), ``scales.action`` = (0.319), ``scales.cost`` = 6.27, ``optimal_cost`` = 7.28 (J* in physical
    units: 45.66), ``region_halfwidth`` = 6.5, ``exit_probability_bound`` = 3.2e-10. ``units="physical"`` gives the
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
        torque_noise_std: float = 0.01,
        noise_cov: ArrayLike | None = None,
        **kwargs: Any,
    ) -> None:
        s = as_scalar("torque_noise_std", torque_noise_std, minimum=0.0)
        p = PendulumParams.from_kwargs(type(self).__name__, kwargs)
        if noise_cov is None:
            _, B = p.matrices()
            noise_cov = s * s * (B @ B.T)
        problem = p.problem(noise_cov=noise_cov)
        super().__init__(problem, **p.env_kwargs())


class StochasticPendulumVectorEnv(LinearQuadraticVectorEnv):
    """Native vector version of :class:`StochasticPendulumEnv`."""

    env_class = StochasticPendulumEnv
