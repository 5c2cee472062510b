"""The interface every dynamics model implements, and small helpers shared by the models.

A :class:`DynamicsModel` is a discrete-time system ``x_{t+1} = f(x_t, u_t)`` with its analytic first and
second derivatives: the ``A_t, B_t`` of the linearisation step of iLQR (notes §2.4, step 2) and the
second-order terms DDP adds (notes §2.5).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError

__all__ = ["DynamicsModel", "FloatArray", "as_positive_float", "wrap_angle"]

FloatArray = NDArray[np.float64]


def wrap_angle(theta: ArrayLike) -> FloatArray:
    """Wrap angles to the half-open interval ``(−π, π]`` (so ``π ↦ π`` and ``−π ↦ π``).

    Angles already in the interval are returned unchanged (bit for bit).
    """
    th = np.asarray(theta, dtype=np.float64)
    inside = (th > -np.pi) & (th <= np.pi)
    return np.where(inside, th, np.pi - np.mod(np.pi - th, 2.0 * np.pi))


def as_positive_float(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite ``float`` that is > 0 (or >= 0 with ``allow_zero``), else raise."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ArgumentTypeError(name, f"expected a real number, got {value!r}")
    out = float(value)
    if not np.isfinite(out):
        raise InvalidArgumentError(name, f"must be finite, got {out}")
    if out < 0 or (out == 0 and not allow_zero):
        raise InvalidArgumentError(name, f"must be {'>= 0' if allow_zero else '> 0'}, got {out}")
    return out


class DynamicsModel(ABC):
    """A discrete-time dynamics model ``x' = f(x, u)`` with analytic derivatives.

    Attributes
    ----------
    n
        State dimension.
    k
        Control dimension.
    dt
        Time step Δt of the discretisation, in seconds.

    Notes
    -----
    Subclasses implement :meth:`step`, :meth:`jacobians` and :meth:`hessians`; :meth:`rollout` is shared.
    Everything is float64. ``step`` does not check for NaN (it is called in inner loops): NaN in gives NaN
    out. Shapes are checked.
    """

    n: int
    k: int
    dt: float

    # ------------------------------------------------------------------ helpers for subclasses
    def _xu(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``x, u`` as float64 arrays with trailing sizes ``n`` and ``k`` (leading dims broadcast)."""
        xa = np.asarray(x, dtype=np.float64)
        ua = np.asarray(u, dtype=np.float64)
        if xa.ndim == 0 or xa.shape[-1] != self.n:
            raise InvalidArgumentError("x", f"expected shape (..., {self.n}), got {xa.shape}")
        if ua.ndim == 0 or ua.shape[-1] != self.k:
            raise InvalidArgumentError("u", f"expected shape (..., {self.k}), got {ua.shape}")
        try:
            lead = np.broadcast_shapes(xa.shape[:-1], ua.shape[:-1])
        except ValueError:
            raise InvalidArgumentError(
                "x, u", f"leading dimensions do not broadcast: {xa.shape} and {ua.shape}"
            ) from None
        return (np.broadcast_to(xa, (*lead, self.n)), np.broadcast_to(ua, (*lead, self.k)))

    # ------------------------------------------------------------------ interface
    @abstractmethod
    def step(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """Next state ``f(x, u)``.

        Parameters
        ----------
        x
            States, shape ``(..., n)``.
        u
            Controls, shape ``(..., k)``; leading dimensions broadcast against those of ``x``.

        Returns
        -------
        numpy.ndarray
            Next states, shape ``(..., n)``, float64.
        """

    @abstractmethod
    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Analytic Jacobians ``A = ∂f/∂x``, ``B = ∂f/∂u`` (notes §2.4, step 2).

        Parameters
        ----------
        x
            States, shape ``(T, n)`` (any leading dimensions work).
        u
            Controls, shape ``(T, k)``.

        Returns
        -------
        A, B
            ``(T, n, n)`` with ``A[t, i, a] = ∂f_i/∂x_a`` and ``(T, n, k)`` with ``B[t, i, b] = ∂f_i/∂u_b``.
        """

    @abstractmethod
    def hessians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Analytic second derivatives of every output component (the extra terms of DDP, notes §2.5).

        Returns
        -------
        fxx, fxu, fuu
            ``(T, n, n, n)`` with ``fxx[t, i, a, b] = ∂²f_i/∂x_a∂x_b``, ``(T, n, n, k)`` with
            ``fxu[t, i, a, b] = ∂²f_i/∂x_a∂u_b`` and ``(T, n, k, k)`` with
            ``fuu[t, i, a, b] = ∂²f_i/∂u_a∂u_b``.
        """

    def rollout(self, x0: ArrayLike, U: ArrayLike) -> FloatArray:
        """Simulate ``x_{t+1} = f(x_t, u_t)`` from ``x0`` under the open-loop controls ``U``.

        Parameters
        ----------
        x0
            Initial state ``(n,)`` (or a batch ``(..., n)``).
        U
            Controls ``(T, k)`` (or ``(T, ..., k)`` for a batch).

        Returns
        -------
        numpy.ndarray
            States ``X`` of shape ``(T+1, n)`` (``(T+1, ..., n)``) with ``X[0] = x0``.
        """
        x = np.asarray(x0, dtype=np.float64)
        Ua = np.asarray(U, dtype=np.float64)
        if x.ndim == 0 or x.shape[-1] != self.n:
            raise InvalidArgumentError("x0", f"expected shape ({self.n},), got {x.shape}")
        if Ua.ndim < 2 or Ua.shape[-1] != self.k:
            raise InvalidArgumentError("U", f"expected shape (T, {self.k}), got {Ua.shape}")
        X = np.empty((Ua.shape[0] + 1, *np.broadcast_shapes(x.shape[:-1], Ua.shape[1:-1]), self.n))
        X[0] = x
        for t in range(Ua.shape[0]):
            X[t + 1] = self.step(X[t], Ua[t])
        return X

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n={self.n}, k={self.k}, dt={self.dt})"
