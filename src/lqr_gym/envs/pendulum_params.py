"""The linear pendulum family's shared pieces: its matrices (2.1.3), default weights and constructor arguments.

A neutral module (it imports nothing from the env classes): :mod:`lqr_gym.envs.linear_quadratic` takes its
default problem (``LinearQuadratic-v0`` with no matrices) from :func:`linear_pendulum_problem` here, and
every pendulum task (``LinearPendulum-v0``, the affine, stochastic, time-varying, delayed, smooth and
broken-motor variants and ``LinearTracking-v0``) reads its common keyword arguments into one
:class:`PendulumParams`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from lqr_gym.errors import ArgumentTypeError
from lqr_gym.problems import LQProblem
from lqr_gym.validation import as_horizon, as_scalar

if TYPE_CHECKING:
    from lqr_gym.envs.scaling import Scales

__all__ = [
    "PENDULUM_Q",
    "PENDULUM_R",
    "PENDULUM_X0_STD",
    "PendulumParams",
    "linear_pendulum_problem",
    "pendulum_defaults",
    "pendulum_matrices",
]

PENDULUM_X0_STD = 0.002
"""Default initial spread ``σ₀``: ``θ₀, θ̇₀ ~ N(0, σ₀²)`` independently (rad, rad/s)."""

PENDULUM_Q = np.diag([1.0, 0.1]) / PENDULUM_X0_STD**2
"""Default state weight ``Q = diag(1, 0.1)/σ₀²`` (standard form ``xᵀQx``)."""

PENDULUM_R = np.array([[0.01]]) / PENDULUM_X0_STD**2
"""Default control weight ``R = 0.01/σ₀²`` (standard form ``uᵀRu``)."""


def pendulum_matrices(
    g: float = 10.0, l: float = 1.0, m: float = 1.0, dt: float = 0.05
) -> tuple[np.ndarray, np.ndarray]:
    """``A, B`` of the point-mass pendulum (2.1.2) linearised at upright with the notes' scheme (2.1.3).

    With ``α = g/l`` and inertia ``I = m l²``, ``θ̈ ≈ αθ + τ/I`` and
    ``θ' = θ + Δt θ̇ + ½Δt² θ̈``, ``θ̇' = θ̇ + Δt θ̈`` give::

        A = [[1 + ½Δt²α, Δt], [αΔt, 1]],      B = [[½Δt²], [Δt]] / I

    (the notes print ``c·Δt`` in A's lower-left entry; ``αΔt`` is the correct value).
    """
    g = as_scalar("g", g, minimum=0.0)
    l = as_scalar("l", l, minimum=0.0, strict=True)
    m = as_scalar("m", m, minimum=0.0, strict=True)
    dt = as_scalar("dt", dt, minimum=0.0, strict=True)
    alpha = g / l
    inertia = m * l * l
    A = np.array([[1.0 + 0.5 * dt * dt * alpha, dt], [alpha * dt, 1.0]])
    B = np.array([[0.5 * dt * dt], [dt]]) / inertia
    return A, B


def pendulum_defaults(
    n: int, Q: ArrayLike | None, R: ArrayLike | None, x0_mean: ArrayLike | None, x0_cov: ArrayLike | None
) -> dict[str, Any]:
    """Fill the pendulum family's defaults for an ``n``-dimensional state whose first two entries are θ, θ̇.

    Extra state entries (a stored command) get zero state weight and start exactly at zero.
    """
    Qd = np.zeros((n, n))
    Qd[:2, :2] = PENDULUM_Q
    cov = np.zeros((n, n))
    cov[:2, :2] = PENDULUM_X0_STD**2 * np.eye(2)
    return {
        "Q": Qd if Q is None else Q,
        "R": PENDULUM_R if R is None else R,
        "x0_mean": np.zeros(n) if x0_mean is None else x0_mean,
        "x0_cov": cov if x0_cov is None else x0_cov,
    }


def linear_pendulum_problem(
    *,
    g: float = 10.0,
    l: float = 1.0,
    m: float = 1.0,
    dt: float = 0.05,
    Q: ArrayLike | None = None,
    R: ArrayLike | None = None,
    Qf: ArrayLike | None = None,
    horizon: int = 200,
    x0_mean: ArrayLike | None = None,
    x0_cov: ArrayLike | None = None,
    offset: ArrayLike | None = None,
    noise_cov: ArrayLike | None = None,
) -> LQProblem:
    """The :class:`LQProblem` of ``LinearPendulum-v0`` (and, with ``offset``/``noise_cov``, its variants)."""
    A, B = pendulum_matrices(g, l, m, dt)
    d = pendulum_defaults(2, Q, R, x0_mean, x0_cov)
    return LQProblem.create(
        A, B, d["Q"], d["R"], horizon=as_horizon(horizon), Qf=Qf, offset=offset,
        noise_cov=noise_cov, x0_mean=d["x0_mean"], x0_cov=d["x0_cov"],
    )


@dataclass(frozen=True)
class PendulumParams:
    """The keyword arguments every linear pendulum task shares (``gym.make(id, **kwargs)`` maps onto it).

    A task's ``__init__`` takes its own arguments (``disturbance``, ``smoothness``, ...) and passes the rest
    to :meth:`from_kwargs`; an unknown keyword raises :class:`~lqr_gym.errors.ArgumentTypeError` (a
    ``TypeError``, as Python does for an unexpected keyword) naming it. Values are validated where they are
    used (the matrices by :func:`pendulum_matrices` and :meth:`LQProblem.create`, the env arguments by
    :class:`~lqr_gym.envs.linear_quadratic.LinearQuadraticEnv`), so every error names the argument.

    Attributes
    ----------
    g, l, m, dt
        Gravity (m/s²), rod length (m), point mass (kg) and time step (s) of (2.1.2), (2.1.3).
    Q, R, Qf
        Standard-form weights (default :data:`PENDULUM_Q`, :data:`PENDULUM_R`, no terminal cost).
    horizon
        Episode length ``T`` (default 200 steps, 10 s).
    x0_mean, x0_cov
        Initial distribution (default ``N(0, σ₀² I)``, ``σ₀ =`` :data:`PENDULUM_X0_STD`).
    action_bound, observe_time, render_mode, units, scales, region
        The env arguments of :class:`~lqr_gym.envs.linear_quadratic.LinearQuadraticEnv` (:meth:`env_kwargs`).
    """

    g: float = 10.0
    l: float = 1.0
    m: float = 1.0
    dt: float = 0.05
    Q: ArrayLike | None = None
    R: ArrayLike | None = None
    Qf: ArrayLike | None = None
    horizon: int = 200
    x0_mean: ArrayLike | None = None
    x0_cov: ArrayLike | None = None
    action_bound: ArrayLike = 1.0
    observe_time: bool = False
    render_mode: str | None = None
    units: str = "rl"
    scales: Scales | None = None
    region: float | None = None

    @classmethod
    def from_kwargs(cls, task: str, kwargs: dict[str, Any]) -> PendulumParams:
        """Read ``kwargs`` (the task's keyword arguments minus its own), refusing unknown names."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(kwargs) - names)
        if unknown:
            raise ArgumentTypeError(
                unknown[0], f"{task} got unexpected keyword argument(s) {unknown}; it accepts its own arguments "
                f"and {sorted(names)}"
            )
        return cls(**kwargs)

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``A, B`` of (2.1.3) for these ``g, l, m, dt``."""
        return pendulum_matrices(self.g, self.l, self.m, self.dt)

    def problem(self, *, offset: ArrayLike | None = None, noise_cov: ArrayLike | None = None) -> LQProblem:
        """:func:`linear_pendulum_problem` of these parameters."""
        return linear_pendulum_problem(
            g=self.g, l=self.l, m=self.m, dt=self.dt, Q=self.Q, R=self.R, Qf=self.Qf, horizon=self.horizon,
            x0_mean=self.x0_mean, x0_cov=self.x0_cov, offset=offset, noise_cov=noise_cov,
        )

    def env_kwargs(self) -> dict[str, Any]:
        """The arguments of ``LinearQuadraticEnv.__init__`` after the problem."""
        names = ("action_bound", "observe_time", "render_mode", "units", "scales", "region")
        return {k: getattr(self, k) for k in names}
