r"""Reference trajectories for the tracking tasks (notes §2.3, "Tracking Trajectories with LQR").

A :class:`Reference` is a nominal trajectory ``(x*_t, u*_t)`` — the "expert demonstration" of the notes,
not necessarily optimal nor exactly consistent with any particular model — that a tracking controller
follows with the costs (2.3.8) or (2.3.9)::

    (2.3.8)  c_t(x, u) = (x − x*_t)ᵀQ(x − x*_t) + (u − u*_t)ᵀR(u − u*_t)      (deviation from the nominal control)
    (2.3.9)  c_t(x, u) = (x − x*_t)ᵀQ(x − x*_t) + uᵀRu                        (plain control penalty)

and ``(x_T − x*_T)ᵀQ_f(x_T − x*_T)`` at the end. This module provides

* :func:`tracking_cost_terms` — the expansion of (2.3.8)/(2.3.9) into the linear and constant cost terms of
  an :class:`~lqr_gym.problems.LQProblem` (``g_x = −q_t = −Q x*_t``, ``d_t = x*_tᵀQx*_t`` of the notes'
  ``Q̃_t``; ``g_u = −R u*_t`` for (2.3.8)); :class:`TrackingCost`, the same cost as a
  :class:`~lqr_gym.costs.Cost` for nonlinear models (angles wrapped);
* smooth angle profiles (:func:`angle_profile`) and the linear-pendulum reference built from one by inverse
  dynamics (:func:`linear_pendulum_reference`), used by ``LinearTracking-v0``;
* the swing-up demonstration of Figure 2.3.1 (:func:`load_swingup_demo`, :func:`swingup_reference`), used
  by ``PendulumTracking-v0``: an iLQR swing-up planned on the *nominal* pendulum.

The swing-up demonstration
--------------------------
The demo is the swing-up benchmark of ``DESIGN.md`` solved on the nominal model — point-mass pendulum
(2.1.2) with ``g = 10``, ``l = 1``, ``m = 1``, no friction, ``Δt = 0.05``, ``T = 100``, ``x_0 = (π, 0)``,
``|u| ≤ 3``, cost ``θ² + 0.1θ̇² + 0.01u²`` plus ``100θ² + 10θ̇²`` at the end — by
:func:`lqr_gym.optimizers.solve_multistart` (deterministic: seeded starts). It ships as a small ``.npz`` in the
package data (``lqr_gym/data/swingup_demo.npz``: the arrays ``X (101, 2)``, ``U (100, 1)`` and a JSON
header, no pickle) and is loaded once per process (:func:`load_swingup_demo` is cached). On load the file
is checked: ``X`` must be the nominal model's rollout of ``U`` from ``x_0`` (so the reference is exactly
dynamically consistent with the nominal model), ``|U| ≤ 3`` and the header must describe the same
problem. If the shipped file is missing or fails the check, the demo is recomputed (a few seconds) and
written to the user cache, ``$LQR_GYM_CACHE_DIR`` or ``~/.cache/lqr_gym``. :func:`regenerate_swingup_demo`
recomputes it and rewrites the shipped file (or any path).
"""

from __future__ import annotations

import functools
import json
import os
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqr_gym.costs import Cost
from lqr_gym.dynamics.base import wrap_angle
from lqr_gym.dynamics.pendulum import PendulumModel
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.validation import (
    as_finite_array,
    as_int,
    as_scalar,
    check_positive_definite,
    check_psd,
    symmetric_part,
)

__all__ = [
    "DEMO_SPEC",
    "ProfileKind",
    "Reference",
    "SwingUpDemo",
    "TrackingCost",
    "TrackingCostForm",
    "angle_profile",
    "cache_dir",
    "compute_swingup_demo",
    "linear_pendulum_reference",
    "load_swingup_demo",
    "normalise_cost_form",
    "regenerate_swingup_demo",
    "swingup_reference",
    "tracking_cost_terms",
]

FloatArray = NDArray[np.float64]
TrackingCostForm = Literal["2.3.8", "2.3.9"]
ProfileKind = Literal["raised_cosine", "sine", "smooth_step"]

_COST_ALIASES: dict[str, TrackingCostForm] = {
    "2.3.8": "2.3.8", "deviation": "2.3.8", "2.3.9": "2.3.9", "control": "2.3.9",
}


def normalise_cost_form(cost: str) -> TrackingCostForm:
    """``"2.3.8"``/``"deviation"`` → ``"2.3.8"``; ``"2.3.9"``/``"control"`` → ``"2.3.9"``; else raise."""
    if not isinstance(cost, str):
        raise ArgumentTypeError("cost", f"expected a string, got {cost!r}")
    try:
        return _COST_ALIASES[cost]
    except KeyError:
        raise InvalidArgumentError(
            "cost", f"must be '2.3.8' (or 'deviation') or '2.3.9' (or 'control'), got {cost!r}"
        ) from None


# --------------------------------------------------------------------------- the reference
@dataclass(frozen=True, eq=False)
class Reference:
    """A nominal trajectory ``(x*_t, u*_t)`` to track (notes §2.3).

    Unpacks as ``x_ref, u_ref = reference``.

    Attributes
    ----------
    x
        ``(T+1, n)`` nominal states ``x*_0 .. x*_T`` (``x*_T`` is the terminal target).
    u
        ``(T, m)`` nominal controls ``u*_0 .. u*_{T-1}``.
    dt
        Time step (s), for plotting.
    wrap
        Indices of angle coordinates: deviations ``x − x*`` in these are taken modulo 2π (in ``(−π, π]``).
    name
        A label.
    """

    x: FloatArray
    u: FloatArray
    dt: float = 0.05
    wrap: tuple[int, ...] = ()
    name: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        x = as_finite_array("x_ref", self.x, ndim=2)
        u = as_finite_array("u_ref", self.u, ndim=2)
        if x.shape[0] < 2 or x.shape[0] != u.shape[0] + 1:
            raise InvalidArgumentError(
                "x_ref", f"expected T+1 states for T={u.shape[0]} controls (T >= 1), got {x.shape[0]}"
            )
        if x.shape[1] < 1 or u.shape[1] < 1:
            raise InvalidArgumentError("x_ref", "state and control dimensions must be at least 1")
        wrap = tuple(as_int("wrap", i, minimum=0) for i in self.wrap)
        if any(i >= x.shape[1] for i in wrap) or len(set(wrap)) != len(wrap):
            raise InvalidArgumentError("wrap", f"expected distinct indices in [0, {x.shape[1]}), got {wrap}")
        x = np.array(x)
        u = np.array(u)
        x.setflags(write=False)
        u.setflags(write=False)
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "wrap", wrap)
        object.__setattr__(self, "dt", float(self.dt))

    def __iter__(self) -> Iterator[FloatArray]:
        return iter((self.x, self.u))

    @property
    def horizon(self) -> int:
        """Number of controls ``T``."""
        return int(self.u.shape[0])

    @property
    def n(self) -> int:
        """State dimension."""
        return int(self.x.shape[1])

    @property
    def m(self) -> int:
        """Control dimension."""
        return int(self.u.shape[1])

    @property
    def times(self) -> FloatArray:
        """``(T+1,)`` times ``t·Δt`` of the states."""
        return np.arange(self.horizon + 1, dtype=np.float64) * self.dt

    def deviation(self, x: ArrayLike, t: ArrayLike) -> FloatArray:
        """``x − x*_t`` with the :attr:`wrap` coordinates wrapped to ``(−π, π]``; ``x (..., n)``, ``t`` ints."""
        xa = np.asarray(x, dtype=np.float64)
        d = xa - self.x[np.asarray(t)]
        if self.wrap:
            idx = list(self.wrap)
            d[..., idx] = wrap_angle(d[..., idx])
        return np.asarray(d)

    def consistency_residual(self, step: Any) -> FloatArray:
        """``f(x*_t, u*_t) − x*_{t+1}`` ``(T, n)`` for a step function ``f`` (wrapped in angles); 0 if consistent."""
        nxt = np.asarray(step(self.x[:-1], self.u), dtype=np.float64)
        d = nxt - self.x[1:]
        if self.wrap:
            idx = list(self.wrap)
            d[..., idx] = wrap_angle(d[..., idx])
        return np.asarray(d)

    def with_hold(self, steps: int, x_hold: ArrayLike | None = None, u_hold: ArrayLike | None = None) -> Reference:
        """Append ``steps`` steps holding ``x_hold`` (default: the origin) with ``u_hold`` (default 0).

        The first appended transition, from ``x*_T`` to ``x_hold``, need not be consistent with any model:
        the tracking LQR absorbs it in its offset (2.3.5), (2.3.10).
        """
        s = as_int("hold_steps", steps, minimum=0)
        if s == 0:
            return self
        xh = np.zeros(self.n) if x_hold is None else as_finite_array("x_hold", x_hold)
        uh = np.zeros(self.m) if u_hold is None else as_finite_array("u_hold", u_hold)
        if xh.shape != (self.n,) or uh.shape != (self.m,):
            raise InvalidArgumentError("x_hold", f"expected shapes ({self.n},) and ({self.m},)")
        x = np.vstack([self.x, np.broadcast_to(xh, (s, self.n))])
        u = np.vstack([self.u, np.broadcast_to(uh, (s, self.m))])
        meta = dict(self.meta, hold_steps=s, demo_horizon=self.horizon)
        return Reference(x, u, dt=self.dt, wrap=self.wrap, name=self.name, meta=meta)


# --------------------------------------------------------------------------- the tracking cost
def _weights(Q: ArrayLike, R: ArrayLike, Qf: ArrayLike | None, n: int, m: int) -> tuple[FloatArray, ...]:
    Qa = as_finite_array("Q", Q)
    Ra = as_finite_array("R", R)
    if Ra.ndim == 0 and m == 1:
        Ra = Ra.reshape(1, 1)
    if Qa.shape != (n, n):
        raise InvalidArgumentError("Q", f"expected shape ({n}, {n}), got {Qa.shape}")
    if Ra.shape != (m, m):
        raise InvalidArgumentError("R", f"expected shape ({m}, {m}), got {Ra.shape}")
    Qfa = np.zeros((n, n)) if Qf is None else as_finite_array("Qf", Qf)
    if Qfa.shape != (n, n):
        raise InvalidArgumentError("Qf", f"expected shape ({n}, {n}), got {Qfa.shape}")
    Qa, Ra, Qfa = symmetric_part(Qa), symmetric_part(Ra), symmetric_part(Qfa)
    check_psd("Q", Qa)
    check_positive_definite("R", Ra)
    check_psd("Qf", Qfa)
    return Qa, Ra, Qfa


def tracking_cost_terms(
    Q: ArrayLike,
    R: ArrayLike,
    x_ref: ArrayLike,
    u_ref: ArrayLike,
    *,
    Qf: ArrayLike | None = None,
    cost: str = "2.3.8",
) -> dict[str, FloatArray | float]:
    r"""The tracking cost (2.3.8) or (2.3.9) as the linear/constant terms of a standard-form LQ cost.

    Expanding the state error as in the notes,
    ``(x − x*_t)ᵀQ(x − x*_t) = xᵀQx − 2q_tᵀx + d_t`` with ``q_t = Q x*_t``, ``d_t = x*_tᵀQx*_t`` — the
    homogeneous weight ``Q̃_t = [[Q, −q_t], [−q_tᵀ, d_t]]`` on ``x̃ = [x; 1]`` (2.3.6) — and likewise the
    control error of (2.3.8), the stage cost is, in :meth:`LQProblem.create`'s standard form
    ``xᵀQx + uᵀRu + 2g_xᵀx + 2g_uᵀu + const``::

        g_x = −Q x*_t,   g_u = −R u*_t  (2.3.8)  or  0  (2.3.9),   const = x*_tᵀQx*_t (+ u*_tᵀRu*_t for 2.3.8)

    and the terminal cost ``(x_T − x*_T)ᵀQ_f(x_T − x*_T)`` gives ``g_f = −Q_f x*_T``, ``const_f = x*_TᵀQ_f x*_T``.

    Parameters
    ----------
    Q, R, Qf
        Weights ``(n, n)`` PSD, ``(m, m)`` PD (a scalar when ``m = 1``), ``(n, n)`` PSD (default 0).
    x_ref, u_ref
        ``(T+1, n)`` and ``(T, m)``.
    cost
        ``"2.3.8"`` / ``"deviation"`` or ``"2.3.9"`` / ``"control"``.

    Returns
    -------
    dict
        ``gx (T, n)``, ``gu (T, m)``, ``const (T,)``, ``gf (n,)``, ``constf`` — keyword arguments for
        :meth:`lqr_gym.problems.LQProblem.create` (standard form).
    """
    form = normalise_cost_form(cost)
    X = as_finite_array("x_ref", x_ref, ndim=2)
    U = as_finite_array("u_ref", u_ref, ndim=2)
    if X.shape[0] != U.shape[0] + 1:
        raise InvalidArgumentError("x_ref", f"expected T+1 = {U.shape[0] + 1} states, got {X.shape[0]}")
    Qa, Ra, Qfa = _weights(Q, R, Qf, X.shape[1], U.shape[1])
    Xs = X[:-1]
    gx = -(Xs @ Qa)
    const = np.einsum("ti,ij,tj->t", Xs, Qa, Xs)
    if form == "2.3.8":
        gu = -(U @ Ra)
        const = const + np.einsum("ti,ij,tj->t", U, Ra, U)
    else:
        gu = np.zeros_like(U)
    xT = X[-1]
    return {"gx": gx, "gu": gu, "const": const, "gf": -(Qfa @ xT), "constf": float(xT @ Qfa @ xT)}


class TrackingCost(Cost):
    """The tracking cost (2.3.8) / (2.3.9) of a :class:`Reference` as a :class:`~lqr_gym.costs.Cost`.

    ``c_t(x, u) = dᵀQd + eᵀRe`` with ``d = x − x*_t`` (the reference's angle coordinates wrapped to
    ``(−π, π]``) and ``e = u − u*_t`` (2.3.8) or ``e = u`` (2.3.9); ``c_T(x) = d_Tᵀ Q_f d_T``. This is what
    ``PendulumTracking-v0`` pays. Derivatives (standard form, no ½): ``l_x = 2Qd``, ``l_u = 2Re``,
    ``l_xx = 2Q``, ``l_uu = 2R``, ``l_ux = 0``; row ``t`` of ``stage_derivatives(X, U)`` is time ``t``.
    """

    def __init__(
        self,
        reference: Reference,
        Q: ArrayLike,
        R: ArrayLike,
        Qf: ArrayLike | None = None,
        *,
        cost: str = "2.3.8",
    ) -> None:
        if not isinstance(reference, Reference):
            raise ArgumentTypeError("reference", f"expected a Reference, got {type(reference).__name__}")
        self.reference = reference
        self.form: TrackingCostForm = normalise_cost_form(cost)
        self.n, self.m = reference.n, reference.m
        self.Q, self.R, self.Qf = _weights(Q, R, Qf, self.n, self.m)
        self._u_nom = reference.u if self.form == "2.3.8" else np.zeros_like(reference.u)

    def _e(self, u: ArrayLike, t: ArrayLike) -> FloatArray:
        ua = np.asarray(u, dtype=np.float64)
        return np.asarray(ua - self._u_nom[np.asarray(t)])

    def stage(self, x: ArrayLike, u: ArrayLike, t: ArrayLike = 0) -> FloatArray:
        """``dᵀQd + eᵀRe`` at time(s) ``t``."""
        d = self.reference.deviation(x, t)
        e = self._e(u, t)
        out = np.einsum("...i,ij,...j->...", d, self.Q, d) + np.einsum("...i,ij,...j->...", e, self.R, e)
        return np.asarray(out, dtype=np.float64)

    def terminal(self, x: ArrayLike) -> FloatArray:
        """``d_Tᵀ Q_f d_T``."""
        d = self.reference.deviation(x, self.reference.horizon)
        return np.asarray(np.einsum("...i,ij,...j->...", d, self.Qf, d), dtype=np.float64)

    def stage_derivatives(
        self, X: ArrayLike, U: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """``l_x = 2Qd_t``, ``l_u = 2Re_t``, ``l_xx = 2Q``, ``l_ux = 0``, ``l_uu = 2R`` for rows ``t = 0..T'-1``."""
        Xa = np.asarray(X, dtype=np.float64)
        Ua = np.asarray(U, dtype=np.float64)
        if Xa.ndim != 2 or Ua.ndim != 2 or Xa.shape[0] != Ua.shape[0] or Xa.shape[0] > self.reference.horizon:
            raise InvalidArgumentError("X, U", f"expected (T, {self.n}) and (T, {self.m}) with T <= "
                                       f"{self.reference.horizon}, got {Xa.shape} and {Ua.shape}")
        T = Xa.shape[0]
        t = np.arange(T)
        d = self.reference.deviation(Xa, t)
        e = self._e(Ua, t)
        return (2.0 * d @ self.Q, 2.0 * e @ self.R, np.broadcast_to(2.0 * self.Q, (T, self.n, self.n)).copy(),
                np.zeros((T, self.m, self.n)), np.broadcast_to(2.0 * self.R, (T, self.m, self.m)).copy())

    def terminal_derivatives(self, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``l_x = 2Q_f d_T``, ``l_xx = 2Q_f``."""
        d = self.reference.deviation(x, self.reference.horizon)
        return 2.0 * self.Qf @ d, 2.0 * self.Qf.copy()

    def __repr__(self) -> str:
        return f"TrackingCost({self.form}, T={self.reference.horizon}, Q={self.Q.tolist()}, R={self.R.tolist()})"


# --------------------------------------------------------------------------- smooth angle profiles
def angle_profile(
    kind: ProfileKind = "raised_cosine",
    *,
    horizon: int = 200,
    dt: float = 0.05,
    amplitude: float = 0.06,
    period: float = 4.0,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""A smooth angle profile ``θ*(t)`` with its exact derivatives, sampled at ``t = 0, Δt, .., TΔt``.

    Kinds (``a`` = ``amplitude``, ``ω = 2π/period``):

    * ``"raised_cosine"`` (default): ``θ* = ½a(1 − cos ωt)`` — starts at rest at 0, sways to ``a`` and back
      once per period;
    * ``"sine"``: ``θ* = a sin ωt``;
    * ``"smooth_step"``: a minimum-jerk move ``0 → a`` during the first quarter of each period, a hold, a
      minimum-jerk return during the third quarter, a hold (the quintic ``10s³ − 15s⁴ + 6s⁵``).

    Returns
    -------
    theta, theta_dot, theta_ddot
        ``(T+1,)`` each.
    """
    T = as_int("horizon", horizon, minimum=1)
    h = as_scalar("dt", dt, minimum=0.0, strict=True)
    a = float(as_finite_array("amplitude", amplitude, ndim=0))
    P = as_scalar("period", period, minimum=0.0, strict=True)
    t = np.arange(T + 1) * h
    w = 2.0 * np.pi / P
    if kind == "raised_cosine":
        return 0.5 * a * (1 - np.cos(w * t)), 0.5 * a * w * np.sin(w * t), 0.5 * a * w * w * np.cos(w * t)
    if kind == "sine":
        return a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t)
    if kind == "smooth_step":
        q = P / 4.0
        phase = np.mod(t, P)
        th, om, ac = np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
        for start, sign, base in ((0.0, 1.0, 0.0), (2 * q, -1.0, a)):
            s = np.clip((phase - start) / q, 0.0, 1.0)
            inside = (phase >= start) & (phase < start + q)
            pos = 10 * s**3 - 15 * s**4 + 6 * s**5
            vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / q
            acc = (60 * s - 180 * s**2 + 120 * s**3) / q**2
            sel = phase >= start
            th = np.where(sel, base + sign * a * pos, th)
            om = np.where(inside, sign * a * vel, np.where(sel, 0.0, om))
            ac = np.where(inside, sign * a * acc, np.where(sel, 0.0, ac))
        return th, om, ac
    raise InvalidArgumentError("profile", f"must be 'raised_cosine', 'sine' or 'smooth_step', got {kind!r}")


def linear_pendulum_reference(
    profile: ProfileKind = "raised_cosine",
    *,
    horizon: int = 200,
    dt: float = 0.05,
    amplitude: float = 0.06,
    period: float = 4.0,
    g: float = 10.0,
    l: float = 1.0,
    m: float = 1.0,
) -> Reference:
    r"""Reference for the linear pendulum: a smooth angle profile and its inverse-dynamics torque.

    ``x*_t = (θ*(tΔt), θ̇*(tΔt))`` from :func:`angle_profile` and ``u*_t = m l² (θ̈*(tΔt) − (g/l) θ*(tΔt))``,
    the torque that makes the *continuous-time* linearised pendulum ``θ̈ = (g/l)θ + τ/(ml²)`` follow the
    profile. It is consistent with the discrete model (2.1.3) only up to ``O(Δt²)`` per step — a realistic
    "expert" reference (notes: not necessarily optimal or consistent); the tracking LQR is exact anyway.
    With ``amplitude = 0`` the reference is identically zero (the regulator).
    """
    th, om, ac = angle_profile(profile, horizon=horizon, dt=dt, amplitude=amplitude, period=period)
    length = as_scalar("l", l, minimum=0.0, strict=True)
    alpha = float(as_finite_array("g", g, ndim=0)) / length
    inertia = as_scalar("m", m, minimum=0.0, strict=True) * length**2
    x = np.stack([th, om], axis=1)
    u = (inertia * (ac - alpha * th))[:-1, None]
    meta = {"profile": profile, "amplitude": float(amplitude), "period": float(period), "g": float(g),
            "l": float(l), "m": float(m)}
    return Reference(x, u, dt=dt, name=f"linear pendulum, {profile} profile", meta=meta)


# --------------------------------------------------------------------------- the swing-up demonstration
DEMO_SPEC: dict[str, Any] = {
    "task": "pendulum swing-up (DESIGN.md benchmark) on the nominal model",
    "g": 10.0, "l": 1.0, "m": 1.0, "friction": 0.0, "dt": 0.05, "horizon": 100,
    "x0": [float(np.pi), 0.0], "u_max": 3.0,
    "cost": "theta^2 + 0.1 theta_dot^2 + 0.01 u^2, terminal 100 theta^2 + 10 theta_dot^2 (theta wrapped)",
}
"""The problem the shipped demonstration solves (stored in its header and checked on load)."""
_DEMO_FILE = "swingup_demo.npz"
_HEADER = "__header__"
_FORMAT = "lqr_gym.swingup_demo"


@dataclass(frozen=True, eq=False)
class SwingUpDemo:
    """The iLQR swing-up demonstration on the nominal pendulum.

    Attributes
    ----------
    X, U
        ``(101, 2)`` states and ``(100, 1)`` controls; ``X`` is the nominal model's rollout of ``U``.
    cost
        Its swing-up cost.
    info
        Solver details (start label, iterations, converged) and the :data:`DEMO_SPEC`.
    source
        Where it was loaded from (a path) or ``"computed"``.
    """

    X: FloatArray
    U: FloatArray
    cost: float
    info: dict[str, Any]
    source: str

    @property
    def model(self) -> PendulumModel:
        """The nominal model the demo was planned on."""
        return nominal_model()


def nominal_model() -> PendulumModel:
    """The demo's nominal pendulum: ``PendulumModel(g=10, l=1, mass=1, dt=0.05, friction=0)``."""
    s = DEMO_SPEC
    return PendulumModel(g=s["g"], l=s["l"], mass=s["m"], dt=s["dt"], friction=s["friction"])


def cache_dir() -> Path:
    """User cache directory for recomputed demos: ``$LQR_GYM_CACHE_DIR`` or ``~/.cache/lqr_gym``."""
    env = os.environ.get("LQR_GYM_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "lqr_gym"


def _package_file() -> Path:
    return Path(__file__).resolve().parent / "data" / _DEMO_FILE


def compute_swingup_demo() -> SwingUpDemo:
    """Solve the demo problem (:data:`DEMO_SPEC`) with :func:`lqr_gym.optimizers.solve_multistart` (deterministic)."""
    from lqr_gym.costs import swingup_cost
    from lqr_gym.optimizers import solve_multistart

    s = DEMO_SPEC
    res = solve_multistart(nominal_model(), swingup_cost(), np.array(s["x0"]), horizon=s["horizon"],
                           lower=-s["u_max"], upper=s["u_max"])
    info = {"spec": DEMO_SPEC, "solver": "lqr_gym.optimizers.solve_multistart", "start": res.start,
            "iterations": int(res.iterations), "converged": bool(res.converged), "reason": res.reason}
    return SwingUpDemo(X=np.array(res.X), U=np.array(res.U), cost=float(res.cost), info=info, source="computed")


def _write(demo: SwingUpDemo, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    header = json.dumps({"format": _FORMAT, "version": 1, "cost": demo.cost, "info": demo.info})
    tmp = path.with_name(path.name + ".tmp.npz")
    arrays: dict[str, Any] = {"X": demo.X, "U": demo.U, _HEADER: np.array(header)}
    np.savez(tmp, **arrays)
    os.replace(tmp, path)
    return path


def _check(X: FloatArray, U: FloatArray) -> None:
    s = DEMO_SPEC
    T = s["horizon"]
    if X.shape != (T + 1, 2) or U.shape != (T, 1):
        raise ValueError(f"bad shapes {X.shape}, {U.shape}")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(U))):
        raise ValueError("non-finite entries")
    if float(np.max(np.abs(U))) > s["u_max"] + 1e-9:
        raise ValueError("controls exceed the limit")
    if not np.allclose(X[0], s["x0"], atol=1e-12):
        raise ValueError("wrong initial state")
    roll = nominal_model().rollout(X[0], U)
    if not np.allclose(roll, X, rtol=0.0, atol=1e-8):
        raise ValueError("X is not the nominal rollout of U")


def _read(path: Path) -> SwingUpDemo:
    with np.load(path, allow_pickle=False) as data:
        if set(data.files) != {"X", "U", _HEADER}:
            raise ValueError(f"unexpected members {data.files}")
        X = np.asarray(data["X"], dtype=np.float64)
        U = np.asarray(data["U"], dtype=np.float64)
        header = json.loads(str(data[_HEADER]))
    if header.get("format") != _FORMAT or header.get("info", {}).get("spec") != json.loads(json.dumps(DEMO_SPEC)):
        raise ValueError("header does not describe this demo problem")
    _check(X, U)
    X.setflags(write=False)
    U.setflags(write=False)
    return SwingUpDemo(X=X, U=U, cost=float(header["cost"]), info=header["info"], source=str(path))


@functools.lru_cache(maxsize=1)
def load_swingup_demo() -> SwingUpDemo:
    """The swing-up demonstration, loaded once per process (see the module docstring).

    Order: the shipped package file, then the user cache (:func:`cache_dir`), then a fresh solve (written
    to the user cache). Files failing the checks are ignored with a warning.
    """
    for path in (_package_file(), cache_dir() / _DEMO_FILE):
        if not path.exists():
            continue
        try:
            return _read(path)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            warnings.warn(f"ignoring invalid swing-up demo file {path}: {exc}", RuntimeWarning, stacklevel=2)
    demo = compute_swingup_demo()
    try:
        _write(demo, cache_dir() / _DEMO_FILE)
    except OSError:  # pragma: no cover - read-only home: keep the in-process copy only
        pass
    return demo


def regenerate_swingup_demo(path: str | os.PathLike[str] | None = None) -> Path:
    """Recompute the demo and write it to ``path`` (default: the shipped package file); return the path.

    Also clears the in-process cache so the next :func:`load_swingup_demo` reads the new file.
    """
    demo = compute_swingup_demo()
    _check(demo.X, demo.U)
    out = _write(demo, _package_file() if path is None else Path(path))
    load_swingup_demo.cache_clear()
    return out


def swingup_reference(hold_steps: int = 60) -> Reference:
    """The Figure 2.3.1 reference: the swing-up demo, then ``hold_steps`` steps holding upright (``u* = 0``).

    ``wrap = (0,)``: ``θ`` is an angle. ``meta`` records the demo's cost, source and the hold.
    """
    demo = load_swingup_demo()
    ref = Reference(demo.X, demo.U, dt=DEMO_SPEC["dt"], wrap=(0,), name="iLQR swing-up demonstration",
                    meta={"demo_cost": demo.cost, "demo_source": demo.source, "demo_horizon": demo.U.shape[0]})
    return ref.with_hold(hold_steps)

