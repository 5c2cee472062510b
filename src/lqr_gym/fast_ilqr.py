"""Compiled iLQR iterations for a built-in model with a :class:`~lqr_gym.costs.QuadraticCost` (numba, cached).

An iLQR iteration on the swing-up (n = 2, m = 1, T = 100) is a few thousand flops; through NumPy it is a few
hundred small calls. :func:`lqr_gym.optimizers.ilqr` therefore runs the two halves of an iteration as two compiled
calls when the model has a compiled kernel (:meth:`DynamicsModel.kernel`) and the cost is a
:class:`~lqr_gym.costs.QuadraticCost` (and no DDP term, and ``m = 1`` or no control limits):

* :func:`backward` — steps 2–4 of notes §2.4: the Jacobians of the model's kernel, the quadratic cost's
  derivatives (``l_x = 2Qd``, ``l_u = 2Ru``, ``l_xx = 2Q``, ``l_uu = 2R``, ``d`` with the angles wrapped), the
  notes' state/control damping, and the backward pass :func:`lqr_gym.riccati_kernel.sweep` (the compiled
  engine of :func:`lqr_gym.solvers.backward_pass`);
* :func:`line_search` — step 5: the closed-loop rollouts of the step sizes (by the one rollout kernel,
  :func:`lqr_gym.dynamics.kernels.rollout_many`), largest first, each costed and judged on the ratio of actual
  to expected improvement (Tassa, Erez & Todorov 2012), stopping at the first acceptable one.

Every other case goes through the general Python functions (:func:`lqr_gym.optimizers.lq_approximation`,
:func:`lqr_gym.optimizers.lq_backward_pass`, :func:`lqr_gym.optimizers.line_search`); ``tests/test_ilqr.py`` checks
that both paths give the same solve.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from lqr_gym._lazy import njit  # numba.njit, imported on the first call (lazy)
from lqr_gym.dynamics.kernels import model_jacobian, rollout_many
from lqr_gym.riccati_kernel import MINIMISE, sweep

__all__ = ["backward", "line_search", "trajectory_cost"]

FloatArray = NDArray[np.float64]

_jit = njit(cache=True, nogil=True)


@_jit
def _difference(x: FloatArray, goal: FloatArray, wrap: FloatArray, d: FloatArray) -> None:  # pragma: no cover
    """``d = x − goal`` with the wrapped coordinates in ``(−π, π]`` (as :func:`lqr_gym.dynamics.wrap_angle`)."""
    for i in range(x.shape[0]):
        v = x[i] - goal[i]
        if wrap[i] != 0.0 and not (v > -math.pi and v <= math.pi):
            v = math.pi - (math.pi - v) % (2.0 * math.pi)
        d[i] = v


@_jit
def _quad(d: FloatArray, W: FloatArray) -> float:  # pragma: no cover
    acc = 0.0
    for i in range(d.shape[0]):
        for j in range(d.shape[0]):
            acc += d[i] * W[i, j] * d[j]
    return acc


@_jit
def trajectory_cost(X: FloatArray, U: FloatArray, Q: FloatArray, R: FloatArray, Qf: FloatArray, goal: FloatArray,
                    wrap: FloatArray) -> float:  # pragma: no cover
    """``Σ_t dᵀQd + uᵀRu + d_Tᵀ Q_f d_T`` of :class:`~lqr_gym.costs.QuadraticCost`; ``+inf`` if not finite."""
    T = U.shape[0]
    d = np.empty(X.shape[1])
    J = 0.0
    for t in range(T):
        _difference(X[t], goal, wrap, d)
        J += _quad(d, Q) + _quad(U[t], R)
    _difference(X[T], goal, wrap, d)
    J += _quad(d, Qf)
    return J if (J == J and abs(J) < math.inf) else math.inf


@_jit
def backward(kind: int, p: FloatArray, X: FloatArray, U: FloatArray, Q: FloatArray, R: FloatArray,
             Qf: FloatArray, goal: FloatArray, wrap: FloatArray, state_damping: float, control_damping: float,
             mu: float, lam: float, lo: FloatArray, hi: FloatArray, bounded: bool, Kt: FloatArray,
             Vt: FloatArray, Ht: FloatArray, stats: FloatArray) -> int:  # pragma: no cover
    """Linearise, quadratise and solve the LQ subproblem about ``(X, U)``; returns ``failed_at`` or ``−1``.

    Deviation coordinates (``c_t = 0``), half-form cost expansion, bounds ``lo − ū_t ≤ v_t ≤ hi − ū_t``.
    Fills ``Kt (T, m, n+1)``, ``Vt``, ``Ht`` as :func:`lqr_gym.riccati_kernel.sweep` does, and ``stats`` with
    ``[ΔJ₁, ΔJ₂, gradient norm]`` (:func:`lqr_gym.solvers.expected_change`, :func:`lqr_gym.optimizers.gradient_norm`).
    """
    T, m = U.shape
    n = X.shape[1]
    nh = n + 1
    M = np.zeros((T, nh, nh + m))
    C = np.zeros((T, nh + m, nh + m))
    A = np.empty((n, n))
    B = np.empty((n, m))
    d = np.empty(n)
    lov = np.empty((T, m))
    hiv = np.empty((T, m))
    for t in range(T):
        model_jacobian(kind, X[t], U[t], p, A, B)
        for i in range(n):
            for j in range(n):
                M[t, i, j] = A[i, j]
            for j in range(m):
                M[t, i, nh + j] = B[i, j]
        M[t, n, n] = 1.0
        _difference(X[t], goal, wrap, d)
        for i in range(n):
            g = 0.0
            for j in range(n):
                C[t, i, j] = 2.0 * Q[i, j]
                g += 2.0 * Q[i, j] * d[j]
            C[t, i, i] += state_damping
            C[t, i, n] = g
            C[t, n, i] = g
        for i in range(m):
            g = 0.0
            for j in range(m):
                C[t, nh + i, nh + j] = 2.0 * R[i, j]
                g += 2.0 * R[i, j] * U[t, j]
            C[t, nh + i, nh + i] += control_damping
            C[t, nh + i, n] = g
            C[t, n, nh + i] = g
            lov[t, i] = lo[i] - U[t, i]
            hiv[t, i] = hi[i] - U[t, i]
    VT = np.zeros((nh, nh))
    _difference(X[T], goal, wrap, d)
    for i in range(n):
        g = 0.0
        for j in range(n):
            VT[i, j] = 2.0 * Qf[i, j]
            g += 2.0 * Qf[i, j] * d[j]
        VT[i, n] = g
        VT[n, i] = g
    bad = sweep(M, C, np.zeros((0, n, n)), VT, T, MINIMISE, np.zeros((1, 1, 1)), mu, lam, lov, hiv, bounded,
                np.zeros((1, 1, 1, 1)), False, Kt, Vt, Ht)
    if bad >= 0:
        return bad
    dJ1 = 0.0
    dJ2 = 0.0
    gsum = 0.0
    for t in range(T):
        gmax = 0.0
        for i in range(m):
            ki = Kt[t, i, n]
            dJ1 += ki * Ht[t, nh + i, n]
            for j in range(m):
                dJ2 += ki * Ht[t, nh + i, nh + j] * Kt[t, j, n]
            g = abs(ki) / (abs(U[t, i]) + 1.0)
            if g > gmax:
                gmax = g
        gsum += gmax
    stats[0] = dJ1
    stats[1] = dJ2
    stats[2] = gsum / T
    return -1


@_jit
def line_search(kind: int, p: FloatArray, x0: FloatArray, X: FloatArray, U: FloatArray, Kt: FloatArray,
                J: float, dJ1: float, dJ2: float, alphas: FloatArray, c1: float, c2: float, lo: FloatArray,
                hi: FloatArray, Q: FloatArray, R: FloatArray, Qf: FloatArray, goal: FloatArray, wrap: FloatArray,
                Xn: FloatArray, Un: FloatArray, out: FloatArray) -> int:  # pragma: no cover
    """Simulate ``u_t = clip(ū_t + α k_t + K_t (x_t − x̄_t))`` for ``α`` in ``alphas`` (largest first) and
    return the index of the first accepted step (``−1``: none). ``Xn, Un`` hold its trajectory and ``out`` its
    ``[cost, expected, actual, ratio]``. Acceptance as :func:`lqr_gym.optimizers.line_search`."""
    T, m = U.shape
    n = X.shape[1]
    # u_t = K_t x_t + b_t(α) with b_t(α) = ū_t + α k_t − K_t x̄_t, simulated by the one rollout kernel
    KT = np.empty((T, n, m))
    base = np.empty((T, m))
    for t in range(T):
        for r in range(m):
            v = U[t, r]
            for a in range(n):
                KT[t, a, r] = Kt[t, r, a]
                v -= Kt[t, r, a] * X[t, a]
            base[t, r] = v
    x0b = np.empty((1, n))
    x0b[0] = x0
    b = np.empty((T, 1, m))
    Xs = np.empty((T + 1, 1, n))
    Us = np.empty((T, 1, m))
    for j in range(alphas.shape[0]):
        alpha = alphas[j]
        for t in range(T):
            for r in range(m):
                b[t, 0, r] = base[t, r] + alpha * Kt[t, r, n]
        rollout_many(kind, p, x0b, KT, b, lo, hi, Xs, Us)
        Xn[:] = Xs[:, 0]
        Un[:] = Us[:, 0]
        Jn = trajectory_cost(Xn, Un, Q, R, Qf, goal, wrap)
        exp = -(alpha * dJ1 + 0.5 * alpha * alpha * dJ2)
        act = J - Jn
        if not (act == act and abs(act) < math.inf):
            continue
        if exp > 0.0:
            z = act / exp
        else:
            z = 1.0 if act > 0.0 else -1.0
        if c1 <= z <= c2:
            out[0] = Jn
            out[1] = exp
            out[2] = act
            out[3] = z
            return j
    return -1
