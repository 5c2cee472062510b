"""Frictionless cart-pole with a continuous force, discretised like the pendulum, and its derivatives."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from lqr_gym.dynamics.base import DynamicsModel, FloatArray
from lqr_gym.dynamics.kernels import CARTPOLE
from lqr_gym.validation import as_positive_float

__all__ = ["CartPoleModel"]


class CartPoleModel(DynamicsModel):
    r"""Cart-pole: a uniform pole hinged on a cart that a horizontal force pushes along a frictionless track.

    State ``x = (x_c, ẋ_c, θ, θ̇)``: cart position (m) and velocity, pole angle from the upward vertical
    (``θ = 0`` upright, positive when the pole leans towards ``+x_c``) and its rate. Control ``u = (F,)``,
    the force on the cart in newtons (positive towards ``+x_c``). Same conventions and default parameters
    as Gymnasium's ``CartPole-v1`` (there with a bang-bang force; here any real force).

    Continuous time — Barto, Sutton & Anderson (1983), in the corrected form of Florian (2007), here
    frictionless (cart–track and pole–pivot friction zero, where the two papers agree)::

        θ̈  = (g sin θ − cos θ · (F + m_p l θ̇² sin θ)/M) / (l (4/3 − m_p cos²θ / M))
        ẍ_c = (F + m_p l (θ̇² sin θ − θ̈ cos θ)) / M

    with ``M = m_c + m_p`` and ``l`` the pole's *half*-length (distance from the pivot to its centre of
    mass; moment of inertia ``m_p l²/3`` about the centre). Equivalently, in mass-matrix form, which is how
    the derivatives are computed (implicit differentiation, exact)::

        [[M,          m_p l cos θ ], [ẍ_c]   [F + m_p l θ̇² sin θ]
         [m_p l cos θ, 4/3 m_p l² ]] [θ̈ ] = [m_p g l sin θ      ]

    Discrete time: the same second-order Taylor step as the pendulum (notes (2.1.3)), applied to both
    generalised coordinates ``q = (x_c, θ)`` with the accelerations evaluated at ``(x_t, u_t)``::

        q_{t+1} = q_t + Δt·q̇_t + ½Δt²·q̈_t,       q̇_{t+1} = q̇_t + Δt·q̈_t

    :meth:`jacobians` and :meth:`hessians` are the exact derivatives of this discrete map.

    Parameters
    ----------
    m_cart
        Cart mass ``m_c`` (kg), default 1.0.
    m_pole
        Pole mass ``m_p`` (kg), default 0.1.
    half_length
        Pole half-length ``l`` (m), default 0.5 (a 1 m pole).
    g
        Gravitational acceleration (m/s²), default 9.8.
    dt
        Time step Δt (s), default 0.05.

    References
    ----------
    A. G. Barto, R. S. Sutton, C. W. Anderson, "Neuronlike adaptive elements that can solve difficult
    learning control problems", IEEE Trans. Systems, Man, and Cybernetics 13(5):834–846, 1983.
    R. V. Florian, "Correct equations for the dynamics of the cart-pole system", Center for Cognitive and
    Neural Studies (Coneural), Romania, technical report, 2007.
    """

    n = 4
    m = 1

    def __init__(
        self,
        m_cart: float = 1.0,
        m_pole: float = 0.1,
        half_length: float = 0.5,
        g: float = 9.8,
        dt: float = 0.05,
    ) -> None:
        self.m_cart = as_positive_float("m_cart", m_cart)
        self.m_pole = as_positive_float("m_pole", m_pole)
        self.half_length = as_positive_float("half_length", half_length)
        self.g = as_positive_float("g", g, allow_zero=True)
        self.dt = as_positive_float("dt", dt)

    def params(self) -> dict[str, Any]:
        """The constructor arguments (JSON-safe floats); :meth:`from_params` rebuilds the model."""
        return {"m_cart": self.m_cart, "m_pole": self.m_pole, "half_length": self.half_length, "g": self.g,
                "dt": self.dt}

    @property
    def total_mass(self) -> float:
        """``M = m_c + m_p``."""
        return self.m_cart + self.m_pole

    # ------------------------------------------------------------------ continuous-time parts
    def _mass_matrix(self, c: FloatArray) -> FloatArray:
        """Mass matrix ``(..., 2, 2)`` at ``cos θ = c``."""
        mpl = self.m_pole * self.half_length
        Mm = np.empty((*c.shape, 2, 2), dtype=np.float64)
        Mm[..., 0, 0] = self.total_mass
        Mm[..., 0, 1] = mpl * c
        Mm[..., 1, 0] = mpl * c
        Mm[..., 1, 1] = 4.0 / 3.0 * self.m_pole * self.half_length**2
        return Mm

    def _rhs(self, s: FloatArray, om: FloatArray, F: FloatArray) -> FloatArray:
        mpl = self.m_pole * self.half_length
        h = np.empty((*s.shape, 2), dtype=np.float64)
        h[..., 0] = F + mpl * om**2 * s
        h[..., 1] = mpl * self.g * s
        return h

    def accelerations(self, theta: ArrayLike, theta_dot: ArrayLike, force: ArrayLike) -> FloatArray:
        """``(ẍ_c, θ̈)`` of the equations above, shape ``(..., 2)``."""
        th, om, F = np.broadcast_arrays(
            np.asarray(theta, dtype=np.float64),
            np.asarray(theta_dot, dtype=np.float64),
            np.asarray(force, dtype=np.float64),
        )
        s, c = np.sin(th), np.cos(th)
        return self._solve(self._mass_matrix(c), self._rhs(s, om, F))

    @staticmethod
    def _solve(Mm: FloatArray, b: FloatArray) -> FloatArray:
        """Solve the 2×2 systems ``Mm y = b`` in closed form.

        ``Mm`` is ``(..., 2, 2)``, ``b`` is ``(..., 2)`` or ``(..., 2, r)`` (``r`` right-hand sides).
        """
        det = Mm[..., 0, 0] * Mm[..., 1, 1] - Mm[..., 0, 1] * Mm[..., 1, 0]
        if b.ndim == Mm.ndim - 1:
            y0 = (Mm[..., 1, 1] * b[..., 0] - Mm[..., 0, 1] * b[..., 1]) / det
            y1 = (Mm[..., 0, 0] * b[..., 1] - Mm[..., 1, 0] * b[..., 0]) / det
            return np.stack([y0, y1], axis=-1)
        d = det[..., None]
        y0 = (Mm[..., 1, 1, None] * b[..., 0, :] - Mm[..., 0, 1, None] * b[..., 1, :]) / d
        y1 = (Mm[..., 0, 0, None] * b[..., 1, :] - Mm[..., 1, 0, None] * b[..., 0, :]) / d
        return np.stack([y0, y1], axis=-2)

    def _acc_derivatives(
        self, th: FloatArray, om: FloatArray, F: FloatArray, order: int
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """Accelerations ``a (..., 2)``, their gradient ``da (..., 2, 3)`` w.r.t. ``z = (θ, θ̇, F)`` and
        (``order == 2``) their Hessian ``dda (..., 2, 3, 3)``, by differentiating ``M(θ) a = h(θ, θ̇, F)``:
        ``M a_i = h_i − M_i a`` and ``M a_ij = h_ij − M_ij a − M_i a_j − M_j a_i`` (only ``M_θ ≠ 0``)."""
        s, c = np.sin(th), np.cos(th)
        mpl = self.m_pole * self.half_length
        lead = th.shape
        Mm = self._mass_matrix(c)
        a = self._solve(Mm, self._rhs(s, om, F))
        # M_θ a and M_θθ a (M_θ = [[0, −mpl s], [−mpl s, 0]], M_θθ = [[0, −mpl c], [−mpl c, 0]])
        Mth_a = np.stack([-mpl * s * a[..., 1], -mpl * s * a[..., 0]], axis=-1)
        # dh (..., 2, 3)
        dh = np.zeros((*lead, 2, 3), dtype=np.float64)
        dh[..., 0, 0] = mpl * om**2 * c
        dh[..., 1, 0] = mpl * self.g * c
        dh[..., 0, 1] = 2.0 * mpl * om * s
        dh[..., 0, 2] = 1.0
        rhs1 = dh.copy()
        rhs1[..., :, 0] -= Mth_a
        da = self._solve(Mm, rhs1)
        if order < 2:
            return a, da, None
        ddh = np.zeros((*lead, 2, 3, 3), dtype=np.float64)
        ddh[..., 0, 0, 0] = -mpl * om**2 * s
        ddh[..., 1, 0, 0] = -mpl * self.g * s
        ddh[..., 0, 0, 1] = ddh[..., 0, 1, 0] = 2.0 * mpl * om * c
        ddh[..., 0, 1, 1] = 2.0 * mpl * s
        rhs2 = ddh
        # − M_θθ a at (θ, θ)
        rhs2[..., 0, 0, 0] += mpl * c * a[..., 1]
        rhs2[..., 1, 0, 0] += mpl * c * a[..., 0]
        # − M_θ a_j (for i = θ) and − M_θ a_i (for j = θ): M_θ v = [−mpl s v_1, −mpl s v_0]
        Mth_da = np.stack([-mpl * s[..., None] * da[..., 1, :], -mpl * s[..., None] * da[..., 0, :]], axis=-2)
        rhs2[..., :, 0, :] -= Mth_da
        rhs2[..., :, :, 0] -= Mth_da
        dda = self._solve(Mm, rhs2.reshape(*lead, 2, 9)).reshape(*lead, 2, 3, 3)
        return a, da, dda

    # ------------------------------------------------------------------ DynamicsModel
    _kernel_kind = CARTPOLE

    def _kernel_params(self) -> FloatArray:
        return np.array([self.total_mass, self.m_pole, self.half_length, self.g, self.dt])

    def step(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """One Taylor step (see class docstring); shapes ``(..., 4), (..., 1) -> (..., 4)``.

        Computed by the compiled kernel :func:`lqr_gym.dynamics.kernels.cartpole_step`, the one place the
        discrete dynamics are written (the NumPy mass-matrix form above serves the second derivatives).
        """
        return self._kernel_step(CARTPOLE, x, u)

    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Exact ``A = ∂f/∂x`` ``(..., 4, 4)``, ``B = ∂f/∂u`` ``(..., 4, 1)`` of the discrete step, by the
        compiled :func:`lqr_gym.dynamics.kernels.cartpole_jacobian` (implicit differentiation)."""
        return self._kernel_jacobians(CARTPOLE, x, u)

    def hessians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Exact second derivatives ``fxx (..., 4, 4, 4)``, ``fxu (..., 4, 4, 1)``, ``fuu (..., 4, 1, 1)``."""
        xa, ua = self._xu(x, u)
        lead = xa.shape[:-1]
        _, _, dda = self._acc_derivatives(xa[..., 2], xa[..., 3], ua[..., 0], order=2)
        assert dda is not None
        dt = self.dt
        w = np.array([0.5 * dt**2, dt, 0.5 * dt**2, dt])
        which = np.array([0, 0, 1, 1])
        D = w[:, None, None] * dda[..., which, :, :]  # (..., 4, 3, 3) w.r.t. z = (θ, θ̇, F)
        fxx = np.zeros((*lead, 4, 4, 4), dtype=np.float64)
        fxx[..., 2:, 2:] = D[..., :2, :2]
        fxu = np.zeros((*lead, 4, 4, 1), dtype=np.float64)
        fxu[..., 2:, 0] = D[..., :2, 2]
        fuu = D[..., 2:, 2:].copy()
        return fxx, fxu, fuu

    def __repr__(self) -> str:
        return (
            f"CartPoleModel(m_cart={self.m_cart}, m_pole={self.m_pole}, half_length={self.half_length}, "
            f"g={self.g}, dt={self.dt})"
        )
