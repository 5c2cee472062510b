"""Iterative LQR (notes §2.4) and differential dynamic programming (notes §2.5) on the one backward pass.

Each iteration linearises the dynamics and quadratises the cost about the nominal trajectory
``(x̄_t, ū_t)`` (notes §2.4 steps 2–3), solves the resulting LQ problem in the deviation coordinates of
the appendix, ``z_t = x_t − x̄_t``, ``v_t = u_t − ū_t`` (``z_{t+1} = A_t z_t + B_t v_t``, so the offset
``c_t = 0``, with the cost's gradients and Hessians at the nominal — the general recursion
(2.7.15)–(2.7.24)), and simulates the true model under the new closed-loop policy (step 5)::

    u_t = ū_t + α k_t + K_t (x_t − x̄_t).

Every backward pass is :func:`lqr_gym.solvers.backward_pass`, used through its hooks:

* ``control_solver`` — control limits by a box-constrained QP at every step (Tassa, Mansard & Todorov
  2014; :mod:`lqr_gym.boxqp`), with the clamped dimensions' feedback rows zeroed; also the control
  variant of the regularisation (``Q_uu + μI``);
* ``mu`` — the Levenberg–Marquardt state regularisation ``V_{t+1} + μI`` of Tassa, Erez & Todorov (2012),
  with their schedule for ``μ`` (:func:`increase_mu`, :func:`decrease_mu`);
* ``hessian_correction`` — DDP's second-order dynamics terms ``Σ_i (V'_x)_i ∇²f_i`` (notes §2.5).

The step size ``α`` comes from a backtracking line search accepted on the ratio ``z`` of actual to
expected improvement (Tassa, Erez & Todorov 2012), the expected one being
``−(α ΔJ₁ + ½ α² ΔJ₂)`` from the backward pass. The candidate steps ``α ∈ {1, 0.5, ...}`` are
simulated *together* in one batched rollout (the sequential loop over time costs the same for one or
eleven candidates) and the largest acceptable ``α`` is taken — the result of a sequential backtracking
search. A rollout that produces NaN/inf costs ``+∞`` and is rejected; when no step is acceptable ``μ`` is
raised and the backward pass repeated.

Also here: the notes' fixes for indefinite cost Hessians (PSD projection or diagonal regularisation) and
their trust-region *state and control damping* (penalising deviation from the previous trajectory),
stopping rules (relative cost change, gradient norm, iteration cap), a per-iteration log, and the
initial-guess strategy (:func:`initial_control_sequences`, :func:`solve_multistart`) that the swing-up
benchmark needs to reach the reference optimum instead of a stall.

References
----------
Y. Tassa, T. Erez, E. Todorov, "Synthesis and stabilization of complex behaviors through online trajectory
optimization", IROS 2012 (notes [1]). Y. Tassa, N. Mansard, E. Todorov, "Control-limited differential
dynamic programming", ICRA 2014. D. H. Jacobson, D. Q. Mayne, *Differential Dynamic Programming*, 1970.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqr_gym import fast_ilqr
from lqr_gym.boxqp import control_solver as make_control_solver
from lqr_gym.costs import Cost, LQCost, QuadraticCost
from lqr_gym.dynamics.affine import AffineModel
from lqr_gym.dynamics.base import DynamicsModel
from lqr_gym.dynamics.kernels import model_step
from lqr_gym.dynamics.rollout import simulate
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError, LQRGymError
from lqr_gym.problems import LQProblem
from lqr_gym.solvers import BackwardPass, backward_pass
from lqr_gym.validation import as_finite_array, as_int, control_bounds

__all__ = [
    "HessianFix",
    "ILQROptions",
    "ILQRResult",
    "IterationLog",
    "LQApproximation",
    "Regularization",
    "closed_loop_rollout",
    "ddp",
    "decrease_mu",
    "diagonal_regularization",
    "expected_improvement",
    "float_step",
    "gradient_norm",
    "ilqr",
    "increase_mu",
    "initial_control_sequences",
    "line_search",
    "linearize_dynamics",
    "linearized_problem",
    "lq_approximation",
    "lq_backward_pass",
    "lq_model_and_cost",
    "policy_rollout",
    "psd_projection",
    "quadratize_cost",
    "second_order_dynamics",
    "solve_multistart",
    "trajectory_cost",
]

FloatArray = NDArray[np.float64]
Regularization = Literal["state", "control"]
HessianFix = Literal["project", "diagonal", "none"]
_DEFAULT_ALPHAS: tuple[float, ...] = tuple(float(a) for a in 10.0 ** np.linspace(0.0, -3.0, 11))


# --------------------------------------------------------------------------- options and results
@dataclass(frozen=True)
class ILQROptions:
    """Settings of :func:`ilqr` / :func:`ddp` (defaults follow Tassa, Erez & Todorov 2012).

    Attributes
    ----------
    max_iter
        Iteration cap (line searches).
    tol_rel
        Stop when an accepted step changes the cost by less than ``tol_rel · |J|``.
    tol_grad
        Stop when :func:`gradient_norm` (Tassa's ``mean_t max_i |k_t,i| / (|ū_t,i| + 1)``) is below it.
    mu_init, mu_min, mu_max, delta0
        Levenberg–Marquardt schedule: ``μ`` starts at ``mu_init``; on failure
        ``Δ ← max(Δ₀, Δ·Δ₀)``, ``μ ← max(μ_min, μ·Δ)``; on success ``Δ ← min(1/Δ₀, Δ/Δ₀)``,
        ``μ ← μ·Δ`` (0 once below ``μ_min``). Above ``mu_max`` the solver gives up.
    regularization
        ``"state"`` (``V_{t+1} + μI`` inside the backward pass — the paper's recommendation, gains stay
        meaningful as ``μ`` grows) or ``"control"`` (``Q_uu + μI``, the classic Levenberg–Marquardt).
    hessian_fix
        What to do with indefinite stage-cost Hessians ``[[l_xx, l_xu], [l_ux, l_uu]]`` (notes §2.4,
        "Issues with iLQR"): ``"project"`` onto the PSD cone (negative eigenvalues set to 0),
        ``"diagonal"`` (add ``λI`` until the smallest eigenvalue is ``hessian_eps``) or ``"none"``.
        :class:`~lqr_gym.costs.QuadraticCost` Hessians are constant and PSD, so they are left alone.
    hessian_eps
        Target smallest eigenvalue of ``"diagonal"``.
    alphas
        Candidate step sizes, largest first (default ``10^linspace(0, −3, 11)``).
    c1, c2
        Accept a step when ``c1 ≤ z ≤ c2`` with ``z`` = actual / expected improvement.
    state_damping, control_damping
        The notes' trust region: ``ρ_x/2 ‖x − x̄‖² + ρ_u/2 ‖u − ū‖²`` added to the LQ model each
        iteration (penalising deviation from the previous trajectory).
    second_order
        Use DDP's second-order dynamics terms (:func:`ddp` sets this).
    verbose
        Print one line per iteration.
    """

    max_iter: int = 200
    tol_rel: float = 1e-9
    tol_grad: float = 1e-7
    mu_init: float = 0.0
    mu_min: float = 1e-6
    mu_max: float = 1e10
    delta0: float = 2.0
    regularization: Regularization = "state"
    hessian_fix: HessianFix = "project"
    hessian_eps: float = 1e-8
    alphas: tuple[float, ...] = _DEFAULT_ALPHAS
    c1: float = 1e-4
    c2: float = math.inf
    state_damping: float = 0.0
    control_damping: float = 0.0
    second_order: bool = False
    verbose: bool = False

    def __post_init__(self) -> None:
        as_int("max_iter", self.max_iter, minimum=0)
        for name in ("tol_rel", "tol_grad", "mu_init", "mu_min", "hessian_eps", "state_damping",
                     "control_damping"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise ArgumentTypeError(name, f"expected a real number, got {value!r}")
            if not (math.isfinite(value) and value >= 0.0):
                raise InvalidArgumentError(name, f"must be finite and >= 0, got {value}")
        if not (self.mu_max > self.mu_min):
            raise InvalidArgumentError("mu_max", f"must exceed mu_min={self.mu_min}, got {self.mu_max}")
        if not (self.delta0 > 1.0 and math.isfinite(self.delta0)):
            raise InvalidArgumentError("delta0", f"must be a finite factor > 1, got {self.delta0}")
        if self.regularization not in ("state", "control"):
            raise InvalidArgumentError(
                "regularization", f"must be 'state' or 'control', got {self.regularization!r}"
            )
        if self.hessian_fix not in ("project", "diagonal", "none"):
            raise InvalidArgumentError(
                "hessian_fix", f"must be 'project', 'diagonal' or 'none', got {self.hessian_fix!r}"
            )
        alphas = tuple(float(a) for a in self.alphas)
        if not alphas or any(not (0.0 < a <= 1.0) for a in alphas):
            raise InvalidArgumentError("alphas", f"need step sizes in (0, 1], got {self.alphas!r}")
        object.__setattr__(self, "alphas", tuple(sorted(alphas, reverse=True)))
        if not (self.c1 < self.c2):
            raise InvalidArgumentError("c1, c2", f"need c1 < c2, got {self.c1}, {self.c2}")


@dataclass(frozen=True)
class IterationLog:
    """One iteration of :func:`ilqr`.

    Attributes
    ----------
    iteration
        0-based index.
    cost
        Cost of the nominal *after* the iteration.
    expected, actual
        Predicted ``−(αΔJ₁ + ½α²ΔJ₂)`` and realised ``J_old − J_new`` improvement of the chosen step
        (``nan`` when no step was accepted).
    ratio
        ``actual / expected``.
    mu
        Regularisation used by the accepted backward pass.
    alpha
        Accepted step size (``0`` if none).
    accepted
        Whether the nominal moved.
    backward_failures
        Backward passes that failed (non-PD ``Q_uu``) before one succeeded in this iteration.
    grad_norm
        :func:`gradient_norm` of the backward pass.
    time
        Seconds since the solve started, at the end of the iteration.
    """

    iteration: int
    cost: float
    expected: float
    actual: float
    ratio: float
    mu: float
    alpha: float
    accepted: bool
    backward_failures: int
    grad_norm: float
    time: float

    def as_dict(self) -> dict[str, Any]:
        """Plain-JSON-friendly dict."""
        return asdict(self)


@dataclass(frozen=True)
class ILQRResult:
    """Locally optimal trajectory and its time-varying affine feedback law.

    The policy around the nominal is ``u_t = U_t + k_t + K_t (x_t − X_t)`` (``k_t ≈ 0`` at convergence;
    ``K_t`` rows of controls saturated at a bound are zero). The cost is a *local* optimum: iLQR/DDP are
    Newton-type descent methods on a non-convex problem.

    Attributes
    ----------
    X, U
        ``(T+1, n)`` states and ``(T, m)`` controls of the nominal trajectory (a true model rollout).
    K, k
        ``(T, m, n)`` feedback and ``(T, m)`` feedforward of the final backward pass about ``(X, U)``.
    cost
        Total cost of ``(X, U)``.
    converged
        Whether a stopping tolerance (not the cap or ``mu_max``) ended the solve.
    reason
        ``"tol_rel"``, ``"tol_grad"``, ``"max_iter"`` or ``"mu_max"``.
    iterations
        Number of iterations (line searches) performed.
    log
        One :class:`IterationLog` per iteration.
    initial_cost
        Cost of the initial guess.
    solve_time
        Wall-clock seconds.
    start
        Label of the initial guess this result came from (see :func:`solve_multistart`).
    """

    X: FloatArray
    U: FloatArray
    K: FloatArray
    k: FloatArray
    cost: float
    converged: bool
    reason: str
    iterations: int
    log: tuple[IterationLog, ...]
    initial_cost: float
    solve_time: float
    start: str = "given"
    costs: tuple[float, ...] = field(default=())

    @property
    def horizon(self) -> int:
        """Number of stages ``T``."""
        return int(self.U.shape[0])

    def policy(self, t: int, x: ArrayLike) -> FloatArray:
        """``U_t + k_t + K_t (x − X_t)`` (no clipping)."""
        dx = np.asarray(x, dtype=np.float64) - self.X[t]
        return np.asarray(self.U[t] + self.k[t] + dx @ self.K[t].T)


# --------------------------------------------------------------------------- pieces named after the math
def linearize_dynamics(model: DynamicsModel, X: FloatArray, U: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``A_t = ∂f/∂x``, ``B_t = ∂f/∂u`` at ``(x̄_t, ū_t)`` for all ``t`` at once (notes §2.4, step 2).

    Raises :class:`InvalidArgumentError` (naming ``model``) if the model returns NaN/inf Jacobians.
    """
    A, B = model.jacobians(X, U)
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64)
    if not (np.isfinite(A).all() and np.isfinite(B).all()):
        t = int(np.argmin(np.isfinite(A).all(axis=(1, 2)) & np.isfinite(B).all(axis=(1, 2))))
        raise InvalidArgumentError("model", f"{model!r}.jacobians returned NaN or inf at t={t}")
    return A, B


def second_order_dynamics(model: DynamicsModel, X: FloatArray, U: FloatArray) -> FloatArray:
    """Stacked second derivatives ``F[t, i] = ∇²_{(x,u)} f_i (x̄_t, ū_t)`` of shape ``(T, n, n+m, n+m)``.

    DDP's extra Q-function term (notes §2.5) is ``Σ_i (V'_x)_i F[t, i]``.
    """
    fxx, fxu, fuu = model.hessians(X, U)
    T, n = X.shape
    m = U.shape[1]
    F = np.empty((T, n, n + m, n + m))
    F[:, :, :n, :n] = fxx
    F[:, :, :n, n:] = fxu
    F[:, :, n:, :n] = np.swapaxes(np.asarray(fxu), 2, 3)
    F[:, :, n:, n:] = fuu
    if not np.isfinite(F).all():
        raise InvalidArgumentError("model", f"{model!r}.hessians returned NaN or inf")
    return F


def psd_projection(H: FloatArray) -> FloatArray:
    """Nearest (Frobenius) PSD matrices ``U max(Λ, 0) Uᵀ`` of a stack of symmetric ``H`` (notes §2.4)."""
    w, V = np.linalg.eigh(0.5 * (H + np.swapaxes(H, -1, -2)))
    if np.all(w >= 0.0):
        return H
    return np.asarray(np.einsum("...ij,...j,...kj->...ik", V, np.maximum(w, 0.0), V))


def diagonal_regularization(H: FloatArray, eps: float = 1e-8) -> FloatArray:
    """``H + λI`` with the smallest ``λ ≥ 0`` making ``λ_min(H + λI) ≥ eps`` (notes §2.4, "Regularize")."""
    w = np.linalg.eigvalsh(0.5 * (H + np.swapaxes(H, -1, -2)))
    lam = np.maximum(eps - w[..., 0], 0.0)
    if not np.any(lam):
        return H
    return np.asarray(H + lam[..., None, None] * np.eye(H.shape[-1]))


def quadratize_cost(
    cost: Cost, X: FloatArray, U: FloatArray, hessian_fix: HessianFix = "project", hessian_eps: float = 1e-8
) -> tuple[FloatArray, ...]:
    """Second-order expansion of the cost about the nominal (notes §2.4 step 3; appendix §2.7).

    ``c_t(x̄+z, ū+v) ≈ c_t + l_xᵀz + l_uᵀv + ½zᵀl_xx z + zᵀl_xu v + ½vᵀl_uu v`` — already the half form the
    backward pass takes (``Q = l_xx``, ``P = l_xu = l_uxᵀ``, ``R = l_uu``, ``g_x = l_x``, ``g_u = l_u``),
    with the cross term. Indefinite stage Hessians are fixed per ``hessian_fix`` (see
    :class:`ILQROptions`).

    Returns
    -------
    lx, lu, lxx, lxu, luu, lfx, lfxx
        ``(T, n)``, ``(T, m)``, ``(T, n, n)``, ``(T, n, m)``, ``(T, m, m)``, terminal ``(n,)``, ``(n, n)``.
    """
    T, n = U.shape[0], X.shape[1]
    lx, lu, lxx, lux, luu = cost.stage_derivatives(X[:-1], U)
    lfx, lfxx = cost.terminal_derivatives(X[-1])
    lxu = np.swapaxes(np.asarray(lux), 1, 2)
    if hessian_fix != "none" and not isinstance(cost, QuadraticCost):
        m = U.shape[1]
        H = np.empty((T, n + m, n + m))
        H[:, :n, :n] = lxx
        H[:, :n, n:] = lxu
        H[:, n:, :n] = lux
        H[:, n:, n:] = luu
        fix: Callable[[FloatArray], FloatArray] = (
            psd_projection if hessian_fix == "project" else (lambda M: diagonal_regularization(M, hessian_eps))
        )
        H = fix(H)
        lxx, lxu, luu = H[:, :n, :n], H[:, :n, n:], H[:, n:, n:]
        lfxx = fix(np.asarray(lfxx)[None])[0]
    out = tuple(np.asarray(a, dtype=np.float64) for a in (lx, lu, lxx, lxu, luu, lfx, lfxx))
    for name, a in zip(("lx", "lu", "lxx", "lxu", "luu", "lfx", "lfxx"), out, strict=True):
        if not np.isfinite(a).all():
            raise InvalidArgumentError("cost", f"{cost!r} derivatives ({name}) contain NaN or inf")
    return out


def trajectory_cost(cost: Cost, X: FloatArray, U: FloatArray, t0: int = 0) -> FloatArray:
    """Total costs of a batch of trajectories ``X (T+1, ..., n)``, ``U (T, ..., m)`` → ``(...)``.

    ``Σ_{t<T} c_{t0+t}(x_t, u_t) + c_T(x_T)``; a non-finite total (a diverged rollout) is ``+∞``.
    """
    T = U.shape[0]
    tt = (np.arange(T) + t0).reshape((T,) + (1,) * (U.ndim - 2))
    total = np.sum(cost.stage(X[:-1], U, tt), axis=0) + cost.terminal(X[-1])
    total = np.asarray(total, dtype=np.float64)
    return np.where(np.isfinite(total), total, np.inf)


def expected_improvement(dJ1: float, dJ2: float, alpha: float) -> float:
    """Predicted cost decrease ``−(α ΔJ₁ + ½ α² ΔJ₂)`` of a step ``α`` (Tassa, Erez & Todorov 2012)."""
    return -(alpha * dJ1 + 0.5 * alpha * alpha * dJ2)


def gradient_norm(k: FloatArray, U: FloatArray) -> float:
    """Tassa's stopping measure ``mean_t max_i |k_t,i| / (|ū_t,i| + 1)`` of the feedforward update."""
    return float(np.mean(np.max(np.abs(k) / (np.abs(U) + 1.0), axis=1)))


def increase_mu(mu: float, delta: float, options: ILQROptions) -> tuple[float, float]:
    """Tassa, Erez & Todorov (2012), §F: ``Δ ← max(Δ₀, Δ·Δ₀)``, ``μ ← max(μ_min, μ·Δ)``."""
    delta = max(options.delta0, delta * options.delta0)
    return max(options.mu_min, mu * delta), delta


def decrease_mu(mu: float, delta: float, options: ILQROptions) -> tuple[float, float]:
    """Tassa, Erez & Todorov (2012), §F: ``Δ ← min(1/Δ₀, Δ/Δ₀)``, ``μ ← μ·Δ`` (0 once below ``μ_min``)."""
    delta = min(1.0 / options.delta0, delta / options.delta0)
    mu = mu * delta
    return (mu if mu >= options.mu_min else 0.0), delta


def closed_loop_rollout(
    model: DynamicsModel,
    x0: FloatArray,
    X: FloatArray,
    U: FloatArray,
    K: FloatArray,
    k: FloatArray,
    alphas: Sequence[float],
    lower: FloatArray | None = None,
    upper: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Simulate the true model under ``u_t = clip(ū_t + α k_t + K_t (x_t − x̄_t))`` for every ``α`` at once.

    Notes §2.4 step 5. The policy is rewritten ``K_t x_t + b_t(α)`` with ``b_t(α) = ū_t + α k_t − K_t x̄_t``
    and simulated by the package's one rollout, :func:`lqr_gym.dynamics.rollout.simulate` (compiled for
    the built-in models), one batch entry per ``α``.

    Returns
    -------
    Xs, Us
        ``(T+1, A, n)`` and ``(T, A, m)`` for the ``A = len(alphas)`` step sizes. A model that raises
        :class:`InvalidArgumentError` (e.g. a :class:`~lqr_gym.dynamics.FunctionDynamics` refusing a
        NaN) is re-run one ``α`` at a time; the failing rollouts are filled with NaN.
    """
    T, m = U.shape
    n = X.shape[1]
    a = np.asarray(alphas, dtype=np.float64)
    na = a.shape[0]
    base = U - np.matmul(K, X[:-1, :, None])[:, :, 0]  # b[t, α] = ū_t − K_t x̄_t + α k_t
    b = base[:, None, :] + a[None, :, None] * k[:, None, :]
    KT = np.ascontiguousarray(np.swapaxes(K, 1, 2))
    x0s = np.broadcast_to(x0, (na, n))
    try:
        return simulate(model, x0s, KT, b, lower, upper)
    except InvalidArgumentError:
        pass
    Xs = np.full((T + 1, na, n), np.nan)
    Us = np.full((T, na, m), np.nan)
    Xs[0] = x0
    for j in range(na if na > 1 else 0):
        try:
            Xj, Uj = simulate(model, x0s[j : j + 1], KT, b[:, j : j + 1], lower, upper)
        except InvalidArgumentError:
            continue
        Xs[:, j] = Xj[:, 0]
        Us[:, j] = Uj[:, 0]
    return Xs, Us


FloatStep = Callable[[list[float], list[float]], list[float]]
"""``(x, u) -> x'`` on Python lists of floats for one state."""


def float_step(model: DynamicsModel) -> FloatStep:
    """``model.step`` for one state on lists of floats (kept for callers that step one state at a time).

    The dynamics are those of ``model.step`` itself (for the built-in models, their compiled kernel), so
    it can never disagree with the model. Rollouts do not need it: :func:`closed_loop_rollout` and
    :func:`policy_rollout` go through :func:`lqr_gym.dynamics.rollout.simulate`.
    """
    kernel = model.kernel()
    if kernel is not None:  # the compiled kernel on one state, without step()'s batch handling
        kind, params = kernel  # the model's parameters now: a model mutated later needs a new float_step
        n = model.n

        def kstep(x: list[float], u: list[float]) -> list[float]:
            out = np.empty(n)
            model_step(kind, np.array(x, dtype=np.float64), np.array(u, dtype=np.float64), params, out)
            res: list[float] = out.tolist()
            return res

        return kstep
    step = model.step

    def fstep(x: list[float], u: list[float]) -> list[float]:
        out: list[float] = np.asarray(step(np.array(x, dtype=np.float64), np.array(u, dtype=np.float64)),
                                      dtype=np.float64).tolist()
        return out

    return fstep


def policy_rollout(
    model: DynamicsModel,
    x0: ArrayLike,
    X: FloatArray,
    U: FloatArray,
    K: FloatArray,
    k: FloatArray | None = None,
    lower: FloatArray | None = None,
    upper: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Simulate the closed loop ``u_t = clip(ū_t + k_t + K_t (x_t − x̄_t))`` of a plan from a new ``x0``.

    The usual warm start when the initial state changes (a new episode, a receding-horizon replan):
    the *closed-loop* controls of the old plan stay near its trajectory where its open-loop controls
    would drift off. :func:`closed_loop_rollout` with ``α = 1``. Returns ``X (T+1, n)``, ``U (T, m)``.
    """
    x = as_finite_array("x0", x0, ndim=1)
    k = np.zeros_like(U) if k is None else k
    Xs, Us = closed_loop_rollout(model, x, X, U, K, k, (1.0,), lower, upper)
    return Xs[:, 0], Us[:, 0]


@dataclass(frozen=True)
class _Step:
    alpha: float
    X: FloatArray
    U: FloatArray
    cost: float
    expected: float
    actual: float
    ratio: float


def line_search(
    model: DynamicsModel,
    cost: Cost,
    x0: FloatArray,
    X: FloatArray,
    U: FloatArray,
    J: float,
    K: FloatArray,
    k: FloatArray,
    dJ1: float,
    dJ2: float,
    options: ILQROptions,
    lower: FloatArray | None = None,
    upper: FloatArray | None = None,
    t0: int = 0,
) -> tuple[_Step | None, int]:
    """Backtracking line search on the ratio of actual to expected improvement (Tassa et al. 2012).

    For ``α = α₀ > α₁ > ...`` (``options.alphas``) the closed loop ``u_t = ū_t + α k_t + K_t(x_t − x̄_t)`` is
    simulated on the true model; the first ``α`` with ``c1 ≤ z ≤ c2``,
    ``z = (J − J(α)) / (−(α ΔJ₁ + ½ α² ΔJ₂))``, is accepted. A non-finite rollout has ``J(α) = +∞`` and is
    rejected, so a NaN trajectory is never returned. All candidates go through ONE batched rollout
    (:func:`closed_loop_rollout`) and one batched cost evaluation: the result of a sequential search.

    Returns
    -------
    (step, rollouts)
        The accepted step (``None`` if none) and the number of candidate rollouts simulated.
    """
    alphas = options.alphas
    done = 0
    # the full step first (accepted in most iterations), then every smaller candidate in one batch
    for batch in (alphas[:1], alphas[1:]):
        if not batch:
            continue
        Xs, Us = closed_loop_rollout(model, x0, X, U, K, k, batch, lower, upper)
        Js = trajectory_cost(cost, Xs, Us, t0)
        done += len(batch)
        for j, alpha in enumerate(batch):
            exp = expected_improvement(dJ1, dJ2, alpha)
            act = J - float(Js[j])
            if not math.isfinite(act):
                continue
            z = act / exp if exp > 0.0 else (1.0 if act > 0.0 else -1.0)
            if options.c1 <= z <= options.c2:
                return _Step(alpha, np.ascontiguousarray(Xs[:, j]), np.ascontiguousarray(Us[:, j]),
                             float(Js[j]), exp, act, z), done
    return None, done


# --------------------------------------------------------------------------- the driver
def _check_inputs(
    model: DynamicsModel, cost: Cost, x0: ArrayLike, U0: ArrayLike | None, horizon: int | None
) -> tuple[FloatArray, FloatArray]:
    if not isinstance(model, DynamicsModel):
        raise ArgumentTypeError("model", f"expected a lqr_gym DynamicsModel, got {type(model).__name__}")
    if not isinstance(cost, Cost):
        raise ArgumentTypeError("cost", f"expected a lqr_gym Cost, got {type(cost).__name__}")
    n, m = model.n, model.m
    if (cost.n, cost.m) != (n, m):
        raise InvalidArgumentError(
            "cost", f"has (n, m)=({cost.n}, {cost.m}) but the model has ({n}, {m})"
        )
    x = as_finite_array("x0", x0, ndim=1)
    if x.shape != (n,):
        raise InvalidArgumentError("x0", f"expected shape ({n},), got {x.shape}")
    if U0 is None:
        if horizon is None:
            raise InvalidArgumentError("horizon", "give an initial control sequence U0 or a horizon")
        T = as_int("horizon", horizon, minimum=1)
        U = np.zeros((T, m))
    else:
        U = as_finite_array("U0", U0, ndim=(1, 2))
        if U.ndim == 1 and m == 1:
            U = U[:, None]
        if U.ndim != 2 or U.shape[1] != m:
            raise InvalidArgumentError("U0", f"expected shape (T, {m}), got {U.shape}")
        if U.shape[0] < 1:
            raise InvalidArgumentError("U0", "needs at least one time step")
        if horizon is not None and as_int("horizon", horizon, minimum=1) != U.shape[0]:
            raise InvalidArgumentError("horizon", f"is {horizon} but U0 has {U.shape[0]} steps")
    return x, U


def _nominal_rollout(model: DynamicsModel, x0: FloatArray, U: FloatArray) -> FloatArray:
    """Open-loop rollout of the initial guess; a non-finite state is the user's dynamics' fault."""
    Xs, _ = simulate(model, x0[None], None, U[:, None])  # a model's own refusal propagates, naming t
    X = Xs[:, 0]
    finite = np.isfinite(X).all(axis=1)
    if not finite.all():
        t = int(np.argmin(finite)) - 1
        raise InvalidArgumentError(
            "model", f"the dynamics returned a non-finite state (NaN or inf) at t={t} from finite "
            f"x={X[t].tolist()}, u={U[t].tolist()}"
        )
    return X


def ilqr(
    model: DynamicsModel,
    cost: Cost,
    x0: ArrayLike,
    U0: ArrayLike | None = None,
    *,
    horizon: int | None = None,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    options: ILQROptions | None = None,
    t0: int = 0,
    **overrides: Any,
) -> ILQRResult:
    """Iterative LQR (notes §2.4 and appendix §2.7) with box control limits, LM regularisation and line search.

    Parameters
    ----------
    model
        The dynamics ``x' = f(x, u)`` with Jacobians (and Hessians for DDP).
    cost
        Stage and terminal cost with derivatives.
    x0
        Initial state ``(n,)``.
    U0
        Initial control sequence ``(T, m)`` (clipped into the limits); default zeros over ``horizon``.
    horizon
        ``T`` when ``U0`` is not given.
    lower, upper
        Control limits (scalar or ``(m,)``; ``None`` for none) — enforced by the box QP in the backward
        pass (Tassa, Mansard & Todorov 2014) and by clipping in the rollout.
    options
        :class:`ILQROptions`; keyword ``overrides`` replace single fields (``ilqr(..., max_iter=50)``).
    t0
        Time index of ``x0`` for time-varying stage costs (receding-horizon use).

    Returns
    -------
    ILQRResult
        A local optimum (never a trajectory containing NaN: diverged rollouts are rejected).

    Raises
    ------
    InvalidArgumentError
        Non-finite ``x0``/``U0``, inverted limits, mismatched sizes, or dynamics/cost returning NaN/inf at
        the initial guess (named ``model``/``cost``).
    ArgumentTypeError
        Wrong argument types.
    """
    opts = options if options is not None else ILQROptions()
    if overrides:
        unknown = set(overrides) - set(ILQROptions.__dataclass_fields__)
        if unknown:
            raise InvalidArgumentError("options", f"unknown iLQR option(s): {sorted(unknown)}")
        opts = replace(opts, **overrides)
    x, U = _check_inputs(model, cost, x0, U0, horizon)
    lo, hi = control_bounds(lower, upper, model.m)
    if lo is not None and hi is not None:
        U = np.clip(U, lo, hi)
    t_start = time.perf_counter()
    X = _nominal_rollout(model, x, U)
    fast = _FastPath.of(model, cost, opts, lo, hi)
    J = fast.cost(X, U) if fast is not None else float(trajectory_cost(cost, X[:, None], U[:, None], t0)[0])
    if not math.isfinite(J):
        raise InvalidArgumentError("cost", f"the initial guess has a non-finite cost ({J})")
    return _optimise(model, cost, x, X, U, J, lo, hi, opts, t0, t_start, fast)


def ddp(
    model: DynamicsModel,
    cost: Cost,
    x0: ArrayLike,
    U0: ArrayLike | None = None,
    **kwargs: Any,
) -> ILQRResult:
    """Differential dynamic programming (notes §2.5): :func:`ilqr` with the dynamics' second-order terms.

    The Q-function Hessian gains ``Σ_i (V'_x)_i ∇²_{(x,u)} f_i`` (passed to the backward pass as its
    ``hessian_correction``; ``V'_x`` is the value gradient at the nominal next state), so the expansion
    of the value function is correct to second order. On linear dynamics it coincides with iLQR.
    """
    kwargs["second_order"] = True
    return ilqr(model, cost, x0, U0, **kwargs)


@dataclass(frozen=True)
class LQApproximation:
    """The LQ subproblem of one iLQR/DDP iteration in deviation coordinates (notes §2.4, appendix §2.7).

    ``z_{t+1} = A_t z_t + B_t v_t`` (no offset: the nominal is a rollout of the model) and the half-form
    cost expansion of :func:`quadratize_cost`, plus, for DDP, the dynamics' second derivatives ``F``.
    """

    A: FloatArray
    B: FloatArray
    lx: FloatArray
    lu: FloatArray
    lxx: FloatArray
    lxu: FloatArray
    luu: FloatArray
    lfx: FloatArray
    lfxx: FloatArray
    F: FloatArray | None = None


def lq_approximation(
    model: DynamicsModel, cost: Cost, X: FloatArray, U: FloatArray, options: ILQROptions | None = None
) -> LQApproximation:
    """Linearise the dynamics and quadratise the cost about ``(X, U)`` for all ``t`` at once.

    Steps 2–3 of notes §2.4, with the options' Hessian fix and trust-region damping
    (``l_xx + ρ_x I``, ``l_uu + ρ_u I``: the notes' state and control damping penalise
    ``½ρ‖x − x̄‖²``, ``½ρ‖u − ū‖²``, the deviation from the previous trajectory), and DDP's ``F``.
    """
    opts = options if options is not None else ILQROptions()
    A, B = linearize_dynamics(model, X[:-1], U)
    lx, lu, lxx, lxu, luu, lfx, lfxx = quadratize_cost(cost, X, U, opts.hessian_fix, opts.hessian_eps)
    if opts.state_damping:
        lxx = lxx + opts.state_damping * np.eye(X.shape[1])
    if opts.control_damping:
        luu = luu + opts.control_damping * np.eye(U.shape[1])
    F = second_order_dynamics(model, X[:-1], U) if opts.second_order else None
    return LQApproximation(A, B, lx, lu, lxx, lxu, luu, lfx, lfxx, F)


def lq_backward_pass(
    approx: LQApproximation,
    U: FloatArray,
    lower: FloatArray | None,
    upper: FloatArray | None,
    mu: float,
    options: ILQROptions | None = None,
    warm_start: FloatArray | None = None,
) -> BackwardPass:
    """Solve the LQ subproblem with :func:`lqr_gym.solvers.backward_pass` (2.7.15)–(2.7.24).

    The hooks carry everything iLQR/DDP add: the box-QP ``control_solver`` on ``v_t ∈ [lower − ū_t,
    upper − ū_t]`` (:func:`lqr_gym.boxqp.control_solver`, also the ``Q_uu + μI`` variant of the
    regularisation), ``mu`` for the ``V + μI`` variant, and DDP's ``hessian_correction``
    ``Σ_i (V'_x)_i F[t, i]`` when ``approx.F`` is set. ``ΔJ₁, ΔJ₂`` of the result give the expected
    improvement (:func:`expected_improvement`).
    """
    opts = options if options is not None else ILQROptions()
    T, n = approx.lx.shape
    m = U.shape[1]
    reg_u = mu if opts.regularization == "control" else 0.0
    bounded = lower is not None and upper is not None
    solver = None
    if bounded and m > 1:  # the projected-Newton box QP (the compiled pass clamps m = 1 itself)
        solver = make_control_solver(lower - U, upper - U, reg=reg_u, warm_start=warm_start)  # type: ignore[operator]
    return backward_pass(
        approx.A, approx.B, np.zeros((T, n)), approx.lxx, approx.lxu, approx.luu, approx.lx, approx.lu,
        np.zeros(T), None, approx.lfxx, approx.lfx, 0.0,
        mu=mu if opts.regularization == "state" else 0.0,
        control_solver=solver,
        lower=(lower - U) if bounded and solver is None else None,  # type: ignore[operator]
        upper=(upper - U) if bounded and solver is None else None,  # type: ignore[operator]
        control_reg=reg_u if solver is None else 0.0,
        second_order=approx.F,
    )


class _FastPath:
    """The compiled iteration (:mod:`lqr_gym.fast_ilqr`) for a built-in model with a QuadraticCost."""

    def __init__(self, kind: int, params: FloatArray, cost: QuadraticCost, opts: ILQROptions,
                 lo: FloatArray | None, hi: FloatArray | None, m: int) -> None:
        self.kind, self.params, self.opts = kind, params, opts
        self.Q, self.R, self.Qf = (np.ascontiguousarray(a, dtype=np.float64) for a in (cost.Q, cost.R, cost.Qf))
        self.goal = np.ascontiguousarray(cost.x_goal, dtype=np.float64)
        self.wrap = np.zeros(cost.n)
        self.wrap[list(cost.wrap)] = 1.0
        self.bounded = lo is not None and hi is not None
        self.lo = np.full(m, -np.inf) if lo is None else np.ascontiguousarray(lo, dtype=np.float64)
        self.hi = np.full(m, np.inf) if hi is None else np.ascontiguousarray(hi, dtype=np.float64)
        self.alphas = np.asarray(opts.alphas, dtype=np.float64)
        self.c1, self.c2 = float(opts.c1), float(opts.c2)
        self.state_damping, self.control_damping = float(opts.state_damping), float(opts.control_damping)
        self.grad_norm = math.nan

    @classmethod
    def of(cls, model: DynamicsModel, cost: Cost, opts: ILQROptions, lo: FloatArray | None,
           hi: FloatArray | None) -> _FastPath | None:
        """The fast path when it computes exactly what the general one does, else ``None``."""
        kernel = model.kernel()
        if kernel is None or opts.second_order or not isinstance(cost, QuadraticCost):
            return None
        for name in ("stage", "terminal", "stage_derivatives", "terminal_derivatives", "difference"):
            if getattr(type(cost), name) is not getattr(QuadraticCost, name):  # a subclass changed the cost
                return None
        if lo is not None and model.m > 1:  # the box QP of m > 1 runs in Python
            return None
        return cls(kernel[0], kernel[1], cost, opts, lo, hi, model.m)

    def backward(self, X: FloatArray, U: FloatArray, mu: float) -> BackwardPass:
        T, m = U.shape
        nh = X.shape[1] + 1
        Kt = np.zeros((T, m, nh))
        Vt = np.zeros((T + 1, nh, nh))
        Ht = np.zeros((T, nh + m, nh + m))
        o = self.opts
        state_mu = mu if o.regularization == "state" else 0.0
        control_mu = mu if o.regularization == "control" else 0.0
        stats = np.empty(3)
        bad = fast_ilqr.backward(self.kind, self.params, X, U, self.Q, self.R, self.Qf, self.goal, self.wrap,
                                 self.state_damping, self.control_damping, float(state_mu), float(control_mu),
                                 self.lo, self.hi, self.bounded, Kt, Vt, Ht, stats)
        if bad >= 0:
            return BackwardPass(Kt=np.zeros_like(Kt), Vt=np.zeros_like(Vt), Quu=np.zeros((T, m, m)), dJ1=0.0,
                                dJ2=0.0, failed_at=int(bad))
        self.grad_norm = float(stats[2])
        return BackwardPass(Kt=Kt, Vt=Vt, Quu=Ht[:, nh:, nh:], dJ1=float(stats[0]), dJ2=float(stats[1]))

    def cost(self, X: FloatArray, U: FloatArray) -> float:
        """The trajectory cost (``+inf`` if not finite), compiled."""
        return float(fast_ilqr.trajectory_cost(X, U, self.Q, self.R, self.Qf, self.goal, self.wrap))

    def line_search(self, x0: FloatArray, X: FloatArray, U: FloatArray, J: float, bp: BackwardPass) -> _Step | None:
        Xn = np.empty_like(X)
        Un = np.empty_like(U)
        out = np.empty(4)
        j = fast_ilqr.line_search(self.kind, self.params, x0, X, U, bp.Kt, J, bp.dJ1, bp.dJ2, self.alphas,
                                  self.c1, self.c2, self.lo, self.hi, self.Q, self.R, self.Qf, self.goal,
                                  self.wrap, Xn, Un, out)
        if j < 0:
            return None
        return _Step(float(self.alphas[j]), Xn, Un, float(out[0]), float(out[1]), float(out[2]), float(out[3]))


def _solve_lq(fast: _FastPath | None, approx: LQApproximation | None, X: FloatArray, U: FloatArray,
              lo: FloatArray | None, hi: FloatArray | None, mu: float, opts: ILQROptions,
              warm: FloatArray | None) -> BackwardPass:
    """Step 4 with regularisation ``mu``: the compiled iteration's backward pass, or the general one."""
    if fast is not None:
        return fast.backward(X, U, mu)
    assert approx is not None
    return lq_backward_pass(approx, U, lo, hi, mu, opts, warm)


def _optimise(
    model: DynamicsModel,
    cost: Cost,
    x0: FloatArray,
    X: FloatArray,
    U: FloatArray,
    J: float,
    lo: FloatArray | None,
    hi: FloatArray | None,
    opts: ILQROptions,
    t0: int,
    t_start: float,
    fast: _FastPath | None = None,
) -> ILQRResult:
    T, m = U.shape
    n = X.shape[1]
    J_initial = J
    mu, delta = opts.mu_init, 1.0
    log: list[IterationLog] = []
    costs = [J]
    reason = "max_iter"
    converged = False
    finishing = False
    bp: BackwardPass | None = None
    warm: FloatArray | None = None
    iteration = 0
    approx: LQApproximation | None = None
    while True:
        if approx is None and fast is None:  # the nominal moved (after a rejected step only μ changes)
            approx = lq_approximation(model, cost, X, U, opts)  # steps 2-3
        # step 4: the backward pass, raising μ until every control QP has a positive-definite Hessian
        failures = 0
        bp = _solve_lq(fast, approx, X, U, lo, hi, mu, opts, warm)
        while not bp.ok:
            failures += 1
            mu, delta = increase_mu(mu, delta, opts)
            if mu > opts.mu_max:
                break
            bp = _solve_lq(fast, approx, X, U, lo, hi, mu, opts, warm)
        if not bp.ok:
            reason, converged, bp = "mu_max", False, None
            break
        k = bp.Kt[:, :, n]
        warm = k
        gnorm = fast.grad_norm if fast is not None else gradient_norm(k, U)
        if finishing:
            break
        if gnorm < opts.tol_grad:
            reason, converged = "tol_grad", True
            break
        if iteration >= opts.max_iter:
            reason, converged = "max_iter", False
            break
        # step 5: forward pass / line search
        if fast is not None:
            step = fast.line_search(x0, X, U, J, bp)
        else:
            step, _ = line_search(model, cost, x0, X, U, J, bp.Kt[:, :, :n], k, bp.dJ1, bp.dJ2, opts,
                                  lo, hi, t0)
        mu_used = mu
        expected = actual = ratio = math.nan
        alpha = 0.0
        if step is not None:
            X, U = step.X, step.U
            approx = None
            J_old, J = J, step.cost
            expected, actual, ratio, alpha = step.expected, step.actual, step.ratio, step.alpha
            mu, delta = decrease_mu(mu, delta, opts)
            if J_old - J < opts.tol_rel * max(abs(J_old), 1e-300):
                reason, converged = "tol_rel", True
                finishing = True  # one more backward pass about the final nominal, then stop
        else:
            mu, delta = increase_mu(mu, delta, opts)
        costs.append(J)
        entry = IterationLog(
            iteration=iteration, cost=J, expected=expected, actual=actual, ratio=ratio, mu=mu_used,
            alpha=alpha, accepted=step is not None, backward_failures=failures, grad_norm=gnorm,
            time=time.perf_counter() - t_start,
        )
        log.append(entry)
        if opts.verbose:
            print(
                f"iter {iteration:3d}  cost {J:12.6g}  expected {expected:10.4g}  actual {actual:10.4g}  "
                f"z {ratio:7.3g}  mu {mu_used:8.2g}  alpha {alpha:6.3g}  t {1e3 * entry.time:8.2f} ms"
            )
        iteration += 1
        if step is None and mu > opts.mu_max:
            reason, converged = "mu_max", False
            break
    if bp is None:
        Kfb = np.zeros((T, m, n))
        k = np.zeros((T, m))
    else:
        Kfb = np.ascontiguousarray(bp.Kt[:, :, :n])
        k = np.ascontiguousarray(bp.Kt[:, :, n])
    return ILQRResult(
        X=X, U=U, K=Kfb, k=k, cost=J, converged=converged, reason=reason, iterations=len(log),
        log=tuple(log), initial_cost=J_initial, solve_time=time.perf_counter() - t_start,
        costs=tuple(costs),
    )


# --------------------------------------------------------------------------- LQ approximation at a point
def linearized_problem(
    model: DynamicsModel,
    cost: Cost,
    horizon: int,
    x_eq: ArrayLike | None = None,
    u_eq: ArrayLike | None = None,
    *,
    x0_mean: ArrayLike | None = None,
    x0_cov: ArrayLike | None = None,
) -> LQProblem:
    """The LQ problem of ``(model, cost)`` expanded about one point (e.g. the upright equilibrium).

    Dynamics to first order (notes §2.4 step 2, affine form (2.3.5)) and cost to second order (appendix),
    written in the *absolute* coordinates the env observes::

        x' ≈ A x + B u + c,          c = f(x̄, ū) − A x̄ − B ū
        c_t ≈ ½xᵀl_xx x + xᵀl_xu u + ½uᵀl_uu u + (l_x − l_xx x̄ − l_xu ū)ᵀx + (l_u − l_ux x̄ − l_uu ū)ᵀu + const

    (``c = 0`` at an equilibrium). The result is an ordinary :class:`~lqr_gym.problems.LQProblem`, so
    :func:`lqr_gym.solvers.solve_lqr` gives the LQR baseline of the balance tasks (valid near ``x̄``).

    Parameters
    ----------
    x_eq, u_eq
        Expansion point; default the cost's goal (``QuadraticCost.x_goal``, else the origin) and ``u = 0``.
    x0_mean, x0_cov
        Initial distribution stored in the problem.
    """
    n, m = model.n, model.m
    T = as_int("horizon", horizon, minimum=1)
    goal = getattr(cost, "x_goal", None)
    xb = (np.zeros(n) if goal is None else np.asarray(goal, dtype=np.float64)) if x_eq is None else \
        as_finite_array("x_eq", x_eq, ndim=1)
    ub = np.zeros(m) if u_eq is None else as_finite_array("u_eq", u_eq, ndim=1)
    if xb.shape != (n,) or ub.shape != (m,):
        raise InvalidArgumentError("x_eq, u_eq", f"expected ({n},) and ({m},), got {xb.shape}, {ub.shape}")
    A, B = linearize_dynamics(model, xb[None], ub[None])
    A0, B0 = A[0], B[0]
    offset = np.asarray(model.step(xb, ub), dtype=np.float64) - A0 @ xb - B0 @ ub
    lx, lu, lxx, lux, luu = (np.asarray(a, dtype=np.float64)[0] for a in cost.stage_derivatives(xb[None], ub[None]))
    lxu = lux.T
    l0 = float(np.asarray(cost.stage(xb, ub, 0)))
    lfx, lfxx = (np.asarray(a, dtype=np.float64) for a in cost.terminal_derivatives(xb))
    lf0 = float(np.asarray(cost.terminal(xb)))
    gx = lx - lxx @ xb - lxu @ ub
    gu = lu - lux @ xb - luu @ ub
    const = l0 - lx @ xb - lu @ ub + 0.5 * xb @ lxx @ xb + xb @ lxu @ ub + 0.5 * ub @ luu @ ub
    gf = lfx - lfxx @ xb
    constf = lf0 - lfx @ xb + 0.5 * xb @ lfxx @ xb
    return LQProblem.create(
        A0, B0, lxx, luu, horizon=T, P=lxu, gx=gx, gu=gu, const=const, offset=offset, Qf=lfxx, gf=gf,
        constf=float(constf), x0_mean=x0_mean, x0_cov=x0_cov, cost_form="half",
    )


def lq_model_and_cost(problem: LQProblem, t0: int = 0) -> tuple[AffineModel, LQCost]:
    """An :class:`~lqr_gym.problems.LQProblem` as ``(model, cost)`` for :func:`ilqr` / :func:`ddp`.

    ``x' = Ax + Bu + c`` (:class:`~lqr_gym.dynamics.AffineModel`) and the problem's own half-form cost
    (:class:`~lqr_gym.costs.LQCost`). On it one iLQR iteration is the exact LQR solve (the LQ subproblem is
    the problem), so the plan's affine law ``u_t = K_t x_t + (U_t + k_t − K_t X_t)`` reproduces
    :func:`lqr_gym.solvers.solve_lqr`'s gains; process noise changes the expected cost (certainty
    equivalence), not the gains, so evaluate that law with :func:`lqr_gym.solvers.evaluate_linear_policy`
    and :func:`lqr_gym.solvers.expected_cost` for the cost of the evaluation protocol.

    Raises
    ------
    InvalidArgumentError
        For time-varying dynamics (a :class:`~lqr_gym.dynamics.DynamicsModel` step has no time argument).
    """
    if not isinstance(problem, LQProblem):
        raise ArgumentTypeError("problem", f"expected an LQProblem, got {type(problem).__name__}")
    if not problem.constant_in_time("A", "B", "c"):
        raise InvalidArgumentError(
            "problem", "iLQR/DDP models are time-invariant (step(x, u) has no t): the dynamics A_t, B_t, c_t "
            "of this problem vary in time; use solve_lqr, which handles them exactly"
        )
    return AffineModel(problem.A[0], problem.B[0], problem.c[0]), LQCost(problem, t0)


# --------------------------------------------------------------------------- initial guesses
def initial_control_sequences(
    horizon: int,
    m: int,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    *,
    dt: float = 0.05,
    n_random: int = 2,
    seed: int = 0,
    scale: float | None = None,
) -> dict[str, FloatArray]:
    """A small, model-agnostic portfolio of initial control sequences for :func:`solve_multistart`.

    iLQR is a local method: from a poor initial guess on a non-convex problem (the swing-up) it can stall
    in a poor local optimum. The portfolio covers the qualitatively different strategies a swing-up can
    use: doing nothing (``"zeros"``), pushing one way (``"const+"``/``"const-"``), pumping energy with
    square waves of a few periods (``"bang_<period>"``, both phases; the period that resonates with the
    system is among them for natural periods of ≈0.5–4 s) and smooth seeded random sequences
    (``"random<i>"``, low-pass filtered noise at half the limit).

    Parameters
    ----------
    horizon, m
        Sequence shape ``(T, m)``.
    lower, upper
        Control limits; the amplitude is ``min(|lower|, |upper|)`` per dimension (or ``scale``).
    dt
        Time step, to express the square-wave periods in seconds.
    n_random, seed
        Number of random sequences and their seed.
    scale
        Amplitude when there are no finite limits (default 1).
    """
    T = as_int("horizon", horizon, minimum=1)
    m = as_int("m", m, minimum=1)
    lo, hi = control_bounds(lower, upper, m)
    if lo is not None and hi is not None:
        amp = np.minimum(np.abs(lo), np.abs(hi))
        amp = np.where(np.isfinite(amp), amp, 1.0 if scale is None else scale)
    else:
        amp = np.full(m, 1.0 if scale is None else float(scale))
    t = np.arange(T) * dt
    out: dict[str, FloatArray] = {"zeros": np.zeros((T, m))}
    out["const+"] = np.broadcast_to(amp, (T, m)).copy()
    out["const-"] = -out["const+"]
    for period in (1.0, 2.0, 3.0):
        wave = np.sign(np.sin(2.0 * np.pi * t / period) + 1e-12)[:, None] * amp
        out[f"bang_{period:g}s+"] = wave
        out[f"bang_{period:g}s-"] = -wave
    rng = np.random.default_rng(seed)
    width = max(1, T // 10)
    kernel = np.ones(width) / width
    for i in range(n_random):
        noise = rng.normal(size=(T + width - 1, m))
        smooth = np.stack([np.convolve(noise[:, j], kernel, mode="valid") for j in range(m)], axis=1)
        smooth /= max(float(np.abs(smooth).max()), 1e-12)
        out[f"random{i}"] = 0.5 * smooth * amp
    if lo is not None and hi is not None:
        out = {key: np.clip(v, lo, hi) for key, v in out.items()}
    return out


def solve_multistart(
    model: DynamicsModel,
    cost: Cost,
    x0: ArrayLike,
    starts: dict[str, FloatArray] | Sequence[FloatArray] | None = None,
    *,
    horizon: int | None = None,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    options: ILQROptions | None = None,
    screen_iter: int = 5,
    keep: int = 1,
    t0: int = 0,
    lower_bound: float | None = None,
    **overrides: Any,
) -> ILQRResult:
    """Run :func:`ilqr` (or DDP) from several initial control sequences and keep the best local optimum.

    Strategy (successive halving): every start gets ``screen_iter`` iterations, the ``keep`` best (lowest
    cost) are run to convergence, and the lowest final cost wins. Starts whose first rollout is invalid
    (NaN) are skipped. Default starts: :func:`initial_control_sequences`. On the swing-up benchmark the
    ranking after 5 iterations already puts the winning start (the 2 s square wave, the pendulum's
    natural period) first, so ``screen_iter=5, keep=1`` is the default.

    ``lower_bound``: a known lower bound of the cost (e.g. 0 for a :class:`~lqr_gym.costs.QuadraticCost`,
    whose weights are PSD); a start that converges to it ends the search (it is a global optimum).

    Returns
    -------
    ILQRResult
        The best solve, with ``start`` naming its initial guess.
    """
    opts = options if options is not None else ILQROptions()
    if overrides:
        opts = replace(opts, **overrides)
    m = model.m
    if starts is None:
        if horizon is None:
            raise InvalidArgumentError("horizon", "needed when no starts are given")
        starts = initial_control_sequences(horizon, m, lower, upper, dt=float(getattr(model, "dt", 0.05)))
    named = dict(starts) if isinstance(starts, dict) else {f"start{i}": s for i, s in enumerate(starts)}
    if not named:
        raise InvalidArgumentError("starts", "need at least one initial control sequence")
    t_start = time.perf_counter()
    screened: list[tuple[float, str, ILQRResult]] = []
    screen_opts = replace(opts, max_iter=min(screen_iter, opts.max_iter))
    last_error: LQRGymError | None = None
    for name, U0 in named.items():
        try:
            res = ilqr(model, cost, x0, U0, lower=lower, upper=upper, options=screen_opts, t0=t0)
        except InvalidArgumentError as exc:
            if exc.argument in ("model", "cost", "step"):
                last_error = exc
                continue
            raise
        res = replace(res, start=name)
        if lower_bound is not None and res.converged and res.cost <= lower_bound + 1e-12 * max(1.0, abs(res.cost)):
            return replace(res, solve_time=time.perf_counter() - t_start)
        screened.append((res.cost, name, res))
    if not screened:
        assert last_error is not None
        raise last_error
    screened.sort(key=lambda item: item[0])
    best: ILQRResult | None = None
    for _, name, res in screened[: max(1, keep)]:
        if res.converged:
            final = res
        else:
            more = ilqr(model, cost, x0, res.U, lower=lower, upper=upper, options=opts, t0=t0)
            # one log for the start's whole run: iterations numbered on, times since its first iteration
            cont = tuple(replace(e, iteration=e.iteration + res.iterations, time=e.time + res.solve_time)
                         for e in more.log)
            final = replace(
                more, start=name, iterations=res.iterations + more.iterations, log=res.log + cont,
                initial_cost=res.initial_cost, costs=res.costs + more.costs[1:],
            )
        if best is None or final.cost < best.cost:
            best = final
    assert best is not None
    return replace(best, solve_time=time.perf_counter() - t_start)
