r"""The observation ↔ state map of the nonlinear tasks: angles observed as ``(cos θ, sin θ)``.

Gymnasium's ``Pendulum-v1`` observes ``[cos θ, sin θ, θ̇]`` rather than ``θ``: the observation is then a
continuous function of the physical state (no jump at ``θ = ±π``) and bounded. The nonlinear tasks of this
package do the same for every angle coordinate of their state, in place::

    pendulum   x = (θ, θ̇)             ↦  z = (cos θ, sin θ, θ̇)
    cart-pole  x = (x_c, ẋ_c, θ, θ̇)   ↦  z = (x_c, ẋ_c, cos θ, sin θ, θ̇)

:class:`AngleObservation` is that map, in ONE place: the envs build their observations with it
(``env.unwrapped.observation_map``), and the analytic agents map observations back with it
(``θ = atan2(sin θ, cos θ) ∈ (−π, π]``) and store it in their files as two integers and a list
(:meth:`AngleObservation.to_json`), so a loaded agent knows it without the env.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.problems import LQProblem
from lqr_gym.validation import as_finite_array, as_int

__all__ = ["AngleObservation", "ObservationMapMixin"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, init=False)
class AngleObservation:
    """State ``x (..., n)`` ↔ observation ``z (..., n + len(angles))``, each angle ``θ`` replaced by ``(cos θ, sin θ)``.

    Parameters
    ----------
    n
        State dimension.
    angles
        State coordinates observed as ``(cos, sin)`` (distinct, in ``[0, n)``); ``()`` is the identity map.

    Attributes
    ----------
    obs_dim
        ``n + len(angles)``.
    """

    n: int
    angles: tuple[int, ...]

    def __init__(self, n: int, angles: Sequence[int] = ()) -> None:
        nn = as_int("n", n, minimum=1)
        if isinstance(angles, (str, bytes)) or not isinstance(angles, Sequence):
            raise ArgumentTypeError("angles", f"expected a sequence of state indices, got {angles!r}")
        idx = tuple(sorted(as_int("angles", i, minimum=0) for i in angles))
        if any(i >= nn for i in idx) or len(set(idx)) != len(idx):
            raise InvalidArgumentError("angles", f"expected distinct indices in [0, {nn}), got {tuple(angles)}")
        object.__setattr__(self, "n", nn)
        object.__setattr__(self, "angles", idx)

    # ------------------------------------------------------------------ layout
    @property
    def obs_dim(self) -> int:
        """Length of an observation (without a ``t/T`` feature)."""
        return self.n + len(self.angles)

    @property
    def is_identity(self) -> bool:
        """True when no coordinate is an angle (the observation is the state)."""
        return not self.angles

    def _layout(self) -> tuple[list[int], list[int], list[int], list[int]]:
        """Observation columns of (non-angle state coords, cos, sin) and the non-angle state coords."""
        plain_state, plain_obs, cos_cols, sin_cols = [], [], [], []
        j = 0
        for i in range(self.n):
            if i in self.angles:
                cos_cols.append(j)
                sin_cols.append(j + 1)
                j += 2
            else:
                plain_state.append(i)
                plain_obs.append(j)
                j += 1
        return plain_state, plain_obs, cos_cols, sin_cols

    def observation_bounds(self, state_high: ArrayLike) -> FloatArray:
        """Upper bounds of the observation (``1`` for cos and sin) from ``state_high (n,)`` (angles' entries unused)."""
        high = np.asarray(state_high, dtype=np.float64).reshape(self.n)
        ps, po, cc, sc = self._layout()
        out = np.empty(self.obs_dim)
        out[po] = high[ps]
        out[cc] = 1.0
        out[sc] = 1.0
        return out

    # ------------------------------------------------------------------ the map
    def observation_from_state(self, x: ArrayLike) -> FloatArray:
        """``z = φ(x)`` for states ``(..., n)`` (batched over leading dims)."""
        xa = np.asarray(x, dtype=np.float64)
        if xa.shape[-1:] != (self.n,):
            raise InvalidArgumentError("x", f"expected shape (..., {self.n}), got {xa.shape}")
        if self.is_identity:
            return np.array(xa)
        ps, po, cc, sc = self._layout()
        z = np.empty((*xa.shape[:-1], self.obs_dim))
        z[..., po] = xa[..., ps]
        th = xa[..., list(self.angles)]
        z[..., cc] = np.cos(th)
        z[..., sc] = np.sin(th)
        return z

    def state_from_observation(self, z: ArrayLike) -> FloatArray:
        """``x = ψ(z)`` for observations ``(..., obs_dim)``: ``θ = atan2(sin, cos)`` wrapped to ``(−π, π]``.

        ``ψ(φ(x)) = x`` up to rounding for states with wrapped angles. ``(cos, sin)`` need not be on the unit
        circle (e.g. after observation noise); only their direction is used.
        """
        za = np.asarray(z, dtype=np.float64)
        if za.shape[-1:] != (self.obs_dim,):
            raise InvalidArgumentError("observation", f"expected shape (..., {self.obs_dim}), got {za.shape}")
        if self.is_identity:
            return np.array(za)
        ps, po, cc, sc = self._layout()
        x = np.empty((*za.shape[:-1], self.n))
        x[..., ps] = za[..., po]
        th = np.arctan2(za[..., sc], za[..., cc])
        x[..., list(self.angles)] = np.where(th == -np.pi, np.pi, th)  # atan2 gives [−π, π]; the house is (−π, π]
        return x

    def observation_jacobian(self, x: ArrayLike) -> FloatArray:
        """``D = ∂φ/∂x`` at one state ``x (n,)``: ``(obs_dim, n)``."""
        xa = as_finite_array("x", x, ndim=1)
        if xa.shape != (self.n,):
            raise InvalidArgumentError("x", f"expected shape ({self.n},), got {xa.shape}")
        ps, po, cc, sc = self._layout()
        D = np.zeros((self.obs_dim, self.n))
        D[po, ps] = 1.0
        for a, c, s in zip(self.angles, cc, sc, strict=True):
            D[c, a] = -np.sin(xa[a])
            D[s, a] = np.cos(xa[a])
        return D

    def state_jacobian(self, x: ArrayLike) -> FloatArray:
        """``E = ∂ψ/∂z`` at ``z = φ(x)`` for one state ``x (n,)``: ``(n, obs_dim)``, with ``E D = I``."""
        D = self.observation_jacobian(x)
        E = np.zeros((self.n, self.obs_dim))
        ps, po, cc, sc = self._layout()
        E[ps, po] = 1.0
        for a, c, s in zip(self.angles, cc, sc, strict=True):
            # on the unit circle ∂atan2(s, c)/∂(c, s) = (−s, c) = (D[c, a], D[s, a])
            E[a, c] = D[c, a]
            E[a, s] = D[s, a]
        return E

    def lift_problem(self, problem: LQProblem, x_bar: ArrayLike) -> LQProblem:
        r"""The LQ ``problem`` (in states ``x``) written in observations ``z``, linearising ``φ`` at ``x̄``.

        With ``D = ∂φ/∂x(x̄)``, ``E = ∂ψ/∂z(φ(x̄))`` (``E D = I``) and the first-order maps
        ``z = z̄ + D(x − x̄)``, ``x = x̄ + E(z − z̄)`` (``z̄ = φ(x̄)``), i.e. ``x = E z + e₀``, ``e₀ = x̄ − E z̄``:

        * dynamics ``z' = D A E z + D B u + z̄ + D(A e₀ + c − x̄)``, noise ``D Σ Dᵀ``;
        * cost (half form) ``½zᵀ(EᵀQE)z + zᵀ(EᵀP)u + ½uᵀRu + (Eᵀ(Q e₀ + g_x))ᵀz + (g_u + Pᵀe₀)ᵀu + const'``;
        * ``z₀ ~ N(z̄ + D(μ₀ − x̄), D Σ₀ Dᵀ)``.

        On the affine set ``z̄ + range(D)`` the lifted problem is the original one (same costs, same optimal
        controls, same ``E[J]``), so an LQR policy ``u = K_z z + k_z`` solved on it is the original LQR policy
        composed with the linearised ``ψ`` — e.g. ``u = K_θ sin θ + K_θ̇ θ̇`` on the pendulum about upright.
        """
        xb = as_finite_array("x_bar", x_bar, ndim=1)
        if xb.shape != (self.n,) or problem.n != self.n:
            raise InvalidArgumentError("x_bar", f"expected a state of shape ({self.n},) for an n={self.n} problem")
        D, E = self.observation_jacobian(xb), self.state_jacobian(xb)
        zb = self.observation_from_state(xb)
        e0 = xb - E @ zb
        S = 1 if problem.time_invariant else problem.horizon  # keep a time-invariant problem time-invariant
        A, B, c = problem.A[:S], problem.B[:S], problem.c[:S]
        Az = D @ A @ E
        Bz = D @ B
        cz = zb + (D @ (np.einsum("tij,j->ti", A, e0) + c - xb).T).T
        Q, P, R, gx, gu = problem.Q[:S], problem.P[:S], problem.R[:S], problem.gx[:S], problem.gu[:S]
        const = problem.const[:S]
        Qe = np.einsum("tij,j->ti", Q, e0)
        Qz = E.T @ Q @ E
        Pz = E.T @ P
        gxz = (E.T @ (Qe + gx).T).T
        guz = gu + np.einsum("tij,i->tj", P, e0)
        constz = const + 0.5 * np.einsum("ti,i->t", Qe, e0) + gx @ e0
        Qf, gf, constf = problem.Qf, problem.gf, problem.constf
        Qfe = Qf @ e0
        noise = D @ problem.noise_cov[:S] @ D.T
        if S == 1:
            Az, Bz, Qz, R, Pz, gxz, guz, constz, cz, noise = (a[0] for a in (Az, Bz, Qz, R, Pz, gxz, guz, constz,
                                                                             cz, noise))
        return LQProblem.create(
            Az, Bz, Qz, R, horizon=problem.horizon, P=Pz, gx=gxz, gu=guz, const=constz, offset=cz,
            noise_cov=noise, Qf=E.T @ Qf @ E, gf=E.T @ (Qfe + gf), constf=float(constf + 0.5 * Qfe @ e0 + gf @ e0),
            x0_mean=zb + D @ (problem.x0_mean - xb), x0_cov=D @ problem.x0_cov @ D.T, cost_form="half",
        )

    # ------------------------------------------------------------------ files
    def to_json(self) -> dict[str, Any]:
        """``{"n": n, "angles": [...]}``: what an agent file stores (JSON, no pickle)."""
        return {"n": self.n, "angles": list(self.angles)}

    @classmethod
    def from_json(cls, spec: Any) -> AngleObservation:
        """Inverse of :meth:`to_json`; refuses anything else with :class:`~lqr_gym.errors.InvalidArgumentError`."""
        if not isinstance(spec, Mapping) or set(spec) != {"n", "angles"}:
            raise InvalidArgumentError("observation", f"expected {{'n': int, 'angles': [int, ...]}}, got {spec!r}")
        n, angles = spec["n"], spec["angles"]
        if isinstance(n, bool) or not isinstance(n, int) or not isinstance(angles, list) or any(
            isinstance(i, bool) or not isinstance(i, int) for i in angles
        ):
            raise InvalidArgumentError("observation", f"expected {{'n': int, 'angles': [int, ...]}}, got {spec!r}")
        try:
            return cls(n, angles)
        except (InvalidArgumentError, ArgumentTypeError) as exc:
            raise InvalidArgumentError("observation", str(exc)) from None

    @classmethod
    def identity(cls, n: int) -> AngleObservation:
        """The map of a task that observes its state as it is."""
        return cls(n, ())


class ObservationMapMixin:
    """``observation_from_state`` / ``state_from_observation`` for an env with an :class:`AngleObservation`.

    The env sets ``observation_map`` and ``extra_features``; the trailing extra features (``t/T`` with
    ``observe_time=True``) are dropped before mapping an observation back to a state.
    """

    observation_map: AngleObservation
    extra_features: int

    def observation_from_state(self, x: ArrayLike) -> FloatArray:
        """``φ(x)``: states ``(..., n)`` to observations (without ``t/T``); see :attr:`observation_map`."""
        return self.observation_map.observation_from_state(x)

    def state_from_observation(self, obs: ArrayLike) -> FloatArray:
        """``ψ(obs)``: observations (the trailing ``extra_features`` entries, e.g. ``t/T``, dropped) to states,
        angles wrapped."""
        z = np.asarray(obs, dtype=np.float64)
        if self.extra_features:
            z = z[..., : z.shape[-1] - self.extra_features]
        return self.observation_map.state_from_observation(z)
