"""The data of a linear-quadratic (LQ) problem, validated once at construction.

An :class:`LQProblem` is the appendix's general problem (notes §2.7) over a finite horizon ``T``:

* dynamics, time-varying and affine with Gaussian process noise (2.3.5), (2.5.2)::

      x_{t+1} = A_t x_t + B_t u_t + c_t + ε_t,      ε_t ~ N(0, Σ_t)

* stage cost with cross and linear terms, ``t = 0 .. T-1``, and a terminal cost on ``x_T``.

Cost conventions
----------------
Internally every cost is stored in the appendix's **half form** (the ``H, g`` of the Taylor expansion,
notes §2.7)::

    c_t(x, u) = ½ xᵀQ_t x + xᵀP_t u + ½ uᵀR_t u + g_x,tᵀ x + g_u,tᵀ u + const_t
    c_T(x)    = ½ xᵀQ_f x + g_fᵀ x + const_f

Users usually write costs in the **standard form** of chapter 2.2 / the homogeneous form (2.3.11)::

    c_t(x, u) = xᵀQ x + 2 xᵀP u + uᵀR u + 2 g_xᵀ x + 2 g_uᵀ u + const
              = [x; u; 1]ᵀ [[Q, P, g_x], [Pᵀ, R, g_u], [g_xᵀ, g_uᵀ, const]] [x; u; 1]

which is what :meth:`LQProblem.create` takes by default (``cost_form="standard"``). The conversion
doubles ``Q, P, R, g_x, g_u`` and keeps the constant, so both forms describe the same cost; gains are
identical and the standard-form value matrix is half of the internal ``V`` (a test checks this).

A non-symmetric ``Q`` (or ``R``, ``Q_f``) is replaced by its symmetric part: ``xᵀQx`` only sees
``(Q + Qᵀ)/2`` (notes §2.1, exercise), so nothing about the cost changes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqr_gym.errors import InvalidArgumentError
from lqr_gym.validation import (
    as_finite_array,
    as_int,
    as_psd_matrix,
    as_scalar,
    as_shaped_array,
    check_allocation,
    check_positive_definite,
    check_psd,
    symmetric_part,
)

__all__ = ["CostForm", "LQProblem"]

FloatArray = NDArray[np.float64]
CostForm = Literal["standard", "half"]


def _stack(name: str, value: Any, T: int | None, shape: tuple[int, ...]) -> tuple[FloatArray, bool]:
    """Read ``value`` as one array of ``shape`` or a stack ``(T, *shape)``; return ``(stack, was_stack)``."""
    arr = as_finite_array(name, value)
    if arr.shape == shape:
        return arr, False
    if arr.ndim == len(shape) + 1 and arr.shape[1:] == shape:
        if T is not None and arr.shape[0] != T:
            raise InvalidArgumentError(
                name, f"a time-varying stack must have horizon T={T} entries, got {arr.shape[0]}"
            )
        return arr, True
    want = f"{shape}" if T is None else f"{shape} or ({T}, {', '.join(map(str, shape))})"
    raise InvalidArgumentError(name, f"expected shape {want}, got {arr.shape}")


def _dynamics_dims(A: ArrayLike, B: ArrayLike) -> tuple[FloatArray, FloatArray, int, int]:
    """``A`` (``(n, n)`` or a stack), ``B`` (``(n, m)`` or a stack) as arrays, with ``n, m >= 1``."""
    A_arr = as_finite_array("A", A, ndim=(2, 3))
    B_arr = as_finite_array("B", B, ndim=(2, 3))
    if A_arr.shape[-1] != A_arr.shape[-2]:
        raise InvalidArgumentError("A", f"must be square, got shape {A_arr.shape}")
    n = A_arr.shape[-1]
    if n < 1:
        raise InvalidArgumentError("A", "state dimension must be at least 1")
    if B_arr.shape[-2] != n:
        raise InvalidArgumentError("B", f"must have n={n} rows to match A, got shape {B_arr.shape}")
    m = B_arr.shape[-1]
    if m < 1:
        raise InvalidArgumentError("B", "control dimension must be at least 1")
    return A_arr, B_arr, n, m


def _broadcast(arr: FloatArray, was_stack: bool, T: int) -> FloatArray:
    if was_stack:
        return arr
    out = np.broadcast_to(arr, (T, *arr.shape))
    return out


@dataclass(frozen=True, eq=False)
class LQProblem:
    """A validated finite-horizon LQ problem in the internal half-form (see module docstring).

    Arrays are read-only stacks over time. Build one with :meth:`create`, which validates everything;
    the raw constructor trusts its arguments.

    Attributes
    ----------
    A, B, c
        Dynamics ``(T, n, n)``, ``(T, n, m)``, offsets ``(T, n)`` of (2.3.5).
    Q, P, R, gx, gu, const
        Stage-cost Hessian blocks ``(T, n, n)``, ``(T, n, m)``, ``(T, m, m)``, gradients ``(T, n)``,
        ``(T, m)`` and constants ``(T,)``, half form (notes §2.7).
    Qf, gf, constf
        Terminal cost on ``x_T`` (half form).
    noise_cov
        Process-noise covariance ``Σ_t`` ``(T, n, n)`` of (2.5.2).
    x0_mean, x0_cov
        Initial-state distribution ``N(x0_mean, x0_cov)``.
    time_invariant
        True when every stage quantity is the same at every ``t`` (enables infinite-horizon solves).
    """

    A: FloatArray
    B: FloatArray
    c: FloatArray
    Q: FloatArray
    P: FloatArray
    R: FloatArray
    gx: FloatArray
    gu: FloatArray
    const: FloatArray
    Qf: FloatArray
    gf: FloatArray
    constf: float
    noise_cov: FloatArray
    x0_mean: FloatArray
    x0_cov: FloatArray
    time_invariant: bool = field(default=False)

    # ------------------------------------------------------------------ sizes
    @property
    def horizon(self) -> int:
        """Number of stage costs ``T``."""
        return int(self.A.shape[0])

    @property
    def n(self) -> int:
        """State dimension."""
        return int(self.A.shape[1])

    @property
    def m(self) -> int:
        """Control dimension."""
        return int(self.B.shape[2])

    @property
    def is_affine(self) -> bool:
        """True when any offset, linear cost term or initial mean makes the problem affine."""
        return bool(np.any(self.c) or np.any(self.gx) or np.any(self.gu) or np.any(self.gf))

    @property
    def is_stochastic(self) -> bool:
        """True when the process noise is non-zero at some ``t``."""
        return bool(np.any(self.noise_cov))

    # ------------------------------------------------------------ construction
    @classmethod
    def create(
        cls,
        A: ArrayLike,
        B: ArrayLike,
        Q: ArrayLike,
        R: ArrayLike,
        *,
        horizon: int | None = None,
        P: ArrayLike | None = None,
        gx: ArrayLike | None = None,
        gu: ArrayLike | None = None,
        const: ArrayLike | None = None,
        offset: ArrayLike | None = None,
        noise_cov: ArrayLike | None = None,
        Qf: ArrayLike | None = None,
        gf: ArrayLike | None = None,
        constf: float = 0.0,
        x0_mean: ArrayLike | None = None,
        x0_cov: ArrayLike | None = None,
        cost_form: CostForm = "standard",
    ) -> LQProblem:
        """Validate and build a problem.

        Every matrix may be given once (time-invariant) or as a stack of ``T`` matrices (time-varying).

        Parameters
        ----------
        A, B
            Dynamics ``(n, n)`` / ``(n, m)`` or stacks ``(T, n, n)`` / ``(T, n, m)``.
        Q, R
            State and control cost weights; ``Q`` PSD, ``R`` PD (together with ``P``: the stage Hessian
            ``[[Q, P], [Pᵀ, R]]`` must be PSD).
        horizon
            ``T >= 1``; required unless some argument is a stack that fixes it.
        P
            Cross term ``(n, m)`` (default 0), as in the appendix.
        gx, gu, const
            Linear and constant cost terms (default 0); see the module docstring for their scaling.
        offset
            Dynamics offset ``c_t`` of (2.3.5) (default 0).
        noise_cov
            Process-noise covariance ``Σ`` (PSD, default 0).
        Qf, gf, constf
            Terminal cost on ``x_T`` (default 0: the notes' chapter-2.2 problem has none).
        x0_mean, x0_cov
            Initial distribution (default: the origin, exactly).
        cost_form
            ``"standard"`` (``xᵀQx + uᵀRu + ...``, chapter 2.2) or ``"half"`` (``½xᵀQx + ...``, appendix).

        Raises
        ------
        InvalidArgumentError
            (a ``ValueError``) naming the argument: wrong shape, mismatched sizes, NaN/inf, ``Q`` not PSD,
            ``R`` not PD, noise or initial covariance not PSD, horizon < 1.
        ArgumentTypeError
            (a ``TypeError``) for non-numeric input.
        """
        if cost_form not in ("standard", "half"):
            raise InvalidArgumentError("cost_form", f"must be 'standard' or 'half', got {cost_form!r}")
        T = None if horizon is None else as_int("horizon", horizon, minimum=1)

        A_arr, B_arr, n, m = _dynamics_dims(A, B)

        # Fix T from the first stack we see, then check every other argument against it.
        stacks: dict[str, tuple[FloatArray, bool]] = {}
        specs: list[tuple[str, Any, tuple[int, ...], Any]] = [
            ("A", A_arr, (n, n), None),
            ("B", B_arr, (n, m), None),
            ("Q", Q, (n, n), None),
            ("R", R, (m, m), None),
            ("P", P, (n, m), np.zeros((n, m))),
            ("gx", gx, (n,), np.zeros(n)),
            ("gu", gu, (m,), np.zeros(m)),
            ("const", const, (), np.zeros(())),
            ("offset", offset, (n,), np.zeros(n)),
            ("noise_cov", noise_cov, (n, n), np.zeros((n, n))),
        ]
        for name, value, shape, default in specs:
            if value is None:
                if default is None:
                    raise InvalidArgumentError(name, "is required")
                value = default
            arr, was_stack = _stack(name, value, T, shape)
            if was_stack and T is None:
                T = arr.shape[0]
            stacks[name] = (arr, was_stack)
        if T is None:
            raise InvalidArgumentError(
                "horizon", "is required when every matrix is time-invariant (give horizon=T >= 1)"
            )
        if T < 1:
            raise InvalidArgumentError("horizon", f"must be >= 1, got {T}")
        # The stacks below hold T entries each: refuse a size the machine cannot hold, before allocating.
        check_allocation("horizon", T * (3 * n * n + 2 * n * m + 2 * m * m + 3 * n + 2 * m + 1),
                         f"the problem's {T}-step stacks (n={n}, m={m})")
        # Second pass: stacks found before T was known must match it.
        for name, (arr, was_stack) in stacks.items():
            if was_stack and arr.shape[0] != T:
                raise InvalidArgumentError(
                    name, f"a time-varying stack must have horizon T={T} entries, got {arr.shape[0]}"
                )
        time_invariant = not any(was for _, was in stacks.values())
        S = {name: _broadcast(arr, was, T) for name, (arr, was) in stacks.items()}

        Qs = symmetric_part(S["Q"])
        Rs = symmetric_part(S["R"])
        check_psd("Q", Qs)
        check_positive_definite("R", Rs)
        H = np.concatenate(
            [
                np.concatenate([Qs, S["P"]], axis=2),
                np.concatenate([np.swapaxes(S["P"], 1, 2), Rs], axis=2),
            ],
            axis=1,
        )
        if np.any(S["P"]):
            check_psd("P", H)  # the joint stage Hessian must be convex
        check_psd("noise_cov", S["noise_cov"])

        Qf_arr = as_psd_matrix("Qf", Qf, n)
        gf_arr = as_shaped_array("gf", gf, (n,), default=np.zeros(n))
        constf_value = as_scalar("constf", constf)
        m0 = as_shaped_array("x0_mean", x0_mean, (n,), default=np.zeros(n))
        S0 = as_psd_matrix("x0_cov", x0_cov, n)

        scale = 2.0 if cost_form == "standard" else 1.0
        # Convert to the half form first, then check finiteness: 2·Q overflows for Q ≳ 9e307.
        half = {"Q": scale * Qs, "P": scale * S["P"], "R": scale * Rs, "gx": scale * S["gx"],
                "gu": scale * S["gu"], "Qf": scale * Qf_arr, "gf": scale * gf_arr}
        for name, arr in half.items():
            if not np.isfinite(arr).all():
                raise InvalidArgumentError(
                    name, f"overflows float64 in the half form used internally (2·{name} for cost_form="
                    "'standard'); scale the cost down (gains do not change when every cost term is scaled)"
                )

        def ro(x: FloatArray) -> FloatArray:
            x = np.ascontiguousarray(x)
            x.setflags(write=False)
            return x

        return cls(
            A=ro(S["A"]),
            B=ro(S["B"]),
            c=ro(S["offset"]),
            Q=ro(half["Q"]),
            P=ro(half["P"]),
            R=ro(half["R"]),
            gx=ro(half["gx"]),
            gu=ro(half["gu"]),
            const=ro(np.array(S["const"], dtype=np.float64)),
            Qf=ro(half["Qf"]),
            gf=ro(half["gf"]),
            constf=constf_value,
            noise_cov=ro(symmetric_part(S["noise_cov"])),
            x0_mean=ro(m0),
            x0_cov=ro(S0),
            time_invariant=time_invariant,
        )

    # ------------------------------------------------------------------ costs
    def stage_cost(self, t: int, x: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
        """Stage cost ``c_t(x, u)`` for one ``(n,)`` / ``(m,)`` pair or batches ``(N, n)`` / ``(N, m)``."""
        xa = np.asarray(x, dtype=np.float64)
        ua = np.asarray(u, dtype=np.float64)
        quad = 0.5 * np.einsum("...i,ij,...j->...", xa, self.Q[t], xa)
        quad = quad + np.einsum("...i,ij,...j->...", xa, self.P[t], ua)
        quad = quad + 0.5 * np.einsum("...i,ij,...j->...", ua, self.R[t], ua)
        return np.asarray(quad + xa @ self.gx[t] + ua @ self.gu[t] + self.const[t])

    def terminal_cost(self, x: ArrayLike) -> NDArray[np.float64]:
        """Terminal cost ``c_T(x)`` for ``(n,)`` or ``(N, n)``."""
        xa = np.asarray(x, dtype=np.float64)
        return np.asarray(0.5 * np.einsum("...i,ij,...j->...", xa, self.Qf, xa) + xa @ self.gf + self.constf)

    def with_horizon(self, horizon: int) -> LQProblem:
        """The same time-invariant problem over a different horizon."""
        if not self.time_invariant:
            raise InvalidArgumentError("horizon", "only a time-invariant problem can change its horizon")
        T = as_int("horizon", horizon, minimum=1)
        return LQProblem.create(
            self.A[0], self.B[0], self.Q[0], self.R[0], horizon=T, P=self.P[0], gx=self.gx[0],
            gu=self.gu[0], const=self.const[0], offset=self.c[0], noise_cov=self.noise_cov[0],
            Qf=self.Qf, gf=self.gf, constf=self.constf, x0_mean=self.x0_mean, x0_cov=self.x0_cov,
            cost_form="half",
        )

    def rescaled(self, state_scale: ArrayLike, action_scale: ArrayLike, cost_scale: float) -> LQProblem:
        r"""The same problem in new units: ``x = S x'``, ``u = D u'``, ``cost = c · cost'``.

        ``S = diag(state_scale)``, ``D = diag(action_scale)`` (every entry finite and ``> 0``) and ``c =
        cost_scale > 0``. A linear change of coordinates keeps the problem exactly LQ; in the new units::

            A' = S⁻¹ A S,   B' = S⁻¹ B D,   c' = S⁻¹ c,   Σ' = S⁻¹ Σ S⁻¹,   x0' ~ N(S⁻¹ μ₀, S⁻¹ Σ₀ S⁻¹)
            Q' = S Q S / c,   P' = S P D / c,   R' = D R D / c,   g_x' = S g_x / c,   g_u' = D g_u / c,
            const' = const / c,   Q_f' = S Q_f S / c,   g_f' = S g_f / c,   const_f' = const_f / c

        so every policy's cost in the new units is its cost in the old ones divided by ``c``, the optimal
        gains map as ``K' = D⁻¹ K S``, ``k' = D⁻¹ k`` and the value as ``V' = S V S / c`` (pure: ``self`` is
        unchanged). Congruences keep every PSD/PD property, so nothing needs re-validating.

        Raises
        ------
        InvalidArgumentError
            Naming ``state_scale`` / ``action_scale`` / ``cost_scale``: wrong shape, not finite, not ``> 0``.
        """
        s = as_finite_array("state_scale", state_scale, ndim=1)
        d = as_finite_array("action_scale", action_scale, ndim=1)
        cs = as_finite_array("cost_scale", cost_scale)
        if s.shape != (self.n,):
            raise InvalidArgumentError("state_scale", f"expected shape ({self.n},), got {s.shape}")
        if d.shape != (self.m,):
            raise InvalidArgumentError("action_scale", f"expected shape ({self.m},), got {d.shape}")
        if cs.shape != ():
            raise InvalidArgumentError("cost_scale", f"expected a scalar, got shape {cs.shape}")
        for name, v in (("state_scale", s), ("action_scale", d), ("cost_scale", cs)):
            if np.any(v <= 0.0):
                raise InvalidArgumentError(name, f"must be > 0, got {v}")
        c = float(cs)
        si = 1.0 / s

        def ro(x: Any) -> FloatArray:
            out = np.ascontiguousarray(x, dtype=np.float64)
            out.setflags(write=False)
            return out

        return LQProblem(
            A=ro(si[:, None] * self.A * s),
            B=ro(si[:, None] * self.B * d),
            c=ro(self.c * si),
            Q=ro(s[:, None] * self.Q * s / c),
            P=ro(s[:, None] * self.P * d / c),
            R=ro(d[:, None] * self.R * d / c),
            gx=ro(self.gx * s / c),
            gu=ro(self.gu * d / c),
            const=ro(self.const / c),
            Qf=ro(s[:, None] * self.Qf * s / c),
            gf=ro(self.gf * s / c),
            constf=float(self.constf / c),
            noise_cov=ro(si[:, None] * self.noise_cov * si),
            x0_mean=ro(self.x0_mean * si),
            x0_cov=ro(si[:, None] * self.x0_cov * si),
            time_invariant=self.time_invariant,
        )
