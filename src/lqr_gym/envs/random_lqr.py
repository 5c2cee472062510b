"""``RandomLQR-v0``: a seeded random stabilisable LQ system of any size ``(n, m)``."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv, LinearQuadraticVectorEnv
from lqr_gym.envs.scaling import Scales
from lqr_gym.errors import InvalidArgumentError, NotStabilisableError
from lqr_gym.problems import LQProblem
from lqr_gym.solvers import check_stabilisable, solve_lqr
from lqr_gym.validation import as_horizon, as_int, as_scalar

__all__ = ["RandomLQREnv", "RandomLQRVectorEnv", "random_stabilisable_system", "unit_start_action_gain"]

_MAX_DRAWS = 100


def random_stabilisable_system(
    n: int, m: int, system_seed: int, spectral_radius: float = 1.05
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Draw ``A`` (Gaussian, rescaled to ``spectral_radius``) and ``B`` (Gaussian, ``/√n``) from ``system_seed``.

    Redraws from the same generator until :func:`lqr_gym.solvers.check_stabilisable` passes (almost surely
    the first draw), so the system is a deterministic function of ``(n, m, system_seed, spectral_radius)``.
    """
    rng = np.random.default_rng(system_seed)
    for _ in range(_MAX_DRAWS):
        A = rng.standard_normal((n, n))
        rho = float(np.max(np.abs(np.linalg.eigvals(A))))
        B = rng.standard_normal((n, m)) / np.sqrt(n)
        if rho < 1e-8:
            continue
        A *= spectral_radius / rho
        try:
            check_stabilisable(A, B)
        except NotStabilisableError:
            continue
        return A, B
    raise InvalidArgumentError(  # pragma: no cover - needs ~100 consecutive measure-zero draws
        "system_seed", f"no stabilisable system found in {_MAX_DRAWS} draws"
    )


def unit_start_action_gain(problem: LQProblem) -> float:
    """``max_{t,i} ‖(K_t Φ_t)_i‖₂``: the largest optimal ``|u_{t,i}|`` per unit of ``‖x_0‖`` (``Φ_t`` the
    closed-loop transition of the finite-horizon optimum, (2.3.4)); linear problems only."""
    sol = solve_lqr(problem)
    Phi = np.eye(problem.n)
    worst = 0.0
    for t in range(problem.horizon):
        G = sol.K[t] @ Phi
        worst = max(worst, float(np.max(np.linalg.norm(G, axis=1))))
        Phi = (problem.A[t] + problem.B[t] @ sol.K[t]) @ Phi
    return worst


class RandomLQREnv(LinearQuadraticEnv):
    r"""A random stabilisable linear system of any size, fixed by ``system_seed``.

    ## Description

    ``x_{t+1} = A x_t + B u_t`` with ``A`` a Gaussian ``n × n`` matrix rescaled to spectral radius
    ``spectral_radius`` (default 1.05: open-loop unstable) and ``B`` Gaussian ``n × m`` (scaled ``1/√n``),
    both drawn from ``numpy.random.default_rng(system_seed)`` at construction — the system does not depend
    on ``reset``'s seed, which only draws initial states. Draws are repeated (deterministically, from the same
    generator) until the PBH test of :func:`lqr_gym.solvers.check_stabilisable` passes, so the infinite-horizon
    optimum exists too. Cost ``xᵀx + uᵀu`` scaled by ``1/s²`` (see Starting State), i.e. measured in units of
    the initial spread, so returns are O(n) whatever the system.

    ## Action Space

    ``Box(-1, 1, (2,), float32)`` in the default RL units: the action ``a`` is the controls divided by the action
    scale ``u_scale = scales.action``, so the Box allows ``|u_phys| ≤ u_scale`` (numbers under Units); actions
    outside are clipped to ``±action_bound`` and counted in ``info``.

    With ``units="physical"``: ``Box(-1, 1, (m,), float32)``, clipped to ``±action_bound``.

    ## Observation Space

    ``Box(-b, b, (4,), float64)`` with ``b = region_halfwidth`` in the default RL units: the physical state divided
    by the state scale ``s = scales.state``, i.e. (x_i/s_i), plus ``t/T ∈ [0, 1]`` with ``observe_time=True``. The
    Box is the divergence region.

    With ``units="physical"``: ``Box(-region, region, (n,), float64)`` (the divergence region) (plus ``t/T`` if
    ``observe_time``).

    ## Rewards

    In the default RL units ``r_t = −c_t(x_t, u_t)/c`` with ``c = scales.cost``: the physical cost below divided by
    ``c``, so the optimal expected return is ``−J*`` (``env.unwrapped.optimal_cost``). A state that leaves the
    region ends the episode (``terminated=True``) with the exit penalty ``J*_τ(x_τ)`` in the reward; the union bound
    on the probability that the optimal policy leaves the region or reaches the action Box's edge is
    ``env.unwrapped.exit_probability_bound`` (numbers under Units).

    With ``units="physical"``: ``r_t = −(x_tᵀx_t + u_tᵀu_t)/s²``.

    ## Starting State

    ``x₀ ~ N(0, s² I)`` with ``s = 0.05 / G`` where ``G = max_{t,i} ‖(K_tΦ_t)_i‖`` is the largest optimal
    control per unit initial state (:func:`unit_start_action_gain`): from any 5σ start the optimal policy
    needs at most 0.25 of the unit bound, exactly (the system is deterministic).

    ## Episode End

    Truncated after ``horizon`` steps (default 200); ``terminated=True`` (reward includes the exit penalty
    ``J*_τ(x_τ)``) when the state
    leaves the divergence region (see :mod:`lqr_gym.envs.linear_quadratic`).

    ## Arguments

    ``gym.make("lqr_gym/RandomLQR-v0", n=4, m=2, system_seed=0, spectral_radius=1.05, horizon=200,
    x0_mean=None, x0_cov=None, action_bound=1.0, observe_time=False)``. ``m`` was called ``k`` in earlier
    versions; ``k=`` is still accepted, with a ``DeprecationWarning``.

    ## Units

    ``units="rl"`` (default): observations ``(x)`` divided by the state scale ``s``, actions in ``[−1, 1]`` times
    ``u_scale``, costs divided by ``c`` (``env.unwrapped.scales``; automatic rule of
    :func:`lqr_gym.envs.scaling.rl_scales` applied once to the default configuration of the system ``(n, m,
    system_seed, spectral_radius)``). These are **the task's units**: other kwargs (``horizon``, ``x0_cov``, ``Q``,
    ...) change the problem, not the units, the region or the Boxes, so a model trained on one configuration loads
    for another; an env warns when its own configuration's bound ``exit_probability_bound`` exceeds 10⁻⁹
    (:mod:`lqr_gym.envs.linear_quadratic`). Numbers of the default configuration (read from ``env.unwrapped``; a
    test checks them to the printed precision): ``scales.state`` = (0.0538, 0.0538, 0.0538, 0.0691),
    ``scales.action`` = (0.276, 0.355), ``scales.cost`` = 5.39, ``optimal_cost`` = 1.93 (J* in physical units:
    10.42), ``region_halfwidth`` = 6.5, ``exit_probability_bound`` = 3.4e-10. For the defaults n=4, m=2,
    system_seed=0 (other systems of the family have their own units). ``units="physical"`` gives the task in the
    physical units described above (same region, ``env.unwrapped.physical_problem``); ``scales=Scales(...)`` and
    ``region=b`` override.

    ## Version History

    * v0: initial version.
    """

    fixed_units = True
    """The task's units are those of its default configuration (:func:`~lqr_gym.envs.linear_quadratic.task_units`)."""

    def __init__(
        self,
        *,
        n: int = 4,
        m: int = 2,
        system_seed: int = 0,
        spectral_radius: float = 1.05,
        horizon: int = 200,
        x0_mean: ArrayLike | None = None,
        x0_cov: ArrayLike | None = None,
        action_bound: ArrayLike = 1.0,
        observe_time: bool = False,
        render_mode: str | None = None,
        units: str = "rl",
        scales: Scales | None = None,
        region: float | None = None,
        k: int | None = None,
    ) -> None:
        n = as_int("n", n, minimum=1)
        if k is not None:  # the control dimension's name before the (T, n, m) rename; configs may still use it
            warnings.warn("RandomLQR-v0's `k` (number of controls) is now `m`", DeprecationWarning, stacklevel=2)
            if m != 2 and m != k:
                raise InvalidArgumentError("k", f"is the old name of m: give one of them, got m={m!r}, k={k!r}")
            m = k
        m = as_int("m", m, minimum=1)
        seed = as_int("system_seed", system_seed, minimum=0)
        rho = as_scalar("spectral_radius", spectral_radius, minimum=0.0, strict=True)
        T = as_horizon(horizon)
        A, B = random_stabilisable_system(n, m, seed, rho)
        unit = LQProblem.create(A, B, np.eye(n), np.eye(m), horizon=T)
        scale = 0.05 / unit_start_action_gain(unit)
        self.system_seed = seed
        """Seed that fixed ``A`` and ``B``."""
        self._system_kwargs = (("n", n), ("m", m), ("system_seed", seed), ("spectral_radius", rho))
        self.start_scale = scale
        """The initial spread ``s``."""
        problem = LQProblem.create(
            A, B, np.eye(n) / scale**2, np.eye(m) / scale**2, horizon=T,
            x0_mean=np.zeros(n) if x0_mean is None else x0_mean,
            x0_cov=scale**2 * np.eye(n) if x0_cov is None else x0_cov,
        )
        super().__init__(
            problem, action_bound=action_bound, observe_time=observe_time, render_mode=render_mode,
            units=units, scales=scales, region=region,
        )


    def _units_key(self) -> tuple[tuple[str, Any], ...]:
        """``n``, ``m``, ``system_seed``, ``spectral_radius`` pick the system: each has its own units."""
        return self._system_kwargs


class RandomLQRVectorEnv(LinearQuadraticVectorEnv):
    """Native vector version of :class:`RandomLQREnv`."""

    env_class = RandomLQREnv
