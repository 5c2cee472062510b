"""The compiled engine of :func:`lqr_gym.solvers.backward_pass` (numba, cached on disk).

:func:`sweep` is the loop over time of :func:`lqr_gym.solvers.lqr_step` written out with explicit loops
for the small matrices of LQ problems (``n + 1 + k`` of a few to a few dozen), where a BLAS call or a NumPy
operation costs far more in overhead than its arithmetic. It covers the options iLQR, DDP and the exact
solvers use — the unconstrained minimiser (2.7.23) (division for ``k = 1``, Cholesky otherwise), policy
evaluation with fixed gains (2.7.15)–(2.7.17), the process-noise trace term (2.5.8), the
Levenberg–Marquardt state regularisation ``V + μI`` and control regularisation ``Q_uu + λI`` (Tassa,
Erez & Todorov 2012), the box clamp of a scalar control (Tassa, Mansard & Todorov 2014; for ``k = 1`` the
box QP is the clamp of the 1-D Newton point) and DDP's second-order dynamics term (notes §2.5).
Anything else (user hooks, the box QP of ``k > 1``) runs :func:`lqr_gym.solvers.lqr_step` in Python;
``tests/test_solvers.py`` checks the two paths against each other.

Conventions are those of :mod:`lqr_gym.solvers`: homogeneous state ``x̃ = [x; 1]`` (``m = n + 1``),
``M̃_t = [[A, c, B], [0, 1, 0]]`` ``(m, m+k)``, stage Hessian ``C̃_t`` ``(m+k, m+k)`` on ``[x̃; u]``, value
``J = ½ x̃ᵀṼx̃``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numpy.typing import NDArray

__all__ = ["EVALUATE", "MINIMISE", "sweep"]

FloatArray = NDArray[np.float64]

MINIMISE = 0
"""Mode of :func:`sweep`: choose the minimising (optionally clamped) policy."""
EVALUATE = 1
"""Mode of :func:`sweep`: evaluate the given gains."""


@nb.njit(cache=True, nogil=True)
def sweep(M: FloatArray, C: FloatArray, noise: FloatArray, V_T: FloatArray, T: int, mode: int,
          gains: FloatArray, mu: float, lam: float, lo: FloatArray, hi: FloatArray, bounded: bool,
          F: FloatArray, second_order: bool, Kt: FloatArray, Vt: FloatArray,
          Ht: FloatArray, fixed_point_rtol: float = 0.0) -> int:  # pragma: no cover - compiled
    # (tested through backward_pass)
    """Backward recursion ``t = T−1 .. 0``; fills ``Kt (T,k,m)``, ``Vt (T+1,m,m)``, ``Ht (T,m+k,m+k)``.

    ``M``, ``C``, ``noise`` hold either one stage (time-invariant: reused at every ``t``) or ``T``. ``lo,
    hi (T, k)`` bound the control change ``v_t`` when ``bounded`` (``k = 1`` only); ``F (T, n, n+k, n+k)``
    are the dynamics' second derivatives when ``second_order``. Returns the step whose control Hessian
    was not positive definite (or not finite), else ``−1``; ``Ht[t]`` is then that step's Q-function.

    ``fixed_point_rtol > 0`` (time-invariant problems only) stops once ``V, G`` reach their fixed point
    (max-norm change ``<= rtol·max|V|``, checked every 8 steps, never on non-finite values) and fills the
    remaining steps in closed form: the same gains, ``W`` growing by a constant per step.
    """
    m = M.shape[1]
    n = m - 1
    mk = M.shape[2]
    k = mk - m
    S = M.shape[0]
    noisy = noise.shape[0] > 0
    V = np.empty((m, m))
    for a in range(m):
        for b in range(m):
            V[a, b] = V_T[a, b]
            Vt[T, a, b] = V_T[a, b]
    P = np.empty((m, mk))
    H = np.empty((mk, mk))
    Hg = np.empty((k, mk))
    K = np.empty((k, m))
    HZ = np.empty((mk, m))
    L = np.empty((k, k))
    grad = np.empty(n)
    for t in range(T - 1, -1, -1):
        s = 0 if S == 1 else t
        Ms = M[s]
        # Q-function H = C + Mᵀ V M (2.7.18)-(2.7.22)
        for a in range(m):
            for j in range(mk):
                acc = 0.0
                for b in range(m):
                    acc += V[a, b] * Ms[b, j]
                P[a, j] = acc
        for i in range(mk):
            for j in range(i, mk):
                acc = C[s, i, j]
                for a in range(m):
                    acc += Ms[a, i] * P[a, j]
                H[i, j] = acc
                H[j, i] = acc
        if noisy:  # ½ tr(V Σ) in the constant, i.e. tr(V Σ) in the corner (2.5.8)
            tr = 0.0
            for a in range(n):
                for b in range(n):
                    tr += V[a, b] * noise[s, a, b]
            H[n, n] += tr
        if second_order:  # DDP: Σ_i (V'_x)_i ∇²f_i on the [x, u] block, V'_x = V[:n] M[:, n]
            for a in range(n):
                acc = 0.0
                for b in range(m):
                    acc += V[a, b] * Ms[b, n]
                grad[a] = acc
            nk = n + k
            for p in range(nk):
                ip = p if p < n else p + 1
                for q in range(nk):
                    iq = q if q < n else q + 1
                    acc = 0.0
                    for a in range(n):
                        acc += grad[a] * F[t, a, p, q]
                    H[ip, iq] += acc
        for i in range(mk):
            for j in range(mk):
                Ht[t, i, j] = H[i, j]
        # the policy K̃ = [K | k]
        if mode == EVALUATE:
            for r in range(k):
                for j in range(m):
                    K[r, j] = gains[t, r, j]
        else:
            # control rows of H (+ μ Nᵀ N with N = M[:n], the V + μI regularisation) (+ λ on Q_uu)
            for r in range(k):
                for j in range(mk):
                    acc = H[m + r, j]
                    if mu > 0.0:
                        reg = 0.0
                        for a in range(n):
                            reg += Ms[a, m + r] * Ms[a, j]
                        acc += mu * reg
                    if j == m + r:
                        acc += lam
                    Hg[r, j] = acc
            if k == 1:
                q = Hg[0, m]
                if not (q > 0.0 and q < math.inf):
                    return t
                v = -Hg[0, n] / q
                if bounded and (v <= lo[t, 0] or v >= hi[t, 0]):
                    for j in range(m):
                        K[0, j] = 0.0
                    K[0, n] = lo[t, 0] if v <= lo[t, 0] else hi[t, 0]
                else:
                    for j in range(m):
                        K[0, j] = -Hg[0, j] / q
            else:
                # Cholesky Q_uu = L Lᵀ, then K̃ = −Q_uu⁻¹ Q_ux̃ by two triangular solves (2.7.23)
                for i in range(k):
                    for j in range(i + 1):
                        acc = Hg[i, m + j]
                        for r in range(j):
                            acc -= L[i, r] * L[j, r]
                        if i == j:
                            if not (acc > 0.0 and acc < math.inf):
                                return t
                            L[i, i] = math.sqrt(acc)
                        else:
                            L[i, j] = acc / L[j, j]
                for j in range(m):
                    for i in range(k):
                        acc = Hg[i, j]
                        for r in range(i):
                            acc -= L[i, r] * K[r, j]
                        K[i, j] = acc / L[i, i]
                    for i in range(k - 1, -1, -1):
                        acc = K[i, j]
                        for r in range(i + 1, k):
                            acc -= L[r, i] * K[r, j]
                        K[i, j] = acc / L[i, i]
                for i in range(k):
                    for j in range(m):
                        K[i, j] = -K[i, j]
        for r in range(k):
            for j in range(m):
                Kt[t, r, j] = K[r, j]
        # value of the policy: V = [I; K̃]ᵀ H [I; K̃] (2.7.15)-(2.7.17), symmetric by construction
        for i in range(mk):
            for j in range(m):
                acc = H[i, j]
                for r in range(k):
                    acc += H[i, m + r] * K[r, j]
                HZ[i, j] = acc
        for i in range(m):
            for j in range(i, m):
                a1 = HZ[i, j]
                a2 = HZ[j, i]
                for r in range(k):
                    a1 += K[r, i] * HZ[m + r, j]
                    a2 += K[r, j] * HZ[m + r, i]
                val = 0.5 * (a1 + a2)
                V[i, j] = val
                V[j, i] = val
        for a in range(m):
            for b in range(m):
                Vt[t, a, b] = V[a, b]
        if fixed_point_rtol > 0.0 and (t & 7) == 0 and t < T - 1:
            dmax = 0.0
            vmax = 0.0
            for a in range(m):
                for b in range(m):
                    if a == n and b == n:
                        continue
                    d = abs(V[a, b] - Vt[t + 1, a, b])
                    if not d <= dmax:  # NaN propagates into dmax
                        dmax = d
                    va = abs(V[a, b])
                    if va > vmax:
                        vmax = va
            if dmax <= fixed_point_rtol * vmax and dmax < math.inf:
                dW = V[n, n] - Vt[t + 1, n, n]
                for t2 in range(t):
                    for r in range(k):
                        for j in range(m):
                            Kt[t2, r, j] = K[r, j]
                    for i in range(mk):
                        for j in range(mk):
                            Ht[t2, i, j] = H[i, j]
                    for a in range(m):
                        for b in range(m):
                            Vt[t2, a, b] = V[a, b]
                    Vt[t2, n, n] = V[n, n] + dW * (t - t2)
                return -1
    return -1
