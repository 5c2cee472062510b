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

import numpy as np
from numpy.typing import NDArray

from lqr_gym._lazy import njit  # numba.njit, imported on the first call (lazy)

__all__ = ["EVALUATE", "MINIMISE", "dare", "sweep"]

FloatArray = NDArray[np.float64]

MINIMISE = 0
"""Mode of :func:`sweep`: choose the minimising (optionally clamped) policy."""
EVALUATE = 1
"""Mode of :func:`sweep`: evaluate the given gains."""


@njit(cache=True, nogil=True)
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


# --------------------------------------------------------------------------- the DARE (2.2.15), compiled
@njit(cache=True, nogil=True)
def _chol(M: FloatArray, shift: float, L: FloatArray) -> bool:  # pragma: no cover
    """Cholesky ``M + shift·I = L Lᵀ``; False if not positive definite (or not finite)."""
    k = M.shape[0]
    for i in range(k):
        for j in range(i + 1):
            acc = M[i, j] + (shift if i == j else 0.0)
            for r in range(j):
                acc -= L[i, r] * L[j, r]
            if i == j:
                if not (acc > 0.0 and acc < math.inf):
                    return False
                L[i, i] = math.sqrt(acc)
            else:
                L[i, j] = acc / L[j, j]
    return True


@njit(cache=True, nogil=True)
def _chol_solve(L: FloatArray, Bm: FloatArray, X: FloatArray) -> None:  # pragma: no cover
    """``X = (L Lᵀ)⁻¹ Bm`` column by column."""
    k = L.shape[0]
    for j in range(Bm.shape[1]):
        for i in range(k):
            acc = Bm[i, j]
            for r in range(i):
                acc -= L[i, r] * X[r, j]
            X[i, j] = acc / L[i, i]
        for i in range(k - 1, -1, -1):
            acc = X[i, j]
            for r in range(i + 1, k):
                acc -= L[r, i] * X[r, j]
            X[i, j] = acc / L[i, i]


@njit(cache=True, nogil=True)
def _lu_solve(Mm: FloatArray, Bm: FloatArray) -> bool:  # pragma: no cover
    """Solve ``Mm X = Bm`` in place (``Bm ← X``) by Gaussian elimination with partial pivoting."""
    n = Mm.shape[0]
    for c in range(n):
        p = c
        big = abs(Mm[c, c])
        for r in range(c + 1, n):
            if abs(Mm[r, c]) > big:
                big = abs(Mm[r, c])
                p = r
        if not (big > 0.0 and big < math.inf):
            return False
        if p != c:
            for j in range(n):
                tmp = Mm[c, j]
                Mm[c, j] = Mm[p, j]
                Mm[p, j] = tmp
            for j in range(Bm.shape[1]):
                tmp = Bm[c, j]
                Bm[c, j] = Bm[p, j]
                Bm[p, j] = tmp
        for r in range(c + 1, n):
            f = Mm[r, c] / Mm[c, c]
            if f != 0.0:
                for j in range(c, n):
                    Mm[r, j] -= f * Mm[c, j]
                for j in range(Bm.shape[1]):
                    Bm[r, j] -= f * Bm[c, j]
    for j in range(Bm.shape[1]):
        for r in range(n - 1, -1, -1):
            acc = Bm[r, j]
            for c in range(r + 1, n):
                acc -= Mm[r, c] * Bm[c, j]
            Bm[r, j] = acc / Mm[r, r]
    return True


@njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})  # no nnan/ninf: the checks stay exact
def dare(A: FloatArray, B: FloatArray, Q0: FloatArray, R0: FloatArray, P0: FloatArray, tol: float, max_iter: int,
         aim: float, V: FloatArray) -> int:  # pragma: no cover - compiled; tested through solve_dare
    """The certified fast path of :func:`lqr_gym.solvers.solve_dare`.

    The weights are symmetrised (``(Q + Qᵀ)/2``) and scaled jointly by a power of two (exact; ``V`` is
    scaled back), as the general path does.

    Checks ``Q`` PSD and ``R`` PD by shifted Cholesky factorisations (``λ_min(Q) ≥ −1e-10·max|Q|``,
    ``λ_min(R) > 1e-12·max|R|``: the tolerances of :func:`lqr_gym.validation.check_psd` /
    ``check_positive_definite``), the joint ``[[Q, P], [Pᵀ, R]]`` likewise, removes the cross term, runs
    structure-preserving doubling (Chu, Fan, Lin & Wang 2004; as ``solvers._dare_doubling``), and accepts
    ``V`` only if the relative residual of (2.2.15) is ``<= aim`` and the closed loop is certified stable
    (``‖A_cl^(2^j)‖_F < ½``). Returns the number of doublings, or ``0`` when anything fails — the caller
    then runs the general path, which decides, refines or names the problem.
    """
    n = A.shape[0]
    k = B.shape[1]
    top = 0.0
    for i in range(n):
        for j in range(n):
            top = max(top, abs(Q0[i, j]))
        for j in range(k):
            top = max(top, abs(P0[i, j]))
    for i in range(k):
        for j in range(k):
            top = max(top, abs(R0[i, j]))
    if not (top > 0.0 and top < math.inf):
        return 0
    scale = 2.0 ** (-math.frexp(top)[1])
    Q = np.empty((n, n))
    R = np.empty((k, k))
    P = np.empty((n, k))
    for i in range(n):
        for j in range(n):
            Q[i, j] = scale * (0.5 * Q0[i, j] + 0.5 * Q0[j, i])
        for j in range(k):
            P[i, j] = scale * P0[i, j]
    for i in range(k):
        for j in range(k):
            R[i, j] = scale * (0.5 * R0[i, j] + 0.5 * R0[j, i])
    L = np.empty((n + k, n + k))
    qmax = 0.0
    for i in range(n):
        for j in range(n):
            qmax = max(qmax, abs(Q[i, j]))
    rmax = 0.0
    for i in range(k):
        for j in range(k):
            rmax = max(rmax, abs(R[i, j]))
    if not _chol(Q, 1e-10 * qmax, L[:n, :n]) and qmax > 0.0:
        return 0
    if not _chol(R, -1e-12 * rmax, L[:k, :k]):
        return 0
    has_p = False
    for i in range(n):
        for j in range(k):
            if P[i, j] != 0.0:
                has_p = True
    if has_p:
        J = np.empty((n + k, n + k))
        jmax = max(qmax, rmax)
        for i in range(n):
            for j in range(n):
                J[i, j] = Q[i, j]
            for j in range(k):
                J[i, n + j] = P[i, j]
                J[n + j, i] = P[i, j]
                jmax = max(jmax, abs(P[i, j]))
        for i in range(k):
            for j in range(k):
                J[n + i, n + j] = R[i, j]
        if not _chol(J, 1e-10 * jmax, L):
            return 0
    # remove the cross term: u = v − R⁻¹Pᵀx  (A, Q) → (A − BR⁻¹Pᵀ, Q − PR⁻¹Pᵀ), G = BR⁻¹Bᵀ
    Lr = np.empty((k, k))
    _chol(R, 0.0, Lr)
    RiPt = np.empty((k, n))
    RiBt = np.empty((k, n))
    _chol_solve(Lr, np.ascontiguousarray(P.T), RiPt)
    _chol_solve(Lr, np.ascontiguousarray(B.T), RiBt)
    Ak = A.copy()
    Hk = Q.copy()
    Gk = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            sa = 0.0
            sh = 0.0
            sg = 0.0
            for r in range(k):
                sa += B[i, r] * RiPt[r, j]
                sh += P[i, r] * RiPt[r, j]
                sg += B[i, r] * RiBt[r, j]
            Ak[i, j] -= sa
            Hk[i, j] -= sh
            Gk[i, j] = sg
    a0 = 0.0
    for i in range(n):
        for j in range(n):
            a0 += Ak[i, j] * Ak[i, j]
    threshold = tol * tol * max(a0, 1.0)
    Mm = np.empty((n, n))
    X = np.empty((n, 2 * n))
    T1 = np.empty((n, n))
    iters = 0
    for it in range(1, max_iter + 1):
        # X = (I + G H)⁻¹ [A, G]
        for i in range(n):
            for j in range(n):
                acc = 1.0 if i == j else 0.0
                for r in range(n):
                    acc += Gk[i, r] * Hk[r, j]
                Mm[i, j] = acc
                X[i, j] = Ak[i, j]
                X[i, n + j] = Gk[i, j]
        if not _lu_solve(Mm, X):
            return 0
        # H ← H + Aᵀ H X₁ ;  G ← G + A X₂ Aᵀ ;  A ← A X₁
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for r in range(n):
                    acc += Hk[i, r] * X[r, j]
                T1[i, j] = acc
        Hn = Hk.copy()
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for r in range(n):
                    acc += Ak[r, i] * T1[r, j]
                Hn[i, j] += acc
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for r in range(n):
                    acc += Ak[i, r] * X[r, n + j]
                T1[i, j] = acc
        Gn = Gk.copy()
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for r in range(n):
                    acc += T1[i, r] * Ak[j, r]
                Gn[i, j] += acc
        An = np.empty((n, n))
        aa = 0.0
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for r in range(n):
                    acc += Ak[i, r] * X[r, j]
                An[i, j] = acc
                aa += acc * acc
        Ak = An
        Hk = Hn
        Gk = Gn
        if aa <= threshold:
            iters = it
            break
        if not aa < 1e300:
            return 0
    if iters == 0:
        return 0
    for i in range(n):
        for j in range(n):
            V[i, j] = 0.5 * (Hk[i, j] + Hk[j, i])
    # certify: relative residual of (2.2.15) and a stable closed loop
    VB = np.empty((n, k))
    for i in range(n):
        for j in range(k):
            acc = 0.0
            for r in range(n):
                acc += V[i, r] * B[r, j]
            VB[i, j] = acc
    Quu = R.copy()
    S = np.empty((k, n))
    for i in range(k):
        for j in range(k):
            acc = 0.0
            for r in range(n):
                acc += B[r, i] * VB[r, j]
            Quu[i, j] += acc
        for j in range(n):
            acc = P[j, i]
            for r in range(n):
                acc += VB[r, i] * A[r, j]
            S[i, j] = acc
    if not _chol(Quu, 0.0, Lr):
        return 0
    K = np.empty((k, n))
    _chol_solve(Lr, S, K)
    for i in range(k):
        for j in range(n):
            K[i, j] = -K[i, j]
    vmax = 0.0
    for i in range(n):
        for j in range(n):
            vmax = max(vmax, abs(V[i, j]))
    if not (vmax > 0.0 and vmax < math.inf):
        return 0
    VA = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for r in range(n):
                acc += V[i, r] * A[r, j]
            VA[i, j] = acc
    fn = 0.0
    vn = 0.0
    for i in range(n):
        for j in range(n):
            acc = Q[i, j] - V[i, j]
            for r in range(n):
                acc += A[r, i] * VA[r, j]
            for r in range(k):  # − Kᵀ Quu K = + Sᵀ K
                acc += S[r, i] * K[r, j]
            fn += (acc / vmax) ** 2
            vn += (V[i, j] / vmax) ** 2
    if not math.sqrt(fn) <= aim * math.sqrt(vn):
        return 0
    Acl = A.copy()
    for i in range(n):
        for j in range(n):
            for r in range(k):
                Acl[i, j] += B[i, r] * K[r, j]
    for _ in range(40):
        nrm = 0.0
        for i in range(n):
            for j in range(n):
                nrm += Acl[i, j] * Acl[i, j]
        if nrm < 0.25:
            for i in range(n):
                for j in range(n):
                    V[i, j] /= scale
            return iters
        if not nrm <= 1e200:
            return 0
        Sq = np.empty((n, n))
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for r in range(n):
                    acc += Acl[i, r] * Acl[r, j]
                Sq[i, j] = acc
        Acl = Sq
    return 0
