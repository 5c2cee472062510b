"""The notes' point-mass pendulum (2.1.2) with the notes' discretisation (2.1.3), and its derivatives.

State ``x = (θ, θ̇)`` with ``θ = 0`` upright (angle from the upward vertical, positive in the direction
gravity pushes it), control ``u = (τ,)`` the torque at the pivot.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from lqr_gym.dynamics.base import DynamicsModel, FloatArray
from lqr_gym.dynamics.kernels import PENDULUM
from lqr_gym.validation import as_positive_float

__all__ = ["PendulumModel"]


class PendulumModel(DynamicsModel):
    r"""Point-mass pendulum on a massless rod, torque-actuated at the pivot (notes (2.1.2), Figure 2.1.1).

    Continuous time (2.1.2), plus an optional viscous friction term (an extension of the notes'
    model; ``friction=0`` by default, which is the notes' model exactly)::

        m l² θ̈ = m g l sin θ + τ − friction·θ̇

    Discrete time, the notes' scheme (2.1.3) with ``θ̈`` evaluated at ``(θ_t, θ̇_t, τ_t)``::

        θ_{t+1} = θ_t + Δt·θ̇_t + ½Δt²·θ̈_t
        θ̇_{t+1} = θ̇_t + Δt·θ̈_t

    At the upright equilibrium with ``m l² = 1`` (the defaults) and ``α = g/l`` the Jacobians are exactly
    ``A = [[1 + ½Δt²α, Δt], [αΔt, 1]]`` and ``B = [[½Δt²], [Δt]]`` — the linear pendulum of (2.1.3) with
    the lower-left entry corrected (the notes print ``c·Δt`` there), i.e. ``LinearPendulum-v0``'s ``A, B``.

    The model does not wrap ``θ`` (it accumulates); the dynamics are 2π-periodic in ``θ``, so callers may
    wrap it (the envs and :class:`~lqr_gym.costs.QuadraticCost` do).

    Parameters
    ----------
    g
        Gravitational acceleration (m/s²), default 10.
    l
        Rod length (m), default 1.
    mass
        Bob mass ``m`` (kg), default 1. Called ``m`` in earlier versions; ``m`` is now the control
        dimension. Agent files storing ``"m"`` still load (:meth:`from_params`).
    dt
        Time step Δt (s), default 0.05.
    friction
        Viscous friction coefficient at the pivot (N·m·s/rad), default 0 (extension, not in the notes).
    """

    n = 2
    m = 1

    def __init__(
        self, g: float = 10.0, l: float = 1.0, mass: float = 1.0, dt: float = 0.05, friction: float = 0.0
    ) -> None:
        self.g = as_positive_float("g", g, allow_zero=True)
        self.l = as_positive_float("l", l)
        self.mass = as_positive_float("mass", mass)
        self.dt = as_positive_float("dt", dt)
        self.friction = as_positive_float("friction", friction, allow_zero=True)

    def params(self) -> dict[str, Any]:
        """The constructor arguments (JSON-safe floats); :meth:`from_params` rebuilds the model."""
        return {"g": self.g, "l": self.l, "mass": self.mass, "dt": self.dt, "friction": self.friction}

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> PendulumModel:
        """Rebuild from :meth:`params`; the key ``"m"`` of files from earlier versions is read as ``"mass"``."""
        if isinstance(params, Mapping) and "m" in params and "mass" not in params:
            params = {("mass" if key == "m" else key): value for key, value in params.items()}
        return super().from_params(params)

    # ------------------------------------------------------------------ physics
    @property
    def alpha(self) -> float:
        """``α = g/l`` of (2.1.3)."""
        return self.g / self.l

    @property
    def inertia(self) -> float:
        """``m l²``."""
        return self.mass * self.l**2

    # ------------------------------------------------------------------ DynamicsModel
    _kernel_kind = PENDULUM

    def _kernel_params(self) -> FloatArray:
        return np.array([self.alpha, self.inertia, self.friction, self.dt])

    def step(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """One step of (2.1.3) applied to (2.1.2); shapes ``(..., 2), (..., 1) -> (..., 2)``.

        Computed by the compiled kernel :func:`lqr_gym.dynamics.kernels.pendulum_step`, the one place the
        pendulum's dynamics are written: ``θ̈ = (g/l) sin θ + (τ − friction·θ̇)/(m l²)``,
        ``θ' = θ + Δtθ̇ + ½Δt²θ̈``, ``θ̇' = θ̇ + Δtθ̈``.
        """
        return self._kernel_step(PENDULUM, x, u)

    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Analytic ``A = ∂f/∂x`` ``(..., 2, 2)`` and ``B = ∂f/∂u`` ``(..., 2, 1)`` (notes §2.4 step 2a),
        by the compiled :func:`lqr_gym.dynamics.kernels.pendulum_jacobian`."""
        return self._kernel_jacobians(PENDULUM, x, u)

    def hessians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Analytic second derivatives; only ``∂²θ̈/∂θ² = −(g/l) sin θ`` is non-zero."""
        xa, _ = self._xu(x, u)
        lead = xa.shape[:-1]
        a_thth = -self.alpha * np.sin(xa[..., 0])
        fxx = np.zeros((*lead, 2, 2, 2), dtype=np.float64)
        fxx[..., 0, 0, 0] = 0.5 * self.dt**2 * a_thth
        fxx[..., 1, 0, 0] = self.dt * a_thth
        fxu = np.zeros((*lead, 2, 2, 1), dtype=np.float64)
        fuu = np.zeros((*lead, 2, 1, 1), dtype=np.float64)
        return fxx, fxu, fuu

    def __repr__(self) -> str:
        return f"PendulumModel(g={self.g}, l={self.l}, mass={self.mass}, dt={self.dt}, friction={self.friction})"
