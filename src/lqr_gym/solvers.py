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
    M = _homogeneous_dynamics(A, B, c)
    C = _homogeneous_cost(Q, P, R, gx, gu, const)
    Mt = np.ascontiguousarray(np.swapaxes(M, 1, 2))
    noisy = noise_cov is not None and bool(np.any(noise_cov))
    Vt = np.empty((T + 1, m, m))
    Kt = np.zeros((T, k, m))
    Quus = np.zeros((T, k, k))
    Vt[T] = _terminal_value(Qf, gf, constf)
    regularised = mu > 0.0
    if regularised:
        N = M[:, :n, :]
        reg = mu * np.einsum("tia,tib->tab", N, N)
    plain = gains is None and control_solver is None and hessian_correction is None
    shortcut = plain and time_invariant and not regularised
    k_is_one = k == 1
    dJ1 = 0.0
    dJ2 = 0.0
    check_every = 4
    failed_at: int | None = None
    t = T - 1
    while t >= 0:
        Vn = Vt[t + 1]
        H = Mt[t] @ (Vn @ M[t])
        H += C[t]
        if noisy:
            H[n, n] += float(np.vdot(Vn[:n, :n], noise_cov[t]))  # type: ignore[index]
        if hessian_correction is not None:
            grad_next = Vn[:n, :] @ M[t, :, n]  # ∇J_{t+1} at the predicted next state
            corr = hessian_correction(t, grad_next)
            idx = np.r_[0:n, m : m + k]
            H[np.ix_(idx, idx)] += corr
        Quu = H[m:, m:]
        Qux = H[m:, :m]
        if gains is not None:
            K = gains[t]
        else:
            if regularised:
                Hr = H + reg[t]
                Quu_g, Qux_g = Hr[m:, m:], Hr[m:, :m]
            else:
                Quu_g, Qux_g = Quu, Qux
            if control_solver is not None:
                K_opt = control_solver(t, Quu_g, Qux_g)
                if K_opt is None:
                    failed_at = t
                    break
                K = K_opt
            elif k_is_one and plain:
                K = Qux_g * (-1.0 / Quu_g[0, 0])
            else:
                try:
                    L = np.linalg.cholesky(Quu_g)
                except np.linalg.LinAlgError:
                    failed_at = t
                    break
                K = -scipy.linalg.cho_solve((L, True), Qux_g)
        if plain and not regularised:
            V = H[:m, :m] + Qux.T @ K
        else:
            QuxK = Qux.T @ K
            V = H[:m, :m] + QuxK + QuxK.T + K.T @ Quu @ K
            kq = K[:, n]
            dJ1 += float(kq @ Qux[:, n])
            dJ2 += float(kq @ Quu @ kq)
        V = 0.5 * (V + V.T)
        Vt[t] = V
        Kt[t] = K
        Quus[t] = Quu
        if shortcut and t % check_every == 0 and t < T - 1:
            prev = Vt[t + 1]
            dV = np.abs(V[:, :n] - prev[:, :n]).max()
            if dV <= fixed_point_rtol * max(np.abs(V[:, :n]).max(), 1e-300):
                # V and G are at their fixed point: K̃ is constant and W grows by a constant per step.
                t_fill = np.arange(t)
                Kt[:t] = K
                Quus[:t] = Quu
                Vt[:t] = V
                dW2 = V[n, n] - prev[n, n]
                Vt[:t, n, n] = V[n, n] + dW2 * (t - t_fill)
                break
        t -= 1
    if plain and not regularised:
        ku = Kt[:, :, n]
        dJ1 = float(np.einsum("ti,ti->", ku, np.einsum("tij,tj->ti", Quus, ku))) * -1.0
        dJ2 = -dJ1
    return BackwardPass(Kt=Kt, Vt=Vt, Quu=Quus, dJ1=dJ1, dJ2=dJ2, failed_at=failed_at)


def _problem_arrays(problem: LQProblem) -> tuple[FloatArray, ...]:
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
    eigvals, left = scipy.linalg.eig(A_arr, left=True, right=False)
    scale = max(1.0, float(np.abs(A_arr).max()), float(np.abs(B_arr).max()))
    for i, lam in enumerate(eigvals):
        if abs(lam) < 1.0 - 1e-12:
            continue
        pencil = np.hstack([A_arr - lam * np.eye(n), B_arr])
        sv = np.linalg.svd(pencil, compute_uv=False)
        if sv[-1] <= 1e-9 * scale:
            w = left[:, i]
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
    return float(np.linalg.norm(V - rhs) / max(np.linalg.norm(V), 1e-300))


def _dare_doubling(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray,
                   tol: float, max_iter: int) -> tuple[FloatArray, int]:
    """Structure-preserving doubling (Chu, Fan, Lin & Wang 2004) for (2.2.15).

    Each iteration doubles the horizon of the value-iteration recursion (2.2.14): after ``j`` iterations
    ``H_j`` equals ``V`` after ``2^j`` Riccati steps started from ``Q``, so convergence is quadratic.
    """
    n = A.shape[0]
    if np.any(P):
        RiPt = np.linalg.solve(R, P.T)
        Ak = A - B @ RiPt
        Hk = Q - P @ RiPt
    else:
        Ak, Hk = A.copy(), Q.copy()
    Gk = B @ np.linalg.solve(R, B.T)
    eye = np.eye(n)
    for it in range(1, max_iter + 1):
        W = np.linalg.solve(eye + Gk @ Hk, np.hstack([Ak, Gk]))
        X1, X2 = W[:, :n], W[:, n:]
        H_next = Hk + Ak.T @ Hk @ X1
        Gk = Gk + Ak @ X2 @ Ak.T
        Ak = Ak @ X1
        delta = np.abs(H_next - Hk).max()
        Hk = H_next
        if delta <= tol * max(np.abs(Hk).max(), 1e-300):
            return 0.5 * (Hk + Hk.T), it
    raise ConvergenceError(f"DARE doubling did not converge in max_iter={max_iter} iterations")


def _dare_value_iteration(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray,
                          tol: float, max_iter: int) -> tuple[FloatArray, int]:
    """Apply (2.2.14) from ``V = Q`` until the relative change is below ``tol`` (2.2.15)."""
    V = Q.copy()
    for it in range(1, max_iter + 1):
        S = B.T @ V @ A + P.T
        K = -np.linalg.solve(R + B.T @ V @ B, S)
        V_next = Q + A.T @ V @ A + S.T @ K
        V_next = 0.5 * (V_next + V_next.T)
        delta = np.abs(V_next - V).max()
        V = V_next
        if delta <= tol * max(np.abs(V).max(), 1e-300):
            return V, it
    raise ConvergenceError(
        f"value iteration did not reach the DARE fixed point (2.2.15) in max_iter={max_iter} iterations "
        f"(last relative change {delta / max(np.abs(V).max(), 1e-300):.3g} > tol={tol:g})"
    )


DareMethod = Literal["doubling", "value_iteration", "scipy"]


def solve_dare(
    A: ArrayLike,
    B: ArrayLike,
    Q: ArrayLike,
    R: ArrayLike,
    P: ArrayLike | None = None,
    *,
    method: DareMethod = "doubling",
    tol: float = 1e-13,
    max_iter: int | None = None,
    check: bool = True,
) -> tuple[FloatArray, int]:
    """Stabilising solution ``V`` of the DARE (2.2.15) (with cross term ``P``), in the weights' own scale.

    Parameters
    ----------
    method
        ``"doubling"`` (default; quadratic convergence), ``"value_iteration"`` (the notes' fixed-point
        iteration of (2.2.14)) or ``"scipy"`` (``scipy.linalg.solve_discrete_are``, as a reference).
    tol, max_iter
        Relative-change tolerance and iteration cap (default 100 for doubling, 100000 for value iteration).
    check
        Run the PBH stabilisability test first (:func:`check_stabilisable`).

    Returns
    -------
    (V, iterations)
    """
    A_arr = as_finite_array("A", A, ndim=2)
    B_arr = as_finite_array("B", B, ndim=2)
    Q_arr = as_finite_array("Q", Q, ndim=2)
    R_arr = as_finite_array("R", R, ndim=2)
    P_arr = np.zeros_like(B_arr) if P is None else as_finite_array("P", P, ndim=2)
    if check:
        check_stabilisable(A_arr, B_arr)
    if method == "doubling":
        V, it = _dare_doubling(A_arr, B_arr, Q_arr, R_arr, P_arr, tol, max_iter or 100)
    elif method == "value_iteration":
        V, it = _dare_value_iteration(A_arr, B_arr, Q_arr, R_arr, P_arr, tol, max_iter or 100_000)
    elif method == "scipy":
        V = scipy.linalg.solve_discrete_are(A_arr, B_arr, Q_arr, R_arr, s=P_arr)
        it = 0
    else:
        raise InvalidArgumentError("method", f"must be 'doubling', 'value_iteration' or 'scipy', got {method!r}")
    return V, it


def stationary_lqr(problem: LQProblem, *, method: DareMethod = "doubling", tol: float = 1e-13,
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
    Quu = R + B.T @ V @ B
    K = -np.linalg.solve(Quu, P.T + B.T @ V @ A)
    Acl = A + B @ K
    n = problem.n
    G = np.linalg.solve(np.eye(n) - Acl.T, gx + K.T @ gu + Acl.T @ V @ c)
    k = -np.linalg.solve(Quu, gu + B.T @ (V @ c + G))
    # Average cost per step: one step of (2.7.17) plus the noise trace, at the fixed point.
    # With x_ss the stationary mean, the per-step cost equals the value increment W_t − W_{t+1}.
    x_next_free = c + B @ k
    avg = (
        0.5 * k @ R @ k + gu @ k + problem.const[0]
        + 0.5 * x_next_free @ V @ x_next_free + G @ x_next_free
        + 0.5 * float(np.vdot(V, problem.noise_cov[0]))
    )
    return StationaryLQR(K=K, k=k, V=V, G=G, average_cost=float(avg), iterations=it, method=method)
