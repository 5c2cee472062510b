"""The one LQ math core: the backward pass, its infinite-horizon fixed point, and policy costs.

Everything in lqr_gym that computes gains or values goes through :func:`backward_pass`, the general
time-varying recursion of the notes' appendix (2.7.15)–(2.7.24). The regulator (2.2.11), the LTV (2.3.4),
affine (2.3.5)–(2.3.7), stochastic (2.5.8) and tracking (2.3.10) problems are *inputs* to it, and iLQR/DDP
call it with a control-QP hook, regularisation and second-order terms.

Implementation note (homogeneous packing)
-----------------------------------------
The value ``J_t(x) = ½ xᵀV_t x + G_tᵀ x + W_t`` of (2.7.2) is carried as one matrix on the homogeneous
state ``x̃ = [x; 1]`` of (2.3.6)::

    Ṽ_t = [[V_t, G_t], [G_tᵀ, 2 W_t]],      J_t(x) = ½ x̃ᵀ Ṽ_t x̃,

and the policy ``u = K_t x + k_t`` (2.7.24) as ``K̃_t = [K_t, k_t]``. Affine dynamics become
``x̃' = Ã x̃ + B̃ u`` (2.3.7), so one symmetric update gives (2.7.15), (2.7.16) and (2.7.17) at once, and the
noise contributes ``½ tr(V_{t+1} Σ_t)`` to ``W_t`` (2.5.8, half form). ``tests/test_solvers.py`` checks this
against a direct, unpacked implementation of (2.7.15)–(2.7.17) and against the plain (2.2.11) loop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from lqr_gym.errors import ConvergenceError, InvalidArgumentError, NotStabilisableError, SolverError
from lqr_gym.problems import LQProblem
from lqr_gym.validation import as_finite_array

_dposv = scipy.linalg.lapack.dposv
_dgesv = scipy.linalg.lapack.dgesv
_dgges = scipy.linalg.lapack.dgges
_dgetrf = scipy.linalg.lapack.dgetrf
_dgetrs = scipy.linalg.lapack.dgetrs
_dgecon = scipy.linalg.lapack.dgecon

__all__ = [
    "BackwardPass",
    "ControlSolver",
    "HessianCorrection",
    "LQSolution",
    "StationaryLQR",
    "backward_pass",
    "check_stabilisable",
    "dare_residual",
    "evaluate_linear_policy",
    "expected_cost",
    "solve_dare",
    "solve_lqr",
    "stationary_lqr",
]

FloatArray = NDArray[np.float64]
ControlSolver = Callable[[int, FloatArray, FloatArray], "FloatArray | None"]
"""``(t, Quu (k,k), Qux̃ (k, n+1)) -> K̃_t (k, n+1)`` or ``None`` to signal failure at ``t``."""
HessianCorrection = Callable[[int, FloatArray], FloatArray]
"""``(t, ∇J_{t+1} at the predicted next state (n,)) -> (n+k, n+k)`` added to the ``[x, u]`` Hessian (DDP)."""


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class BackwardPass:
    """Raw result of :func:`backward_pass` in homogeneous form.

    Attributes
    ----------
    Kt
        ``(T, k, n+1)`` stacked ``[K_t, k_t]``.
    Vt
        ``(T+1, n+1, n+1)`` stacked ``Ṽ_t``.
    Quu
        ``(T, k, k)`` the (unregularised) control Hessians, kept for iLQR's expected improvement.
    dJ1, dJ2
        ``Σ_t k_tᵀ q_u,t`` and ``Σ_t k_tᵀ Q_uu,t k_t``: the expected change of cost for a step ``α`` is
        ``α dJ1 + ½ α² dJ2`` (Tassa, Erez & Todorov 2012).
    failed_at
        ``None`` on success, else the time step whose control solve failed (iLQR raises ``μ``).
    """

    Kt: FloatArray
    Vt: FloatArray
    Quu: FloatArray
    dJ1: float
    dJ2: float
    failed_at: int | None = None

    @property
    def ok(self) -> bool:
        """True when every step's control solve succeeded."""
        return self.failed_at is None


@dataclass(frozen=True)
class LQSolution:
    """Gains and value of a finite-horizon LQ problem (half-form value, see :mod:`lqr_gym.problems`).

    Attributes
    ----------
    K, k
        ``(T, k, n)`` feedback and ``(T, k)`` feedforward: ``u_t = K_t x_t + k_t`` (2.7.24).
    V, G, W
        ``(T+1, n, n)``, ``(T+1, n)``, ``(T+1,)``: ``J_t(x) = ½ xᵀV_t x + G_tᵀx + W_t`` (2.7.2); index ``T`` is
        the terminal cost. In the chapter-2.2 (standard) convention the value matrix is ``V_t / 2``.
    """

    K: FloatArray
    k: FloatArray
    V: FloatArray
    G: FloatArray
    W: FloatArray

    @classmethod
    def from_backward(cls, bp: BackwardPass) -> LQSolution:
        """Unpack a homogeneous :class:`BackwardPass`."""
        n = bp.Vt.shape[1] - 1
        return cls(
            K=bp.Kt[:, :, :n],
            k=bp.Kt[:, :, n],
            V=bp.Vt[:, :n, :n],
            G=bp.Vt[:, :n, n],
            W=0.5 * bp.Vt[:, n, n],
        )

    @property
    def horizon(self) -> int:
        """Number of stages ``T``."""
        return int(self.K.shape[0])

    def value(self, t: int, x: ArrayLike) -> NDArray[np.float64]:
        """``J_t(x)`` for ``(n,)`` or ``(N, n)``."""
        xa = np.asarray(x, dtype=np.float64)
        quad = 0.5 * np.einsum("...i,ij,...j->...", xa, self.V[t], xa)
        return np.asarray(quad + xa @ self.G[t] + self.W[t])


@dataclass(frozen=True)
class StationaryLQR:
    """The infinite-horizon (stationary) LQR policy and value of a time-invariant problem.

    ``u = K x + k``; ``V`` solves the DARE (2.2.15) (half form); ``G`` the stationary linear value term;
    ``average_cost`` the long-run cost per step (noise and affine terms), zero for the plain regulator.
    """

    K: FloatArray
    k: FloatArray
    V: FloatArray
    G: FloatArray
    average_cost: float
    iterations: int
    method: str

    def closed_loop(self, A: FloatArray, B: FloatArray) -> NDArray[np.complex128]:
        """Eigenvalues of ``A + BK``."""
        return np.asarray(np.linalg.eigvals(A + B @ self.K))


# --------------------------------------------------------------------------- packing
def _homogeneous_dynamics(A: FloatArray, B: FloatArray, c: FloatArray) -> FloatArray:
    """``M_t = [[A_t, c_t, B_t], [0, 1, 0]]`` of shape ``(T, n+1, n+1+k)`` — (2.3.7) with the control appended."""
    T, n, _ = A.shape
    k = B.shape[2]
    M = np.zeros((T, n + 1, n + 1 + k))
    M[:, :n, :n] = A
    M[:, :n, n] = c
    M[:, :n, n + 1 :] = B
    M[:, n, n] = 1.0
    return M


def _homogeneous_cost(
    Q: FloatArray, P: FloatArray, R: FloatArray, gx: FloatArray, gu: FloatArray, const: FloatArray
) -> FloatArray:
    """Stage Hessian on ``[x, 1, u]``: ``½ z̃ᵀ C̃ z̃ = c_t(x, u)`` in half form (appendix cost, with 2.3.11's Q̃)."""
    T, n, _ = Q.shape
    k = R.shape[2]
    C = np.zeros((T, n + 1 + k, n + 1 + k))
    C[:, :n, :n] = Q
    C[:, :n, n] = gx
    C[:, n, :n] = gx
    C[:, :n, n + 1 :] = P
    C[:, n + 1 :, :n] = np.swapaxes(P, 1, 2)
    C[:, n, n] = 2.0 * const
    C[:, n, n + 1 :] = gu
    C[:, n + 1 :, n] = gu
    C[:, n + 1 :, n + 1 :] = R
    return C


def _terminal_value(Qf: FloatArray, gf: FloatArray, constf: float) -> FloatArray:
    n = Qf.shape[0]
    V = np.zeros((n + 1, n + 1))
    V[:n, :n] = Qf
    V[:n, n] = gf
    V[n, :n] = gf
    V[n, n] = 2.0 * constf
    return V


# --------------------------------------------------------------------------- the backward pass
def _at_fixed_point(S: FloatArray, S_next: FloatArray, tol2: float) -> bool:
    """``‖S − S_next‖² <= tol2·‖S‖²`` over the ``V`` and ``G`` entries of ``S = 2Ṽ`` (``W`` keeps growing)."""
    d = S - S_next
    d[-1, -1] = 0.0
    dv = d.ravel()
    vv = S.ravel()
    return bool(dv.dot(dv) <= tol2 * (vv.dot(vv) - S[-1, -1] * S[-1, -1]))


def backward_pass(
    A: FloatArray,
    B: FloatArray,
    c: FloatArray,
    Q: FloatArray,
    P: FloatArray,
    R: FloatArray,
    gx: FloatArray,
    gu: FloatArray,
    const: FloatArray,
    noise_cov: FloatArray | None,
    Qf: FloatArray,
    gf: FloatArray,
    constf: float,
    *,
    gains: FloatArray | None = None,
    mu: float = 0.0,
    control_solver: ControlSolver | None = None,
    hessian_correction: HessianCorrection | None = None,
    time_invariant: bool = False,
    fixed_point_rtol: float = 1e-14,
) -> BackwardPass:
    """The general backward recursion (2.7.15)–(2.7.24), the only copy of it in lqr_gym.

    For each ``t = T-1 .. 0`` it forms the Q-function of ``c_t + E[J_{t+1}]`` (with the trace term of 2.5.8),
    chooses ``K̃_t = [K_t, k_t]`` and propagates ``Ṽ_t``. With ``gains`` given it *evaluates* that
    linear-affine policy instead of optimising (the value update is the general (2.7.15)–(2.7.17), valid
    for any ``K, k``); otherwise it minimises (2.7.23), by Cholesky or by ``control_solver``.

    Parameters
    ----------
    A, B, c
        ``(T, n, n)``, ``(T, n, k)``, ``(T, n)`` dynamics (2.3.5).
    Q, P, R, gx, gu, const
        Half-form stage cost stacks (appendix).
    noise_cov
        ``(T, n, n)`` or ``None``.
    Qf, gf, constf
        Half-form terminal cost.
    gains
        Optional ``(T, k, n+1)`` stacked ``[K_t, k_t]`` to evaluate.
    mu
        Levenberg–Marquardt regularisation of Tassa, Erez & Todorov (2012): the gains are computed from
        ``V_{t+1} + μI`` (so ``Quu + μBᵀB``, ``Qux + μBᵀA``); the value update uses the unregularised terms.
    control_solver
        ``(t, Quu, Qux̃) -> K̃_t`` or ``None`` on failure; e.g. the box-QP of Tassa, Mansard & Todorov (2014).
        The default is the unconstrained minimiser via Cholesky (failure when ``Quu`` is not PD).
    hessian_correction
        DDP's second-order dynamics term, added to the ``[x, u]`` block of the Q-function Hessian.
    time_invariant
        Promise that every stage quantity is constant in ``t``. With no gains, hooks or ``mu``, the
        recursion stops once ``V, G`` reach their fixed point (relative change ``<= fixed_point_rtol``)
        and fills the remaining steps in closed form (``W`` then grows by a constant per step).

    Returns
    -------
    BackwardPass
        Homogeneous stacks; ``failed_at`` set (and the remaining entries zero) if a control solve failed.
    """
    T, n, _ = A.shape
    k = B.shape[2]
    m = n + 1
    # Python lists of small contiguous arrays: indexing a list is far cheaper than slicing a stack,
    # and ``.dot`` has less call overhead than ``@`` on tiny matrices. This loop is the hot path.
    # A time-invariant problem is packed once and the same matrices are reused at every t.
    steps = 1 if time_invariant else T
    M = _homogeneous_dynamics(A[:steps], B[:steps], c[:steps])
    C = _homogeneous_cost(Q[:steps], P[:steps], R[:steps], gx[:steps], gu[:steps], const[:steps])
    Mt = np.ascontiguousarray(np.swapaxes(M, 1, 2))
    reps = T if time_invariant else 1
    # The loop carries S = Ṽ + Ṽᵀ = 2Ṽ, symmetric by construction: an asymmetric rounding error would
    # otherwise be propagated by the open-loop dynamics and blow up on unstable systems. The ½ is folded
    # into the right factor, so H = Mᵀ (S/2) M costs no extra operation.
    Ml = list(0.5 * M) * reps
    Mtl = list(Mt) * reps
    Cl = list(C) * reps
    noisy = noise_cov is not None and bool(np.any(noise_cov[:steps]))
    Sl = list(noise_cov[:steps]) * reps if noisy else []  # type: ignore[index]
    regularised = mu > 0.0
    regl: list[FloatArray] = []
    if regularised:
        N = M[:, :n, :]
        regl = list(mu * np.einsum("tia,tib->tab", N, N)) * reps
    plain = gains is None and control_solver is None and hessian_correction is None and not regularised
    shortcut = plain and time_invariant
    scalar_control = k == 1
    fast_scalar = plain and scalar_control
    if hessian_correction is not None:
        idx = np.r_[0:n, m : m + k]
        ix = np.ix_(idx, idx)
    Vs: list[FloatArray] = [np.empty(0)] * (T + 1)
    Ks: list[FloatArray] = [np.empty(0)] * T
    Quus: list[FloatArray] = [np.empty(0)] * T
    Hs: list[FloatArray] = [np.empty(0)] * T  # the Q-function Hessians of the general (non-plain) path
    Z = np.zeros((m + k, m))
    Z[:m] = np.eye(m)
    Zt = Z.T
    V = _terminal_value(Qf, gf, constf)
    S = 2.0 * V
    Vs[T] = S
    dJ1 = 0.0
    dJ2 = 0.0
    failed_at: int | None = None
    converged_at: int | None = None
    tol2 = fixed_point_rtol * fixed_point_rtol
    for t in range(T - 1, -1, -1):
        H = Mtl[t].dot(S.dot(Ml[t]))
        H += Cl[t]
        if noisy:
            H[n, n] += 0.5 * float(np.vdot(S[:n, :n], Sl[t]))  # ½ tr(V Σ) in W, (2.5.8)
        if hessian_correction is not None:
            grad_next = S[:n, :].dot(Ml[t][:, n])  # ∇J_{t+1} at the predicted next state
            H[ix] += hessian_correction(t, grad_next)
        if fast_scalar:
            # k = 1 and the plain optimum: row m of H is [Qux̃ | Quu]; store −K̃ = Qux̃/Quu (negated after
            # the loop, Quu > 0 checked there) and V = Hxx − Qux̃ᵀQux̃/Quu, (2.7.15) with (2.7.23).
            h = H[m]
            q = h[m]
            K = h[:m] / q
            V = H[:m, :m] - h[:m, None] * K
            S = V + V.T
            Vs[t] = S
            Ks[t] = K
            Quus[t] = q
            if shortcut and (t & 7) == 0 and t < T - 1 and _at_fixed_point(S, Vs[t + 1], tol2):
                converged_at = t
                break
            continue
        Quu = H[m:, m:]
        Qux = H[m:, :m]
        if gains is not None:
            K = gains[t]
        else:
            if regularised:
                Hr = H + regl[t]
                Quu_g, Qux_g = Hr[m:, m:], Hr[m:, :m]
            else:
                Quu_g, Qux_g = Quu, Qux
            if control_solver is not None:
                K_opt = control_solver(t, Quu_g, Qux_g)
                if K_opt is None:
                    failed_at = t
                    break
                K = K_opt
            elif scalar_control:
                q = float(Quu_g[0, 0])
                if not q > 0.0:
                    failed_at = t
                    break
                K = Qux_g * (-1.0 / q)
            else:
                _, sol, info = _dposv(Quu_g, Qux_g)
                if info != 0:
                    failed_at = t
                    break
                K = -sol
        if plain:
            V = H[:m, :m] + Qux.T.dot(K)  # optimal K: KᵀQuuK + KᵀQux = 0 in (2.7.15)-(2.7.17)
        else:
            # Any K̃ (clamped box-QP rows, regularised or fixed gains): (2.7.15)-(2.7.17) are
            # V = Hxx + QuxᵀK + KᵀQux + KᵀQuuK = ZᵀHZ with Z = [I; K̃] — two products on the hot path.
            # ΔJ₁, ΔJ₂ are summed after the loop from the stored H.
            Z[m:] = K
            V = Zt.dot(H.dot(Z))
            Hs[t] = H
        S = V + V.T
        Vs[t] = S
        Ks[t] = K
        Quus[t] = Quu
        if shortcut and (t & 7) == 0 and t < T - 1 and _at_fixed_point(S, Vs[t + 1], tol2):
            converged_at = t
            break
    Vt = np.empty((T + 1, m, m))
    Kt = np.zeros((T, k, m))
    Quut = np.zeros((T, k, k))
    lo = 0 if failed_at is None else failed_at + 1
    if converged_at is not None:
        # V and G are at their fixed point: K̃ is constant and W grows by a constant per step.
        t0 = converged_at
        lo = t0 + 1
        Kt[:lo] = Ks[t0]  # broadcasts the (k, m) gain or, on the k = 1 fast path, the (m,) row
        Quut[:lo] = Quus[t0]
        Vt[:lo] = Vs[t0]
        dW2 = Vs[t0][n, n] - Vs[t0 + 1][n, n]
        Vt[:lo, n, n] = Vs[t0][n, n] + dW2 * (t0 - np.arange(lo))
    elif failed_at is not None:
        Vt[: lo] = 0.0
    if lo < T:
        if fast_scalar:
            Kt[lo:, 0] = Ks[lo:]
            Quut[lo:, 0, 0] = Quus[lo:]
        else:
            Kt[lo:] = Ks[lo:]
            Quut[lo:] = Quus[lo:]
    Vt[lo:] = Vs[lo:]
    Vt *= 0.5  # the loop stored S = 2Ṽ
    if fast_scalar:
        np.negative(Kt, out=Kt)
        bad = np.flatnonzero(~(Quut[:, 0, 0] > 0.0))
        if bad.size:  # pragma: no cover - validated problems always have R > 0
            failed_at = int(bad.max())
            Kt[: failed_at + 1] = 0.0
            Vt[: failed_at + 1] = 0.0
    if not plain and failed_at is None and converged_at is None:
        # ΔJ₁ = Σ k_tᵀ q_u,t and ΔJ₂ = Σ k_tᵀ Q_uu,t k_t with the unregularised Q (Tassa et al. 2012).
        Hst = np.array(Hs)
        ku = Kt[:, :, n]
        dJ1 = float(np.einsum("ti,ti->", ku, Hst[:, m:, n]))
        dJ2 = float(np.einsum("ti,tij,tj->", ku, Hst[:, m:, m:], ku))
    if plain and failed_at is None:
        ku = Kt[:, :, n]
        dJ2 = float(np.einsum("ti,tij,tj->", ku, Quut, ku))
        dJ1 = -dJ2  # k = −Quu⁻¹q_u  ⇒  kᵀq_u = −kᵀQuu k
    Quus_arr = Quut
    return BackwardPass(Kt=Kt, Vt=Vt, Quu=Quus_arr, dJ1=dJ1, dJ2=dJ2, failed_at=failed_at)


_NineArrays = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
                    FloatArray]


def _problem_arrays(problem: LQProblem) -> _NineArrays:
    return (
        problem.A, problem.B, problem.c, problem.Q, problem.P, problem.R,
        problem.gx, problem.gu, problem.const,
    )


# --------------------------------------------------------------------------- finite horizon
def solve_lqr(problem: LQProblem) -> LQSolution:
    """Exact finite-horizon optimum of ``problem``: time-varying ``K_t, k_t`` and ``V_t, G_t, W_t``.

    Implements (2.2.11) / (2.3.4) / (2.3.7) / (2.5.8) through :func:`backward_pass`. Valid for systems that are
    not stabilisable (notes §2.2, broken motor): the finite recursion never needs stabilisability.
    """
    bp = backward_pass(
        *_problem_arrays(problem),
        problem.noise_cov,
        problem.Qf,
        problem.gf,
        problem.constf,
        time_invariant=problem.time_invariant,
    )
    if not bp.ok:  # pragma: no cover - validated problems always have PD Quu
        raise SolverError(f"backward pass failed at t={bp.failed_at}: Quu not positive definite")
    return LQSolution.from_backward(bp)


def _check_gains(problem: LQProblem, K: ArrayLike, k: ArrayLike | None) -> FloatArray:
    T, n, kk = problem.horizon, problem.n, problem.k
    K_arr = as_finite_array("K", K, ndim=(2, 3))
    if K_arr.ndim == 2:
        K_arr = np.broadcast_to(K_arr, (T, *K_arr.shape))
    if K_arr.shape != (T, kk, n):
        raise InvalidArgumentError("K", f"expected shape ({kk}, {n}) or ({T}, {kk}, {n}), got {K_arr.shape}")
    k_arr = np.zeros((T, kk)) if k is None else as_finite_array("k", k, ndim=(1, 2))
    if k_arr.ndim == 1:
        k_arr = np.broadcast_to(k_arr, (T, *k_arr.shape))
    if k_arr.shape != (T, kk):
        raise InvalidArgumentError("k", f"expected shape ({kk},) or ({T}, {kk}), got {k_arr.shape}")
    gains = np.empty((T, kk, n + 1))
    gains[:, :, :n] = K_arr
    gains[:, :, n] = k_arr
    return gains


def evaluate_linear_policy(problem: LQProblem, K: ArrayLike, k: ArrayLike | None = None) -> LQSolution:
    """Exact value of ANY linear-affine policy ``u_t = K_t x_t + k_t`` on ``problem``.

    The same backward pass with the gains fixed: (2.7.15)–(2.7.17) hold for any ``K, k``, and the trace
    term (2.5.8) adds the noise. ``K`` may be ``(k, n)`` (stationary) or ``(T, k, n)``; ``k`` likewise.
    The returned ``K, k`` are the ones evaluated.
    """
    gains = _check_gains(problem, K, k)
    bp = backward_pass(
        *_problem_arrays(problem),
        problem.noise_cov,
        problem.Qf,
        problem.gf,
        problem.constf,
        gains=gains,
    )
    return LQSolution.from_backward(bp)


def expected_cost(
    problem: LQProblem,
    solution: LQSolution,
    x0_mean: ArrayLike | None = None,
    x0_cov: ArrayLike | None = None,
) -> float:
    """``E[J_0(x_0)]`` for ``x_0 ~ N(mean, cov)`` (default: the problem's own initial distribution).

    ``E[½ x₀ᵀV₀x₀ + G₀ᵀx₀ + W₀] = ½ μᵀV₀μ + ½ tr(V₀ S) + G₀ᵀμ + W₀`` (2.5.7); the process-noise trace terms
    of (2.5.8) are already in ``W₀``. Analytic — nothing is simulated.
    """
    mu = problem.x0_mean if x0_mean is None else as_finite_array("x0_mean", x0_mean, ndim=1)
    S = problem.x0_cov if x0_cov is None else as_finite_array("x0_cov", x0_cov, ndim=2)
    V0, G0, W0 = solution.V[0], solution.G[0], solution.W[0]
    return float(0.5 * mu @ V0 @ mu + 0.5 * np.vdot(V0, S) + G0 @ mu + W0)


# --------------------------------------------------------------------------- infinite horizon
def check_stabilisable(A: ArrayLike, B: ArrayLike, *, argument: str = "A, B") -> None:
    """PBH test: raise :class:`NotStabilisableError` naming the first mode ``B`` cannot reach.

    ``(A, B)`` is stabilisable iff ``rank [A − λI, B] = n`` for every eigenvalue ``|λ| >= 1``
    (Hautus); equivalently no left eigenvector ``w`` (``wᵀA = λwᵀ``) of an unstable mode has ``wᵀB = 0``.
    """
    A_arr = np.asarray(A, dtype=np.float64)
    B_arr = np.asarray(B, dtype=np.float64)
    n = A_arr.shape[0]
    eigvals = np.linalg.eigvals(A_arr)
    scale = max(1.0, float(np.abs(A_arr).max()), float(np.abs(B_arr).max()))
    lam: complex
    for lam in eigvals:
        if abs(lam) < 1.0 - 1e-12:
            continue
        pencil = np.hstack([A_arr - lam * np.eye(n), B_arr])
        U, sv, _ = np.linalg.svd(pencil)
        if sv[-1] <= 1e-9 * scale:
            # The left singular vector of the smallest singular value is the certificate:
            # wᴴ[A − λI, B] ≈ 0, i.e. a left eigenvector of the mode that B cannot reach.
            w = U[:, -1].conj()
            w = w / w[np.argmax(np.abs(w))]
            lam_c = complex(lam)
            lam_s = f"{lam_c.real:.6g}" if abs(lam_c.imag) < 1e-12 else f"{lam_c:.6g}"
            w_s = np.array2string(np.real_if_close(w), precision=4, suppress_small=True)
            raise NotStabilisableError(
                argument,
                f"system is not stabilisable: the mode with eigenvalue λ={lam_s} (|λ|={abs(lam_c):.6g} >= 1, "
                f"left eigenvector w={w_s}) cannot be reached by B (rank [A−λI, B] < n={n}); "
                "an infinite-horizon solve has no finite optimum — use a finite horizon instead",
                eigenvalue=lam_c,
                left_eigenvector=w,
            )


def dare_residual(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, V: FloatArray,
                  P: FloatArray | None = None) -> float:
    """Relative residual ``‖V − (Q + AᵀVA − (AᵀVB + P)(R + BᵀVB)⁻¹(BᵀVA + Pᵀ))‖_F / ‖V‖_F`` of (2.2.15)."""
    Pm = np.zeros_like(B) if P is None else P
    S = A.T @ V @ B + Pm
    rhs = Q + A.T @ V @ A - S @ np.linalg.solve(R + B.T @ V @ B, S.T)
    return float(np.linalg.norm(V - rhs)) / max(float(np.linalg.norm(V)), 1e-300)


def _reduce_cross_term(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray,
                       P: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Remove the cross term: ``u = v − R⁻¹Pᵀx`` turns (A, Q, P) into (A − BR⁻¹Pᵀ, Q − PR⁻¹Pᵀ, 0)."""
    if not np.any(P):
        return A, Q, B.dot(_dgesv(R, B.T)[2])
    RiPt = _dgesv(R, P.T)[2]
    return A - B.dot(RiPt), Q - P.dot(RiPt), B.dot(_dgesv(R, B.T)[2])


def _inside_unit_circle(alphar: float, alphai: float, beta: float) -> bool:
    return alphar * alphar + alphai * alphai < beta * beta


def _dare_schur(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray,
                tol: float, max_iter: int) -> tuple[FloatArray, int] | None:
    """Direct solve of (2.2.15) by the generalised Schur method (Laub 1979; Pappas, Laub & Sandell 1980).

    The symplectic pencil ``[[A, 0], [−Q, I]] − λ[[I, G], [0, Aᵀ]]`` (``G = BR⁻¹Bᵀ``) is reduced by QZ with
    the eigenvalues inside the unit circle ordered first; its stable deflating subspace ``[U₁; U₂]`` gives
    ``V = U₂U₁⁻¹``. Returns ``None`` when no stabilising solution is found (the caller then runs PBH).
    """
    n = A.shape[0]
    # (2.2.15) is homogeneous in (Q, R, P): solve with weights of unit scale, rescale V at the end. Without
    # this the pencil mixes entries of very different size and QZ loses digits (e.g. Q ~ 1e5).
    scale = max(float(np.abs(Q).max()), float(np.abs(R).max()), float(np.abs(P).max()), 1e-300)
    Ar, Qr, G = _reduce_cross_term(A, B, Q / scale, R / scale, P / scale)
    L = np.zeros((2 * n, 2 * n))
    Mm = np.zeros((2 * n, 2 * n))
    L[:n, :n] = Ar
    L[n:, :n] = -Qr
    L[n:, n:] = np.eye(n)
    Mm[:n, :n] = np.eye(n)
    Mm[:n, n:] = G
    Mm[n:, n:] = Ar.T
    out = _dgges(_inside_unit_circle, L, Mm, jobvsl=0, jobvsr=1, sort_t=1, overwrite_a=1, overwrite_b=1)
    sdim, Z, info = out[2], out[7], out[-1]
    if info != 0 or sdim != n:
        return None
    U1t = Z[:n, :n].T
    lu, piv, info = _dgetrf(U1t)
    if info != 0:
        return None
    # U₁ must be well conditioned: when a mode is unreachable the stable subspace still has dimension n,
    # but U₁ is singular (the DARE then has only non-stabilising solutions).
    rcond, _ = _dgecon(lu, float(np.abs(U1t).sum(axis=0).max()))
    if not rcond > 1e-12:
        return None
    Vt, info = _dgetrs(lu, piv, Z[n:, :n].T)  # Vᵀ = U₁⁻ᵀU₂ᵀ
    if info != 0 or not np.all(np.isfinite(Vt)):
        return None
    V = (0.5 * scale) * (Vt + Vt.T)
    # Accept only THE stabilising solution, accurately: the DARE also has non-stabilising solutions
    # (e.g. when a mode is unreachable), and QZ can lose digits on badly scaled problems.
    VB = V.dot(B)
    Quu = R + B.T.dot(VB)
    S = VB.T.dot(A) + P.T
    K = -_dgesv(Quu, S)[2]
    residual = V - Q - A.T.dot(V.dot(A)) - S.T.dot(K)
    r = residual.ravel()
    v = V.ravel()
    if not r.dot(r) <= 1e-22 * v.dot(v) or not _is_schur_stable(A + B.dot(K)):
        return None
    return V, 1


def _is_schur_stable(M: FloatArray, max_squarings: int = 40) -> bool:
    """Certificate that every eigenvalue of ``M`` lies inside the unit circle, without an eigensolver.

    ``ρ(M)^(2^j) = ρ(M^(2^j)) <= ‖M^(2^j)‖_F``, so ``‖M^(2^j)‖_F < 1`` for some ``j`` proves ``ρ(M) < 1``;
    repeated squaring reaches it in ``O(log(1/(1−ρ)))`` products, and diverges when ``ρ(M) >= 1``.
    """
    X = M
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(max_squarings):
            x = X.ravel()
            nrm2 = x.dot(x)
            if nrm2 < 0.25:
                return True
            if not np.isfinite(nrm2) or nrm2 > 1e200:
                return False
            X = X.dot(X)
    return False


def _dare_doubling(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray,
                   tol: float, max_iter: int) -> tuple[FloatArray, int] | None:
    """Structure-preserving doubling (Chu, Fan, Lin & Wang 2004) for (2.2.15).

    Each iteration doubles the horizon of the value-iteration recursion (2.2.14): after ``j`` iterations
    ``H_j`` is ``V`` after ``2^j`` Riccati steps started from ``Q``, and ``A_j → 0`` quadratically exactly
    when the stabilising solution exists. Returns ``None`` if ``A_j`` does not vanish in ``max_iter``.
    """
    n = A.shape[0]
    Ak, Hk, Gk = _reduce_cross_term(A, B, Q, R, P)
    Ak = Ak.copy()
    Hk = Hk.copy()
    eye = np.eye(n)
    rhs = np.empty((n, 2 * n))
    a0 = float(Ak.ravel().dot(Ak.ravel()))
    threshold = (tol * tol) * max(a0, 1.0)
    with np.errstate(over="ignore", invalid="ignore"):
        for it in range(1, max_iter + 1):
            rhs[:, :n] = Ak
            rhs[:, n:] = Gk
            _, _, X, info = _dgesv(eye + Gk.dot(Hk), rhs)
            if info != 0:
                return None
            X1 = X[:, :n]
            Hk = Hk + Ak.T.dot(Hk.dot(X1))
            Gk = Gk + Ak.dot(X[:, n:].dot(Ak.T))
            Ak = Ak.dot(X1)
            a = Ak.ravel()
            aa = float(a.dot(a))
            if aa <= threshold:
                return 0.5 * (Hk + Hk.T), it
            if not aa < 1e300:  # diverging, or NaN
                return None
    return None


def _dare_value_iteration(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray,
                          tol: float, max_iter: int) -> tuple[FloatArray, int]:
    """Apply (2.2.14) from ``V = Q`` until the relative change is below ``tol`` (2.2.15)."""
    V = Q.copy()
    delta = np.inf
    for it in range(1, max_iter + 1):
        S = B.T @ V @ A + P.T
        K = -np.linalg.solve(R + B.T @ V @ B, S)
        V_next = Q + A.T @ V @ A + S.T @ K
        V_next = 0.5 * (V_next + V_next.T)
        delta = np.abs(V_next - V).max()
        V = V_next
        if not np.isfinite(delta):
            break
        if delta <= tol * max(np.abs(V).max(), 1e-300):
            return V, it
    raise ConvergenceError(
        f"value iteration did not reach the DARE fixed point (2.2.15) in max_iter={max_iter} iterations "
        f"(last relative change {delta / max(np.abs(V).max(), 1e-300):.3g} > tol={tol:g})"
    )


DareMethod = Literal["auto", "schur", "doubling", "value_iteration", "scipy"]


def solve_dare(
    A: ArrayLike,
    B: ArrayLike,
    Q: ArrayLike,
    R: ArrayLike,
    P: ArrayLike | None = None,
    *,
    method: DareMethod = "auto",
    tol: float = 1e-13,
    max_iter: int | None = None,
) -> tuple[FloatArray, int]:
    """Stabilising solution ``V`` of the DARE (2.2.15) (with cross term ``P``), in the weights' own scale.

    Parameters
    ----------
    method
        ``"schur"`` (direct: generalised Schur method), ``"doubling"`` (structure-preserving doubling,
        quadratic convergence), ``"value_iteration"`` (the notes' fixed-point iteration of (2.2.14), with
        ``tol`` and ``max_iter``), ``"scipy"`` (``scipy.linalg.solve_discrete_are``, as a reference), or
        ``"auto"`` (default: ``"doubling"``, the fastest here at every size — ``scripts/bench_core.py`` —
        falling back to ``"schur"`` when ``(Q, A)`` is not detectable).
    tol, max_iter
        Tolerance and iteration cap of the iterative methods (defaults 100 doublings, 100000 VI steps).

    Returns
    -------
    (V, iterations)

    Raises
    ------
    NotStabilisableError
        When no stabilising solution exists because a mode ``|λ| >= 1`` cannot be reached by ``B``: the
        PBH test (:func:`check_stabilisable`) names it. Run only when the fast path fails, so a
        stabilisable system pays nothing for it.
    SolverError
        When the system is stabilisable but no stabilising solution exists (an unobservable mode on the
        unit circle), or an iteration diverges.
    """
    A_arr = as_finite_array("A", A, ndim=2)
    B_arr = as_finite_array("B", B, ndim=2)
    Q_arr = as_finite_array("Q", Q, ndim=2)
    R_arr = as_finite_array("R", R, ndim=2)
    P_arr = np.zeros_like(B_arr) if P is None else as_finite_array("P", P, ndim=2)
    if method == "auto":
        method = "doubling"
    result: tuple[FloatArray, int] | None
    if method == "schur":
        result = _dare_schur(A_arr, B_arr, Q_arr, R_arr, P_arr, tol, 1)
    elif method == "doubling":
        result = _dare_doubling(A_arr, B_arr, Q_arr, R_arr, P_arr, tol, max_iter or 100)
    elif method == "value_iteration":
        check_stabilisable(A_arr, B_arr)  # otherwise (2.2.14) diverges: say why before iterating
        result = _dare_value_iteration(A_arr, B_arr, Q_arr, R_arr, P_arr, tol, max_iter or 100_000)
    elif method == "scipy":
        check_stabilisable(A_arr, B_arr)
        result = scipy.linalg.solve_discrete_are(A_arr, B_arr, Q_arr, R_arr, s=P_arr), 0
    else:
        raise InvalidArgumentError(
            "method", f"must be 'auto', 'schur', 'doubling', 'value_iteration' or 'scipy', got {method!r}"
        )
    if result is None and method == "doubling":
        # Doubling needs (Q, A) detectable; the direct method does not (it only excludes unobservable
        # modes on the unit circle), so let it decide before giving up.
        result = _dare_schur(A_arr, B_arr, Q_arr, R_arr, P_arr, tol, 1)
    elif result is None and method == "schur":
        # QZ may be too inaccurate on an ill-conditioned pencil; doubling is the second opinion.
        result = _dare_doubling(A_arr, B_arr, Q_arr, R_arr, P_arr, tol, max_iter or 100)
        method = "schur"
    if result is not None and method == "schur":
        # The U₁ conditioning test of _dare_schur is scale-dependent: with large weights an unreachable
        # unstable mode can pass it and give a non-stabilising V. Certify the closed loop (cheap).
        VB = result[0].dot(B_arr)
        K = -_dgesv(R_arr + B_arr.T.dot(VB), P_arr.T + VB.T.dot(A_arr))[2]
        if not _is_schur_stable(A_arr + B_arr.dot(K)):
            result = None
    if result is None:
        check_stabilisable(A_arr, B_arr)
        raise SolverError(
            f"no stabilising DARE solution (method={method!r}) although (A, B) is stabilisable: a mode of "
            "(Q, A) on the unit circle is unobservable, or the problem is too ill-conditioned"
        )
    if method == "value_iteration":
        V = result[0]
        VB = V.dot(B_arr)
        K = -_dgesv(R_arr + B_arr.T.dot(VB), P_arr.T + VB.T.dot(A_arr))[2]
        if not _is_schur_stable(A_arr + B_arr.dot(K)):
            raise SolverError(
                "value iteration (2.2.14) converged to a fixed point of (2.2.15) whose policy does not "
                "stabilise the system: Q does not see an unstable mode ((Q, A) is not detectable), so the "
                "iteration from V = Q never leaves it; use method='schur' for the stabilising solution"
            )
    return result


def stationary_lqr(problem: LQProblem, *, method: DareMethod = "auto", tol: float = 1e-13,
                   max_iter: int | None = None) -> StationaryLQR:
    """Infinite-horizon optimal stationary policy of a time-invariant problem (2.2.15).

    ``V`` from :func:`solve_dare`; ``K = −(R + BᵀVB)⁻¹(Pᵀ + BᵀVA)`` (2.7.24); for affine problems the
    stationary ``G`` solves ``(I − (A+BK)ᵀ) G = g_x + Kᵀg_u + (A+BK)ᵀVc`` and ``k = −(R+BᵀVB)⁻¹(g_u + Bᵀ(Vc+G))``
    — the fixed point of (2.7.16), (2.7.23). ``average_cost`` is the long-run cost per step.

    Raises
    ------
    NotStabilisableError
        If a mode with ``|λ| >= 1`` cannot be reached by ``B`` (named in the message).
    """
    if not problem.time_invariant:
        raise InvalidArgumentError(
            "problem", "an infinite-horizon solve needs a time-invariant problem (A, B, Q, R constant in t)"
        )
    A, B, c = problem.A[0], problem.B[0], problem.c[0]
    Q, P, R = problem.Q[0], problem.P[0], problem.R[0]
    gx, gu = problem.gx[0], problem.gu[0]
    V, it = solve_dare(A, B, Q, R, P, method=method, tol=tol, max_iter=max_iter)
    VB = V.dot(B)
    Quu = R + B.T.dot(VB)
    K = -_dgesv(Quu, P.T + VB.T.dot(A))[2]
    Acl = A + B.dot(K)
    n = problem.n
    G = _dgesv(np.eye(n) - Acl.T, gx + K.T.dot(gu) + Acl.T.dot(V.dot(c)))[2]
    k = -_dgesv(Quu, gu + B.T.dot(V.dot(c) + G))[2]
    # Average cost per step: one step of (2.7.17) plus the noise trace, at the fixed point.
    # With x_ss the stationary mean, the per-step cost equals the value increment W_t − W_{t+1}.
    x_next_free = c + B @ k
    avg = (
        0.5 * k @ R @ k + gu @ k + problem.const[0]
        + 0.5 * x_next_free @ V @ x_next_free + G @ x_next_free
        + 0.5 * float(np.vdot(V, problem.noise_cov[0]))
    )
    return StationaryLQR(K=K, k=k, V=V, G=G, average_cost=float(avg), iterations=it, method=method)
