"""Time-invariant affine dynamics ``x' = A x + B u + c`` as a :class:`DynamicsModel` (exact derivatives).

The bridge that lets iLQR/DDP run on the linear tasks: :func:`lqr_gym.optimizers.lq_model_and_cost` turns an
:class:`~lqr_gym.problems.LQProblem` into this model and an :class:`~lqr_gym.costs.LQCost`, on which one
iLQR iteration is the exact LQR solve (the LQ subproblem *is* the problem).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from lqr_gym.dynamics.base import DynamicsModel, FloatArray
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.validation import as_finite_array, as_positive_float

__all__ = ["AffineModel"]


class AffineModel(DynamicsModel):
    """``x_{t+1} = A x_t + B u_t + c`` (notes (2.3.5) without noise), time-invariant.

    Parameters
    ----------
    A, B
        ``(n, n)`` and ``(n, m)``.
    c
        ``(n,)`` offset (default 0).
    dt
        Time step, only informational (default 1).
    """

    def __init__(self, A: ArrayLike, B: ArrayLike, c: ArrayLike | None = None, dt: float = 1.0) -> None:
        self.A = as_finite_array("A", A, ndim=2)
        n = self.A.shape[0]
        if self.A.shape != (n, n) or n < 1:
            raise InvalidArgumentError("A", f"must be square, got shape {self.A.shape}")
        self.B = as_finite_array("B", B, ndim=2)
        if self.B.shape[0] != n or self.B.shape[1] < 1:
            raise InvalidArgumentError("B", f"expected shape ({n}, m), got {self.B.shape}")
        self.c = np.zeros(n) if c is None else as_finite_array("c", c, ndim=1)
        if self.c.shape != (n,):
            raise InvalidArgumentError("c", f"expected shape ({n},), got {self.c.shape}")
        self.n, self.m = n, self.B.shape[1]
        self.dt = as_positive_float("dt", dt)

    def params(self) -> dict[str, Any]:
        """``A, B, c`` as nested lists and ``dt``: JSON-safe; :meth:`from_params` rebuilds the model."""
        return {"A": self.A.tolist(), "B": self.B.tolist(), "c": self.c.tolist(), "dt": self.dt}

    def step(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """``A x + B u + c`` over leading dimensions."""
        xa, ua = self._xu(x, u)
        out: FloatArray = xa @ self.A.T + ua @ self.B.T + self.c
        return out

    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``A``, ``B`` at every point."""
        xa, _ = self._xu(x, u)
        lead = xa.shape[:-1]
        return (np.broadcast_to(self.A, (*lead, self.n, self.n)).copy(),
                np.broadcast_to(self.B, (*lead, self.n, self.m)).copy())

    def hessians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """All zero."""
        xa, _ = self._xu(x, u)
        lead = xa.shape[:-1]
        n, m = self.n, self.m
        return np.zeros((*lead, n, n, n)), np.zeros((*lead, n, n, m)), np.zeros((*lead, n, m, m))
