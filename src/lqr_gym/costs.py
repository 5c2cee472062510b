"""Task costs for the nonlinear envs and the iLQR/DDP agents, with analytic derivatives.

A :class:`Cost` is ``J = Σ_{t=0}^{T-1} c_t(x_t, u_t) + c_T(x_T)``. Its derivatives are the quadratic
expansion of step 3 of iLQR (notes §2.4) in the appendix's half form (notes §2.7): the gradient
``g = (l_x, l_u)`` and Hessian ``H = [[l_xx, l_xu], [l_ux, l_uu]]`` of the cost *as written* (no extra
½ anywhere: ``c ≈ c* + gᵀδ + ½ δᵀHδ``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqr_gym.dynamics.base import wrap_angle
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.validation import (
    as_finite_array,
    as_int,
    check_positive_definite,
    check_psd,
    symmetric_part,
)

__all__ = ["Cost", "LQCost", "QuadraticCost", "swingup_cost"]

FloatArray = NDArray[np.float64]


class Cost(ABC):
    """A stage cost ``c_t(x, u)`` for ``t = 0..T-1`` plus a terminal cost ``c_T(x)``.

    Attributes
    ----------
    n
        State dimension.
    m
        Control dimension.
    """

    n: int
    m: int

    @abstractmethod
    def stage(self, x: ArrayLike, u: ArrayLike, t: ArrayLike = 0) -> FloatArray:
        """Stage cost ``c_t(x, u)``, vectorised over leading dimensions of ``x (..., n)``, ``u (..., m)``
        (and of ``t``, an int or int array broadcasting against them). Returns an array of shape ``(...)``."""

    @abstractmethod
    def terminal(self, x: ArrayLike) -> FloatArray:
        """Terminal cost ``c_T(x)``, vectorised over the leading dimensions of ``x (..., n)``."""

    @abstractmethod
    def stage_derivatives(
        self, X: ArrayLike, U: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Derivatives of ``c_t`` at ``(X[t], U[t])`` for ``t = 0..T-1``.

        Parameters
        ----------
        X
            States ``(T, n)`` (``x_0 .. x_{T-1}``, *not* including ``x_T``).
        U
            Controls ``(T, m)``.

        Returns
        -------
        lx, lu, lxx, lux, luu
            ``(T, n)``, ``(T, m)``, ``(T, n, n)``, ``(T, m, n)``, ``(T, m, m)``.
        """

    @abstractmethod
    def terminal_derivatives(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Gradient ``(n,)`` and Hessian ``(n, n)`` of ``c_T`` at ``x (n,)``."""

    def total(self, X: ArrayLike, U: ArrayLike) -> float:
        """Total cost ``Σ_{t<T} c_t(X[t], U[t]) + c_T(X[T])`` of a trajectory ``X (T+1, n)``, ``U (T, m)``."""
        Xa = np.asarray(X, dtype=np.float64)
        Ua = np.asarray(U, dtype=np.float64)
        if Xa.ndim != 2 or Ua.ndim != 2 or Xa.shape[0] != Ua.shape[0] + 1:
            raise InvalidArgumentError("X, U", f"expected (T+1, n) and (T, m), got {Xa.shape}, {Ua.shape}")
        T = Ua.shape[0]
        return float(np.sum(self.stage(Xa[:-1], Ua, np.arange(T))) + self.terminal(Xa[-1]))


def _square(name: str, value: Any, size: int | None) -> FloatArray:
    M = as_finite_array(name, value)
    if M.ndim == 0:
        M = M.reshape(1, 1)
    elif M.ndim == 1:  # a diagonal
        M = np.diag(M)
    if M.ndim != 2 or M.shape[0] != M.shape[1]:
        raise InvalidArgumentError(name, f"expected a square matrix (or its diagonal), got shape {M.shape}")
    if size is not None and M.shape[0] != size:
        raise InvalidArgumentError(name, f"expected shape ({size}, {size}), got {M.shape}")
    return symmetric_part(M)


class QuadraticCost(Cost):
    """Time-invariant quadratic cost in the standard form of (2.1.1) (no ½, as the envs' rewards are)::

        c_t(x, u) = dᵀ Q d + uᵀ R u,     c_T(x) = dᵀ Q_f d,     d = x − x_goal

    with the coordinates listed in ``wrap`` (angles) taken modulo 2π: ``d_i = wrap(x_i − x_goal_i)`` in
    ``(−π, π]``. Where the wrap is smooth (everywhere except ``d_i = π``) the derivatives are those of the
    unwrapped quadratic at the wrapped point: ``l_x = 2 Q d``, ``l_xx = 2 Q``, ``l_u = 2 R u``,
    ``l_uu = 2 R``, ``l_ux = 0``.

    Parameters
    ----------
    Q
        State weight ``(n, n)`` (or its diagonal ``(n,)``), positive semi-definite (PSD-not-PD is fine,
        notes §2.1: e.g. not caring where the cart is). A non-symmetric ``Q`` is replaced by its symmetric
        part, which gives the same cost.
    R
        Control weight ``(m, m)`` (or diagonal, or a scalar when ``m = 1``), positive definite.
    Qf
        Terminal weight ``(n, n)``, PSD; ``None`` means zero.
    x_goal
        Goal state ``(n,)``; ``None`` means the origin.
    wrap
        Indices of angle coordinates to wrap to ``(−π, π]``.
    """

    def __init__(
        self,
        Q: ArrayLike,
        R: ArrayLike,
        Qf: ArrayLike | None = None,
        x_goal: ArrayLike | None = None,
        wrap: Sequence[int] = (),
    ) -> None:
        Qa = _square("Q", Q, None)
        n = Qa.shape[0]
        Ra = _square("R", R, None)
        Qfa = np.zeros((n, n)) if Qf is None else _square("Qf", Qf, n)
        check_psd("Q", Qa)
        check_positive_definite("R", Ra)
        check_psd("Qf", Qfa)
        goal = np.zeros(n) if x_goal is None else as_finite_array("x_goal", x_goal, ndim=1)
        if goal.shape != (n,):
            raise InvalidArgumentError("x_goal", f"expected shape ({n},), got {goal.shape}")
        if isinstance(wrap, (str, bytes)) or not isinstance(wrap, Sequence | np.ndarray):
            raise InvalidArgumentError("wrap", f"expected a sequence of state indices, got {wrap!r}")
        idx = tuple(as_int("wrap", i, minimum=0) for i in wrap)
        if any(i >= n for i in idx) or len(set(idx)) != len(idx):
            raise InvalidArgumentError("wrap", f"expected distinct indices in [0, {n}), got {idx}")
        self.n = n
        self.m = Ra.shape[0]
        self.Q, self.R, self.Qf, self.x_goal, self.wrap = Qa, Ra, Qfa, goal, idx
        for arr in (self.Q, self.R, self.Qf, self.x_goal):
            arr.flags.writeable = False

    def difference(self, x: ArrayLike) -> FloatArray:
        """``d = x − x_goal`` with the ``wrap`` coordinates wrapped to ``(−π, π]``; shape ``(..., n)``."""
        xa = np.asarray(x, dtype=np.float64)
        if xa.ndim == 0 or xa.shape[-1] != self.n:
            raise InvalidArgumentError("x", f"expected shape (..., {self.n}), got {xa.shape}")
        d = xa - self.x_goal
        if self.wrap:
            idx = list(self.wrap)
            d[..., idx] = wrap_angle(d[..., idx])
        return d

    def _u(self, u: ArrayLike) -> FloatArray:
        ua = np.asarray(u, dtype=np.float64)
        if ua.ndim == 0 and self.m == 1:
            ua = ua.reshape(1)
        if ua.ndim == 0 or ua.shape[-1] != self.m:
            raise InvalidArgumentError("u", f"expected shape (..., {self.m}), got {ua.shape}")
        return ua

    def stage(self, x: ArrayLike, u: ArrayLike, t: ArrayLike = 0) -> FloatArray:
        """``dᵀQd + uᵀRu`` (time-invariant: ``t`` only broadcasts)."""
        d = self.difference(x)
        ua = self._u(u)
        out = np.sum((d @ self.Q) * d, axis=-1) + np.sum((ua @ self.R) * ua, axis=-1)
        if np.ndim(t):
            out = out + np.zeros(np.shape(t))
        return np.asarray(out, dtype=np.float64)

    def terminal(self, x: ArrayLike) -> FloatArray:
        """``dᵀ Q_f d``."""
        d = self.difference(x)
        return np.asarray(np.sum((d @ self.Qf) * d, axis=-1), dtype=np.float64)

    def stage_derivatives(
        self, X: ArrayLike, U: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """``l_x = 2Qd``, ``l_u = 2Ru``, ``l_xx = 2Q``, ``l_ux = 0``, ``l_uu = 2R`` at each ``t``."""
        d = self.difference(X)
        Ua = self._u(U)
        if d.ndim != 2 or Ua.ndim != 2 or d.shape[0] != Ua.shape[0]:
            raise InvalidArgumentError(
                "X, U", f"expected (T, {self.n}) and (T, {self.m}), got {np.shape(X)} and {np.shape(U)}"
            )
        T = d.shape[0]
        lx = 2.0 * d @ self.Q
        lu = 2.0 * Ua @ self.R
        lxx = np.broadcast_to(2.0 * self.Q, (T, self.n, self.n)).copy()
        lux = np.zeros((T, self.m, self.n))
        luu = np.broadcast_to(2.0 * self.R, (T, self.m, self.m)).copy()
        return lx, lu, lxx, lux, luu

    def terminal_derivatives(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``l_x = 2 Q_f d``, ``l_xx = 2 Q_f``."""
        d = self.difference(x)
        if d.shape != (self.n,):
            raise InvalidArgumentError("x", f"expected shape ({self.n},), got {d.shape}")
        return 2.0 * self.Qf @ d, 2.0 * self.Qf.copy()

    def __repr__(self) -> str:
        return (
            f"QuadraticCost(Q={self.Q.tolist()}, R={self.R.tolist()}, Qf={self.Qf.tolist()}, "
            f"x_goal={self.x_goal.tolist()}, wrap={self.wrap})"
        )


class LQCost(Cost):
    """The cost of an :class:`~lqr_gym.problems.LQProblem` as a :class:`Cost` (half form, notes §2.7)::

        c_t(x, u) = ½xᵀQ_t x + xᵀP_t u + ½uᵀR_t u + g_x,tᵀx + g_u,tᵀu + const_t,
        c_T(x)    = ½xᵀQ_f x + g_fᵀx + const_f

    exactly as the problem stores it (time-varying allowed). ``stage_derivatives(X, U)`` reads ``X[i]`` as
    time ``t0 + i``; give ``t0`` when planning from a later time step (receding horizon).
    """

    def __init__(self, problem: Any, t0: int = 0) -> None:
        from lqr_gym.problems import LQProblem

        if not isinstance(problem, LQProblem):
            raise ArgumentTypeError("problem", f"expected an LQProblem, got {type(problem).__name__}")
        self.problem = problem
        self.n, self.m = problem.n, problem.m
        self.t0 = as_int("t0", t0, minimum=0)
        if self.t0 >= problem.horizon:
            raise InvalidArgumentError("t0", f"must be < horizon T={problem.horizon}, got {self.t0}")

    def _t(self, t: ArrayLike) -> NDArray[np.intp]:
        tt = np.asarray(t, dtype=np.intp)
        if np.any(tt < 0) or np.any(tt >= self.problem.horizon):
            raise InvalidArgumentError("t", f"time steps must be in [0, {self.problem.horizon})")
        return tt

    def stage(self, x: ArrayLike, u: ArrayLike, t: ArrayLike = 0) -> FloatArray:
        """``c_t(x, u)``; ``t`` an int or an int array broadcasting against the leading dimensions."""
        p = self.problem
        xa = np.asarray(x, dtype=np.float64)
        ua = np.asarray(u, dtype=np.float64)
        tt = self._t(t)
        Q, P, R = p.Q[tt], p.P[tt], p.R[tt]
        quad = 0.5 * np.einsum("...i,...ij,...j->...", xa, Q, xa) + np.einsum("...i,...ij,...j->...", xa, P, ua)
        quad = quad + 0.5 * np.einsum("...i,...ij,...j->...", ua, R, ua)
        lin = np.einsum("...i,...i->...", xa, p.gx[tt]) + np.einsum("...i,...i->...", ua, p.gu[tt])
        return np.asarray(quad + lin + p.const[tt], dtype=np.float64)

    def terminal(self, x: ArrayLike) -> FloatArray:
        """``c_T(x)``."""
        return self.problem.terminal_cost(x)

    def stage_derivatives(
        self, X: ArrayLike, U: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """``l_x = Q x + P u + g_x``, ``l_u = Pᵀx + R u + g_u``, ``l_xx = Q``, ``l_ux = Pᵀ``, ``l_uu = R``."""
        p = self.problem
        Xa = np.asarray(X, dtype=np.float64)
        Ua = np.asarray(U, dtype=np.float64)
        T = Xa.shape[0]
        if Xa.ndim != 2 or Ua.shape != (T, self.m) or Xa.shape[1] != self.n or self.t0 + T > p.horizon:
            raise InvalidArgumentError(
                "X, U", f"expected (T, {self.n}) and (T, {self.m}) with t0 + T <= {p.horizon}, got "
                f"{Xa.shape}, {Ua.shape}"
            )
        sl = slice(self.t0, self.t0 + T)
        Q, P, R = p.Q[sl], p.P[sl], p.R[sl]
        lx = np.einsum("tij,tj->ti", Q, Xa) + np.einsum("tij,tj->ti", P, Ua) + p.gx[sl]
        lu = np.einsum("tji,tj->ti", P, Xa) + np.einsum("tij,tj->ti", R, Ua) + p.gu[sl]
        return lx, lu, np.array(Q), np.ascontiguousarray(np.swapaxes(P, 1, 2)), np.array(R)

    def terminal_derivatives(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``Q_f x + g_f``, ``Q_f``."""
        xa = np.asarray(x, dtype=np.float64)
        return self.problem.Qf @ xa + self.problem.gf, np.array(self.problem.Qf)

    def __repr__(self) -> str:
        return f"LQCost(n={self.n}, m={self.m}, T={self.problem.horizon}, t0={self.t0})"


def swingup_cost() -> QuadraticCost:
    """The swing-up benchmark cost (DESIGN.md): ``θ² + 0.1θ̇² + 0.01u²``, terminal ``100θ² + 10θ̇²``.

    ``θ`` is wrapped to ``(−π, π]``.
    """
    return QuadraticCost(Q=np.diag([1.0, 0.1]), R=[[0.01]], Qf=np.diag([100.0, 10.0]), wrap=(0,))
