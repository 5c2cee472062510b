"""Compiled (numba) kernels of the built-in models and the one closed-loop rollout.

Each built-in model's discrete dynamics is written **once**, here, as a scalar kernel on one state
(``*_step``), with its exact Jacobian (``*_jacobian``). The models' vectorised ``step`` / ``jacobians``
(:class:`~lqr_gym.dynamics.PendulumModel`, :class:`~lqr_gym.dynamics.CartPoleModel`) loop over a batch
with them (:func:`step_many`, :func:`jacobians_many`), and :func:`rollout_many` is the compiled form of the
package's one closed-loop rollout (:func:`lqr_gym.dynamics.rollout.simulate`).

Why compiled: a rollout is ``T`` *sequential* steps of a 2- or 4-state system, a few dozen flops each;
through NumPy every step pays NumPy's per-call overhead on every operation, which dominates the flops;
compiled, it does not (``scripts/bench_core.py`` measures the ratio on this machine).

A model is named by an integer id (:data:`PENDULUM`, :data:`CARTPOLE`) and a parameter vector, not by a
function object: numba caches compiled functions on disk (``cache=True``) only when their arguments are
plain arrays and numbers, so the dispatch is an ``if`` inside the kernels.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from lqr_gym._lazy import njit  # numba.njit, imported on the first call (lazy)

__all__ = [
    "CARTPOLE",
    "PENDULUM",
    "jacobians_many",
    "rollout_many",
    "step_many",
]

FloatArray = NDArray[np.float64]

PENDULUM = 0
"""Kernel id of :class:`~lqr_gym.dynamics.PendulumModel`; parameters ``[g/l, m l², friction, Δt]``."""
CARTPOLE = 1
"""Kernel id of :class:`~lqr_gym.dynamics.CartPoleModel`; parameters ``[m_c + m_p, m_p, l, g, Δt]``."""

_jit = njit(cache=True, nogil=True)


# --------------------------------------------------------------------------- pendulum (notes 2.1.2, 2.1.3)
@_jit
def pendulum_step(x: FloatArray, u: FloatArray, p: FloatArray, out: FloatArray) -> None:  # pragma: no cover
    """``θ̈ = (g/l) sin θ + (τ − friction·θ̇)/(m l²)``; ``θ' = θ + Δtθ̇ + ½Δt²θ̈``, ``θ̇' = θ̇ + Δtθ̈``."""
    th = x[0]
    om = x[1]
    acc = p[0] * math.sin(th) + (u[0] - p[2] * om) / p[1]
    dt = p[3]
    out[0] = th + dt * om + 0.5 * dt**2 * acc
    out[1] = om + dt * acc


@_jit
def pendulum_jacobian(x: FloatArray, u: FloatArray, p: FloatArray, A: FloatArray,
                      B: FloatArray) -> None:  # pragma: no cover
    """Exact ``∂f/∂x`` ``(2, 2)`` and ``∂f/∂u`` ``(2, 1)`` of :func:`pendulum_step`."""
    dt = p[3]
    h = 0.5 * dt**2
    a_th = p[0] * math.cos(x[0])
    a_om = -p[2] / p[1]
    a_u = 1.0 / p[1]
    A[0, 0] = 1.0 + h * a_th
    A[0, 1] = dt + h * a_om
    A[1, 0] = dt * a_th
    A[1, 1] = 1.0 + dt * a_om
    B[0, 0] = h * a_u
    B[1, 0] = dt * a_u


# --------------------------------------------------------------------------- cart-pole (Florian 2007)
@_jit
def cartpole_accelerations(x: FloatArray, u: FloatArray, p: FloatArray) -> tuple[float, ...]:  # pragma: no cover
    """``(ẍ, θ̈)`` from ``[[M, m_p l c], [m_p l c, 4/3 m_p l²]] [ẍ, θ̈] = [F + m_p l θ̇² s, m_p g l s]``, with the
    intermediate terms the Jacobian reuses: ``(ax, ath, s, c, mpl, m01, m11, det)``."""
    M = p[0]
    mp = p[1]
    hl = p[2]
    g = p[3]
    th = x[2]
    om = x[3]
    s = math.sin(th)
    c = math.cos(th)
    mpl = mp * hl
    m01 = mpl * c
    m11 = 4.0 / 3.0 * mp * hl**2
    b0 = u[0] + mpl * om**2 * s
    b1 = mpl * g * s
    det = M * m11 - m01 * m01
    ax = (m11 * b0 - m01 * b1) / det
    ath = (M * b1 - m01 * b0) / det
    return ax, ath, s, c, mpl, m01, m11, det


@_jit
def cartpole_step(x: FloatArray, u: FloatArray, p: FloatArray, out: FloatArray) -> None:  # pragma: no cover
    """Solve ``[[M, m_p l c], [m_p l c, 4/3 m_p l²]] [ẍ, θ̈] = [F + m_p l θ̇² s, m_p g l s]`` and take the
    Taylor step of both coordinates (see :class:`~lqr_gym.dynamics.CartPoleModel`)."""
    dt = p[4]
    th = x[2]
    om = x[3]
    ax, ath, _, _, _, _, _, _ = cartpole_accelerations(x, u, p)
    h = 0.5 * dt**2
    out[0] = x[0] + dt * x[1] + h * ax
    out[1] = x[1] + dt * ax
    out[2] = th + dt * om + h * ath
    out[3] = om + dt * ath


@_jit
def cartpole_jacobian(x: FloatArray, u: FloatArray, p: FloatArray, A: FloatArray,
                      B: FloatArray) -> None:  # pragma: no cover
    """Exact Jacobians of :func:`cartpole_step`, by differentiating ``M(θ) a = h(θ, θ̇, F)`` implicitly:
    ``M ∂a/∂z = ∂h/∂z − (∂M/∂z) a`` with ``z = (θ, θ̇, F)`` (only ``∂M/∂θ ≠ 0``)."""
    M = p[0]
    g = p[3]
    dt = p[4]
    om = x[3]
    ax, ath, s, c, mpl, m01, m11, det = cartpole_accelerations(x, u, p)
    # right-hand sides r[i, j] = ∂h_i/∂z_j − (∂M/∂z_j a)_i, with ∂M/∂θ a = [−mpl s ath, −mpl s ax]
    r00 = mpl * om**2 * c + mpl * s * ath
    r10 = mpl * g * c + mpl * s * ax
    r01 = 2.0 * mpl * om * s
    r11 = 0.0
    r02 = 1.0
    r12 = 0.0
    # ∂(ẍ, θ̈)/∂z_j = M⁻¹ r[:, j]
    dax0 = (m11 * r00 - m01 * r10) / det
    dth0 = (M * r10 - m01 * r00) / det
    dax1 = (m11 * r01 - m01 * r11) / det
    dth1 = (M * r11 - m01 * r01) / det
    dax2 = (m11 * r02 - m01 * r12) / det
    dth2 = (M * r12 - m01 * r02) / det
    h = 0.5 * dt**2
    for i in range(4):
        for j in range(4):
            A[i, j] = 1.0 if i == j else 0.0
    A[0, 1] += dt
    A[2, 3] += dt
    A[0, 2] += h * dax0
    A[1, 2] += dt * dax0
    A[2, 2] += h * dth0
    A[3, 2] += dt * dth0
    A[0, 3] += h * dax1
    A[1, 3] += dt * dax1
    A[2, 3] += h * dth1
    A[3, 3] += dt * dth1
    B[0, 0] = h * dax2
    B[1, 0] = dt * dax2
    B[2, 0] = h * dth2
    B[3, 0] = dt * dth2


# --------------------------------------------------------------------------- dispatch and batches
@_jit
def model_step(kind: int, x: FloatArray, u: FloatArray, p: FloatArray, out: FloatArray) -> None:  # pragma: no cover
    """``out = f(x, u)`` for the built-in model ``kind``."""
    if kind == PENDULUM:
        pendulum_step(x, u, p, out)
    else:
        cartpole_step(x, u, p, out)


@_jit
def step_many(kind: int, p: FloatArray, X: FloatArray, U: FloatArray, out: FloatArray) -> None:  # pragma: no cover
    """``out[i] = f(X[i], U[i])`` for ``(N, n)`` states and ``(N, m)`` controls."""
    for i in range(X.shape[0]):
        model_step(kind, X[i], U[i], p, out[i])


@_jit
def model_jacobian(kind: int, x: FloatArray, u: FloatArray, p: FloatArray, A: FloatArray,
                   B: FloatArray) -> None:  # pragma: no cover
    """``A = ∂f/∂x``, ``B = ∂f/∂u`` at ``(x, u)`` for the built-in model ``kind``."""
    if kind == PENDULUM:
        pendulum_jacobian(x, u, p, A, B)
    else:
        cartpole_jacobian(x, u, p, A, B)


@_jit
def jacobians_many(kind: int, p: FloatArray, X: FloatArray, U: FloatArray, A: FloatArray,
                   B: FloatArray) -> None:  # pragma: no cover
    """``A[i], B[i]`` = the Jacobians at ``(X[i], U[i])``, for all ``i`` at once."""
    for i in range(X.shape[0]):
        model_jacobian(kind, X[i], U[i], p, A[i], B[i])


@_jit
def rollout_many(kind: int, p: FloatArray, x0: FloatArray, KT: FloatArray, b: FloatArray, lo: FloatArray,
                 hi: FloatArray, Xs: FloatArray, Us: FloatArray) -> None:  # pragma: no cover
    """The closed loop ``u_t = clip(K_t x_t + b_t, lo, hi)``, ``x_{t+1} = f(x_t, u_t)`` for a batch.

    ``x0 (N, n)``, ``KT (T, n, m)`` (``K_tᵀ``, shared by the batch), ``b (T, N, m)``; fills ``Xs (T+1, N, n)``
    and ``Us (T, N, m)``. Infinite bounds clip nothing; NaN propagates (the caller rejects the rollout).
    """
    T = b.shape[0]
    N = x0.shape[0]
    n = x0.shape[1]
    m = b.shape[2]
    for i in range(N):
        for a in range(n):
            Xs[0, i, a] = x0[i, a]
        for t in range(T):
            for j in range(m):
                v = b[t, i, j]
                for a in range(n):
                    v += Xs[t, i, a] * KT[t, a, j]
                if v < lo[j]:
                    v = lo[j]
                elif v > hi[j]:
                    v = hi[j]
                Us[t, i, j] = v
            model_step(kind, Xs[t, i], Us[t, i], p, Xs[t + 1, i])
