"""``DelayedPendulum-v0``: one step of actuation latency, the last command kept in the state (2.4.1)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from lqr_gym.envs.linear_pendulum import PendulumParams, pendulum_defaults
from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv, LinearQuadraticVectorEnv
from lqr_gym.problems import LQProblem
from lqr_gym.validation import as_horizon

__all__ = ["DelayedPendulumEnv", "DelayedPendulumVectorEnv", "delayed_matrices"]


def delayed_matrices(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The latency model (2.4.1): state ``[x_t; u_{t−1}]``, ``Ã = [[A, B], [0, 0]]``, ``B̃ = [[0], [I]]``."""
    n, m = B.shape
    Ad = np.zeros((n + m, n + m))
    Ad[:n, :n] = A
    Ad[:n, n:] = B
    Bd = np.zeros((n + m, m))
    Bd[n:, :] = np.eye(m)
    return Ad, Bd


class DelayedPendulumEnv(LinearQuadraticEnv):
    r"""Balance the linear pendulum when each command takes effect one step late (notes (2.4.1)).

    ## Description

    ``LinearPendulum-v0`` (2.1.3) with one step of actuation latency: the torque commanded at step ``t``
    is applied during step ``t+1``. The notes' trick (2.4.1) keeps the pending command in the state::

        x̃_t = (θ_t, θ̇_t, u_{t−1}),   x̃_{t+1} = [[A, B], [0, 0]] x̃_t + [[0], [1]] u_t

    so the delayed system is again an LQ problem (solved exactly by the same backward pass). The policy
    must anticipate: the command it sends now only acts after the pendulum has moved once more.

    ## Action Space

    ``Box(-1, 1, (1,), float32)`` in the default RL units: the action ``a`` is the torque command u_t (N·m) divided
    by the action scale ``u_scale = scales.action``, so the Box allows ``|u_phys| ≤ u_scale`` (numbers under Units);
    actions outside are clipped to ``±action_bound`` and counted in ``info``.

    With ``units="physical"``: ``Box(-1, 1, (1,), float32)``: the torque command ``u_t`` (N·m), clipped to
    ``±action_bound``.

    ## Observation Space

    ``Box(-b, b, (3,), float64)`` with ``b = region_halfwidth`` in the default RL units: the physical state divided
    by the state scale ``s = scales.state``, i.e. (θ (rad)/s_1, θ̇ (rad/s)/s_2, the pending command u_{t−1}
    (N·m)/s_3), plus ``t/T ∈ [0, 1]`` with ``observe_time=True``. The Box is the divergence region.

    With ``units="physical"``: ``Box(-region, region, (3,), float64)`` (the divergence region): ``(θ, θ̇, u_{t−1})``
    — the pending (clipped) command is part of the state (plus ``t/T`` if ``observe_time``).

    ## Rewards

    In the default RL units ``r_t = −c_t(x_t, u_t)/c`` with ``c = scales.cost``: the physical cost below divided by
    ``c``, so the optimal expected return is ``−J*`` (``env.unwrapped.optimal_cost``). A state that leaves the
    region ends the episode (``terminated=True``) with the exit penalty ``J*_τ(x_τ)`` in the reward; the union bound
    on the probability that the optimal policy leaves the region or reaches the action Box's edge is
    ``env.unwrapped.exit_probability_bound`` (numbers under Units).

    With ``units="physical"``: ``r_t = −(x_tᵀQx_t + u_tᵀRu_t)`` on the pendulum state ``x = (θ, θ̇)`` and the
    command, with ``LinearPendulum-v0``'s weights (``Q`` is padded with a zero row/column for ``u_{t−1}``; a ``(3,
    3)`` ``Q`` may be given instead). Optimal episode cost ≈ 32 (≈ 24 without the delay).

    ## Starting State

    ``θ₀, θ̇₀ ~ N(0, σ₀²)``, ``σ₀ = 0.002``, and no pending command (``u_{−1} = 0``). The optimal torque from
    any 5σ start stays below ≈ 0.27 N·m: the unit bound is > 3.7× what the optimum needs.

    ## Episode End

    Truncated after ``horizon`` steps (default 200); ``terminated=True`` (reward includes the exit penalty
    ``J*_τ(x_τ)``) when the state
    leaves the divergence region (see :mod:`lqr_gym.envs.linear_quadratic`).

    ## Arguments

    ``gym.make("lqr_gym/DelayedPendulum-v0", g=10.0, l=1.0, m=1.0, dt=0.05, Q=None, R=None, Qf=None,
    horizon=200, x0_mean=None, x0_cov=None, action_bound=1.0, observe_time=False)``; ``Q``, ``Qf``,
    ``x0_mean``, ``x0_cov`` are on the 3-dimensional augmented state (a ``(2, 2)`` ``Q``/``Qf`` is padded).

    ## Units

    ``units="rl"`` (default): observations ``(θ, θ̇, u_{t−1})`` divided by the state scale ``s``, actions in ``[−1,
    1]`` times ``u_scale``, costs divided by ``c`` (``env.unwrapped.scales``; automatic rule of
    :func:`lqr_gym.envs.scaling.rl_scales` applied once to the default configuration). These are **the task's
    units**: other kwargs (``horizon``, ``x0_cov``, ``Q``, ...) change the problem, not the units, the region or the
    Boxes, so a model trained on one configuration loads for another; an env warns when its own configuration's
    bound ``exit_probability_bound`` exceeds 10⁻⁹ (:mod:`lqr_gym.envs.linear_quadratic`). Numbers of the default
    configuration (read from ``env.unwrapped``; a test checks them to the printed precision): ``scales.state`` =
    (0.00205, 0.00282, 0.053), ``scales.action`` = (0.371), ``scales.cost`` = 8.13, ``optimal_cost`` = 3.9 (J* in
    physical units: 31.66), ``region_halfwidth`` = 6.5, ``exit_probability_bound`` = 4.4e-10. ``units="physical"``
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
        **kwargs: Any,
    ) -> None:
        p = PendulumParams.from_kwargs(type(self).__name__, kwargs)
        A, B = p.matrices()
        Ad, Bd = delayed_matrices(A, B)
        d = pendulum_defaults(3, _pad(p.Q), p.R, p.x0_mean, p.x0_cov)
        problem = LQProblem.create(
            Ad, Bd, d["Q"], d["R"], horizon=as_horizon(p.horizon), Qf=_pad(p.Qf),
            x0_mean=d["x0_mean"], x0_cov=d["x0_cov"],
        )
        super().__init__(problem, **p.env_kwargs())


def _pad(M: ArrayLike | None) -> ArrayLike | None:
    """Pad a ``(2, 2)`` pendulum weight with a zero row and column for the stored command."""
    try:
        if M is None or np.shape(M) != (2, 2):
            return M
    except ValueError:  # ragged input: let LQProblem.create report it, naming the argument
        return M
    out = np.zeros((3, 3))
    out[:2, :2] = np.asarray(M, dtype=np.float64)
    return out


class DelayedPendulumVectorEnv(LinearQuadraticVectorEnv):
    """Native vector version of :class:`DelayedPendulumEnv`."""

    env_class = DelayedPendulumEnv
