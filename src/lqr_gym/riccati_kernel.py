"""The per-step math of the backward pass, written once, and its compiled loops (numba, cached on disk).

Every gain and value in lqr_gym comes from the functions of this module:

* :func:`q_function` — the Q-function ``H̃_t = C̃_t + M̃_tᵀ Ṽ_{t+1} M̃_t`` on ``[x̃; u]`` (2.7.18)–(2.7.22), with
  the process-noise trace term (2.5.8);
* :func:`lqr_gain` — the one gain formula, the minimiser ``K̃_t = −Q_uu⁻¹ Q_ux̃`` (2.7.23)–(2.7.24), by
  Cholesky (:func:`cholesky`, :func:`cholesky_solve`; a division for ``m = 1``);
* :func:`value_update` — the value of a policy ``Ṽ_t = [I; K̃]ᵀ H̃ [I; K̃]`` (2.7.15)–(2.7.17);
* :func:`lqr_step` — one step: those three, with the hooks that the compiled loop understands: the DDP
  second-order term (notes §2.5, :func:`second_order_term`), the Levenberg–Marquardt regularisation
  ``V + μI`` / ``Q_uu + λI`` (Tassa, Erez & Todorov 2012, :func:`control_rows`), and the box of a scalar
  control (Tassa, Mansard & Todorov 2014: for ``m = 1`` the box QP is the clamp of the Newton point,
  :func:`policy`);
* :func:`sweep` — the loop over time ``t = T−1 .. 0`` calling :func:`lqr_step`, with the fixed-point shortcut
  of time-invariant problems.

They are written with explicit loops for the small matrices of LQ problems (``n + 1 + m`` of a few to a few
dozen), where a BLAS call or a NumPy operation costs far more in overhead than its arithmetic. The Python
path of :func:`lqr_gym.solvers.backward_pass` — user hooks (a ``control_solver``, a ``HessianCorrection``),
the box QP of ``m > 1``, block floating point — calls the same functions step by step (compiled, or as plain
Python under :func:`lqr_gym._lazy.plain_python`), with its hooks between them; there is no second copy of the
formulas. :func:`dare` (the fast path of :func:`lqr_gym.solvers.solve_dare`) uses the same gain helper.

Conventions are those of :mod:`lqr_gym.solvers`: ``T`` horizon, ``n`` state, ``m`` control dimension,
homogeneous state ``x̃ = [x; 1]`` of dimension ``nh = n + 1``, ``M̃_t = [[A, c, B], [0, 1, 0]]``
``(nh, nh+m)``, stage Hessian ``C̃_t`` ``(nh+m, nh+m)`` on ``[x̃; u]``, value ``J = ½ x̃ᵀṼx̃``, policy
``K̃_t = [K_t | k_t]`` ``(m, nh)``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from lqr_gym._lazy import njit  # numba.njit, imported on the first call (lazy)

__all__ = [
    "EVALUATE",
    "MINIMISE",
    "cholesky",
    "cholesky_solve",
    "control_rows",
    "dare",
    "lqr_gain",
    "lqr_step",
    "policy",
    "q_function",
    "second_order_term",
    "sweep",
    "value_update",
]

FloatArray = NDArray[np.float64]

MINIMISE = 0
"""Mode of :func:`sweep` / :func:`lqr_step`: choose the minimising (optionally clamped) policy."""
EVALUATE = 1
"""Mode of :func:`sweep` / :func:`lqr_step`: evaluate the given gains."""

_jit = njit(cache=True, nogil=True, inline="always", _nrt=False)
"""The small kernels: inlined into their callers by numba (a call between compiled functions costs as much as a
step's arithmetic for small n), and free of reference counting (they allocate nothing; inlined into
:func:`_sweep_loop`, which allocates nothing either, their array arguments cost no atomic increments — with
them, a pendulum step took twice as long)."""


# --------------------------------------------------------------------------- linear algebra of small matrices
@_jit
def cholesky(A: FloatArray, shift: float, L: FloatArray) -> bool:  # pragma: no cover - compiled
    """``A + shift·I = L Lᵀ`` (the lower triangle of ``A`` is read); False if not positive definite or not finite."""
    m = A.shape[0]
    for i in range(m):
        for j in range(i + 1):
            acc = A[i, j] + (shift if i == j else 0.0)
            for r in range(j):
                acc -= L[i, r] * L[j, r]
            if i == j:
                if not (acc > 0.0 and acc < math.inf):
                    return False
                L[i, i] = math.sqrt(acc)
            else:
                L[i, j] = acc / L[j, j]
    return True


@_jit
def cholesky_solve(L: FloatArray, Bm: FloatArray, X: FloatArray) -> None:  # pragma: no cover - compiled
    """``X = (L Lᵀ)⁻¹ Bm`` column by column (two triangular solves; ``X`` may be ``Bm``)."""
    m = L.shape[0]
    for j in range(Bm.shape[1]):
        for i in range(m):
            acc = Bm[i, j]
            for r in range(i):
                acc -= L[i, r] * X[r, j]
            X[i, j] = acc / L[i, i]
        for i in range(m - 1, -1, -1):
            acc = X[i, j]
            for r in range(i + 1, m):
                acc -= L[r, i] * X[r, j]
            X[i, j] = acc / L[i, i]


@_jit
def _matmul(A: FloatArray, B: FloatArray, out: FloatArray) -> None:  # pragma: no cover - compiled
    """``out = A B`` (``A.T`` for ``AᵀB``: a transposed view)."""
    for i in range(A.shape[0]):
        for j in range(B.shape[1]):
            acc = 0.0
            for r in range(A.shape[1]):
                acc += A[i, r] * B[r, j]
            out[i, j] = acc


@_jit
def _store(A: FloatArray, out: FloatArray, t: int) -> None:  # pragma: no cover - compiled
    """``out[t] = A`` (explicit loops: cheaper than a slice assignment for small matrices)."""
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            out[t, i, j] = A[i, j]


@_jit
def _max_abs(A: FloatArray) -> float:  # pragma: no cover - compiled
    top = 0.0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            top = max(top, abs(A[i, j]))
    return top


@_jit
def _sum_squares(A: FloatArray) -> float:  # pragma: no cover - compiled
    acc = 0.0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            acc += A[i, j] * A[i, j]
    return acc


# --------------------------------------------------------------------------- one step of the backward pass
# The stage matrices are passed as stacks with the stage index ``s`` (``M[s]`` is ``M̃_t``), not as per-step
# views: creating a view costs reference counting at every step, a large share of a step for small n.
@_jit
def q_function(V: FloatArray, M: FloatArray, C: FloatArray, noise: FloatArray, s: int, P: FloatArray,
               H: FloatArray) -> None:  # pragma: no cover - compiled
    """``H = C̃_t + M̃_tᵀ Ṽ_{t+1} M̃_t``, the Q-function's Hessian on ``[x̃; u]`` (2.7.18)–(2.7.22).

    ``V`` ``(nh, nh)`` is ``Ṽ_{t+1}``; ``M[s]`` ``(nh, nh+m)`` and ``C[s]`` ``(nh+m, nh+m)`` are the stage's
    dynamics and cost; ``P`` ``(nh, nh+m)`` is workspace. ``noise[s]`` ``(n, n)`` is ``Σ_t`` (an empty
    stack: none): it adds ``½ tr(V_{t+1} Σ_t)`` to the constant of the Q-function, ``tr(V Σ)`` in the corner
    of ``H`` (2.5.8).
    """
    nh = M.shape[1]
    nm = M.shape[2]
    n = nh - 1
    for a in range(nh):  # P = Ṽ M̃
        for j in range(nm):
            acc = 0.0
            for b in range(nh):
                acc += V[a, b] * M[s, b, j]
            P[a, j] = acc
    for i in range(nm):  # H = C̃ + M̃ᵀ P, symmetric
        for j in range(i, nm):
            acc = C[s, i, j]
            for a in range(nh):
                acc += M[s, a, i] * P[a, j]
            H[i, j] = acc
            H[j, i] = acc
    if noise.shape[0] > 0:
        tr = 0.0
        for a in range(n):
            for b in range(n):
                tr += V[a, b] * noise[s, a, b]
        H[n, n] += tr


@_jit
def second_order_term(V: FloatArray, M: FloatArray, s: int, F: FloatArray, t: int, grad: FloatArray,
                      H: FloatArray) -> None:  # pragma: no cover - compiled
    """DDP's second-order dynamics term (notes §2.5): ``H_[x,u] += Σ_i (V'_x)_i ∇²_{(x,u)} f_i``.

    ``V'_x = V_{t+1}[:n] M̃[:, n]`` is the value gradient at the predicted next state, ``F[t]``
    ``(n, n+m, n+m)`` the dynamics' second derivatives, ``grad`` ``(n,)`` workspace.
    """
    nh = M.shape[1]
    n = nh - 1
    for a in range(n):
        acc = 0.0
        for b in range(nh):
            acc += V[a, b] * M[s, b, n]
        grad[a] = acc
    nm = F.shape[2]
    for p in range(nm):
        ip = p if p < n else p + 1
        for q in range(nm):
            iq = q if q < n else q + 1
            acc = 0.0
            for a in range(n):
                acc += grad[a] * F[t, a, p, q]
            H[ip, iq] += acc


@_jit
def control_rows(H: FloatArray, M: FloatArray, s: int, mu: float, lam: float,
                 Hg: FloatArray) -> None:  # pragma: no cover - compiled
    """The control rows ``Hg = [Q_ux̃ | Q_uu]`` ``(m, nh+m)`` of ``H`` that the gain is computed from, regularised.

    ``μ > 0`` adds ``μ BᵀN`` with ``N = M̃[:n]`` — the Q-function of ``V_{t+1} + μI`` (Tassa, Erez & Todorov
    2012, their recommended variant: the value update keeps the unregularised ``H``); ``λ > 0`` adds ``λI``
    to ``Q_uu`` (classic Levenberg–Marquardt).
    """
    nh = M.shape[1]
    n = nh - 1
    for r in range(Hg.shape[0]):
        for j in range(M.shape[2]):
            acc = H[nh + r, j]
            if mu > 0.0:
                reg = 0.0
                for a in range(n):
                    reg += M[s, a, nh + r] * M[s, a, j]
                acc += mu * reg
            if j == nh + r:
                acc += lam
            Hg[r, j] = acc


@_jit
def lqr_gain(Hg: FloatArray, L: FloatArray, K: FloatArray) -> bool:  # pragma: no cover - compiled
    """The one gain formula: ``K̃_t = −Q_uu⁻¹ Q_ux̃`` (2.7.23)–(2.7.24), the minimiser of the Q-function.

    ``Hg = [Q_ux̃ | Q_uu]`` ``(m, nh+m)`` with ``Q_ux̃ = [Q_ux | q_u]``, so ``K̃ = [K_t | k_t]`` ``(m, nh)`` comes
    at once. Cholesky ``Q_uu = L Lᵀ`` (``L`` ``(m, m)`` workspace) and two triangular solves; a division for
    ``m = 1``. False when ``Q_uu`` is not positive definite (or not finite): the caller's signal to
    regularise or to report the failure.
    """
    m = Hg.shape[0]
    nh = Hg.shape[1] - m
    if m == 1:
        q = Hg[0, nh]
        if not (q > 0.0 and q < math.inf):
            return False
        for j in range(nh):
            K[0, j] = -Hg[0, j] / q
        return True
    if not cholesky(Hg[:, nh:], 0.0, L):
        return False
    cholesky_solve(L, Hg[:, :nh], K)
    for i in range(m):
        for j in range(nh):
            K[i, j] = -K[i, j]
    return True


@_jit
def policy(H: FloatArray, M: FloatArray, s: int, mu: float, lam: float, lo: float, hi: float, bounded: bool,
           Hg: FloatArray, L: FloatArray, K: FloatArray) -> bool:  # pragma: no cover - compiled
    """The minimising policy ``K̃_t``: :func:`lqr_gain` of the regularised Q-function (:func:`control_rows`).

    ``bounded`` (``m = 1`` only) is the box ``lo ≤ v_t ≤ hi`` of Tassa, Mansard & Todorov (2014): for a scalar
    control the box QP is the clamp of the Newton point, with the feedback of a clamped control zeroed.
    """
    nh = M.shape[1]
    control_rows(H, M, s, mu, lam, Hg)
    if not lqr_gain(Hg, L, K):
        return False
    if bounded:
        v = K[0, nh - 1]
        if v <= lo or v >= hi:
            for j in range(nh):
                K[0, j] = 0.0
            K[0, nh - 1] = lo if v <= lo else hi
    return True


@_jit
def value_update(H: FloatArray, K: FloatArray, HZ: FloatArray, V: FloatArray) -> None:  # pragma: no cover
    """``Ṽ_t = [I; K̃]ᵀ H̃_t [I; K̃]``, the value of the policy ``u = K̃_t x̃`` (2.7.15)–(2.7.17).

    Valid for any ``K̃`` (policy evaluation as well as the minimiser). ``HZ`` ``(nh+m, nh)`` is workspace;
    ``V`` is symmetric by construction (an asymmetric rounding error would be amplified by unstable dynamics).
    """
    m, nh = K.shape
    for i in range(nh + m):  # HZ = H [I; K̃]
        for j in range(nh):
            acc = H[i, j]
            for r in range(m):
                acc += H[i, nh + r] * K[r, j]
            HZ[i, j] = acc
    for i in range(nh):  # V = [I; K̃]ᵀ HZ, symmetrised
        for j in range(i, nh):
            a1 = HZ[i, j]
            a2 = HZ[j, i]
            for r in range(m):
                a1 += K[r, i] * HZ[nh + r, j]
                a2 += K[r, j] * HZ[nh + r, i]
            val = 0.5 * (a1 + a2)
            V[i, j] = val
            V[j, i] = val


@_jit
def lqr_step(V_next: FloatArray, M: FloatArray, C: FloatArray, noise: FloatArray, s: int, t: int, F: FloatArray,
             second_order: bool, mode: int, gains: FloatArray, mu: float, lam: float, lo: float, hi: float,
             bounded: bool, H: FloatArray, K: FloatArray, V: FloatArray, P: FloatArray, grad: FloatArray,
             Hg: FloatArray, L: FloatArray, HZ: FloatArray) -> bool:  # pragma: no cover - compiled
    """One step of the backward recursion at time ``t`` (stage ``s`` of the stacks): fills ``H``, ``K``, ``V``.

    :func:`q_function` (+ :func:`second_order_term` of ``F[t]`` when ``second_order``), then the policy —
    ``gains[t]`` in ``EVALUATE`` mode, else :func:`policy` (:func:`lqr_gain` of the regularised Q-function,
    clamped to ``[lo, hi]`` when ``bounded``) — then :func:`value_update` from the unregularised ``H``. False
    when the control solve fails (``H`` then holds that step's Q-function, ``V`` is untouched). ``V`` may be
    ``V_next`` (updated in place). ``P, grad, Hg, L, HZ`` are workspaces of ``(nh, nh+m)``, ``(n,)``,
    ``(m, nh+m)``, ``(m, m)``, ``(nh+m, nh)``.
    """
    q_function(V_next, M, C, noise, s, P, H)
    if second_order:
        second_order_term(V_next, M, s, F, t, grad, H)
    if mode == EVALUATE:
        for r in range(K.shape[0]):
            for j in range(K.shape[1]):
                K[r, j] = gains[t, r, j]
    elif not policy(H, M, s, mu, lam, lo, hi, bounded, Hg, L, K):
        return False
    value_update(H, K, HZ, V)
    return True


@njit(cache=True, nogil=True, _nrt=False)
def _sweep_loop(M: FloatArray, C: FloatArray, noise: FloatArray, V_T: FloatArray, T: int, mode: int,
                gains: FloatArray, mu: float, lam: float, lo: FloatArray, hi: FloatArray, bounded: bool,
                F: FloatArray, second_order: bool, Kt: FloatArray, Vt: FloatArray, Ht: FloatArray,
                fixed_point_rtol: float, V: FloatArray, H: FloatArray, K: FloatArray, P: FloatArray,
                grad: FloatArray, Hg: FloatArray, L: FloatArray, HZ: FloatArray) -> int:  # pragma: no cover
    """The loop of :func:`sweep` over :func:`lqr_step`, on the workspaces :func:`sweep` allocated."""
    nh = M.shape[1]
    n = nh - 1
    S = M.shape[0]
    for a in range(nh):
        for b in range(nh):
            V[a, b] = V_T[a, b]
            Vt[T, a, b] = V_T[a, b]
    for t in range(T - 1, -1, -1):
        ok = lqr_step(V, M, C, noise, 0 if S == 1 else t, t, F, second_order, mode, gains, mu, lam,
                      lo[t, 0] if bounded else 0.0, hi[t, 0] if bounded else 0.0, bounded,
                      H, K, V, P, grad, Hg, L, HZ)
        _store(H, Ht, t)
        if not ok:
            return t
        _store(K, Kt, t)
        _store(V, Vt, t)
        if fixed_point_rtol > 0.0 and (t & 7) == 0 and t < T - 1:
            dmax = 0.0
            vmax = 0.0
            for a in range(nh):
                for b in range(nh):
                    if a == n and b == n:
                        continue
                    d = abs(V[a, b] - Vt[t + 1, a, b])
                    if not d <= dmax:  # NaN propagates into dmax
                        dmax = d
                    vmax = max(vmax, abs(V[a, b]))
            if dmax <= fixed_point_rtol * vmax and dmax < math.inf:
                dW = V[n, n] - Vt[t + 1, n, n]
                for t2 in range(t):
                    _store(K, Kt, t2)
                    _store(H, Ht, t2)
                    _store(V, Vt, t2)
                    Vt[t2, n, n] = V[n, n] + dW * (t - t2)
                return -1
    return -1




@njit(cache=True, nogil=True)
def sweep(M: FloatArray, C: FloatArray, noise: FloatArray, V_T: FloatArray, T: int, mode: int,
          gains: FloatArray, mu: float, lam: float, lo: FloatArray, hi: FloatArray, bounded: bool,
          F: FloatArray, second_order: bool, Kt: FloatArray, Vt: FloatArray,
          Ht: FloatArray, fixed_point_rtol: float = 0.0) -> int:  # pragma: no cover - compiled
    """The backward recursion ``t = T−1 .. 0`` over :func:`lqr_step`; fills ``Kt (T,m,nh)``, ``Vt (T+1,nh,nh)``,
    ``Ht (T,nh+m,nh+m)``.

    ``M``, ``C``, ``noise`` hold either one stage (time-invariant: reused at every ``t``) or ``T``
    (``noise`` ``(0, n, n)``: none). ``gains (T, m, nh)`` are evaluated in ``EVALUATE`` mode. ``lo, hi
    (T, m)`` bound the control change ``v_t`` when ``bounded`` (``m = 1`` only); ``F (T, n, n+m, n+m)`` are
    the dynamics' second derivatives when ``second_order``. Returns the step whose control Hessian was not
    positive definite (or not finite), else ``−1``; ``Ht[t]`` is then that step's Q-function.

    ``fixed_point_rtol > 0`` (time-invariant problems only) stops once ``V, G`` reach their fixed point
    (max-norm change ``<= rtol·max|V|`` — never a squared norm, which overflows past ~1e154 — checked every
    8 steps, never on non-finite values) and fills the remaining steps in closed form: the same gains, ``W``
    growing by a constant per step.
    """
    nh = M.shape[1]
    n = nh - 1
    m = M.shape[2] - nh
    # the step works on buffers of its own (no aliasing with the output stacks: faster code)
    V = np.empty((nh, nh))
    H = np.empty((nh + m, nh + m))
    K = np.empty((m, nh))
    P = np.empty((nh, nh + m))
    grad = np.empty(n)
    Hg = np.empty((m, nh + m))
    L = np.empty((m, m))
    HZ = np.empty((nh + m, nh))
    return _sweep_loop(M, C, noise, V_T, T, mode, gains, mu, lam, lo, hi, bounded, F, second_order, Kt, Vt, Ht,
                       fixed_point_rtol, V, H, K, P, grad, Hg, L, HZ)


# --------------------------------------------------------------------------- the DARE (2.2.15), compiled
@_jit
def _lu_solve(Mm: FloatArray, Bm: FloatArray) -> bool:  # pragma: no cover - compiled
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
                Mm[c, j], Mm[p, j] = Mm[p, j], Mm[c, j]
            for j in range(Bm.shape[1]):
                Bm[c, j], Bm[p, j] = Bm[p, j], Bm[c, j]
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
    (``‖A_cl^(2^j)‖_F < ½``). The policy of ``V`` is :func:`lqr_gain` of ``Q_uu = R + BᵀVB``,
    ``Q_ux = BᵀVA + Pᵀ`` (2.7.24). Returns the number of doublings, or ``0`` when anything fails — the caller
    then runs the general path, which decides, refines or names the problem.
    """
    n = A.shape[0]
    m = B.shape[1]
    top = max(_max_abs(Q0), _max_abs(P0), _max_abs(R0))
    if not (top > 0.0 and top < math.inf):
        return 0
    scale = 2.0 ** (-math.frexp(top)[1])
    Q = scale * (0.5 * Q0 + 0.5 * Q0.T)
    R = scale * (0.5 * R0 + 0.5 * R0.T)
    P = scale * P0
    L = np.empty((n + m, n + m))
    qmax = _max_abs(Q)
    rmax = _max_abs(R)
    if not cholesky(Q, 1e-10 * qmax, L[:n, :n]) and qmax > 0.0:
        return 0
    if not cholesky(R, -1e-12 * rmax, L[:m, :m]):
        return 0
    pmax = _max_abs(P)
    if pmax > 0.0:
        J = np.empty((n + m, n + m))
        J[:n, :n] = Q
        J[:n, n:] = P
        J[n:, :n] = P.T
        J[n:, n:] = R
        if not cholesky(J, 1e-10 * max(qmax, rmax, pmax), L):
            return 0
    # remove the cross term: u = v − R⁻¹Pᵀx  (A, Q) → (A − BR⁻¹Pᵀ, Q − PR⁻¹Pᵀ), G = BR⁻¹Bᵀ
    Lr = np.empty((m, m))
    cholesky(R, 0.0, Lr)
    RiPt = np.empty((m, n))
    RiBt = np.empty((m, n))
    cholesky_solve(Lr, np.ascontiguousarray(P.T), RiPt)
    cholesky_solve(Lr, np.ascontiguousarray(B.T), RiBt)
    T1 = np.empty((n, n))
    _matmul(B, RiPt, T1)
    Ak = A - T1
    _matmul(P, RiPt, T1)
    Hk = Q - T1
    Gk = np.empty((n, n))
    _matmul(B, RiBt, Gk)
    threshold = tol * tol * max(_sum_squares(Ak), 1.0)
    Mm = np.empty((n, n))
    X = np.empty((n, 2 * n))
    T2 = np.empty((n, n))
    An = np.empty((n, n))
    iters = 0
    for it in range(1, max_iter + 1):
        # X = (I + G H)⁻¹ [A, G]
        _matmul(Gk, Hk, Mm)
        for i in range(n):
            Mm[i, i] += 1.0
        X[:, :n] = Ak
        X[:, n:] = Gk
        if not _lu_solve(Mm, X):
            return 0
        # H ← H + Aᵀ H X₁ ;  G ← G + A X₂ Aᵀ ;  A ← A X₁
        _matmul(Hk, X[:, :n], T1)
        _matmul(Ak.T, T1, T2)
        Hk += T2
        _matmul(Ak, X[:, n:], T1)
        _matmul(T1, Ak.T, T2)
        Gk += T2
        _matmul(Ak, X[:, :n], An)
        Ak, An = An, Ak
        aa = _sum_squares(Ak)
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
    VB = np.empty((n, m))
    _matmul(V, B, VB)
    Quu = np.empty((m, m))
    _matmul(B.T, VB, Quu)
    Quu += R
    S = np.empty((m, n))
    _matmul(VB.T, A, S)
    S += P.T
    K = np.empty((m, n))
    Hg = np.empty((m, n + m))  # [Q_ux | Q_uu]
    Hg[:, :n] = S
    Hg[:, n:] = Quu
    if not lqr_gain(Hg, Lr, K):
        return 0
    vmax = _max_abs(V)
    if not (vmax > 0.0 and vmax < math.inf):
        return 0
    VA = np.empty((n, n))
    _matmul(V, A, VA)
    _matmul(A.T, VA, T1)  # AᵀVA
    _matmul(S.T, K, T2)  # − Kᵀ Quu K = + Sᵀ K
    F = (Q - V + T1 + T2) / vmax
    if not math.sqrt(_sum_squares(F)) <= aim * math.sqrt(_sum_squares(V / vmax)):
        return 0
    Acl = A.copy()
    _matmul(B, K, T1)
    Acl += T1
    for _ in range(40):
        nrm = _sum_squares(Acl)
        if nrm < 0.25:
            for i in range(n):
                for j in range(n):
                    V[i, j] /= scale
            return iters
        if not nrm <= 1e200:
            return 0
        _matmul(Acl, Acl, T1)
        Acl, T1 = T1, Acl
    return 0
