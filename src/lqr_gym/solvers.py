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

import math
import os
import warnings
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager, nullcontext
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqr_gym import _lazy
from lqr_gym import riccati_kernel as _rk
from lqr_gym.errors import (
    ArgumentTypeError,
    ConvergenceError,
    InvalidArgumentError,
    NotStabilisableError,
    NumericalAccuracyWarning,
    NumericalOverflowError,
    SolverError,
)
from lqr_gym.problems import LQProblem
from lqr_gym.validation import (
    as_finite_array,
    as_int,
    check_allocation,
    check_positive_definite,
    check_psd,
    symmetric_part,
)

_dgesv = _lazy.Lapack("dgesv")
_dgges = _lazy.Lapack("dgges")
_dgetrf = _lazy.Lapack("dgetrf")
_dgetrs = _lazy.Lapack("dgetrs")
_dgecon = _lazy.Lapack("dgecon")

__all__ = [
    "BackwardPass",
    "ControlSolver",
    "Engine",
    "HessianCorrection",
    "LQSolution",
    "ScaledValue",
    "StationaryLQR",
    "backward_pass",
    "check_stabilisable",
    "dare_residual",
    "default_engine",
    "evaluate_linear_policy",
    "expected_change",
    "expected_cost",
    "load_kernels",
    "lqr_gain",
    "lqr_step",
    "q_function",
    "solve_dare",
    "solve_lqr",
    "stationary_gain",
    "stationary_lqr",
    "value_update",
]

FloatArray = NDArray[np.float64]
ControlSolver = Callable[[int, FloatArray, FloatArray], "FloatArray | None"]
"""``(t, Quu (m,m), Qux̃ (m, n+1)) -> K̃_t (m, n+1)`` or ``None`` to signal failure at ``t``."""
HessianCorrection = Callable[[int, FloatArray], FloatArray]
"""``(t, ∇J_{t+1} at the predicted next state (n,)) -> (n+m, n+m)`` added to the ``[x, u]`` Hessian (DDP)."""


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class BackwardPass:
    """Raw result of :func:`backward_pass` in homogeneous form.

    Attributes
    ----------
    Kt
        ``(T, m, n+1)`` stacked ``[K_t, k_t]``.
    Vt
        ``(T+1, n+1, n+1)`` stacked ``Ṽ_t``.
    Quu
        ``(T, m, m)`` the (unregularised) control Hessians, kept for iLQR's expected improvement.
    dJ1, dJ2
        ``Σ_t k_tᵀ q_u,t`` and ``Σ_t k_tᵀ Q_uu,t k_t``: the expected change of cost for a step ``α`` is
        ``α dJ1 + ½ α² dJ2`` (Tassa, Erez & Todorov 2012).
    failed_at
        ``None`` on success, else the time step whose control solve failed (iLQR raises ``μ``).
    overflow_at
        ``None``, or the latest time step whose value left the float64 range (the failure, if any, is an
        overflow rather than an indefinite ``Quu``).
    scaled
        The block-floating-point values of a policy evaluation that overflowed (``Vt`` then holds them
        rounded: ``±inf`` beyond 1.8e308), else ``None``.
    """

    Kt: FloatArray
    Vt: FloatArray
    Quu: FloatArray
    dJ1: float
    dJ2: float
    failed_at: int | None = None
    overflow_at: int | None = None
    scaled: ScaledValue | None = None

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
        ``(T, m, n)`` feedback and ``(T, m)`` feedforward: ``u_t = K_t x_t + k_t`` (2.7.24).
    V, G, W
        ``(T+1, n, n)``, ``(T+1, n)``, ``(T+1,)``: ``J_t(x) = ½ xᵀV_t x + G_tᵀx + W_t`` (2.7.2); index ``T`` is
        the terminal cost. In the chapter-2.2 (standard) convention the value matrix is ``V_t / 2``.
    scaled
        For a policy evaluation whose values pass 1.8e308 (:func:`evaluate_linear_policy` of a destabilising
        policy over a long horizon): the exact values in block floating point; ``V, G, W`` hold them
        rounded (``±inf``, never ``NaN``) and :func:`expected_cost` uses them. ``None`` otherwise.
    """

    K: FloatArray
    k: FloatArray
    V: FloatArray
    G: FloatArray
    W: FloatArray
    scaled: ScaledValue | None = None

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
            scaled=bp.scaled,
        )

    @property
    def horizon(self) -> int:
        """Number of stages ``T``."""
        return int(self.K.shape[0])

    def value(self, t: int, x: ArrayLike) -> NDArray[np.float64]:
        """``J_t(x)`` for ``(n,)`` or ``(N, n)`` (``+inf``/``−inf`` beyond the float64 range, never ``NaN``)."""
        xa = np.asarray(x, dtype=np.float64)
        if self.scaled is not None:
            xt = np.concatenate([xa, np.ones((*xa.shape[:-1], 1))], axis=-1)
            q = 0.5 * np.einsum("...i,ij,...j->...", xt, self.scaled.mantissa[t], xt)
            return np.asarray(np.ldexp(q, int(self.scaled.exponent[t])))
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
    """``M_t = [[A_t, c_t, B_t], [0, 1, 0]]`` of shape ``(T, n+1, n+1+m)`` — (2.3.7) with the control appended."""
    T, n, _ = A.shape
    m = B.shape[2]
    M = np.zeros((T, n + 1, n + 1 + m))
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
    m = R.shape[2]
    C = np.zeros((T, n + 1 + m, n + 1 + m))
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


# --------------------------------------------------------------------------- which engine runs the recursion
Engine = Literal["compiled", "python"]
"""Engine of :func:`backward_pass` and :func:`solve_dare`'s fast path: the numba kernels or the Python code."""

_ENGINES: tuple[str, ...] = ("compiled", "python")
_default_engine: list[str] = ["compiled"]


@contextmanager
def default_engine(engine: Engine) -> Iterator[None]:
    """Within the block, calls that give no ``engine`` run on ``engine`` (``$LQR_GYM_KERNELS`` still wins).

    The default is ``"compiled"`` everywhere: the same inputs give the same bits in every process (the two
    engines agree to ~1e-15 relative, not bit for bit, and ``compare``'s workers must reproduce a serial run).
    ``lqr-gym solve`` runs its few small solves with ``"python"``: they cost milliseconds, while importing numba
    and loading the cached kernels costs ~0.5 s of the command's cold start (``scripts/bench_cold_start.py``).
    """
    if engine not in _ENGINES:
        raise InvalidArgumentError("engine", f"must be 'compiled' or 'python', got {engine!r}")
    _default_engine.append(engine)
    try:
        yield
    finally:
        _default_engine.pop()


def load_kernels() -> None:
    """Hand the compiled kernels of the backward pass and the DARE to numba now (benchmarks, before timing).

    Otherwise numba is imported, and the cached kernels loaded, on the first compiled call (~0.3–0.6 s once per
    process; the first-ever compile takes tens of seconds and is cached on disk).
    """
    _lazy.materialise("lqr_gym.riccati_kernel")


def _compiled_engine(engine: Engine | None) -> bool:
    """Whether to run compiled: the ``engine`` argument, else ``$LQR_GYM_KERNELS``, else :func:`default_engine`."""
    if engine is None:
        forced = os.environ.get("LQR_GYM_KERNELS", "")
        if forced and forced not in _ENGINES:
            raise InvalidArgumentError("LQR_GYM_KERNELS", f"must be 'compiled' or 'python', got {forced!r}")
        engine = forced or _default_engine[-1]  # type: ignore[assignment]
    elif engine not in _ENGINES:
        raise InvalidArgumentError("engine", f"must be 'compiled' or 'python', got {engine!r}")
    return engine == "compiled"


# --------------------------------------------------------------------------- the backward pass
# The per-step math (Q-function, gain, value update) is written once, in lqr_gym.riccati_kernel, with explicit
# loops that numba compiles; the functions below are its readable NumPy-facing entry points and the loop that
# runs user hooks between its pieces. Under the "python" engine the same functions run as plain Python.
_NO_NOISE = np.zeros((0, 0, 0))


def _engine_scope(compiled: bool) -> AbstractContextManager[None]:
    """Run the kernels compiled, or (``compiled=False``) as their plain Python functions (numba not imported)."""
    return nullcontext() if compiled else _lazy.plain_python()


def _f64(a: ArrayLike) -> FloatArray:
    return np.ascontiguousarray(a, dtype=np.float64)


def lqr_gain(Quu: FloatArray, Qux: FloatArray) -> FloatArray | None:
    """The minimiser ``K̃_t = −Q_uu⁻¹ Q_ux̃`` of the Q-function (2.7.23)–(2.7.24), by the one gain formula
    :func:`lqr_gym.riccati_kernel.lqr_gain`.

    ``Q_ux̃ = [Q_ux | q_u]`` ``(m, n+1)`` gives ``K̃ = [K_t | k_t]`` at once. Cholesky (a division for
    ``m = 1``); ``None`` when ``Q_uu`` is not positive definite (or not finite), the caller's signal to
    regularise or to report the failure.
    """
    m, nh = np.shape(Qux)
    K = np.empty((m, nh))
    with _engine_scope(_compiled_engine(None)):
        ok = _rk.lqr_gain(np.hstack((Qux, Quu)).astype(np.float64), np.empty((m, m)), K)
    return K if ok else None


def stationary_gain(A: FloatArray, B: FloatArray, R: FloatArray, P: FloatArray,
                    V: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(K, Q_uu)`` of a value matrix ``V``: :func:`lqr_gain` with ``Q_uu = R + BᵀVB`` and
    ``Q_ux = BᵀVA + Pᵀ`` (2.7.24) — the policy of one Riccati step (2.2.14) from ``V``.

    Raises
    ------
    SolverError
        If ``R + BᵀVB`` is not positive definite (cannot happen for PSD ``V`` and PD ``R``).
    """
    VB = V.dot(B)
    Quu = R + B.T.dot(VB)
    K = lqr_gain(Quu, VB.T.dot(A) + P.T)
    if K is None:
        raise SolverError("R + BᵀVB is not positive definite: V is not a PSD value matrix")
    return K, Quu


def q_function(V_next: FloatArray, M: FloatArray, C: FloatArray,
               noise_cov: FloatArray | None = None) -> FloatArray:
    """Hessian ``H̃_t = C̃_t + M̃_tᵀ Ṽ_{t+1} M̃_t`` of the Q-function on ``[x̃; u]`` (2.7.18)–(2.7.22).

    :func:`lqr_gym.riccati_kernel.q_function`. ``V_next`` ``(n+1, n+1)``, ``M`` ``(n+1, n+1+m)``, ``C``
    ``(n+1+m, n+1+m)``. Process noise ``Σ_t`` adds ``½ tr(V_{t+1} Σ_t)`` to the constant (2.5.8, half form).
    """
    H = np.empty(C.shape)
    noise = _NO_NOISE if noise_cov is None else _f64(noise_cov)[None]
    _rk.q_function(_f64(V_next), _f64(M)[None], _f64(C)[None], noise, 0, np.empty(M.shape), H)
    return H


def value_update(H: FloatArray, K: FloatArray) -> FloatArray:
    """``Ṽ_t = [I; K̃]ᵀ H̃_t [I; K̃]``, the value of the policy ``u = K̃_t x̃`` (2.7.15)–(2.7.17).

    :func:`lqr_gym.riccati_kernel.value_update`: valid for any ``K̃``, symmetric by construction.
    """
    nh = K.shape[1]
    V = np.empty((nh, nh))
    _rk.value_update(H, _f64(K), np.empty((H.shape[0], nh)), V)
    return V


def lqr_step(
    t: int,
    V_next: FloatArray,
    M: FloatArray,
    C: FloatArray,
    noise_cov: FloatArray | None = None,
    *,
    gain: FloatArray | None = None,
    control_solver: ControlSolver | None = None,
    mu: float = 0.0,
    control_reg: float = 0.0,
    bounds: tuple[float, float] | None = None,
    second_order: FloatArray | None = None,
    correction: HessianCorrection | None = None,
) -> tuple[FloatArray | None, FloatArray, FloatArray]:
    """One step of the backward recursion: Q-function, policy, value — ``(K̃_t, Ṽ_t, H̃_t)``.

    The readable form of :func:`lqr_gym.riccati_kernel.lqr_step`, calling the same pieces, with the Python
    hooks between them:

    1. :func:`q_function` ``H̃_t = C̃_t + M̃_tᵀṼ_{t+1}M̃_t`` (2.7.18)–(2.7.22), noise trace (2.5.8);
       DDP's second-order term ``Σ_i (V'_x)_i ∇²f_i`` (notes §2.5) from ``second_order`` ``(n, n+m, n+m)``
       (compiled) and/or the ``correction`` hook ``(t, V'_x) -> (n+m, n+m)``, added to the ``[x, u]`` block;
    2. the policy: ``gain`` when given (policy evaluation), else the minimiser (2.7.23) of the Q-function
       regularised by ``mu`` (``V_{t+1} + μI``) and ``control_reg`` (``Q_uu + λI``) — by the ``control_solver``
       hook ``(t, Q_uu, Q_ux̃)`` when given (it applies its own ``λ``), else :func:`lqr_gain`, clamped to
       ``bounds = (lo, hi)`` for ``m = 1``;
    3. :func:`value_update` ``Ṽ_t = [I; K̃]ᵀH̃[I; K̃]`` (2.7.15)–(2.7.17), from the unregularised ``H̃``.

    ``K̃_t`` is ``None`` when the control solve fails (then ``Ṽ_t`` is ``V_next``, meaningless).
    """
    H = q_function(V_next, M, C, noise_cov)
    nh = M.shape[0]
    n = nh - 1
    Ms = _f64(M)[None]  # the kernels take stacks and a stage index
    if second_order is not None:
        _rk.second_order_term(_f64(V_next), Ms, 0, _f64(second_order)[None], 0, np.empty(n), H)
    if correction is not None:
        grad_next = V_next[:n].dot(M[:, n])  # V'_x: the value gradient at the predicted next state
        idx = np.r_[0:n, nh : H.shape[0]]
        H[np.ix_(idx, idx)] += correction(t, grad_next)
    m = H.shape[0] - nh
    K: FloatArray | None
    if gain is not None:
        K = gain
    elif control_solver is not None:
        Hg = np.empty((m, nh + m))
        _rk.control_rows(H, Ms, 0, float(mu), 0.0, Hg)
        K = control_solver(t, Hg[:, nh:], Hg[:, :nh])
    else:
        K = np.empty((m, nh))
        lo, hi = bounds if bounds is not None else (0.0, 0.0)
        if not _rk.policy(H, Ms, 0, float(mu), float(control_reg), float(lo), float(hi), bounds is not None,
                          np.empty((m, nh + m)), np.empty((m, m)), K):
            K = None
    if K is None:
        return None, V_next, H
    return K, value_update(H, K), H


@dataclass(frozen=True)
class ScaledValue:
    """Values beyond the float64 range, in block floating point: ``Ṽ_t = 2^{e_t}·mantissa[t]``.

    Produced by :func:`backward_pass` when a policy evaluation overflows (a destabilising policy over a long
    horizon): each ``mantissa[t]`` has entries of order one, so the expectation of (2.5.7) is computed
    exactly and rounded once, to ``±inf`` if it is beyond 1.8e308, never ``NaN``.
    """

    mantissa: FloatArray
    exponent: NDArray[np.int64]

    def expectation(self, t: int, second_moment: FloatArray) -> float:
        """``½ tr(Ṽ_t E[x̃x̃ᵀ])`` for the homogeneous second moment ``E[x̃x̃ᵀ]`` ``(n+1, n+1)``."""
        return float(np.ldexp(0.5 * float(np.vdot(self.mantissa[t], second_moment)), int(self.exponent[t])))


def _renormalise(V: FloatArray) -> tuple[FloatArray, int]:
    """``V = 2^e·Ṽ`` with ``max|Ṽ|`` in ``[½, 1)`` (exact: a power-of-two scaling)."""
    top = float(np.abs(V).max())
    if top == 0.0 or not math.isfinite(top):
        return V, 0
    e = math.frexp(top)[1]
    return np.ldexp(V, -e), e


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
    lower: FloatArray | None = None,
    upper: FloatArray | None = None,
    control_reg: float = 0.0,
    second_order: FloatArray | None = None,
    engine: Engine | None = None,
) -> BackwardPass:
    """The general backward recursion (2.7.15)–(2.7.24), the only copy of it in lqr_gym.

    A loop ``t = T-1 .. 0`` over the one step :func:`lqr_step` (:func:`lqr_gym.riccati_kernel.lqr_step`): form
    the Q-function of ``c_t + E[J_{t+1}]`` (with the trace term of 2.5.8), choose ``K̃_t = [K_t, k_t]`` and
    propagate ``Ṽ_t``. With ``gains`` given it *evaluates* that linear-affine policy instead of optimising (the
    value update is the general (2.7.15)–(2.7.17), valid for any ``K, k``); otherwise it minimises (2.7.23), by
    :func:`lqr_gain` or by ``control_solver``.

    Without Python hooks the loop is :func:`lqr_gym.riccati_kernel.sweep`; with them it is the Python loop
    over :func:`lqr_step`, whose pieces are the same kernels.

    Parameters
    ----------
    A, B, c
        ``(T, n, n)``, ``(T, n, m)``, ``(T, n)`` dynamics (2.3.5).
    Q, P, R, gx, gu, const
        Half-form stage cost stacks (appendix).
    noise_cov
        ``(T, n, n)`` or ``None``.
    Qf, gf, constf
        Half-form terminal cost.
    gains
        Optional ``(T, m, n+1)`` stacked ``[K_t, k_t]`` to evaluate.
    mu
        Levenberg–Marquardt regularisation of Tassa, Erez & Todorov (2012): the gains are computed from
        ``V_{t+1} + μI`` (so ``Quu + μBᵀB``, ``Qux + μBᵀA``); the value update uses the unregularised terms.
    control_solver
        ``(t, Quu, Qux̃) -> K̃_t`` or ``None`` on failure; e.g. the box-QP of Tassa, Mansard & Todorov (2014).
        The default is the unconstrained minimiser :func:`lqr_gain` (failure when ``Quu`` is not PD).
    hessian_correction
        DDP's second-order dynamics term as a Python hook, added to the ``[x, u]`` block of the Q-function.
    lower, upper
        ``(T, m)`` box on the control ``u_t`` of the recursion (iLQR: the change ``v_t = u_t − ū_t``): the
        minimisation is the box QP of Tassa, Mansard & Todorov (2014) — for ``m = 1`` the clamp of the Newton
        point (compiled), else :func:`lqr_gym.boxqp.box_qp` — with the feedback of a clamped control zeroed.
    control_reg
        ``λ ≥ 0`` added to the diagonal of ``Q_uu`` for the control solve (the ``Q_uu + λI`` variant of
        Levenberg–Marquardt).
    second_order
        ``(T, n, n+m, n+m)`` second derivatives ``∇²_{(x,u)} f_i`` of the dynamics (DDP, notes §2.5): adds
        ``Σ_i (V'_x)_i ∇²f_i`` to the ``[x, u]`` block (``V'_x`` the value gradient at the predicted state).
    time_invariant
        Promise that every stage quantity is constant in ``t``. With no gains, hooks, regularisation or box,
        the recursion stops once ``V, G`` reach their fixed point (relative change ``<= fixed_point_rtol``)
        and fills the remaining steps in closed form (``W`` then grows by a constant per step).
    engine
        ``"compiled"``: the kernels of :mod:`lqr_gym.riccati_kernel` run compiled (numba); ``"python"``: the
        same kernels as plain Python (numba is not imported; kernels already compiled stay compiled);
        ``None`` (default): ``$LQR_GYM_KERNELS`` if set, else :func:`default_engine` (``"compiled"`` unless
        changed).

    Returns
    -------
    BackwardPass
        Homogeneous stacks; ``failed_at`` set (and the entries up to it zero) if a control solve failed;
        ``overflow_at`` set if a value left the float64 range. A policy *evaluation* that overflows is
        recomputed in block floating point (:class:`ScaledValue`): its values come back as ``±inf`` where
        they are beyond 1.8e308, never ``NaN``.
    """
    T, n, _ = A.shape
    m = B.shape[2]
    nh = n + 1
    compiled = _compiled_engine(engine)
    if control_solver is None and hessian_correction is None and (lower is None or m == 1):
        shortcut = (time_invariant and gains is None and not mu > 0.0 and lower is None and not control_reg > 0.0
                    and second_order is None)
        return _compiled_backward_pass(A, B, c, Q, P, R, gx, gu, const, noise_cov, Qf, gf, constf, gains, mu,
                                       time_invariant, lower, upper, control_reg, second_order,
                                       fixed_point_rtol if shortcut else 0.0, compiled=compiled)
    bounds: list[tuple[float, float] | None] = [None] * T
    if control_solver is None and lower is not None and gains is None:
        if m == 1:
            assert upper is not None
            bounds = list(zip(lower[:, 0].tolist(), upper[:, 0].tolist(), strict=True))
        else:
            from lqr_gym.boxqp import control_solver as box_control_solver

            control_solver = box_control_solver(lower, upper, reg=control_reg)
    M, C, N = _pack(A, B, c, Q, P, R, gx, gu, const, noise_cov, time_invariant)
    s = [0] * T if time_invariant else list(range(T))
    V_T = _terminal_value(Qf, gf, constf)
    Vt = np.zeros((T + 1, nh, nh))
    Vt[T] = V_T
    Kt = np.zeros((T, m, nh))
    Ht = np.zeros((T, nh + m, nh + m))
    failed_at: int | None = None
    with _engine_scope(compiled):
        for t in range(T - 1, -1, -1):
            K, V, H = lqr_step(t, Vt[t + 1], M[s[t]], C[s[t]], None if N is None else N[s[t]],
                               gain=None if gains is None else gains[t], control_solver=control_solver, mu=mu,
                               control_reg=control_reg, bounds=bounds[t],
                               second_order=None if second_order is None else second_order[t],
                               correction=hessian_correction)
            Ht[t] = H
            if K is None:
                failed_at = t
                break
            Kt[t], Vt[t] = K, V
    hooks = control_solver is not None or hessian_correction is not None
    return _finish(Kt, Vt, Ht, failed_at, None if hooks else gains, M, C, N, V_T, s, compiled)


def _pack(A: FloatArray, B: FloatArray, c: FloatArray, Q: FloatArray, P: FloatArray, R: FloatArray,
          gx: FloatArray, gu: FloatArray, const: FloatArray, noise_cov: FloatArray | None,
          time_invariant: bool) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """``M̃ (S, n+1, n+1+m)``, ``C̃ (S, n+1+m, n+1+m)``, ``Σ (S, n, n)`` or ``None``: one stage (``S = 1``) when
    ``time_invariant``, else ``S = T`` (2.3.6)–(2.3.7)."""
    steps = 1 if time_invariant else A.shape[0]
    M = _homogeneous_dynamics(A[:steps], B[:steps], c[:steps])
    C = _homogeneous_cost(Q[:steps], P[:steps], R[:steps], gx[:steps], gu[:steps], const[:steps])
    noisy = noise_cov is not None and bool(np.any(noise_cov[:steps]))
    N = np.array(noise_cov[:steps], dtype=np.float64) if noisy else None  # type: ignore[index]
    return M, C, N


def _finish(Kt: FloatArray, Vt: FloatArray, Ht: FloatArray, failed_at: int | None, gains: FloatArray | None,
            M: FloatArray, C: FloatArray, N: FloatArray | None, V_T: FloatArray, s: list[int],
            compiled: bool) -> BackwardPass:
    """The :class:`BackwardPass` of a finished loop: failure and overflow reported, an overflowing policy
    evaluation (``gains``) redone in block floating point, the expected change of cost."""
    nh = Vt.shape[1]
    overflow_at: int | None = None
    scaled: ScaledValue | None = None
    if failed_at is not None:
        if not np.isfinite(Ht[failed_at]).all():  # an overflow, not an indefinite Quu
            overflow_at = failed_at
        Kt[: failed_at + 1] = 0.0
        Vt[: failed_at + 1] = 0.0
        Ht[: failed_at + 1] = 0.0
    elif not np.isfinite(Vt).all():
        overflow_at = int(np.flatnonzero(~np.isfinite(Vt).all(axis=(1, 2))).max())
        if gains is not None:  # a policy evaluation: exact values in block floating point, never NaN
            with _engine_scope(compiled):
                scaled = _evaluate_scaled(M, C, N, s, gains, V_T)
            Vt = np.ldexp(scaled.mantissa, scaled.exponent[:, None, None])
            overflow_at = None
    dJ1, dJ2 = expected_change(Kt[:, :, nh - 1], Ht, nh)
    return BackwardPass(Kt=Kt, Vt=Vt, Quu=np.ascontiguousarray(Ht[:, nh:, nh:]), dJ1=dJ1, dJ2=dJ2,
                        failed_at=failed_at, overflow_at=overflow_at, scaled=scaled)


def expected_change(ku: FloatArray, H: FloatArray, nh: int) -> tuple[float, float]:
    """``ΔJ₁ = Σ_t k_tᵀ q_u,t`` and ``ΔJ₂ = Σ_t k_tᵀ Q_uu,t k_t`` (Tassa, Erez & Todorov 2012); ``nh = n + 1``."""
    with np.errstate(over="ignore", invalid="ignore"):
        dJ1 = float(np.sum(ku * H[:, nh:, nh - 1]))
        dJ2 = float(np.sum(ku * np.matmul(H[:, nh:, nh:], ku[:, :, None])[:, :, 0]))
    return dJ1, dJ2


def _compiled_backward_pass(
    A: FloatArray, B: FloatArray, c: FloatArray, Q: FloatArray, P: FloatArray, R: FloatArray, gx: FloatArray,
    gu: FloatArray, const: FloatArray, noise_cov: FloatArray | None, Qf: FloatArray, gf: FloatArray,
    constf: float, gains: FloatArray | None, mu: float, time_invariant: bool, lower: FloatArray | None,
    upper: FloatArray | None, control_reg: float, second_order: FloatArray | None, fixed_point_rtol: float = 0.0,
    *, compiled: bool = True,
) -> BackwardPass:
    """:func:`backward_pass` without Python hooks: the loop :func:`lqr_gym.riccati_kernel.sweep`, compiled or
    (``compiled=False``) as plain Python."""
    T, n, _ = A.shape
    m = B.shape[2]
    nh = n + 1
    M, C, N = _pack(A, B, c, Q, P, R, gx, gu, const, noise_cov, time_invariant)
    bounded = lower is not None and upper is not None
    lo = _f64(lower) if lower is not None and bounded else np.zeros((1, 1))
    hi = _f64(upper) if upper is not None and bounded else np.zeros((1, 1))
    G = np.zeros((1, m, nh)) if gains is None else _f64(gains)
    F = np.zeros((1, n, n + m, n + m)) if second_order is None else _f64(second_order)
    Kt = np.zeros((T, m, nh))
    Vt = np.zeros((T + 1, nh, nh))
    Ht = np.zeros((T, nh + m, nh + m))
    V_T = _terminal_value(Qf, gf, constf)
    with np.errstate(all="ignore"), _engine_scope(compiled):
        bad = _rk.sweep(M, C, np.zeros((0, n, n)) if N is None else N, V_T, T,
                        _rk.MINIMISE if gains is None else _rk.EVALUATE, G, float(mu), float(control_reg), lo, hi,
                        bounded, F, second_order is not None, Kt, Vt, Ht, float(fixed_point_rtol))
    s = [0] * T if time_invariant else list(range(T))
    return _finish(Kt, Vt, Ht, None if bad < 0 else int(bad), gains, M, C, N, V_T, s, compiled)


def _evaluate_scaled(M: FloatArray, C: FloatArray, N: FloatArray | None, s: list[int], gains: FloatArray,
                     V_T: FloatArray) -> ScaledValue:
    """Policy evaluation by :func:`lqr_step` in block floating point, for values beyond float64.

    The value is carried as ``Ṽ_t = 2^{e}·V̂_t`` with ``V̂_t`` renormalised after every step (exact powers of
    two), so the recursion is the same as in :func:`backward_pass` with the stage cost scaled by ``2^{-e}``.

    Raises
    ------
    NumericalOverflowError
        When even one step with ``max|V̂| < 1`` overflows: the dynamics entries themselves are too large.
    """
    T = len(s)
    V, e = _renormalise(V_T)
    mant = np.empty((T + 1, *V.shape))
    expo = np.empty(T + 1, dtype=np.int64)
    mant[T], expo[T] = V, e
    for t in range(T - 1, -1, -1):
        _, V, _ = lqr_step(t, V, M[s[t]], np.ldexp(C[s[t]], -e), None if N is None else N[s[t]], gain=gains[t])
        if not np.isfinite(V).all():
            raise NumericalOverflowError(
                f"policy evaluation: one Riccati step overflows float64 at t={t} even with a normalised "
                "value: the entries of A, B, c or K are too large; rescale the state or the control"
            )
        V, de = _renormalise(V)
        e += de
        mant[t], expo[t] = V, e
    return ScaledValue(mantissa=mant, exponent=expo)


_NineArrays = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
                    FloatArray]


def _problem_arrays(problem: LQProblem) -> _NineArrays:
    """The stage stacks :func:`backward_pass` takes, as the problem stores them (never copied).

    A time-invariant problem's stacks are one stage broadcast over ``T`` (zero stride in ``t``): called with
    ``time_invariant=True``, the backward pass packs that one stage and reuses it at every ``t``.
    """
    return (
        problem.A, problem.B, problem.c, problem.Q, problem.P, problem.R,
        problem.gx, problem.gu, problem.const,
    )


def _check_solution_size(problem: LQProblem, *, gains: bool = False) -> None:
    """Refuse (naming ``horizon``) a solve whose per-step results exceed the memory budget, before allocating.

    The backward pass stores ``K̃_t``, ``Ṽ_t`` and the Q-function Hessians of every step (and, for a
    time-varying problem, the packed per-step dynamics and costs; with ``gains``, the gains to evaluate):
    ``O(T)`` memory even for a time-invariant problem, whose own definition is ``O(n²)``.
    """
    T, n, m = problem.horizon, problem.n, problem.m
    p = n + 1
    per_step = m * p + p * p + 2 * (p + m) ** 2 + m * m
    if not problem.time_invariant:
        per_step += p * (p + m) + (p + m) ** 2 + n * n
    if gains:
        per_step += 2 * m * p
    check_allocation("horizon", (T + 1) * per_step,
                     f"the per-step solution (K_t, k_t, V_t, G_t, W_t) of horizon T={T} (n={n}, m={m})")


# --------------------------------------------------------------------------- finite horizon
def _check_problem(problem: object) -> LQProblem:
    if not isinstance(problem, LQProblem):
        raise ArgumentTypeError("problem", f"expected an LQProblem, got {type(problem).__name__}")
    return problem


def solve_lqr(problem: LQProblem) -> LQSolution:
    """Exact finite-horizon optimum of ``problem``: time-varying ``K_t, k_t`` and ``V_t, G_t, W_t``.

    Implements (2.2.11) / (2.3.4) / (2.3.7) / (2.5.8) through :func:`backward_pass`. Valid for systems that are
    not stabilisable (notes §2.2, broken motor): the finite recursion never needs stabilisability. Scale-free:
    multiplying every cost term by ``s`` multiplies ``V, G, W`` by ``s`` and leaves the gains unchanged.

    Raises
    ------
    NumericalOverflowError
        When the optimal value passes the float64 range (≈1.8e308; e.g. an unstabilisable mode over a very
        long horizon) or one Riccati step overflows: no finite answer exists to return.
    InvalidArgumentError
        Naming ``horizon``, when the ``T`` per-step gains and values would exceed
        :data:`lqr_gym.validation.MAX_ALLOCATION_BYTES` (a time-invariant problem itself is ``O(n²)`` at any
        ``T``; use :func:`stationary_lqr` for the infinite-horizon policy).
    """
    problem = _check_problem(problem)
    _check_solution_size(problem)
    bp = backward_pass(
        *_problem_arrays(problem),
        problem.noise_cov,
        problem.Qf,
        problem.gf,
        problem.constf,
        time_invariant=problem.time_invariant,
    )
    if bp.overflow_at is not None:
        raise NumericalOverflowError(
            f"the optimal value exceeds the float64 range (≈1.8e308) at t={bp.overflow_at} of T={problem.horizon}: "
            "the cost grows without bound over this horizon (an unstabilisable mode, or huge A, B); "
            "shorten the horizon or rescale the state"
        )
    if not bp.ok:  # pragma: no cover - validated problems always have PD Quu
        raise SolverError(f"backward pass failed at t={bp.failed_at}: Quu not positive definite")
    return LQSolution.from_backward(bp)


def _check_gains(problem: LQProblem, K: ArrayLike, k: ArrayLike | None) -> FloatArray:
    T, n, m = problem.horizon, problem.n, problem.m
    K_arr = as_finite_array("K", K, ndim=(2, 3))
    if K_arr.ndim == 2:
        K_arr = np.broadcast_to(K_arr, (T, *K_arr.shape))
    if K_arr.shape != (T, m, n):
        raise InvalidArgumentError("K", f"expected shape ({m}, {n}) or ({T}, {m}, {n}), got {K_arr.shape}")
    k_arr = np.zeros((T, m)) if k is None else as_finite_array("k", k, ndim=(1, 2))
    if k_arr.ndim == 1:
        k_arr = np.broadcast_to(k_arr, (T, *k_arr.shape))
    if k_arr.shape != (T, m):
        raise InvalidArgumentError("k", f"expected shape ({m},) or ({T}, {m}), got {k_arr.shape}")
    gains = np.empty((T, m, n + 1))
    gains[:, :, :n] = K_arr
    gains[:, :, n] = k_arr
    return gains


def evaluate_linear_policy(problem: LQProblem, K: ArrayLike, k: ArrayLike | None = None) -> LQSolution:
    """Exact value of ANY linear-affine policy ``u_t = K_t x_t + k_t`` on ``problem``.

    The same backward pass with the gains fixed: (2.7.15)–(2.7.17) hold for any ``K, k``, and the trace
    term (2.5.8) adds the noise. ``K`` may be ``(m, n)`` (stationary) or ``(T, m, n)``; ``k`` likewise
    ``(m,)`` or ``(T, m)``.
    The returned ``K, k`` are the ones evaluated. A destabilising policy whose value passes 1.8e308 gets
    ``±inf`` value entries (never ``NaN``) and its exact values in block floating point
    (:attr:`LQSolution.scaled`), so :func:`expected_cost` is ``+inf`` for it.

    Raises
    ------
    NumericalOverflowError
        When one Riccati step overflows even with a normalised value (entries of ``A, B, K`` ≳ 1e150).
    InvalidArgumentError
        Naming ``horizon``, when the per-step values would exceed :data:`lqr_gym.validation.MAX_ALLOCATION_BYTES`.
    """
    problem = _check_problem(problem)
    _check_solution_size(problem, gains=True)
    gains = _check_gains(problem, K, k)
    bp = backward_pass(
        *_problem_arrays(problem),
        problem.noise_cov,
        problem.Qf,
        problem.gf,
        problem.constf,
        gains=gains,
        time_invariant=problem.time_invariant,  # one packed stage reused at every t; the gains still vary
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
    of (2.5.8) are already in ``W₀``. Analytic — nothing is simulated. ``x0_cov`` is symmetrised (``xᵀSx``
    only sees its symmetric part) and must be PSD. ``+inf`` for a policy whose cost passes the float64 range
    (a destabilising policy over a long horizon); never ``NaN``.

    Raises
    ------
    InvalidArgumentError
        ``x0_mean``/``x0_cov`` of the wrong shape, non-finite or (``x0_cov``) not PSD; a ``solution`` whose
        sizes do not match ``problem``.
    """
    problem = _check_problem(problem)
    if not isinstance(solution, LQSolution):
        raise ArgumentTypeError("solution", f"expected an LQSolution, got {type(solution).__name__}")
    n = problem.n
    if solution.V.shape[1:] != (n, n) or solution.V.shape[0] < 1:
        raise InvalidArgumentError(
            "solution", f"has state dimension {solution.V.shape[-1]} but the problem has n={n}"
        )
    if x0_mean is None:
        mu = problem.x0_mean
    else:
        mu = as_finite_array("x0_mean", x0_mean, ndim=1)
        if mu.shape != (n,):
            raise InvalidArgumentError("x0_mean", f"expected shape ({n},), got {mu.shape}")
    if x0_cov is None:
        S = problem.x0_cov
    else:
        S = as_finite_array("x0_cov", x0_cov, ndim=2)
        if S.shape != (n, n):
            raise InvalidArgumentError("x0_cov", f"expected shape ({n}, {n}), got {S.shape}")
        S = symmetric_part(S)
        check_psd("x0_cov", S)
    if solution.scaled is not None:
        moment = np.empty((n + 1, n + 1))  # E[x̃x̃ᵀ] of x̃ = [x; 1]
        moment[:n, :n] = S + np.outer(mu, mu)
        moment[:n, n] = mu
        moment[n, :n] = mu
        moment[n, n] = 1.0
        return solution.scaled.expectation(0, moment)
    V0, G0, W0 = solution.V[0], solution.G[0], solution.W[0]
    with np.errstate(over="ignore", invalid="ignore"):
        value = float(0.5 * mu @ V0 @ mu + 0.5 * np.vdot(V0, S) + G0 @ mu + W0)
    if math.isnan(value):
        raise NumericalOverflowError("solution: its value entries are not finite, so E[J_0] is undefined")
    return value


# --------------------------------------------------------------------------- infinite horizon
def _system_arrays(A: ArrayLike, B: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """``A (n, n)``, ``B (n, m)`` validated as :meth:`LQProblem.create` does (finite, square, matching)."""
    A_arr = as_finite_array("A", A, ndim=2)
    if A_arr.shape[0] != A_arr.shape[1] or A_arr.shape[0] < 1:
        raise InvalidArgumentError("A", f"must be square with n >= 1, got shape {A_arr.shape}")
    B_arr = as_finite_array("B", B, ndim=2)
    n = A_arr.shape[0]
    if B_arr.shape[0] != n or B_arr.shape[1] < 1:
        raise InvalidArgumentError("B", f"expected shape ({n}, m) with m >= 1 to match A, got {B_arr.shape}")
    return A_arr, B_arr


def _weight_arrays(n: int, m: int, Q: ArrayLike, R: ArrayLike, P: ArrayLike | None,
                   *, check_definiteness: bool = True) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Cost weights validated as :meth:`LQProblem.create` does: ``Q`` symmetrised and PSD, ``R`` symmetrised
    and positive definite, the joint ``[[Q, P], [Pᵀ, R]]`` PSD. ``R`` singular is refused: the Riccati
    equation (2.2.15) inverts ``R + BᵀVB`` and the methods here reduce by ``R⁻¹``."""
    Q_arr = as_finite_array("Q", Q, ndim=2)
    if Q_arr.shape != (n, n):
        raise InvalidArgumentError("Q", f"expected shape ({n}, {n}), got {Q_arr.shape}")
    R_arr = as_finite_array("R", R, ndim=2)
    if R_arr.shape != (m, m):
        raise InvalidArgumentError("R", f"expected shape ({m}, {m}), got {R_arr.shape}")
    Q_arr = symmetric_part(Q_arr)
    R_arr = symmetric_part(R_arr)
    if check_definiteness:
        check_psd("Q", Q_arr)
        check_positive_definite("R", R_arr)
    if P is None:
        P_arr = np.zeros((n, m))
    else:
        P_arr = as_finite_array("P", P, ndim=2)
        if P_arr.shape != (n, m):
            raise InvalidArgumentError("P", f"expected shape ({n}, {m}), got {P_arr.shape}")
        if check_definiteness and np.any(P_arr):
            check_psd("P", np.block([[Q_arr, P_arr], [P_arr.T, R_arr]]))
    return Q_arr, R_arr, P_arr


def check_stabilisable(A: ArrayLike, B: ArrayLike, *, argument: str = "A, B") -> None:
    """PBH test: raise :class:`NotStabilisableError` naming the first mode ``B`` cannot reach.

    ``(A, B)`` is stabilisable iff ``rank [A − λI, B] = n`` for every eigenvalue ``|λ| >= 1``
    (Hautus); equivalently no left eigenvector ``w`` (``wᵀA = λwᵀ``) of an unstable mode has ``wᵀB = 0``.

    The rank test is scale-aware: ``B`` is first scaled to the norm of ``A`` (the rank does not depend on
    the scale of ``B``), and the smallest singular value of the pencil is compared with ``1e-9`` times
    its largest. So the verdict is the same for ``(sA, tB)`` at any scales ``s, t > 0`` with ``|λ|`` ≥ 1
    preserved — ``A = [[1e100]], B = [[1]]`` is stabilisable.
    """
    A_arr, B_arr = _system_arrays(A, B)
    n = A_arr.shape[0]
    eigvals = np.linalg.eigvals(A_arr)
    a = float(np.linalg.norm(A_arr))
    b = float(np.linalg.norm(B_arr))
    Bn = B_arr / b * a if b > 0.0 else B_arr
    lam: complex
    for lam in eigvals:
        if abs(lam) < 1.0 - 1e-12:
            continue
        pencil = np.hstack([A_arr - lam * np.eye(n), Bn])
        U, sv, _ = np.linalg.svd(pencil)
        if sv[-1] <= 1e-9 * sv[0] or b == 0.0:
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


def _pow2_scale(*arrays: FloatArray) -> float:
    """A power of two ``2^-e`` bringing the largest entry of ``arrays`` to ``[½, 1)`` (exact scaling)."""
    top = max(float(np.abs(x).max()) if x.size else 0.0 for x in arrays)
    if not 0.0 < top < math.inf:
        return 1.0
    return math.ldexp(1.0, -math.frexp(top)[1])


def dare_residual(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, V: ArrayLike,
                  P: ArrayLike | None = None) -> float:
    """Relative residual ``‖V − (Q + AᵀVA − (AᵀVB + P)(R + BᵀVB)⁻¹(BᵀVA + Pᵀ))‖_F / ‖V‖_F`` of (2.2.15).

    Inputs are validated as for :func:`solve_dare` (``Q``, ``R`` symmetrised). Computed on ``(Q, R, P, V)``
    scaled jointly by a power of two (the residual is invariant under that scaling), so it neither
    overflows nor underflows at extreme weights; ``+inf`` if it is not finite.
    """
    A_arr, B_arr = _system_arrays(A, B)
    n, m = B_arr.shape
    Q_arr, R_arr, P_arr = _weight_arrays(n, m, Q, R, P)
    V_arr = as_finite_array("V", V, ndim=2)
    if V_arr.shape != (n, n):
        raise InvalidArgumentError("V", f"expected shape ({n}, {n}), got {V_arr.shape}")
    s = _pow2_scale(Q_arr, R_arr, P_arr, V_arr)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        try:
            return _riccati_residual(A_arr, B_arr, s * Q_arr, s * R_arr, s * P_arr, s * V_arr)[2]
        except (ValueError, np.linalg.LinAlgError):
            return math.inf
def _reduce_cross_term(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray,
                       P: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Remove the cross term: ``u = v − R⁻¹Pᵀx`` turns (A, Q, P) into (A − BR⁻¹Pᵀ, Q − PR⁻¹Pᵀ, 0)."""
    if not np.any(P):
        return A, Q, B.dot(_dgesv(R, B.T)[2])
    RiPt = _dgesv(R, P.T)[2]
    return A - B.dot(RiPt), Q - P.dot(RiPt), B.dot(_dgesv(R, B.T)[2])


def _inside_unit_circle(alphar: float, alphai: float, beta: float) -> bool:
    return alphar * alphar + alphai * alphai < beta * beta


def _dare_schur(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray,
                P: FloatArray) -> tuple[FloatArray, int] | None:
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
    # solve_dare accepts only THE stabilising solution, accurately (residual, certified closed loop): the
    # DARE also has non-stabilising solutions (e.g. when a mode is unreachable), and QZ can lose digits.
    return (0.5 * scale) * (Vt + Vt.T), 1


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
                if not np.isfinite(Hk).all():
                    raise _Overflow
                return None
    return None


def _dare_value_iteration(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray,
                          tol: float, max_iter: int) -> tuple[FloatArray, int]:
    """Apply (2.2.14) from ``V = Q`` until the relative change is below ``tol`` (2.2.15).

    Each iteration is one :func:`lqr_step` of the time-invariant problem (no affine terms): the Riccati step
    (2.2.14) is the backward pass's step (2.7.15)–(2.7.24) on the homogeneous packing.
    """
    n, m = B.shape
    M = _homogeneous_dynamics(A[None], B[None], np.zeros((1, n)))[0]
    C = _homogeneous_cost(Q[None], P[None], R[None], np.zeros((1, n)), np.zeros((1, m)), np.zeros(1))[0]
    Vh = np.zeros((n + 1, n + 1))
    Vh[:n, :n] = Q
    V = Q
    delta = np.inf
    with _engine_scope(_compiled_engine(None)):
        for it in range(1, max_iter + 1):
            K, Vh_next, _ = lqr_step(0, Vh, M, C)
            if K is None:
                raise SolverError("R + BᵀVB is not positive definite: V is not a PSD value matrix")
            V_next = Vh_next[:n, :n]
            delta = np.abs(V_next - V).max()
            V, Vh = V_next, Vh_next
            if not np.isfinite(delta):
                break
            if delta <= tol * max(np.abs(V).max(), 1e-300):
                return np.ascontiguousarray(V), it
    raise ConvergenceError(
        f"value iteration did not reach the DARE fixed point (2.2.15) in max_iter={max_iter} iterations "
        f"(last relative change {delta / max(np.abs(V).max(), 1e-300):.3g} > tol={tol:g})"
    )


DareMethod = Literal["auto", "schur", "doubling", "value_iteration", "scipy"]


class _Overflow(Exception):
    """Internal: a DARE method met entries beyond the float64 range."""


def _riccati_residual(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray,
                      V: FloatArray) -> tuple[FloatArray, FloatArray, float]:
    """``(K, F(V), ‖F(V)‖_F/‖V‖_F)``: the policy of ``V`` (2.7.24) and the DARE residual (2.2.15)
    ``F(V) = Q + AᵀVA − Sᵀ(R + BᵀVB)⁻¹S − V``, ``S = BᵀVA + Pᵀ`` — the measure of :func:`dare_residual`,
    computed with the norms taken on ``/max|V|`` (no overflow of the squares)."""
    K, Quu = stationary_gain(A, B, R, P, V)
    F = Q + A.T.dot(V.dot(A)) - K.T.dot(Quu.dot(K)) - V
    F = 0.5 * (F + F.T)
    top = max(float(np.abs(V).max()), 1e-300)
    with np.errstate(invalid="ignore", over="ignore"):
        rel_res = float(np.linalg.norm(F / top)) / max(float(np.linalg.norm(V / top)), 1e-300)
    return K, F, rel_res if math.isfinite(rel_res) else math.inf


def _newton_refine(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P: FloatArray,
                   V: FloatArray, target: float, steps: int = 4, *,
                   start: tuple[FloatArray, FloatArray, float] | None = None) -> tuple[FloatArray, float]:
    """Newton–Kleinman refinement (Hewer 1971) of an approximate stabilising solution ``V`` of (2.2.15).

    Each step solves the Stein equation ``X − A_clᵀ X A_cl = F(V)`` of the closed loop of ``V`` (the
    derivative of the DARE is ``X ↦ A_clᵀXA_cl − X``) and sets ``V ← V + X``: Newton's method on the
    residual, quadratically convergent from a stabilising start. Stops at ``target``; returns the best
    iterate seen (a step that does not lower the residual is not taken) and its relative residual.
    ``start`` is ``_riccati_residual(..., V)`` when the caller has it and has certified that its ``K``
    stabilises (then neither is recomputed for the first step).
    """
    K, F, r = start if start is not None else _riccati_residual(A, B, Q, R, P, V)
    certified = start is not None
    for _ in range(steps):
        if r <= target:
            break
        Acl = A + B.dot(K)
        if not certified and not _is_schur_stable(Acl):
            break
        certified = False
        try:
            with warnings.catch_warnings():
                import scipy.linalg

                warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
                X = scipy.linalg.solve_discrete_lyapunov(Acl.T, F)
        except (np.linalg.LinAlgError, ValueError):
            break
        V_new = V + 0.5 * (X + X.T)
        if not np.isfinite(V_new).all():
            break
        K_new, F_new, r_new = _riccati_residual(A, B, Q, R, P, V_new)
        if not r_new < r:
            break
        V, K, F, r = V_new, K_new, F_new, r_new
    return V, r


_DARE_TARGET = 1e-10
"""Relative residual (:func:`dare_residual`) an accepted DARE solution must reach (issue #10)."""
_DARE_AIM = 1e-12
"""Residual above which an answer is refined by Newton steps (a margin below the target)."""
_COMPILED_DARE_MAX_N = 40
"""Largest state dimension for the compiled doubling path; above it BLAS-based NumPy is faster."""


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

    Inputs are validated as :meth:`LQProblem.create` does: shapes, finiteness, ``Q`` symmetrised (``xᵀQx``
    only sees ``(Q + Qᵀ)/2``) and PSD, ``R`` symmetrised and positive definite (a singular ``R`` is
    refused), ``[[Q, P], [Pᵀ, R]]`` PSD. The weights are scaled jointly by a power of two before solving
    (exact), so ``V(sQ, sR, sP) = s·V(Q, R, P)`` at every scale.

    Every answer is checked: finite, stabilising (certified closed loop) and with relative residual
    ``max|Res| / max|V| <= 1e-10``. An answer that misses the residual is refined by Newton–Kleinman steps
    (:func:`_newton_refine`) and, failing that, the other method is tried — badly scaled weights
    (``Q·s, R/s``), near-uncontrollable ``B`` and lightly damped modes are where this matters.

    Parameters
    ----------
    method
        ``"schur"`` (direct: generalised Schur method), ``"doubling"`` (structure-preserving doubling,
        quadratic convergence), ``"value_iteration"`` (the notes' fixed-point iteration of (2.2.14), with
        ``tol`` and ``max_iter``), ``"scipy"`` (``scipy.linalg.solve_discrete_are``, as a reference), or
        ``"auto"`` (default: ``"doubling"``, the fastest here at every size — ``scripts/bench_core.py`` —
        falling back to ``"schur"`` when ``(Q, A)`` is not detectable).
    tol, max_iter
        Tolerance (> 0) and iteration cap (>= 1) of the iterative methods (defaults 100 doublings,
        100000 VI steps).

    Returns
    -------
    (V, iterations)

    Raises
    ------
    InvalidArgumentError, ArgumentTypeError
        Bad input, named.
    NotStabilisableError
        When no stabilising solution exists because a mode ``|λ| >= 1`` cannot be reached by ``B``: the
        PBH test (:func:`check_stabilisable`) names it. Run only when the fast path fails, so a
        stabilisable system pays nothing for it.
    NumericalOverflowError
        When the solution's entries are beyond the float64 range (e.g. ``A = [[1e200]]``: ``V ≈ 1e400``).
    SolverError
        When the system is stabilisable but no stabilising solution exists (an unobservable mode on the
        unit circle), or no method reaches the residual.
    """
    A_arr, B_arr = _system_arrays(A, B)
    n, m = B_arr.shape
    if (method in ("auto", "doubling") and n <= _COMPILED_DARE_MAX_N and type(tol) is float and 0.0 < tol < 1.0
            and (max_iter is None or (type(max_iter) is int and max_iter >= 1))):
        if _compiled_engine(None):
            # the certified compiled path (symmetrisation, scaling and definiteness checks included); anything
            # it cannot certify goes on to the general path, which decides, refines or names the problem
            Q_f = as_finite_array("Q", Q, ndim=2)
            R_f = as_finite_array("R", R, ndim=2)
            P_f = np.zeros((n, m)) if P is None else as_finite_array("P", P, ndim=2)
            if Q_f.shape == (n, n) and R_f.shape == (m, m) and P_f.shape == (n, m):
                V_fast = np.empty((n, n))
                it_fast = _rk.dare(A_arr, B_arr, Q_f, R_f, P_f, tol, max_iter or 100, _DARE_AIM, V_fast)
                if it_fast > 0 and np.isfinite(V_fast).all():
                    return V_fast, int(it_fast)
    return _solve_dare_general(A_arr, B_arr, Q, R, P, method, tol, max_iter)


def _solve_dare_general(A_arr: FloatArray, B_arr: FloatArray, Q: ArrayLike, R: ArrayLike, P: ArrayLike | None,
                        method: DareMethod, tol: float, max_iter: int | None) -> tuple[FloatArray, int]:
    """:func:`solve_dare` past its compiled fast path: validation, doubling / Schur / scipy, checks, refinement."""
    n, m = B_arr.shape
    Q_in, R_in, P_in = _weight_arrays(n, m, Q, R, P)
    if isinstance(tol, bool) or not isinstance(tol, (int, float, np.floating, np.integer)):
        raise ArgumentTypeError("tol", f"expected a real number, got {tol!r}")
    if not 0.0 < float(tol) < 1.0:
        raise InvalidArgumentError("tol", f"must be in (0, 1), got {tol}")
    if max_iter is not None:
        max_iter = as_int("max_iter", max_iter, minimum=1)
    if method not in ("auto", "schur", "doubling", "value_iteration", "scipy"):
        raise InvalidArgumentError(
            "method", f"must be 'auto', 'schur', 'doubling', 'value_iteration' or 'scipy', got {method!r}"
        )
    s = _pow2_scale(Q_in, R_in, P_in)  # exact: (2.2.15) is homogeneous in (Q, R, P, V)
    Q_arr, R_arr, P_arr = s * Q_in, s * R_in, s * P_in
    tol = float(tol)
    target = max(_DARE_TARGET, tol)
    overflow = False

    def attempt(name: str) -> tuple[FloatArray, int, float] | None:
        """Run one method; ``(V, iterations, residual)`` for a finite stabilising answer, else ``None``."""
        nonlocal overflow
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                if name == "schur":
                    out = _dare_schur(A_arr, B_arr, Q_arr, R_arr, P_arr)
                elif name == "doubling":
                    out = _dare_doubling(A_arr, B_arr, Q_arr, R_arr, P_arr, tol, max_iter or 100)
                elif name == "value_iteration":
                    out = _dare_value_iteration(A_arr, B_arr, Q_arr, R_arr, P_arr, tol, max_iter or 100_000)
                else:
                    try:
                        import scipy.linalg

                        out = scipy.linalg.solve_discrete_are(A_arr, B_arr, Q_arr, R_arr, s=P_arr), 0
                    except (np.linalg.LinAlgError, ValueError):
                        out = None
        except _Overflow:
            overflow = True
            return None
        if out is None:
            return None
        V, it = out
        if not np.isfinite(V).all():
            overflow = True
            return None
        V = 0.5 * (V + V.T)
        with np.errstate(over="ignore", invalid="ignore"):
            try:
                K, F, r = _riccati_residual(A_arr, B_arr, Q_arr, R_arr, P_arr, V)
            except ValueError:
                return None
            if not np.isfinite(K).all():
                overflow = True
                return None
            if not _is_schur_stable(A_arr + B_arr.dot(K)):
                return None
            if r > _DARE_AIM:
                V, r = _newton_refine(A_arr, B_arr, Q_arr, R_arr, P_arr, V, _DARE_AIM, start=(K, F, r))
        return V, it, r

    if method in ("value_iteration", "scipy"):
        check_stabilisable(A_arr, B_arr)  # otherwise the iteration diverges: say why before iterating
    primary = "doubling" if method == "auto" else method
    # Doubling needs (Q, A) detectable and QZ may be inaccurate on an ill-conditioned pencil: each is the
    # other's second opinion; scipy's (balanced) Schur solver is the last. The first answer that reaches
    # the residual target is taken, else the most accurate one, with a warning.
    order = {"doubling": ("doubling", "schur", "scipy"), "schur": ("schur", "doubling", "scipy"),
             "value_iteration": ("value_iteration",), "scipy": ("scipy",)}[primary]
    best: tuple[FloatArray, int, float] | None = None
    for name in order:
        got = attempt(name)
        if got is not None and (best is None or got[2] < best[2]):
            best = got
        if best is not None and best[2] <= target:
            break
    if best is None:
        check_stabilisable(A_arr, B_arr)
        if overflow:
            raise NumericalOverflowError(
                "the stabilising DARE solution has entries beyond the float64 range (≈1.8e308): A is too "
                "large for the weights; rescale the state"
            )
        if method == "value_iteration":
            raise SolverError(
                "value iteration (2.2.14) converged to a fixed point of (2.2.15) whose policy does not "
                "stabilise the system: Q does not see an unstable mode ((Q, A) is not detectable), so the "
                "iteration from V = Q never leaves it; use method='schur' for the stabilising solution"
            )
        raise SolverError(
            f"no stabilising DARE solution (method={method!r}) although (A, B) is stabilisable: a mode of "
            "(Q, A) on the unit circle is unobservable, or the problem is too ill-conditioned"
        )
    V, it, r = best
    if r > target:
        warnings.warn(
            f"solve_dare: the best stabilising solution found has relative residual {r:.2g} > {target:g} "
            "(doubling, Schur and scipy, each refined by Newton steps): the DARE is ill-conditioned here "
            "(e.g. an unstable mode B barely reaches); treat V with care",
            NumericalAccuracyWarning,
            stacklevel=3,
        )
    V = V / s
    if not np.isfinite(V).all():
        raise NumericalOverflowError("the stabilising DARE solution V exceeds the float64 range (≈1.8e308)")
    return V, it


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
    problem = _check_problem(problem)
    if not problem.time_invariant:
        raise InvalidArgumentError(
            "problem", "an infinite-horizon solve needs a time-invariant problem (A, B, Q, R constant in t)"
        )
    A, B, c = problem.A[0], problem.B[0], problem.c[0]
    Q, P, R = problem.Q[0], problem.P[0], problem.R[0]
    gx, gu = problem.gx[0], problem.gu[0]
    V, it = solve_dare(A, B, Q, R, P, method=method, tol=tol, max_iter=max_iter)
    K, Quu = stationary_gain(A, B, R, P, V)
    Acl = A + B.dot(K)
    n = problem.n
    G = _dgesv(np.eye(n) - Acl.T, gx + K.T.dot(gu) + Acl.T.dot(V.dot(c)))[2]
    k_col = lqr_gain(Quu, (gu + B.T.dot(V.dot(c) + G))[:, None])
    assert k_col is not None  # Quu is PD: stationary_gain checked it
    k = k_col[:, 0]
    # Average cost per step: one step of (2.7.17) plus the noise trace, at the fixed point.
    # With x_ss the stationary mean, the per-step cost equals the value increment W_t − W_{t+1}.
    x_next_free = c + B @ k
    avg = (
        0.5 * k @ R @ k + gu @ k + problem.const[0]
        + 0.5 * x_next_free @ V @ x_next_free + G @ x_next_free
        + 0.5 * float(np.vdot(V, problem.noise_cov[0]))
    )
    if not (np.isfinite(K).all() and np.isfinite(G).all() and np.isfinite(k).all() and np.isfinite(avg)):
        raise NumericalOverflowError(
            "the stationary policy or its average cost exceeds the float64 range (≈1.8e308): A, c or the "
            "weights are too large; rescale the state"
        )
    return StationaryLQR(K=K, k=k, V=V, G=G, average_cost=float(avg), iterations=it, method=method)
