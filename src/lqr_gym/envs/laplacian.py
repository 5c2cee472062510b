"""``Laplacian-v0``: the graph-Laplacian benchmark of Dean et al. (2017) and Recht (2018)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv, LinearQuadraticVectorEnv
from lqr_gym.envs.scaling import Scales
from lqr_gym.problems import LQProblem
from lqr_gym.validation import as_horizon

__all__ = ["LAPLACIAN_A", "LaplacianEnv", "LaplacianVectorEnv"]

LAPLACIAN_A = np.array([[1.01, 0.01, 0.0], [0.01, 1.01, 0.01], [0.0, 0.01, 1.01]])
"""The benchmark's dynamics: three weakly coupled, slightly unstable nodes (spectral radius ≈ 1.024)."""


class LaplacianEnv(LinearQuadraticEnv):
    r"""The graph-Laplacian LQR benchmark (Dean, Mania, Matni, Recht & Tu 2017; Recht 2018).

    ## Description

    Three nodes (e.g. data centres) whose loads ``x`` heat each other up along a line graph, each slightly
    unstable on its own, driven by i.i.d. Gaussian disturbances and controlled directly::

        x_{t+1} = A x_t + u_t + ε_t,   A = [[1.01, .01, 0], [.01, 1.01, .01], [0, .01, 1.01]],
        ε_t ~ N(0, I)   (2.5.2)

    The cost weights control heavily (``Q = 10⁻³ I``, ``R = I``), so the optimal policy barely stabilises
    the system (closed-loop spectral radius ≈ 0.969): learned controllers that are slightly off become
    unstable, which is what makes the benchmark hard for model-free RL.

    ## Action Space

    ``Box(-1, 1, (3,), float32)`` in the default RL units: the action ``a`` is the control of each node divided by
    the action scale ``u_scale = scales.action``, so the Box allows ``|u_phys| ≤ u_scale`` (numbers under Units);
    actions outside are clipped to ``±action_bound`` and counted in ``info``.

    With ``units="physical"``: ``Box(-1, 1, (3,), float32)``: the control of each node, clipped to
    ``±action_bound``.

    ## Observation Space

    ``Box(-b, b, (3,), float64)`` with ``b = region_halfwidth`` in the default RL units: the physical state divided
    by the state scale ``s = scales.state``, i.e. (node 1/s_1, node 2/s_2, node 3/s_3), plus ``t/T ∈ [0, 1]`` with
    ``observe_time=True``. The Box is the divergence region.

    With ``units="physical"``: ``Box(-region, region, (3,), float64)`` (the divergence region): the node states
    (plus ``t/T`` if ``observe_time``).

    ## Rewards

    In the default RL units ``r_t = −c_t(x_t, u_t)/c`` with ``c = scales.cost``: the physical cost below divided by
    ``c``, so the optimal expected return is ``−J*`` (``env.unwrapped.optimal_cost``). A state that leaves the
    region ends the episode (``terminated=True``) with the exit penalty ``J*_τ(x_τ)`` in the reward; the union bound
    on the probability that the optimal policy leaves the region or reaches the action Box's edge is
    ``env.unwrapped.exit_probability_bound`` (numbers under Units).

    With ``units="physical"``: ``r_t = −(10⁻³ x_tᵀx_t + u_tᵀu_t)``. Optimal expected episode cost ≈ 24 (mostly the
    noise's trace terms).

    ## Starting State

    ``x₀ ~ N(0, I)``. The optimal controls are small (gains ≈ 0.04): the largest optimal ``|u_i|`` over an
    episode is ≈ 0.45 on average and exceeded 1 in one of 2·10⁵ simulated episodes. The noise is unbounded,
    so the unit bound is not a hard guarantee here (``info["n_clipped"]`` counts any clip); a wider
    ``action_bound`` removes the question (at the price of an action-space warning from the checkers).

    ## Episode End

    Truncated after ``horizon`` steps (default 200); ``terminated=True`` (reward includes the exit penalty
    ``J*_τ(x_τ)``) when the state
    leaves the divergence region (see :mod:`lqr_gym.envs.linear_quadratic`).

    ## Arguments

    ``gym.make("lqr_gym/Laplacian-v0", horizon=200, noise_cov=None, x0_mean=None, x0_cov=None,
    action_bound=1.0, observe_time=False)``.

    ## Units

    ``units="rl"`` (default): observations ``(x₁, x₂, x₃)`` divided by the state scale ``s``, actions in ``[−1, 1]``
    times ``u_scale``, costs divided by ``c`` (``env.unwrapped.scales``; automatic rule of
    :func:`lqr_gym.envs.scaling.rl_scales` applied once to the default configuration). These are **the task's
    units**: other kwargs (``horizon``, ``x0_cov``, ``Q``, ...) change the problem, not the units, the region or the
    Boxes, so a model trained on one configuration loads for another; an env warns when its own configuration's
    bound ``exit_probability_bound`` exceeds 10⁻⁹ (:mod:`lqr_gym.envs.linear_quadratic`). Numbers of the default
    configuration (read from ``env.unwrapped``; a test checks them to the printed precision): ``scales.state`` =
    (6.81, 6.92, 6.81), ``scales.action`` = (1.24, 1.28, 1.24), ``scales.cost`` = 0.242, ``optimal_cost`` = 100 (J*
    in physical units: 24.16), ``region_halfwidth`` = 6.5, ``exit_probability_bound`` = 5.4e-10. The noise builds
    the state up, so s is large; J* is capped at 100. ``units="physical"`` gives the task in the physical units
    described above (same region, ``env.unwrapped.physical_problem``); ``scales=Scales(...)`` and ``region=b``
    override.

    ## Version History

    * v0: initial version.
    """

    fixed_units = True
    """The task's units are those of its default configuration (:func:`~lqr_gym.envs.linear_quadratic.task_units`)."""

    def __init__(
        self,
        *,
        horizon: int = 200,
        noise_cov: ArrayLike | None = None,
        x0_mean: ArrayLike | None = None,
        x0_cov: ArrayLike | None = None,
        action_bound: ArrayLike = 1.0,
        observe_time: bool = False,
        render_mode: str | None = None,
        units: str = "rl",
        scales: Scales | None = None,
        region: float | None = None,
    ) -> None:
        problem = LQProblem.create(
            LAPLACIAN_A, np.eye(3), 1e-3 * np.eye(3), np.eye(3), horizon=as_horizon(horizon),
            noise_cov=np.eye(3) if noise_cov is None else noise_cov,
            x0_mean=np.zeros(3) if x0_mean is None else x0_mean,
            x0_cov=np.eye(3) if x0_cov is None else x0_cov,
        )
        super().__init__(
            problem, action_bound=action_bound, observe_time=observe_time, render_mode=render_mode,
            units=units, scales=scales, region=region,
        )


class LaplacianVectorEnv(LinearQuadraticVectorEnv):
    """Native vector version of :class:`LaplacianEnv`."""

    env_class = LaplacianEnv
