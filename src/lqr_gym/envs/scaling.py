r"""Units of the linear tasks: the automatic RL scale and the divergence region, from the exact optimum.

Every linear env works in one of two unit systems (``units="rl"`` or ``"physical"``) related by a linear
change of units (:meth:`lqr_gym.problems.LQProblem.rescaled`)::

    x_phys = S · x_env   (S = diag(s), s > 0),      u_phys = u_scale ⊙ u_env,      cost_phys = c · cost_env

The scale factors are a :class:`Scales`. They are not hand-tuned per task: :func:`rl_scales` derives them
from the physical problem's exact optimum, so the optimal closed loop is O(1) in env units. A registered
task applies the rules ONCE, to its default configuration: those are **the task's units** (scales and
region half-width ``b``, :func:`lqr_gym.envs.linear_quadratic.task_units`), kept whatever the kwargs
(``horizon``, ``x0_cov``, ``Q``, ...), which change the problem but not the units, so every configuration
of a task has the same observation and action Boxes (a model trained on short episodes loads for the full
task). Each env computes the bound below for its OWN configuration (``exit_probability_bound``) and warns
when it exceeds ``10⁻⁹``. ``LinearQuadratic-v0`` with ``units="rl"`` has no default configuration: its
units come from the given system, so they depend on its kwargs, ``horizon`` included.

Under the optimal policy ``u_t = K_t x_t + k_t`` of :func:`lqr_gym.solvers.solve_lqr` the state is exactly
Gaussian at every ``t`` — ``x_0 ~ N(μ₀, Σ₀)`` and, by (2.5.3),
``x_{t+1} ~ N((A_t + B_tK_t) μ_t + B_t k_t + c_t, (A_t + B_tK_t) Σ_t (A_t + B_tK_t)ᵀ + Σ_noise,t)`` —
and so is the optimal action ``u_t ~ N(K_tμ_t + k_t, K_tΣ_tK_tᵀ)`` (:func:`closed_loop_moments`). From
those moments:

* **state scale** ``s_i = max_t sqrt(μ_{t,i}² + Σ_{t,ii})``: the optimal state's RMS, at its largest over
  the episode, is 1 in env units. A coordinate that is identically 0 under the optimum (the broken
  pendulum, which starts at rest and is never driven) gets the median of the other scales (1 if all are
  0), so random actions and the region are still sensible on it;
* **action scale** ``u_scale_j = max_t (|E u_{t,j}| + z_a · std u_{t,j})`` with ``z_a`` chosen so that the
  union bound ``Σ_t Σ_j P(|u_{t,j}| ≥ u_scale_j) ≤ 2 T m Φ(−z_a) = 0.5·10⁻⁹`` (:func:`action_z`): the
  optimal action never reaches the action Box ``[−1, 1]`` except with probability ``≤ 0.5·10⁻⁹`` (its
  standard deviation is about ``1/z_a ≈ 0.14`` in env units). The maximum is also taken over the stationary (DARE)
  policy's closed loop over the same horizon when there is one (:func:`reference_policies`): it is not the
  task's optimum, but it is the classic baseline, and a user evaluating it must not be clipped routinely
  either (on the default tasks its actions are the smaller ones, so this changes no scale today; it makes
  the property a guarantee instead of an accident). An action that is identically 0 under the
  optimum (the broken motor's) gets the median of the other action scales (1 if all are 0);
* **cost scale** ``c``: the largest expected optimal per-step cost (the last step's includes the terminal
  cost) becomes 1, unless that makes ``J* > 100``, in which case ``J* = 100``. So ``J*`` lies in about
  ``[1, 100]`` and the optimal rewards are O(1).

The **divergence region** (:func:`divergence_region`) is ``|x_phys,i| ≤ b · s_i``, one scalar ``b`` in
RL coordinates: the smallest "nice" value (:func:`nice_ceil`) such that the union bound
``Σ_{t=0..T} Σ_i P(|x_{t,i}| > b s_i)`` under the optimal closed loop's exact Gaussian distribution is
``≤ 0.5·10⁻⁹`` (for the stationary policy too, :func:`reference_policies`); with the action bound above,
the optimal policy clips *or* leaves the region with probability ``≤ 10⁻⁹`` (:data:`TOTAL_TAIL`).
Coordinates with zero variance only need ``b s_i ≥ max_t |μ_{t,i}|``; ``b ≥ 2``
(:data:`MIN_REGION`) keeps a margin over them. The region is the same set of physical states in both
unit systems: in RL units its bounds are exactly ``b`` (a nice number, no round trip through physical
units), in physical units ``b s_i``, under explicit ``scales=`` ``b s_i / S_ii``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtr, ndtri

from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError, NotStabilisableError
from lqr_gym.problems import LQProblem
from lqr_gym.solvers import LQSolution, expected_cost, solve_lqr, stationary_lqr
from lqr_gym.validation import as_finite_array

__all__ = [
    "ACTION_TAIL",
    "MAX_OPTIMAL_COST",
    "MIN_REGION",
    "REGION_TAIL",
    "TOTAL_TAIL",
    "ClosedLoopMoments",
    "Scales",
    "action_z",
    "clip_union_bound",
    "closed_loop_moments",
    "divergence_region",
    "nice_ceil",
    "reference_policies",
    "region_union_bound",
    "rl_scales",
]

FloatArray = NDArray[np.float64]

ACTION_TAIL = 0.5e-9
"""Union bound on ``P(the optimal action ever reaches the Box's edge)`` in RL units."""

REGION_TAIL = 0.5e-9
"""Union bound on ``P(the optimal closed loop ever leaves the divergence region)``."""

TOTAL_TAIL = ACTION_TAIL + REGION_TAIL
"""Union bound on ``P(the optimal policy ever clips or leaves the region)`` of a task's default configuration;
an env whose own configuration exceeds it (in RL units) warns."""

MAX_OPTIMAL_COST = 100.0
"""``J*`` in RL units is at most this (see :func:`rl_scales`)."""

MIN_REGION = 2.0
"""Smallest region half-width ``b`` in RL coordinates (margin over deterministic coordinates)."""


# --------------------------------------------------------------------------- the scales
@dataclass(frozen=True, eq=False)
class Scales:
    """Env units as a linear change of the physical ones: ``x_phys = state ⊙ x_env``, etc.

    Attributes
    ----------
    state
        ``(n,)`` ``s > 0``: ``x_phys = s ⊙ x_env``.
    action
        ``(m,)`` ``u_scale > 0``: ``u_phys = u_scale ⊙ u_env``.
    cost
        ``c > 0``: ``cost_phys = c · cost_env`` (rewards, values and ``J*`` alike).
    """

    state: FloatArray
    action: FloatArray
    cost: float

    def __post_init__(self) -> None:
        s = as_finite_array("state", self.state, ndim=1)
        a = as_finite_array("action", self.action, ndim=1)
        c = as_finite_array("cost", self.cost)
        if c.shape != ():
            raise InvalidArgumentError("cost", f"expected a scalar, got shape {c.shape}")
        for name, v in (("state", s), ("action", a), ("cost", c)):
            if np.any(v <= 0.0):
                raise InvalidArgumentError(name, f"scales must be > 0, got {v}")
        s, a = np.array(s), np.array(a)
        s.setflags(write=False)
        a.setflags(write=False)
        object.__setattr__(self, "state", s)
        object.__setattr__(self, "action", a)
        object.__setattr__(self, "cost", float(c))

    @classmethod
    def ones(cls, n: int, m: int) -> Scales:
        """The identity change of units (``units="physical"``)."""
        return cls(np.ones(n), np.ones(m), 1.0)

    @property
    def is_identity(self) -> bool:
        """True when every scale is 1."""
        return bool(np.all(self.state == 1.0) and np.all(self.action == 1.0) and self.cost == 1.0)

    def check(self, n: int, m: int, argument: str = "scales") -> Scales:
        """Return ``self`` if its sizes are ``(n, m)``, else raise naming ``argument``."""
        if self.state.shape != (n,) or self.action.shape != (m,):
            raise InvalidArgumentError(
                argument, f"expected state ({n},) and action ({m},) scales, got {self.state.shape}, "
                f"{self.action.shape}"
            )
        return self

    def state_to_physical(self, x: ArrayLike) -> FloatArray:
        """``x_phys = s ⊙ x_env`` for ``(..., n)``."""
        return np.asarray(x, dtype=np.float64) * self.state

    def state_from_physical(self, x: ArrayLike) -> FloatArray:
        """``x_env = x_phys / s`` for ``(..., n)``."""
        return np.asarray(x, dtype=np.float64) / self.state

    def action_to_physical(self, u: ArrayLike) -> FloatArray:
        """``u_phys = u_scale ⊙ u_env`` for ``(..., m)``."""
        return np.asarray(u, dtype=np.float64) * self.action

    def action_from_physical(self, u: ArrayLike) -> FloatArray:
        """``u_env = u_phys / u_scale`` for ``(..., m)``."""
        return np.asarray(u, dtype=np.float64) / self.action

    def cost_to_physical(self, cost: ArrayLike) -> Any:
        """``cost_phys = c · cost_env`` (also rewards and values)."""
        return np.asarray(cost, dtype=np.float64) * self.cost

    def cost_from_physical(self, cost: ArrayLike) -> Any:
        """``cost_env = cost_phys / c``."""
        return np.asarray(cost, dtype=np.float64) / self.cost

    def apply(self, problem: LQProblem) -> LQProblem:
        """``problem`` (in physical units) in these env units (:meth:`LQProblem.rescaled`)."""
        if self.is_identity:
            return problem
        return problem.rescaled(self.state, self.action, self.cost)

    def __repr__(self) -> str:
        return f"Scales(state={self.state.tolist()}, action={self.action.tolist()}, cost={self.cost:.6g})"


def as_scales(value: Any, n: int, m: int) -> Scales:
    """Validate an explicit ``scales=`` argument (a :class:`Scales`)."""
    if not isinstance(value, Scales):
        raise ArgumentTypeError("scales", f"expected a Scales or None, got {type(value).__name__}")
    return value.check(n, m)


# --------------------------------------------------------------------------- the optimal closed loop
@dataclass(frozen=True)
class ClosedLoopMoments:
    """Exact Gaussian moments of a linear-affine closed loop ``u_t = K_t x_t + k_t`` (2.5.3).

    Attributes
    ----------
    x_mean, x_cov
        ``(T+1, n)``, ``(T+1, n, n)``: ``x_t ~ N(x_mean[t], x_cov[t])``, ``t = 0..T``.
    u_mean, u_cov
        ``(T, m)``, ``(T, m, m)``: ``u_t ~ N(u_mean[t], u_cov[t])``.
    stage_cost
        ``(T,)`` ``E[c_t(x_t, u_t)]``.
    terminal_cost
        ``E[c_T(x_T)]``.
    """

    x_mean: FloatArray
    x_cov: FloatArray
    u_mean: FloatArray
    u_cov: FloatArray
    stage_cost: FloatArray
    terminal_cost: float


def _quad_mean(M: FloatArray, mean: FloatArray, cov: FloatArray) -> float:
    """``E[½ zᵀMz]`` for ``z ~ N(mean, cov)`` (2.5.7)."""
    return float(0.5 * (mean @ M @ mean + np.vdot(M, cov)))


def closed_loop_moments(problem: LQProblem, K: ArrayLike, k: ArrayLike) -> ClosedLoopMoments:
    r"""Propagate the exact state distribution of ``problem`` under ``u_t = K_t x_t + k_t``.

    ``x_0 ~ N(x0_mean, x0_cov)``; the dynamics (2.5.2) make every ``x_t`` Gaussian with (2.5.3)::

        μ_{t+1} = (A_t + B_tK_t) μ_t + B_t k_t + c_t,      Σ_{t+1} = (A_t + B_tK_t) Σ_t (A_t + B_tK_t)ᵀ + Σ_noise,t

    and ``u_t ~ N(K_tμ_t + k_t, K_tΣ_tK_tᵀ)``; the expected costs use (2.5.7) on the joint ``(x_t, u_t)``.
    Monte-Carlo free, ``O(T n³)``.
    """
    T, n, m = problem.horizon, problem.n, problem.m
    Ks = np.broadcast_to(as_finite_array("K", K), (T, m, n))
    ks = np.broadcast_to(as_finite_array("k", k), (T, m))
    xm = np.empty((T + 1, n))
    xc = np.empty((T + 1, n, n))
    um = np.empty((T, m))
    uc = np.empty((T, m, m))
    cost = np.empty(T)
    xm[0] = problem.x0_mean
    xc[0] = problem.x0_cov
    H = np.zeros((n + m, n + m))
    for t in range(T):
        Kt, mu, S = Ks[t], xm[t], xc[t]
        um[t] = Kt @ mu + ks[t]
        SK = S @ Kt.T
        uc[t] = Kt @ SK
        zm = np.concatenate([mu, um[t]])
        zc = np.block([[S, SK], [SK.T, uc[t]]])
        H[:n, :n] = problem.Q[t]
        H[:n, n:] = problem.P[t]
        H[n:, :n] = problem.P[t].T
        H[n:, n:] = problem.R[t]
        cost[t] = _quad_mean(H, zm, zc) + problem.gx[t] @ mu + problem.gu[t] @ um[t] + problem.const[t]
        Acl = problem.A[t] + problem.B[t] @ Kt
        xm[t + 1] = Acl @ mu + problem.B[t] @ ks[t] + problem.c[t]
        Sn = Acl @ S @ Acl.T + problem.noise_cov[t]
        xc[t + 1] = 0.5 * (Sn + Sn.T)
    term = _quad_mean(problem.Qf, xm[T], xc[T]) + float(problem.gf @ xm[T]) + problem.constf
    return ClosedLoopMoments(xm, xc, um, uc, cost, float(term))


# --------------------------------------------------------------------------- tails
def _two_sided_tail(mean: FloatArray, std: FloatArray, bound: FloatArray) -> FloatArray:
    """``P(|N(mean, std²)| > bound)`` elementwise; exact 0/1 where ``std == 0``."""
    mean, std, bound = np.broadcast_arrays(mean, std, bound)
    out = np.asarray((np.abs(mean) > bound).astype(np.float64))
    pos = std > 0.0
    if np.any(pos):
        mu, s, b = mean[pos], std[pos], bound[pos]
        out[pos] = ndtr((-b - mu) / s) + ndtr((mu - b) / s)
    return out


def action_z(horizon: int, m: int, total: float = ACTION_TAIL) -> float:
    """``z_a`` with ``2 T m Φ(−z_a) = total``: the per-action tail that makes the union bound ``total``."""
    return float(-ndtri(total / (2.0 * horizon * m)))


def region_union_bound(moments: ClosedLoopMoments, region: ArrayLike) -> float:
    """``Σ_{t=0..T} Σ_i P(|x_{t,i}| > region_i)`` under the Gaussian ``moments`` (exact terms, union bound)."""
    b = np.asarray(region, dtype=np.float64)
    std = np.sqrt(np.maximum(np.diagonal(moments.x_cov, axis1=1, axis2=2), 0.0))
    return float(_two_sided_tail(moments.x_mean, std, np.broadcast_to(b, moments.x_mean.shape)).sum())


def clip_union_bound(moments: ClosedLoopMoments, bound: ArrayLike) -> float:
    """``Σ_t Σ_j P(|u_{t,j}| ≥ bound_j)`` under the Gaussian ``moments`` (exact terms, union bound)."""
    b = np.asarray(bound, dtype=np.float64)
    std = np.sqrt(np.maximum(np.diagonal(moments.u_cov, axis1=1, axis2=2), 0.0))
    return float(_two_sided_tail(moments.u_mean, std, np.broadcast_to(b, moments.u_mean.shape)).sum())


def nice_ceil(value: float) -> float:
    """Round ``value > 0`` up to ``{1, 1.5, 2, 2.5, ..., 9.5} × 10^e`` (a half-step of its leading digit)."""
    if not value > 0.0:
        raise InvalidArgumentError("value", f"must be > 0, got {value}")
    e = math.floor(math.log10(value))
    step = 0.5 * 10.0**e
    out = math.ceil(value / step * (1 - 1e-12)) * step
    return float(out if out >= value else out + step)


# --------------------------------------------------------------------------- the rules
def _positive_fallback(values: FloatArray) -> FloatArray:
    """Replace zero scales by the median of the non-zero ones (1 when all are zero)."""
    out = np.array(values, dtype=np.float64)
    pos = out > 0.0
    if not np.all(pos):
        out[~pos] = float(np.median(out[pos])) if np.any(pos) else 1.0
    return out


def reference_policies(problem: LQProblem, solution: LQSolution) -> list[ClosedLoopMoments]:
    """Closed-loop moments of the analytic reference policies the units must accommodate.

    The finite-horizon optimum ``solution`` and, when the problem is time-invariant and stabilisable, the
    stationary (DARE, (2.2.15)) policy of :func:`lqr_gym.solvers.stationary_lqr` run over the same horizon:
    it is not the task's optimum, but it is the classic baseline (``LQRAgent(infinite_horizon=True)``) and
    a user evaluating it should not be clipped or leave the region routinely either.
    """
    out = [closed_loop_moments(problem, solution.K, solution.k)]
    if problem.time_invariant:
        try:
            st = stationary_lqr(problem)
        except (NotStabilisableError, InvalidArgumentError, np.linalg.LinAlgError):
            return out
        out.append(closed_loop_moments(problem, st.K, st.k))
    return out


def rl_scales(problem: LQProblem, solution: LQSolution | None = None) -> Scales:
    r"""The automatic RL units of a problem given in physical units (see the module docstring).

    Parameters
    ----------
    problem
        The task in physical units.
    solution
        ``solve_lqr(problem)`` if already computed (it is, once, by the env).

    Returns
    -------
    Scales
        ``s`` (the optimal state's largest RMS per coordinate), ``u_scale`` (``max_t |E u| + z_a std u``
        over the :func:`reference_policies`) and ``c`` (largest expected per-step cost → 1, capped so that
        ``J* ≤ 100``).
    """
    sol = solve_lqr(problem) if solution is None else solution
    policies = reference_policies(problem, sol)
    mom = policies[0]
    var_x = np.maximum(np.diagonal(mom.x_cov, axis1=1, axis2=2), 0.0)
    s = _positive_fallback(np.sqrt(np.max(mom.x_mean**2 + var_x, axis=0)))
    z = action_z(problem.horizon, problem.m)
    a_raw = np.zeros(problem.m)
    for mom in policies:
        std_u = np.sqrt(np.maximum(np.diagonal(mom.u_cov, axis1=1, axis2=2), 0.0))
        a_raw = np.maximum(a_raw, np.max(np.abs(mom.u_mean) + z * std_u, axis=0))
    a = _positive_fallback(a_raw)
    per_step = np.array(mom.stage_cost)
    per_step[-1] += mom.terminal_cost
    top = float(np.max(np.abs(per_step)))
    J = abs(expected_cost(problem, sol))
    if not top > 0.0:
        c = 1.0 if not J > 0.0 else J / MAX_OPTIMAL_COST
    else:
        c = max(top, J / MAX_OPTIMAL_COST)
    return Scales(s, a, c)


def divergence_region(
    problem: LQProblem, solution: LQSolution, state_scale: ArrayLike, *, total: float = REGION_TAIL
) -> tuple[float, float]:
    """Smallest nice ``b`` with ``Σ_t Σ_i P(|x_{t,i}| > b s_i) ≤ total`` under the optimal closed loop.

    The same holds for the stationary policy when there is one (:func:`reference_policies`; the bound used
    is the larger of the two, the one returned is the optimum's). ``problem`` and ``solution`` in any
    units, ``state_scale`` the RL state scale ``s`` in those units (the region is ``|x_i| ≤ b s_i``).
    Bisection on ``b`` (the bound is non-increasing in ``b``), then rounded
    up with :func:`nice_ceil`, floored at :data:`MIN_REGION`.

    Returns
    -------
    b, bound
        The half-width in RL coordinates and the union bound it achieves (``≤ total``).
    """
    s = np.asarray(state_scale, dtype=np.float64)
    policies = reference_policies(problem, solution)

    def bound(b: float) -> float:
        return max(region_union_bound(mom, b * s) for mom in policies)

    lo, hi = 0.0, MIN_REGION
    while bound(hi) > total:
        lo, hi = hi, 2.0 * hi
        if hi > 1e12:  # pragma: no cover - Gaussian tails always get there
            raise InvalidArgumentError("problem", "no finite divergence region reaches the bound")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if bound(mid) > total:
            lo = mid
        else:
            hi = mid
    b = max(MIN_REGION, nice_ceil(hi))
    return b, region_union_bound(policies[0], b * s)
