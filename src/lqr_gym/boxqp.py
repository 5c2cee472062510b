"""Box-constrained quadratic programs by projected Newton, and the control-limited backward-pass hook.

Control limits in iLQR/DDP are handled *inside* the backward pass, as in Tassa, Mansard & Todorov (2014),
"Control-limited differential dynamic programming", ICRA: at every step the Q-function is minimised over
the box of admissible control changes instead of in closed form (2.7.23),

    v_t* = argmin_{lo_t ≤ v ≤ hi_t}  ½ vᵀ Q_uu v + vᵀ q_u,        lo_t = u_lo − ū_t,  hi_t = u_hi − ū_t,

by the projected-Newton method of Bertsekas (1982) (their Algorithm 3). The feedforward term is
``k_t = v_t*`` and the feedback rows of the dimensions clamped at a bound are zero (a saturated control
cannot respond to a state deviation): ``K_t[free] = −Q_uu[free, free]⁻¹ Q_ux[free]``, ``K_t[clamped] = 0``.

:func:`box_qp` solves one QP; :func:`control_solver` builds the ``control_solver`` hook that
:func:`lqr_gym.solvers.backward_pass` calls (homogeneous form: it receives ``Q_ux̃ = [Q_ux | q_u]`` and
returns ``K̃ = [K | k]``), optionally with control regularisation ``Q_uu + λI``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqr_gym._lazy import Lapack
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.solvers import ControlSolver, lqr_gain
from lqr_gym.validation import as_bounds, as_finite_array

__all__ = ["BoxQPResult", "BoxQPStatus", "box_qp", "control_solver"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

_dpotrf = Lapack("dpotrf")  # scipy.linalg is imported on the first call
_dpotrs = Lapack("dpotrs")


class BoxQPStatus:
    """Exit codes of :func:`box_qp` (those of Tassa, Mansard & Todorov 2014, ``boxQP.m``)."""

    HESSIAN_NOT_PD = -1
    NO_DESCENT = 0
    MAX_ITER = 1
    MAX_LINE_SEARCH = 2
    UNCONSTRAINED = 3
    SMALL_IMPROVEMENT = 4
    SMALL_GRADIENT = 5
    ALL_CLAMPED = 6

    @staticmethod
    def ok(status: int) -> bool:
        """True for every exit except a non-positive-definite free Hessian."""
        return status != BoxQPStatus.HESSIAN_NOT_PD


@dataclass(frozen=True)
class BoxQPResult:
    """Solution of ``min ½xᵀHx + gᵀx`` s.t. ``lo ≤ x ≤ hi``.

    Attributes
    ----------
    x
        ``(m,)`` the minimiser (on failure, the last iterate).
    free
        ``(m,)`` boolean: dimensions *not* clamped at the solution (a dimension at a bound whose gradient
        pushes it outward is clamped).
    chol
        Lower Cholesky factor of ``H[free][:, free]`` (``(0, 0)`` when all dims are clamped, ``None`` on
        failure): the gains use it, ``K[free] = −H_ff⁻¹ Q_ux[free]``.
    status
        A :class:`BoxQPStatus` code.
    iterations
        Projected-Newton iterations taken.
    """

    x: FloatArray
    free: BoolArray
    chol: FloatArray | None
    status: int
    iterations: int

    @property
    def ok(self) -> bool:
        """False only when the free block of ``H`` was not positive definite."""
        return BoxQPStatus.ok(self.status)


def _cholesky(H: FloatArray) -> FloatArray | None:
    """Lower Cholesky factor, or ``None`` if ``H`` is not positive definite (LAPACK ``dpotrf``)."""
    if H.shape[0] == 0:
        return H.copy()
    L, info = _dpotrf(H, lower=1, clean=1)
    if info != 0:
        return None
    return np.asarray(L)


def _cho_solve(L: FloatArray, b: FloatArray) -> FloatArray:
    x, _ = _dpotrs(L, b, lower=1)
    return np.asarray(x)


def _free_set(x: FloatArray, grad: FloatArray, lo: FloatArray, hi: FloatArray) -> BoolArray:
    """Dimensions not clamped: a bound is active when ``x`` sits on it and the gradient points outward."""
    clamped = ((x <= lo) & (grad > 0.0)) | ((x >= hi) & (grad < 0.0))
    return np.asarray(~clamped)


def box_qp(
    H: ArrayLike,
    g: ArrayLike,
    lo: ArrayLike,
    hi: ArrayLike,
    x0: ArrayLike | None = None,
    *,
    max_iter: int = 100,
    min_grad: float = 1e-8,
    min_rel_improve: float = 1e-8,
    step_dec: float = 0.6,
    min_step: float = 1e-22,
    armijo: float = 0.1,
    check: bool = True,
) -> BoxQPResult:
    """Projected-Newton solution of ``min_x ½ xᵀHx + gᵀx`` subject to ``lo ≤ x ≤ hi``.

    Tassa, Mansard & Todorov (2014), Algorithm 3 (after Bertsekas 1982): at each iterate the clamped set
    ``c`` (at a bound, gradient pointing out) is held fixed and a Newton step is taken on the free set ``f``,
    ``Δx_f = −H_ff⁻¹ (g_f + H_fc x_c) − x_f``, followed by a projected Armijo line search
    (``x ← clamp(x + s Δx)``, accepted when the decrease is at least ``armijo · s · Δxᵀ∇``). It stops when
    every dimension is clamped, the free gradient is below ``min_grad``, the relative improvement is below
    ``min_rel_improve``, or after ``max_iter`` iterations. The search converges to the exact minimiser for
    a positive-definite ``H`` in a finite number of steps (the active set is identified exactly).

    Parameters
    ----------
    H
        ``(m, m)`` symmetric Hessian; its free block must be positive definite.
    g
        ``(m,)`` gradient at ``x = 0``.
    lo, hi
        ``(m,)`` bounds, ``-inf``/``inf`` allowed; ``lo ≤ hi`` elementwise.
    x0
        Warm start (projected onto the box); default the box point nearest 0.
    check
        Validate the inputs (the backward-pass hook skips this on its hot path).

    Returns
    -------
    BoxQPResult
    """
    if check:
        Ha = as_finite_array("H", H, ndim=2)
        ga = as_finite_array("g", g, ndim=1)
        m = ga.shape[0]
        if Ha.shape != (m, m):
            raise InvalidArgumentError("H", f"expected shape ({m}, {m}) to match g, got {Ha.shape}")
        Ha = 0.5 * (Ha + Ha.T)
        loa, hia = as_bounds(lo, hi, m, names=("lo", "hi"))
    else:
        Ha = np.asarray(H, dtype=np.float64)
        ga = np.asarray(g, dtype=np.float64)
        loa = np.asarray(lo, dtype=np.float64)
        hia = np.asarray(hi, dtype=np.float64)
        m = ga.shape[0]
    start = np.zeros(m) if x0 is None else np.asarray(x0, dtype=np.float64)
    x = np.minimum(np.maximum(start, loa), hia)

    if np.all(loa == -np.inf) and np.all(hia == np.inf):  # no bounds at all: one Newton step (status 3)
        L = _cholesky(Ha)
        if L is None:
            return BoxQPResult(x, np.ones(m, dtype=bool), None, BoxQPStatus.HESSIAN_NOT_PD, 0)
        return BoxQPResult(-_cho_solve(L, ga), np.ones(m, dtype=bool), L, BoxQPStatus.UNCONSTRAINED, 1)

    value = float(x.dot(ga) + 0.5 * x.dot(Ha.dot(x)))
    status = BoxQPStatus.MAX_ITER
    free_prev: BoolArray | None = None
    L = None
    iterations = 0
    for it in range(max_iter):
        iterations = it + 1
        grad = ga + Ha.dot(x)
        free = _free_set(x, grad, loa, hia)
        if not free.any():
            status = BoxQPStatus.ALL_CLAMPED
            break
        if free_prev is None or not np.array_equal(free, free_prev):
            L = _cholesky(Ha[np.ix_(free, free)])
            if L is None:
                return BoxQPResult(x, free, None, BoxQPStatus.HESSIAN_NOT_PD, iterations)
        free_prev = free
        if float(np.linalg.norm(grad[free])) < min_grad:
            status = BoxQPStatus.SMALL_GRADIENT
            break
        # Newton step on the free set with the clamped dims held at their bounds.
        clamped_x = np.where(free, 0.0, x)
        grad_clamped = ga + Ha.dot(clamped_x)
        search = np.zeros(m)
        assert L is not None
        search[free] = -_cho_solve(L, grad_clamped[free]) - x[free]
        sdotg = float(search.dot(grad))
        if sdotg >= 0.0:  # only possible through rounding at the optimum
            status = BoxQPStatus.NO_DESCENT
            break
        step = 1.0
        while True:
            xc = np.minimum(np.maximum(x + step * search, loa), hia)
            vc = float(xc.dot(ga) + 0.5 * xc.dot(Ha.dot(xc)))
            if (vc - value) / (step * sdotg) >= armijo:
                break
            step *= step_dec
            if step < min_step:
                status = BoxQPStatus.MAX_LINE_SEARCH
                break
        if status == BoxQPStatus.MAX_LINE_SEARCH:
            break
        improvement = value - vc
        x, value = xc, vc
        if improvement < min_rel_improve * max(abs(value), 1e-300):
            status = BoxQPStatus.SMALL_IMPROVEMENT
            break
    # The free set and its factor at the returned point (the gains use them).
    grad = ga + Ha.dot(x)
    free = _free_set(x, grad, loa, hia)
    if free_prev is None or not np.array_equal(free, free_prev):
        L = _cholesky(Ha[np.ix_(free, free)])
        if L is None:
            return BoxQPResult(x, free, None, BoxQPStatus.HESSIAN_NOT_PD, iterations)
    return BoxQPResult(x, free, L, status, iterations)


def control_solver(
    lower: FloatArray | None,
    upper: FloatArray | None,
    *,
    reg: float = 0.0,
    warm_start: FloatArray | None = None,
) -> ControlSolver:
    """The ``control_solver`` hook of :func:`~lqr_gym.solvers.backward_pass` for iLQR/DDP.

    Minimises the control part of the Q-function at step ``t``, ``½ vᵀ(Q_uu + λI)v + vᵀq_u`` over
    ``lower[t] ≤ v ≤ upper[t]`` (Tassa, Mansard & Todorov 2014), or without bounds in closed form (2.7.23).
    Receives ``Q_uu (m, m)`` and ``Q_ux̃ = [Q_ux | q_u] (m, n+1)``; returns ``K̃_t = [K_t | k_t]`` with the
    feedback rows of clamped dimensions zeroed, or ``None`` when the (free block of the) regularised
    ``Q_uu`` is not positive definite, which makes iLQR raise its regularisation ``μ``.

    Parameters
    ----------
    lower, upper
        ``(T, m)`` bounds on the control *change* ``v_t = u_t − ū_t``, i.e. ``u_lo − ū_t`` and
        ``u_hi − ū_t`` (so the hook is a closure over the nominal controls). ``None``: unconstrained.
    reg
        Control regularisation ``λ ≥ 0`` added to the diagonal of ``Q_uu`` (the ``Q_uu + μI`` variant of
        Levenberg–Marquardt; the state variant ``V + μI`` is :func:`backward_pass`'s own ``mu``).
    warm_start
        ``(T, m)`` starting points for the QPs, e.g. the previous iteration's ``k_t`` (default: ``0``).
    """
    lam = float(reg)
    if (lower is None) != (upper is None):
        raise InvalidArgumentError("lower, upper", "give both bounds or neither")
    bounded = lower is not None
    if bounded:
        assert lower is not None and upper is not None
        lo_l: Sequence[FloatArray] = list(lower)
        hi_l: Sequence[FloatArray] = list(upper)
        m = lower.shape[1]
        if m == 1:
            lo_f = lower[:, 0].tolist()
            hi_f = upper[:, 0].tolist()
    warm: Sequence[FloatArray] | None = None if warm_start is None else list(warm_start)

    def solve_scalar(t: int, Quu: FloatArray, Qux: FloatArray) -> FloatArray | None:
        # m = 1: the box QP is a clamp of the 1-D Newton point (exactly the projected-Newton answer).
        q = Quu[0, 0] + lam
        if not q > 0.0:
            return None
        v = -Qux[0, -1] / q
        if bounded:
            lo_t = lo_f[t]
            hi_t = hi_f[t]
            if v <= lo_t or v >= hi_t:
                out = np.zeros(Qux.shape)
                out[0, -1] = lo_t if v <= lo_t else hi_t
                return out
        return lqr_gain(Quu + lam if lam else Quu, Qux)  # unclamped: the unconstrained minimiser (2.7.23)

    def solve_vector(t: int, Quu: FloatArray, Qux: FloatArray) -> FloatArray | None:
        H = Quu + lam * np.eye(Quu.shape[0]) if lam else Quu
        if not bounded:
            return lqr_gain(H, Qux)
        res = box_qp(H, Qux[:, -1], lo_l[t], hi_l[t], None if warm is None else warm[t], check=False)
        if not res.ok:
            return None
        out = np.zeros(Qux.shape)
        out[:, -1] = res.x
        if res.free.any():
            assert res.chol is not None
            out[res.free, :-1] = -_cho_solve(res.chol, np.ascontiguousarray(Qux[res.free, :-1]))
        return out

    scalar = (lower.shape[1] == 1) if bounded else False  # type: ignore[union-attr]
    if not bounded:
        # unconstrained m = 1 uses the same scalar code with no clamp
        def solve_unbounded(t: int, Quu: FloatArray, Qux: FloatArray) -> FloatArray | None:
            if Quu.shape[0] == 1:
                return solve_scalar(t, Quu, Qux)
            return solve_vector(t, Quu, Qux)

        return solve_unbounded
    return solve_scalar if scalar else solve_vector
