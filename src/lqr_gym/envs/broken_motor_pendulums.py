"""``BrokenMotorPendulums-v0``: two pendulums, two motors, one broken — not stabilisable (notes §2.2)."""

from __future__ import annotations

from typing import Any

import numpy as np

from lqr_gym.envs.linear_pendulum import PENDULUM_Q, PENDULUM_R, PENDULUM_X0_STD, PendulumParams
from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv, LinearQuadraticVectorEnv
from lqr_gym.problems import LQProblem
from lqr_gym.validation import as_horizon, as_scalar

__all__ = ["BrokenMotorPendulumsEnv", "BrokenMotorPendulumsVectorEnv", "broken_motor_matrices"]


def broken_motor_matrices(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two copies of a pendulum ``(A, B)``; motor 1 drives pendulum 1, motor 2 is broken.

    ``A₂ = blockdiag(A, A)``, ``B₂ = [[B, 0], [0, 0]]``: pendulum 2's rows of ``B₂`` are zero, so its
    unstable mode cannot be reached (PBH test fails) and no infinite-horizon solution exists.
    """
    n, m = B.shape
    A2 = np.zeros((2 * n, 2 * n))
    A2[:n, :n] = A
    A2[n:, n:] = A
    B2 = np.zeros((2 * n, 2 * m))
    B2[:n, :m] = B
    return A2, B2


class BrokenMotorPendulumsEnv(LinearQuadraticEnv):
    r"""Two inverted pendulums, each with its own motor, one of the motors broken (notes §2.2).

    ## Description

    The notes' example of a system that is *not stabilisable*: two copies of the linear pendulum (2.1.3),
    state ``x = (θ₁, θ̇₁, θ₂, θ̇₂)``, two torque commands, and motor 2 broken::

        A = blockdiag(A₁, A₁),      B = [[B₁, 0], [0, 0]]

    Pendulum 2's unstable mode (eigenvalue 1.164) cannot be influenced, so value iteration does not converge
    and the infinite-horizon problem has no solution (:func:`lqr_gym.solvers.stationary_lqr` raises
    :class:`~lqr_gym.errors.NotStabilisableError`, naming that mode). The finite-horizon problem is
    perfectly well posed and solved exactly by :func:`lqr_gym.solvers.solve_lqr`: the optimum balances
    pendulum 1 with the good motor and sends nothing to the broken one. Pendulum 2's block of ``V_t`` grows
    like ``1.164^{2(T−t)}`` — the divergence the notes describe.

    ## Action Space

    ``Box(-1, 1, (2,), float32)`` in the default RL units: the action ``a`` is the torques of motors 1 and 2 (N·m)
    divided by the action scale ``u_scale = scales.action``, so the Box allows ``|u_phys| ≤ u_scale`` (numbers under
    Units); actions outside are clipped to ``±action_bound`` and counted in ``info``.

    With ``units="physical"``: ``Box(-1, 1, (2,), float32)``: the torques of motor 1 and motor 2 (N·m; motor 2's has
    no effect but is still paid for), clipped to ``±action_bound``.

    ## Observation Space

    ``Box(-b, b, (4,), float64)`` with ``b = region_halfwidth`` in the default RL units: the physical state divided
    by the state scale ``s = scales.state``, i.e. (θ₁ (rad)/s_1, θ̇₁ (rad/s)/s_2, θ₂ (rad)/s_3, θ̇₂ (rad/s)/s_4),
    plus ``t/T ∈ [0, 1]`` with ``observe_time=True``. The Box is the divergence region.

    With ``units="physical"``: ``Box(-region, region, (4,), float64)`` (the divergence region): ``(θ₁, θ̇₁, θ₂,
    θ̇₂)`` (plus ``t/T`` if ``observe_time``).

    ## Rewards

    In the default RL units ``r_t = −c_t(x_t, u_t)/c`` with ``c = scales.cost``: the physical cost below divided by
    ``c``, so the optimal expected return is ``−J*`` (``env.unwrapped.optimal_cost``). A state that leaves the
    region ends the episode (``terminated=True``) with the exit penalty ``J*_τ(x_τ)`` in the reward; the union bound
    on the probability that the optimal policy leaves the region or reaches the action Box's edge is
    ``env.unwrapped.exit_probability_bound`` (numbers under Units).

    With ``units="physical"``: ``r_t = −(x_tᵀQx_t + u_tᵀRu_t)`` with ``Q = blockdiag(Q₁, Q₁)``, ``R = R₁·I₂`` and
    ``LinearPendulum-v0``'s ``Q₁, R₁``. Optimal episode cost ≈ 24 with the default start.

    ## Starting State

    Pendulum 1: ``θ₁, θ̇₁ ~ N(0, σ₀²)``, ``σ₀ = 0.002``. Pendulum 2 starts exactly upright and at rest by
    default (``broken_x0_std=0``) — it then stays there, since nothing moves it; any deviation instead grows
    by 16% per step (×10¹³ over 200 steps) and its cost, the same for every policy, swamps everything else.
    The optimal torque from any 5σ start stays below ≈ 0.23 N·m: the unit bound is > 4× what it needs.

    ## Episode End

    Truncated after ``horizon`` steps (default 200); ``terminated=True`` (reward includes the exit penalty
    ``J*_τ(x_τ)``) when the state
    leaves the divergence region (see :mod:`lqr_gym.envs.linear_quadratic`). There is no infinite-horizon
    version of this task.

    ## Arguments

    ``gym.make("lqr_gym/BrokenMotorPendulums-v0", broken_x0_std=0.0, g=10.0, l=1.0, m=1.0, dt=0.05,
    Q=None, R=None, Qf=None, horizon=200, x0_mean=None, x0_cov=None, action_bound=1.0,
    observe_time=False)``; ``Q``, ``Qf`` ``(4, 4)``, ``R`` ``(2, 2)``, ``x0_*`` on the 4-dimensional state.

    ## Units

    ``units="rl"`` (default): observations ``(θ₁, θ̇₁, θ₂, θ̇₂)`` divided by the state scale ``s``, actions in
    ``[−1, 1]`` times ``u_scale``, costs divided by ``c`` (``env.unwrapped.scales``; automatic rule of
    :func:`lqr_gym.envs.scaling.rl_scales` applied once to the default configuration). These are **the task's
    units**: other kwargs (``horizon``, ``x0_cov``, ``Q``, ...) change the problem, not the units, the region or the
    Boxes, so a model trained on one configuration loads for another; an env warns when its own configuration's
    bound ``exit_probability_bound`` exceeds 10⁻⁹ (:mod:`lqr_gym.envs.linear_quadratic`). Numbers of the default
    configuration (read from ``env.unwrapped``; a test checks them to the printed precision): ``scales.state`` =
    (0.002, 0.00275, 0.00237, 0.00237), ``scales.action`` = (0.323, 0.323), ``scales.cost`` = 6.27, ``optimal_cost``
    = 3.85 (J* in physical units: 24.17), ``region_halfwidth`` = 6.5, ``exit_probability_bound`` = 3.1e-10. Pendulum
    2's state and motor 2's command stay at 0 under the optimum, so their scales are the fallback median of the
    others. ``units="physical"`` gives the task in the physical units described above (same region,
    ``env.unwrapped.physical_problem``); ``scales=Scales(...)`` and ``region=b`` override.

    ## Version History

    * v0: initial version.
    """

    fixed_units = True
    """The task's units are those of its default configuration (:func:`~lqr_gym.envs.linear_quadratic.task_units`)."""

    pendulum_angles = (0, 2)

    def __init__(
        self,
        *,
        broken_x0_std: float = 0.0,
        **kwargs: Any,
    ) -> None:
        s2 = as_scalar("broken_x0_std", broken_x0_std, minimum=0.0)
        p = PendulumParams.from_kwargs(type(self).__name__, kwargs)
        A1, B1 = p.matrices()
        A, B = broken_motor_matrices(A1, B1)
        Qd = np.zeros((4, 4))
        Qd[:2, :2] = PENDULUM_Q
        Qd[2:, 2:] = PENDULUM_Q
        cov = np.diag([PENDULUM_X0_STD**2] * 2 + [s2 * s2] * 2)
        problem = LQProblem.create(
            A, B, Qd if p.Q is None else p.Q, PENDULUM_R[0, 0] * np.eye(2) if p.R is None else p.R,
            horizon=as_horizon(p.horizon), Qf=p.Qf,
            x0_mean=np.zeros(4) if p.x0_mean is None else p.x0_mean, x0_cov=cov if p.x0_cov is None else p.x0_cov,
        )
        super().__init__(problem, **p.env_kwargs())


class BrokenMotorPendulumsVectorEnv(LinearQuadraticVectorEnv):
    """Native vector version of :class:`BrokenMotorPendulumsEnv`."""

    env_class = BrokenMotorPendulumsEnv
