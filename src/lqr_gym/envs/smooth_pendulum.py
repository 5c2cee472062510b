"""``SmoothPendulum-v0``: a cost on control changes, the previous control in the state (cross term ``P``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from lqr_gym.envs.linear_pendulum import PENDULUM_R, PendulumParams, pendulum_defaults
from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv, LinearQuadraticVectorEnv
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.problems import LQProblem
from lqr_gym.validation import as_finite_array, as_horizon, as_scalar

__all__ = ["SMOOTHNESS", "SmoothPendulumEnv", "SmoothPendulumVectorEnv", "smooth_problem_matrices"]

SMOOTHNESS = 10.0 * float(PENDULUM_R[0, 0])
"""Default weight ``S`` of the control-change penalty ``S (u_t − u_{t−1})²`` (ten times ``R``)."""


def smooth_problem_matrices(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, S: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Augmented ``Ã, B̃, Q̃, R̃, P̃`` (standard form) for the cost ``xᵀQx + uᵀRu + (u − u_prev)ᵀS(u − u_prev)``.

    State ``x̃ = [x; u_prev]``; expanding the change penalty gives ``u_prevᵀS u_prev`` in ``Q̃``, ``S`` added
    to ``R̃`` and the cross term ``2 x̃ᵀP̃u`` with ``P̃ = [0; −S]`` (notes §2.4: penalise changes in control,
    the previous control stored in the state).
    """
    n, m = B.shape
    At = np.zeros((n + m, n + m))
    At[:n, :n] = A
    Bt = np.zeros((n + m, m))
    Bt[:n] = B
    Bt[n:] = np.eye(m)
    Qt = np.zeros((n + m, n + m))
    Qt[:n, :n] = Q
    Qt[n:, n:] = S
    Pt = np.zeros((n + m, m))
    Pt[n:] = -S
    return At, Bt, Qt, R + S, Pt


class SmoothPendulumEnv(LinearQuadraticEnv):
    r"""Balance the linear pendulum with a penalty on changes of torque (notes §2.4, cross term ``P``).

    ## Description

    ``LinearPendulum-v0`` (2.1.3) with the stage cost extended by ``S (u_t − u_{t−1})²``, which damps the
    high-frequency, "stiff" control LQR otherwise produces (notes §2.4). To keep the problem LQ the previous
    torque is stored in the state, ``x̃ = (θ, θ̇, u_{t−1})``::

        x̃_{t+1} = [[A, 0], [0, 0]] x̃_t + [[B], [1]] u_t
        c_t = xᵀQx + uᵀRu + S(u − u_{t−1})² = x̃ᵀQ̃x̃ + 2x̃ᵀP̃u + uᵀ(R + S)u,   P̃ = (0, 0, −S)ᵀ

    — the cross term ``P`` of the appendix's general cost is what makes this expressible.

    ## Action Space

    ``Box(-1, 1, (1,), float32)`` in the default RL units: the action ``a`` is the torque τ (N·m) divided by the
    action scale ``u_scale = scales.action``, so the Box allows ``|u_phys| ≤ u_scale`` (numbers under Units);
    actions outside are clipped to ``±action_bound`` and counted in ``info``.

    With ``units="physical"``: ``Box(-1, 1, (1,), float32)``: the torque ``τ`` (N·m), applied immediately, clipped
    to ``±action_bound``.

    ## Observation Space

    ``Box(-b, b, (3,), float64)`` with ``b = region_halfwidth`` in the default RL units: the physical state divided
    by the state scale ``s = scales.state``, i.e. (θ (rad)/s_1, θ̇ (rad/s)/s_2, the previous torque u_{t−1}
    (N·m)/s_3), plus ``t/T ∈ [0, 1]`` with ``observe_time=True``. The Box is the divergence region.

    With ``units="physical"``: ``Box(-region, region, (3,), float64)`` (the divergence region): ``(θ, θ̇, u_{t−1})``
    (plus ``t/T`` if ``observe_time``).

    ## Rewards

    In the default RL units ``r_t = −c_t(x_t, u_t)/c`` with ``c = scales.cost``: the physical cost below divided by
    ``c``, so the optimal expected return is ``−J*`` (``env.unwrapped.optimal_cost``). A state that leaves the
    region ends the episode (``terminated=True``) with the exit penalty ``J*_τ(x_τ)`` in the reward; the union bound
    on the probability that the optimal policy leaves the region or reaches the action Box's edge is
    ``env.unwrapped.exit_probability_bound`` (numbers under Units).

    With ``units="physical"``: ``r_t = −c_t`` above, with ``LinearPendulum-v0``'s ``Q, R`` and ``S = 10 R =
    0.1/σ₀²``. Optimal episode cost ≈ 42 (≈ 24 without the smoothness term).

    ## Starting State

    ``θ₀, θ̇₀ ~ N(0, σ₀²)``, ``σ₀ = 0.002``, ``u_{−1} = 0``. The optimal torque from any 5σ start stays
    below ≈ 0.16 N·m: the unit bound is > 6× what the optimum needs.

    ## Episode End

    Truncated after ``horizon`` steps (default 200); ``terminated=True`` (reward includes the exit penalty
    ``J*_τ(x_τ)``) when the state
    leaves the divergence region (see :mod:`lqr_gym.envs.linear_quadratic`).

    ## Arguments

    ``gym.make("lqr_gym/SmoothPendulum-v0", smoothness=S, g=10.0, l=1.0, m=1.0, dt=0.05, Q=None, R=None,
    Qf=None, horizon=200, x0_mean=None, x0_cov=None, action_bound=1.0, observe_time=False)``: ``Q`` is
    the ``(2, 2)`` pendulum weight, ``R`` and ``smoothness`` scalars or ``(1, 1)``; ``Qf``, ``x0_mean``,
    ``x0_cov`` are on the augmented state (``Qf`` may be ``(2, 2)``, then padded).

    ## Units

    ``units="rl"`` (default): observations ``(θ, θ̇, u_{t−1})`` divided by the state scale ``s``, actions in ``[−1,
    1]`` times ``u_scale``, costs divided by ``c`` (``env.unwrapped.scales``; automatic rule of
    :func:`lqr_gym.envs.scaling.rl_scales` applied once to the default configuration). These are **the task's
    units**: other kwargs (``horizon``, ``x0_cov``, ``Q``, ...) change the problem, not the units, the region or the
    Boxes, so a model trained on one configuration loads for another; an env warns when its own configuration's
    bound ``exit_probability_bound`` exceeds 10⁻⁹ (:mod:`lqr_gym.envs.linear_quadratic`). Numbers of the default
    configuration (read from ``env.unwrapped``; a test checks them to the printed precision): ``scales.state`` =
    (0.00202, 0.00245, 0.0311), ``scales.action`` = (0.218), ``scales.cost`` = 8.9, ``optimal_cost`` = 4.68 (J* in
    physical units: 41.65), ``region_halfwidth`` = 7, ``exit_probability_bound`` = 2.2e-11. ``units="physical"``
    gives the task in the physical units described above (same region, ``env.unwrapped.physical_problem``);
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
        smoothness: float = SMOOTHNESS,
        **kwargs: Any,
    ) -> None:
        S = as_scalar("smoothness", smoothness, minimum=0.0)
        p = PendulumParams.from_kwargs(type(self).__name__, kwargs)
        A, B = p.matrices()
        d = pendulum_defaults(3, None, p.R, p.x0_mean, p.x0_cov)
        Qx = d["Q"][:2, :2] if p.Q is None else as_finite_array("Q", p.Q)
        if Qx.shape != (2, 2):
            raise InvalidArgumentError("Q", f"expected the (2, 2) pendulum weight, got shape {Qx.shape}")
        Rx = as_finite_array("R", d["R"])
        if Rx.size != 1:
            raise InvalidArgumentError("R", f"expected a scalar or shape (1, 1), got shape {Rx.shape}")
        self.smoothness = S
        """Weight ``S`` of ``S (u_t − u_{t−1})²``."""
        At, Bt, Qt, Rt, Pt = smooth_problem_matrices(A, B, Qx, Rx.reshape(1, 1), np.array([[S]]))
        Qf_arr = p.Qf
        if p.Qf is not None and as_finite_array("Qf", p.Qf).shape == (2, 2):
            Qf_arr = np.zeros((3, 3))
            Qf_arr[:2, :2] = as_finite_array("Qf", p.Qf)
        problem = LQProblem.create(
            At, Bt, Qt, Rt, P=Pt, horizon=as_horizon(p.horizon), Qf=Qf_arr,
            x0_mean=d["x0_mean"], x0_cov=d["x0_cov"],
        )
        super().__init__(problem, **p.env_kwargs())


class SmoothPendulumVectorEnv(LinearQuadraticVectorEnv):
    """Native vector version of :class:`SmoothPendulumEnv`."""

    env_class = SmoothPendulumEnv
