"""The notes' three ways to linearise dynamics about a trajectory (notes §2.4, step 2), for ANY dynamics.

Given a trajectory ``(x_t, u_t)``, ``t = 0..T-1``, each function returns ``A_t = ∂f/∂x`` and
``B_t = ∂f/∂u`` at every point, as arrays ``A (T, n, n)`` and ``B (T, n, m)``:

(a) analytical, via automatic differentiation — :func:`linearize_autodiff` (``torch.func``);
(b) numerical, via central finite differences — :func:`linearize_finite_differences`;
(c) statistical, a least-squares fit of a linear model to sampled deviations around the trajectory —
    :func:`linearize_statistical`.

:class:`FunctionDynamics` wraps a user step function as a :class:`~lqr_gym.dynamics.base.DynamicsModel`
(Jacobians by one of the three methods, second derivatives by central differences of the Jacobians), so
iLQR/DDP can run on any dynamics.

User step functions take ONE state ``(n,)`` and ONE control ``(m,)`` and return the next state ``(n,)``.
Pass ``vectorized=True`` if yours also maps batches ``(..., n), (..., m) -> (..., n)``: every function then
evaluates all perturbed points in a single call. A step that returns NaN or inf from finite inputs is
refused with an :class:`~lqr_gym.errors.InvalidArgumentError` naming the function and the time step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from lqr_gym.dynamics.base import DynamicsModel, FloatArray
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.validation import as_finite_array, as_int, as_positive_float

__all__ = [
    "FunctionDynamics",
    "LinearizeMethod",
    "linearize_autodiff",
    "linearize_finite_differences",
    "linearize_statistical",
]

StepFn = Callable[[Any, Any], Any]
LinearizeMethod = Literal["finite_differences", "autodiff", "statistical"]


# ---------------------------------------------------------------------- helpers
def _name(f: object) -> str:
    return str(getattr(f, "__qualname__", None) or getattr(f, "__name__", None) or repr(f))


def _trajectory(x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray, bool]:
    """``x, u`` as ``(T, n)``, ``(T, m)`` float arrays (a single point ``(n,), (m,)`` becomes ``T = 1``)."""
    X = as_finite_array("x", x, ndim=(1, 2))
    U = as_finite_array("u", u, ndim=(1, 2))
    single = X.ndim == 1
    if X.ndim == 1:
        X = X[None]
    if U.ndim == 1:
        U = U[None]
    if X.shape[0] != U.shape[0]:
        raise InvalidArgumentError("x, u", f"need the same number of time steps, got {X.shape} and {U.shape}")
    return X, U, single


def _evaluate(step: StepFn, X: FloatArray, U: FloatArray, *, vectorized: bool, n: int | None = None) -> FloatArray:
    """Evaluate ``step`` at every point of ``X (T, S, n)``, ``U (T, S, m)``; returns ``(T, S, n_out)``.

    Raises :class:`InvalidArgumentError` naming ``step`` and the (first) time step ``t`` where the output is
    NaN/inf or has the wrong shape.
    """
    lead = X.shape[:-1]
    n_out = X.shape[-1] if n is None else n
    if vectorized:
        try:
            out = np.asarray(step(X, U), dtype=np.float64)
        except InvalidArgumentError:
            raise
        if out.shape != (*lead, n_out):
            raise InvalidArgumentError(
                "step",
                f"{_name(step)} (vectorized=True) returned shape {out.shape} for inputs of shape "
                f"{X.shape}, {U.shape}; expected {(*lead, n_out)}",
            )
    else:
        Xf = X.reshape(-1, X.shape[-1])
        Uf = U.reshape(-1, U.shape[-1])
        out = np.empty((Xf.shape[0], n_out), dtype=np.float64)
        for i in range(Xf.shape[0]):
            yi = np.asarray(step(Xf[i].copy(), Uf[i].copy()), dtype=np.float64)
            if yi.shape != (n_out,):
                t = np.unravel_index(i, lead)[0]
                raise InvalidArgumentError(
                    "step", f"{_name(step)} returned shape {yi.shape} at time step t={t}; expected ({n_out},)"
                )
            out[i] = yi
        out = out.reshape(*lead, n_out)
    _check_finite(step, out, X, U)
    return out


def _check_finite(step: object, out: FloatArray, X: FloatArray, U: FloatArray) -> None:
    """Raise if ``out (T, ..., n)`` has NaN/inf, naming the function and the first bad time step."""
    finite = np.isfinite(out).all(axis=-1)
    if np.all(finite):
        return
    where = np.unravel_index(int(np.argmin(finite.ravel())), finite.shape)
    t = int(where[0])
    x_bad = np.broadcast_to(X, (*finite.shape, X.shape[-1]))[where].tolist()
    u_bad = np.broadcast_to(U, (*finite.shape, U.shape[-1]))[where].tolist()
    raise InvalidArgumentError(
        "step",
        f"dynamics function {_name(step)} returned NaN or inf at time step t={t} (x={x_bad}, u={u_bad})",
    )


def _reshape_out(A: FloatArray, B: FloatArray, single: bool) -> tuple[FloatArray, FloatArray]:
    return (A[0], B[0]) if single else (A, B)


# ---------------------------------------------------------------------- (b) finite differences
def linearize_finite_differences(
    step: StepFn, x: ArrayLike, u: ArrayLike, eps: float = 1e-6, *, vectorized: bool = False
) -> tuple[FloatArray, FloatArray]:
    """Numerical linearisation by central differences (notes §2.4, step 2b).

    ``A[t, :, a] = (f(x_t + ε e_a, u_t) − f(x_t − ε e_a, u_t)) / 2ε`` and likewise for ``B`` (error
    ``O(ε²)`` plus rounding ``O(machine-ε / ε)``). All ``2(n+m)`` perturbed points of all ``T`` time steps
    are evaluated together (in one call when ``vectorized``).

    Parameters
    ----------
    step
        The dynamics ``f(x (n,), u (m,)) -> (n,)`` (NumPy).
    x, u
        Trajectory ``(T, n)``, ``(T, m)`` (or one point ``(n,)``, ``(m,)``, giving ``(n, n)``, ``(n, m)``).
    eps
        Absolute perturbation ε, default ``1e-6``.
    vectorized
        Whether ``step`` accepts batches ``(..., n), (..., m)``.

    Returns
    -------
    A, B
        ``(T, n, n)`` and ``(T, n, m)``.
    """
    X, U, single = _trajectory(x, u)
    h = as_positive_float("eps", eps)
    n = X.shape[1]
    m = U.shape[1]
    nz = n + m
    E = np.concatenate([np.eye(nz), -np.eye(nz)]) * h  # (2·nz, nz)
    Xp = X[:, None, :] + E[None, :, :n]
    Up = U[:, None, :] + E[None, :, n:]
    Y = _evaluate(step, Xp, Up, vectorized=vectorized, n=n)  # (T, 2·nz, n)
    J = (Y[:, :nz] - Y[:, nz:]) / (2.0 * h)  # (T, nz, n): J[t, a, i] = ∂f_i/∂z_a
    J = np.swapaxes(J, 1, 2)
    return _reshape_out(np.ascontiguousarray(J[:, :, :n]), np.ascontiguousarray(J[:, :, n:]), single)


# ---------------------------------------------------------------------- (c) statistical
def linearize_statistical(
    step: StepFn,
    x: ArrayLike,
    u: ArrayLike,
    n_samples: int | None = None,
    scale: float | ArrayLike = 1e-2,
    rng: np.random.Generator | int | None = None,
    *,
    vectorized: bool = False,
) -> tuple[FloatArray, FloatArray]:
    """Statistical linearisation: fit a linear model to sampled deviations (notes §2.4, step 2c).

    Around each ``(x_t, u_t)`` draw deviations ``δ = (δx, δu) ~ N(0, diag(scale²))`` in antithetic pairs
    ``±δ``, simulate ``x'_s = f(x_t + δx_s, u_t + δu_s)``, and fit ``x'_s ≈ A_t δx_s + B_t δu_s + b_t`` by
    least squares. With antithetic pairs the fit is exact for quadratic dynamics; the error is
    ``O(scale²)`` (third derivatives), so this agrees with the other methods only to a looser tolerance —
    and, unlike them, it averages the dynamics over the sampled neighbourhood, which is its point.

    Parameters
    ----------
    step
        The dynamics ``f(x (n,), u (m,)) -> (n,)`` (NumPy).
    x, u
        Trajectory ``(T, n)``, ``(T, m)`` (or one point).
    n_samples
        Samples per time step (rounded up to even; at least ``n + m + 1``). Default ``max(4(n+m), 20)``.
    scale
        Standard deviation of the deviations: a scalar or one value per coordinate of ``(x, u)``.
    rng
        A :class:`numpy.random.Generator` or a seed; ``None`` uses a fresh unseeded generator.
    vectorized
        Whether ``step`` accepts batches.

    Returns
    -------
    A, B
        ``(T, n, n)`` and ``(T, n, m)``.
    """
    X, U, single = _trajectory(x, u)
    T, n = X.shape
    m = U.shape[1]
    nz = n + m
    S = max(4 * nz, 20) if n_samples is None else as_int("n_samples", n_samples, minimum=nz + 1)
    S += S % 2
    sc = as_finite_array("scale", scale, ndim=(0, 1))
    sc = np.broadcast_to(sc, (nz,)) if sc.ndim == 0 or sc.shape == (nz,) else None  # type: ignore[assignment]
    if sc is None or np.any(sc <= 0):
        raise InvalidArgumentError("scale", f"expected a positive scalar or {nz} positive values, got {scale!r}")
    if not isinstance(rng, np.random.Generator):
        if rng is not None:
            rng = as_int("rng", rng, minimum=0)
        rng = np.random.default_rng(rng)
    Z = rng.standard_normal((T, S // 2, nz))
    Z = np.concatenate([Z, -Z], axis=1)  # antithetic pairs, standardised deviations (T, S, nz)
    D = Z * sc
    Y = _evaluate(step, X[:, None, :] + D[..., :n], U[:, None, :] + D[..., n:], vectorized=vectorized, n=n)
    design = np.concatenate([Z, np.ones((T, S, 1))], axis=2)  # (T, S, nz+1)
    coef = np.stack([np.linalg.lstsq(design[t], Y[t], rcond=None)[0] for t in range(T)])  # (T, nz+1, n)
    J = np.swapaxes(coef[:, :nz, :], 1, 2) / sc  # (T, n, nz)
    return _reshape_out(np.ascontiguousarray(J[:, :, :n]), np.ascontiguousarray(J[:, :, n:]), single)


# ---------------------------------------------------------------------- (a) autodiff
def _torch() -> Any:
    try:
        import torch
    except ImportError as exc:  # pragma: no cover - torch is in the [rl] extra
        raise ImportError("linearize_autodiff needs PyTorch: pip install 'lqr_gym[rl]' (or torch itself)") from exc
    return torch


def _torch_eval(step_torch: StepFn, X: FloatArray, U: FloatArray) -> FloatArray:
    """Evaluate a single-point torch step at every row of ``X (N, n)``, ``U (N, m)`` (vmap, else a loop)."""
    torch = _torch()
    Xt = torch.tensor(np.array(X, dtype=np.float64))
    Ut = torch.tensor(np.array(U, dtype=np.float64))
    with torch.no_grad():
        try:
            Y = torch.func.vmap(step_torch)(Xt, Ut)
        except Exception:  # data-dependent control flow etc.: fall back to one call per point
            Y = torch.stack([torch.as_tensor(step_torch(Xt[i], Ut[i])) for i in range(Xt.shape[0])])
    out: FloatArray = Y.detach().cpu().numpy().astype(np.float64)
    return out


def linearize_autodiff(step_torch: StepFn, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Analytical linearisation by automatic differentiation (notes §2.4, step 2a).

    Uses ``torch.func.vmap(torch.func.jacrev(step_torch, argnums=(0, 1)))`` over the trajectory (falling
    back to one ``jacrev`` per time step if ``step_torch`` cannot be vmapped, e.g. data-dependent ``if``).

    Parameters
    ----------
    step_torch
        The dynamics written with torch operations: ``f(x: Tensor (n,), u: Tensor (m,)) -> Tensor (n,)``
        (float64 tensors are passed).
    x, u
        Trajectory ``(T, n)``, ``(T, m)`` (or one point).

    Returns
    -------
    A, B
        ``(T, n, n)`` and ``(T, n, m)`` as float64 NumPy arrays.
    """
    torch = _torch()
    X, U, single = _trajectory(x, u)
    n = X.shape[1]
    Y = _torch_eval(step_torch, X, U)
    if Y.shape != X.shape:
        raise InvalidArgumentError("step_torch", f"{_name(step_torch)} returned shape {Y.shape[1:]}, expected ({n},)")
    _check_finite(step_torch, Y, X, U)
    Xt = torch.tensor(np.array(X, dtype=np.float64))
    Ut = torch.tensor(np.array(U, dtype=np.float64))
    jac = torch.func.jacrev(step_torch, argnums=(0, 1))
    try:
        At, Bt = torch.func.vmap(jac)(Xt, Ut)
    except Exception:
        pairs = [jac(Xt[t], Ut[t]) for t in range(Xt.shape[0])]
        At = torch.stack([p[0] for p in pairs])
        Bt = torch.stack([p[1] for p in pairs])
    A = At.detach().cpu().numpy().astype(np.float64)
    B = Bt.detach().cpu().numpy().astype(np.float64)
    bad = ~(np.isfinite(A).reshape(A.shape[0], -1).all(axis=1) & np.isfinite(B).reshape(B.shape[0], -1).all(axis=1))
    if np.any(bad):
        t = int(np.argmax(bad))
        raise InvalidArgumentError(
            "step_torch",
            f"the derivative of {_name(step_torch)} is NaN or inf at time step t={t} "
            f"(x={X[t].tolist()}, u={U[t].tolist()})",
        )
    return _reshape_out(A, B, single)


# ---------------------------------------------------------------------- FunctionDynamics
class FunctionDynamics(DynamicsModel):
    """A user step function as a :class:`~lqr_gym.dynamics.base.DynamicsModel`.

    Parameters
    ----------
    step
        ``f(x (n,), u (m,)) -> (n,)``: NumPy for ``"finite_differences"`` and ``"statistical"``; written
        with torch operations for ``"autodiff"`` (the model then evaluates it through torch too).
    n, m
        State and control dimensions.
    dt
        Time step of the discretisation (informational, seconds).
    method
        How :meth:`jacobians` linearises (notes §2.4 step 2): ``"finite_differences"`` (default),
        ``"autodiff"`` or ``"statistical"``.
    vectorized
        Whether a NumPy ``step`` accepts batches ``(..., n), (..., m)`` (faster).
    eps
        Finite-difference step for ``"finite_differences"`` Jacobians.
    hessian_eps
        Step of the central differences of the Jacobians that give :meth:`hessians` (the Jacobians there
        are the autodiff ones for ``"autodiff"``; otherwise central differences with the same step, i.e.
        a plain second difference of ``f``). Accuracy is about ``1e-7`` (relative to ``|f|``) with
        finite differences, ``1e-9`` with autodiff Jacobians.
    n_samples, scale, seed
        Settings of ``"statistical"`` (see :func:`linearize_statistical`); ``seed`` seeds the model's own
        generator so repeated calls are reproducible.

    Notes
    -----
    ``step``, :meth:`jacobians` and :meth:`hessians` raise :class:`~lqr_gym.errors.InvalidArgumentError`
    naming the function and the time step (the leading index of the inputs) if the user's dynamics return
    NaN or inf; :meth:`rollout` names the time step of the rollout.
    """

    def __init__(
        self,
        step: StepFn,
        n: int,
        m: int,
        dt: float,
        method: LinearizeMethod = "finite_differences",
        *,
        vectorized: bool = False,
        eps: float = 1e-6,
        hessian_eps: float = 1e-4,
        n_samples: int | None = None,
        scale: float | ArrayLike = 1e-2,
        seed: int = 0,
    ) -> None:
        if not callable(step):
            raise ArgumentTypeError("step", f"expected a callable f(x, u) -> x_next, got {step!r}")
        if method not in ("finite_differences", "autodiff", "statistical"):
            raise InvalidArgumentError(
                "method", f"expected 'finite_differences', 'autodiff' or 'statistical', got {method!r}"
            )
        self.step_fn = step
        self.n = as_int("n", n, minimum=1)
        self.m = as_int("m", m, minimum=1)
        self.dt = as_positive_float("dt", dt)
        self.method: LinearizeMethod = method
        self.vectorized = bool(vectorized)
        self.eps = as_positive_float("eps", eps)
        self.hessian_eps = as_positive_float("hessian_eps", hessian_eps)
        self.n_samples = n_samples
        self.scale = scale
        self.rng = np.random.default_rng(as_int("seed", seed, minimum=0))
        if method == "autodiff":
            _torch()

    # ------------------------------------------------------------------ evaluation
    def _eval_flat(self, X: FloatArray, U: FloatArray) -> FloatArray:
        """Evaluate at ``X (N, n)``, ``U (N, m)`` (rows are time steps for error messages)."""
        if self.method == "autodiff":
            Y = _torch_eval(self.step_fn, X, U)
            if Y.shape != X.shape:
                raise InvalidArgumentError(
                    "step", f"{_name(self.step_fn)} returned shape {Y.shape[1:]}, expected ({self.n},)"
                )
            _check_finite(self.step_fn, Y, X, U)
            return Y
        return _evaluate(self.step_fn, X[:, None], U[:, None], vectorized=self.vectorized, n=self.n)[:, 0]

    def step(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """``f(x, u)`` for ``x (..., n)``, ``u (..., m)``; NaN/inf outputs from finite inputs are refused."""
        xa, ua = self._xu(x, u)
        lead = xa.shape[:-1]
        Xf = xa.reshape(-1, self.n)
        Uf = ua.reshape(-1, self.m)
        if not (np.all(np.isfinite(Xf)) and np.all(np.isfinite(Uf))):
            raise InvalidArgumentError("x, u", "contain NaN or inf")
        return self._eval_flat(Xf, Uf).reshape(*lead, self.n)

    def rollout(self, x0: ArrayLike, U: ArrayLike) -> FloatArray:
        """As :meth:`DynamicsModel.rollout`; a NaN/inf from the user's function names the rollout step."""
        x = as_finite_array("x0", x0, ndim=1)
        Ua = as_finite_array("U", U, ndim=2)
        if x.shape != (self.n,) or Ua.shape[1] != self.m:
            raise InvalidArgumentError("x0, U", f"expected ({self.n},) and (T, {self.m}), got {x.shape}, {Ua.shape}")
        return super().rollout(x, Ua)  # the one rollout; it names the time step of a refusal

    # ------------------------------------------------------------------ derivatives
    def _jac_flat(self, X: FloatArray, U: FloatArray, method: LinearizeMethod) -> tuple[FloatArray, FloatArray]:
        if method == "autodiff":
            return linearize_autodiff(self.step_fn, X, U)
        if method == "statistical":
            return linearize_statistical(
                self.step_fn, X, U, self.n_samples, self.scale, self.rng, vectorized=self.vectorized
            )
        return linearize_finite_differences(self.step_fn, X, U, self.eps, vectorized=self.vectorized)

    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``A (..., n, n)``, ``B (..., n, m)`` by the model's ``method`` (notes §2.4 step 2)."""
        xa, ua = self._xu(x, u)
        lead = xa.shape[:-1]
        A, B = self._jac_flat(
            np.ascontiguousarray(xa.reshape(-1, self.n)),
            np.ascontiguousarray(ua.reshape(-1, self.m)),
            self.method,
        )
        return A.reshape(*lead, self.n, self.n), B.reshape(*lead, self.n, self.m)

    def hessians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Second derivatives by central differences (step ``hessian_eps``) of the Jacobians.

        The Jacobians differenced are the autodiff ones for ``method="autodiff"`` and central differences
        with step ``hessian_eps`` otherwise (also for ``"statistical"``, whose sampled Jacobians are too
        noisy to difference).

        ``fxx[t, i, a, b] = ∂A[i, a]/∂x_b``, ``fxu[t, i, a, b]`` = the average of ``∂A[i, a]/∂u_b`` and
        ``∂B[i, b]/∂x_a``, ``fuu[t, i, a, b] = ∂B[i, a]/∂u_b``; ``fxx`` and ``fuu`` are symmetrised.
        """
        xa, ua = self._xu(x, u)
        lead = xa.shape[:-1]
        n, m = self.n, self.m
        X = xa.reshape(-1, n)
        U = ua.reshape(-1, m)
        N = X.shape[0]
        nz = n + m
        h = self.hessian_eps
        E = np.concatenate([np.eye(nz), -np.eye(nz)]) * h  # (2·nz, nz)
        Xp = (X[:, None, :] + E[None, :, :n]).reshape(-1, n)
        Up = (U[:, None, :] + E[None, :, n:]).reshape(-1, m)
        if self.method == "autodiff":
            A, B = linearize_autodiff(self.step_fn, Xp, Up)
        else:  # central differences with the same step: a plain second difference of f
            A, B = linearize_finite_differences(self.step_fn, Xp, Up, h, vectorized=self.vectorized)
        A = A.reshape(N, 2 * nz, n, n)
        B = B.reshape(N, 2 * nz, n, m)
        dA = (A[:, :nz] - A[:, nz:]) / (2 * h)  # (N, nz, n, n): dA[t, c, i, a] = ∂A[i, a]/∂z_c
        dB = (B[:, :nz] - B[:, nz:]) / (2 * h)  # (N, nz, n, m)
        fxx = np.transpose(dA[:, :n], (0, 2, 3, 1))  # (N, i, a, b)
        fxx = 0.5 * (fxx + np.swapaxes(fxx, 2, 3))
        fxu_a = np.transpose(dA[:, n:], (0, 2, 3, 1))  # ∂A[i,a]/∂u_b -> (N, i, a, b)
        fxu_b = np.transpose(dB[:, :n], (0, 2, 1, 3))  # ∂B[i,b]/∂x_a -> (N, i, a, b)
        fxu = 0.5 * (fxu_a + fxu_b)
        fuu = np.transpose(dB[:, n:], (0, 2, 3, 1))
        fuu = 0.5 * (fuu + np.swapaxes(fuu, 2, 3))
        return fxx.reshape(*lead, n, n, n), fxu.reshape(*lead, n, n, m), fuu.reshape(*lead, n, m, m)

    def __repr__(self) -> str:
        return f"FunctionDynamics({_name(self.step_fn)}, n={self.n}, m={self.m}, dt={self.dt}, method={self.method!r})"
