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

from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqr_gym.errors import InvalidArgumentError
from lqr_gym.validation import (
    as_finite_array,
    as_int,
    as_psd_matrix,
    as_scalar,
    as_shaped_array,
    as_stage_or_stack,
    check_allocation,
    check_positive_definite,
    check_psd,
    symmetric_part,
)

__all__ = ["CostForm", "LQProblem"]

FloatArray = NDArray[np.float64]
CostForm = Literal["standard", "half"]


_STAGE_FIELDS = ("A", "B", "c", "Q", "P", "R", "gx", "gu", "const", "noise_cov")
"""The per-step fields of :class:`LQProblem` (time axis first)."""


def _one_stage(arr: NDArray[Any]) -> bool:
    """Whether the stack ``arr`` is ONE stage broadcast over the horizon: stride zero along its time axis."""
    return arr.strides[0] == 0


def _read_only(arr: ArrayLike) -> FloatArray:
    """``arr`` as a contiguous float64 array, marked read-only."""
    out = np.ascontiguousarray(arr, dtype=np.float64)
    out.setflags(write=False)
    return out


def _broadcast_stage(stage: ArrayLike, T: int) -> FloatArray:
    """A read-only ``(T, *stage.shape)`` view of one stage (a copy of it), with stride zero along ``t``.

    ``O(stage)`` memory whatever ``T``: this is how a time-invariant quantity is stored.
    """
    one = np.array(stage, dtype=np.float64)
    one.setflags(write=False)
    return np.broadcast_to(one, (T, *one.shape))


def _stagewise(arr: FloatArray, f: Any) -> FloatArray:
    """``f`` applied to a stage stack, on its one stage when it is a broadcast one (then broadcast again).

    ``f`` maps a ``(S, ...)`` array to a ``(S, ...)`` array, stage by stage (any ``S``).
    """
    if _one_stage(arr):
        return _broadcast_stage(f(arr[:1])[0], arr.shape[0])
    return _read_only(f(arr))


class _Stage(NamedTuple):
    """One stage quantity while :meth:`LQProblem.create` works on it.

    ``value`` is ``(1, *shape)`` when the caller gave one matrix (time-invariant) and ``(T, *shape)`` when they
    gave a stack (``stacked``): every check and conversion runs on the distinct stages only.
    """

    value: FloatArray
    stacked: bool

    def with_value(self, value: FloatArray) -> _Stage:
        """The same kind of quantity (one stage or a stack) with new values."""
        return _Stage(value, self.stacked)

    def field(self, T: int) -> FloatArray:
        """The problem's ``(T, *shape)`` field: the stack itself, or the one stage broadcast (zero stride)."""
        return _read_only(self.value) if self.stacked else _broadcast_stage(self.value[0], T)


def _check_cost_form(cost_form: Any) -> None:
    """``cost_form`` must be ``"standard"`` or ``"half"``."""
    if cost_form not in ("standard", "half"):
        raise InvalidArgumentError("cost_form", f"must be 'standard' or 'half', got {cost_form!r}")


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


def _stage_specs(n: int, m: int) -> list[tuple[str, tuple[int, ...], Any]]:
    """``(argument, shape of one stage, default)`` of every stage argument of :meth:`LQProblem.create`, in the
    order they are checked (``None``: required)."""
    return [
        ("A", (n, n), None),
        ("B", (n, m), None),
        ("Q", (n, n), None),
        ("R", (m, m), None),
        ("P", (n, m), np.zeros((n, m))),
        ("gx", (n,), np.zeros(n)),
        ("gu", (m,), np.zeros(m)),
        ("const", (), np.zeros(())),
        ("offset", (n,), np.zeros(n)),
        ("noise_cov", (n, n), np.zeros((n, n))),
    ]


def _read_stage(name: str, value: Any, T: int | None, shape: tuple[int, ...], default: Any) -> _Stage:
    """One stage argument (:func:`~lqr_gym.validation.as_stage_or_stack`) as a :class:`_Stage`."""
    arr, stacked = as_stage_or_stack(name, value, shape, T, default=default)
    return _Stage(arr if stacked else arr[None], stacked)


def _resolved_horizon(T: int | None) -> int:
    """The horizon, given or fixed by a stack: refused when nothing fixed it, or below 1."""
    if T is None:
        raise InvalidArgumentError(
            "horizon", "is required when every matrix is time-invariant (give horizon=T >= 1)"
        )
    if T < 1:
        raise InvalidArgumentError("horizon", f"must be >= 1, got {T}")
    return T


def _check_stack_budget(T: int, n: int, m: int) -> None:
    """Refuse (naming ``horizon``) a time-varying problem whose ``T``-step stacks exceed the memory budget:
    the checks and conversions of :meth:`LQProblem.create` hold ``T`` entries per stacked quantity."""
    check_allocation("horizon", T * (3 * n * n + 2 * n * m + 2 * m * m + 3 * n + 2 * m + 1),
                     f"the problem's {T}-step stacks (n={n}, m={m})")


def _read_stages(values: dict[str, Any], n: int, m: int, T: int | None) -> tuple[dict[str, _Stage], int]:
    """Every stage argument read by :func:`_read_stage`, and the horizon.

    The first stack fixes ``T`` when ``horizon`` was not given, and every other argument is checked against it.
    A time-varying problem's stacks are checked against the memory budget (:func:`check_allocation`) before
    anything is computed from them; a time-invariant one stores one stage of each, whatever ``T``.
    """
    stages: dict[str, _Stage] = {}
    for name, shape, default in _stage_specs(n, m):
        stage = _read_stage(name, values[name], T, shape, default)
        if stage.stacked and T is None:
            T = stage.value.shape[0]
        stages[name] = stage
    T = _resolved_horizon(T)
    if any(stage.stacked for stage in stages.values()):
        _check_stack_budget(T, n, m)
    for name, stage in stages.items():  # stacks read before T was known must match it
        if stage.stacked and stage.value.shape[0] != T:
            raise InvalidArgumentError(
                name, f"a time-varying stack must have horizon T={T} entries, got {stage.value.shape[0]}"
            )
    return stages, T


def _joint_hessian(Q: FloatArray, P: FloatArray, R: FloatArray) -> FloatArray:
    """The stage Hessians ``[[Q_t, P_t], [P_tᵀ, R_t]]`` (stacks of one stage or ``T``, broadcast together)."""
    S = max(Q.shape[0], P.shape[0], R.shape[0])
    Qb, Pb, Rb = (np.broadcast_to(X, (S, *X.shape[1:])) for X in (Q, P, R))
    return np.concatenate(
        [np.concatenate([Qb, Pb], axis=2), np.concatenate([np.swapaxes(Pb, 1, 2), Rb], axis=2)], axis=1
    )


def _check_stage_costs(stages: dict[str, _Stage]) -> dict[str, _Stage]:
    """Symmetrise ``Q``, ``R``, ``noise_cov`` and check definiteness: ``Q`` PSD, ``R`` PD, the joint stage
    Hessian PSD when ``P`` is non-zero (the cost must be convex), ``noise_cov`` PSD. Returns the stages with
    the symmetric parts in place (``xᵀQx`` only sees them)."""
    Qs = symmetric_part(stages["Q"].value)
    Rs = symmetric_part(stages["R"].value)
    check_psd("Q", Qs)
    check_positive_definite("R", Rs)
    P = stages["P"].value
    if np.any(P):
        check_psd("P", _joint_hessian(Qs, P, Rs))
    check_psd("noise_cov", stages["noise_cov"].value)
    return {**stages, "Q": stages["Q"].with_value(Qs), "R": stages["R"].with_value(Rs),
            "noise_cov": stages["noise_cov"].with_value(symmetric_part(stages["noise_cov"].value))}


def _read_terminal_and_start(
    n: int, Qf: ArrayLike | None, gf: ArrayLike | None, constf: Any, x0_mean: ArrayLike | None,
    x0_cov: ArrayLike | None,
) -> tuple[FloatArray, FloatArray, float, FloatArray, FloatArray]:
    """The terminal cost ``(Q_f, g_f, const_f)`` (``Q_f`` symmetrised, PSD) and the initial distribution
    ``(mean, cov)`` (``cov`` symmetrised, PSD); ``None`` gives zeros."""
    Qf_arr = as_psd_matrix("Qf", Qf, n)
    gf_arr = as_shaped_array("gf", gf, (n,), default=np.zeros(n))
    constf_value = as_scalar("constf", constf)
    mean = as_shaped_array("x0_mean", x0_mean, (n,), default=np.zeros(n))
    cov = as_psd_matrix("x0_cov", x0_cov, n)
    return Qf_arr, gf_arr, constf_value, mean, cov


def _to_half_form(cost_form: CostForm, stages: dict[str, _Stage], Qf: FloatArray,
                  gf: FloatArray) -> tuple[dict[str, _Stage], FloatArray, FloatArray]:
    """The cost in the internal half form (module docstring): ``Q, P, R, g_x, g_u, Q_f, g_f`` doubled for
    ``cost_form="standard"``, kept for ``"half"``; a doubled entry that overflows float64 is refused."""
    scale = 2.0 if cost_form == "standard" else 1.0
    # Convert to the half form first, then check finiteness: 2·Q overflows for Q ≳ 9e307.
    half = {name: scale * stages[name].value for name in ("Q", "P", "R", "gx", "gu")}
    half.update(Qf=scale * Qf, gf=scale * gf)
    for name, arr in half.items():
        if not np.isfinite(arr).all():
            raise InvalidArgumentError(
                name, f"overflows float64 in the half form used internally (2·{name} for cost_form="
                "'standard'); scale the cost down (gains do not change when every cost term is scaled)"
            )
    out = dict(stages)
    for name in ("Q", "P", "R", "gx", "gu"):
        out[name] = stages[name].with_value(half[name])
    return out, half["Qf"], half["gf"]


@dataclass(frozen=True, eq=False)
class LQProblem:
    """A validated finite-horizon LQ problem in the internal half-form (see module docstring).

    Arrays are read-only stacks over time. A quantity given once is stored as that one stage broadcast over
    the horizon (:func:`numpy.broadcast_to`: a view with stride zero along ``t``), so a time-invariant problem
    costs ``O(n²)`` memory whatever ``T``; code that needs contiguous data takes one stage (``A[0]``) when
    :attr:`time_invariant` instead of copying the stack. Build one with :meth:`create`, which validates
    everything; the raw constructor trusts its arguments.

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
    def time_invariant(self) -> bool:
        """True when every stage quantity is one stage broadcast over the horizon — as :meth:`create` stores
        a quantity given once — and so the same at every ``t`` (enables infinite-horizon solves).

        Derived from the arrays (stride zero along ``t``), so it cannot disagree with them; a problem whose
        stacks were given in full is time-varying even if they repeat one stage (see :meth:`constant_in_time`).
        """
        return all(_one_stage(getattr(self, name)) for name in _STAGE_FIELDS)

    def constant_in_time(self, *names: str) -> bool:
        """Whether the named stage quantities (``"A"``, ``"c"``, ``"Q"``, ...; default all) are the same at every
        ``t``: immediate for a broadcast stage, a comparison of the values for a stack given in full."""
        for name in names or _STAGE_FIELDS:
            if name not in _STAGE_FIELDS:
                raise InvalidArgumentError("names", f"{name!r} is not a stage quantity (one of {_STAGE_FIELDS})")
            arr = getattr(self, name)
            if not (_one_stage(arr) or bool(np.all(arr == arr[:1]))):
                return False
        return True

    def _distinct(self, name: str) -> FloatArray:
        """The distinct stages of a field: its one stage ``(1, ...)`` when broadcast, else the whole stack."""
        arr: FloatArray = getattr(self, name)
        return arr[:1] if _one_stage(arr) else arr

    @property
    def is_affine(self) -> bool:
        """True when any offset, linear cost term or initial mean makes the problem affine."""
        return bool(np.any(self._distinct("c")) or np.any(self._distinct("gx")) or np.any(self._distinct("gu"))
                    or np.any(self.gf))

    @property
    def is_stochastic(self) -> bool:
        """True when the process noise is non-zero at some ``t``."""
        return bool(np.any(self._distinct("noise_cov")))

    # ------------------------------------------------------------ copies
    def __getstate__(self) -> dict[str, Any]:
        """Pickle and :mod:`copy` state: ONE stage of each broadcast quantity, not ``T`` copies (NumPy would
        write a broadcast view out in full, and the copy would no longer be time-invariant)."""
        state = dict(self.__dict__)
        once = [name for name in _STAGE_FIELDS if _one_stage(state[name])]
        for name in once:
            state[name] = np.array(state[name][0])
        state["_horizon"] = self.horizon
        state["_broadcast"] = once
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`__getstate__`: broadcast the stored stages again, every array read-only."""
        state = dict(state)
        state.pop("time_invariant", None)  # a stored field before it was derived from the arrays
        T = state.pop("_horizon", None)
        once = set(state.pop("_broadcast", ()))
        for name, value in state.items():
            if isinstance(value, np.ndarray):
                value = _broadcast_stage(value, int(T)) if name in once else _read_only(value)
            object.__setattr__(self, name, value)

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

        Every matrix may be given once (time-invariant) or as a stack of ``T`` matrices (time-varying). A
        matrix given once is stored once, broadcast over the horizon: a time-invariant problem costs ``O(n²)``
        memory whatever ``T`` (what needs per-step storage, such as :func:`lqr_gym.solvers.solve_lqr`'s
        ``K_t, V_t``, checks its own budget).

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
        _check_cost_form(cost_form)
        T = None if horizon is None else as_int("horizon", horizon, minimum=1)
        A_arr, B_arr, n, m = _dynamics_dims(A, B)
        values = {"A": A_arr, "B": B_arr, "Q": Q, "R": R, "P": P, "gx": gx, "gu": gu, "const": const,
                  "offset": offset, "noise_cov": noise_cov}
        stages, T = _read_stages(values, n, m, T)
        stages = _check_stage_costs(stages)
        Qf_arr, gf_arr, constf_value, mean, cov = _read_terminal_and_start(n, Qf, gf, constf, x0_mean, x0_cov)
        stages, Qf_half, gf_half = _to_half_form(cost_form, stages, Qf_arr, gf_arr)
        f = {name: stage.field(T) for name, stage in stages.items()}
        return cls(
            A=f["A"], B=f["B"], c=f["offset"], Q=f["Q"], P=f["P"], R=f["R"], gx=f["gx"], gu=f["gu"],
            const=f["const"], Qf=_read_only(Qf_half), gf=_read_only(gf_half), constf=constf_value,
            noise_cov=f["noise_cov"], x0_mean=_read_only(mean), x0_cov=_read_only(cov),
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
        # Stage by stage, on the one stage of a broadcast quantity (a time-invariant problem stays O(n²)).
        return LQProblem(
            A=_stagewise(self.A, lambda A: si[:, None] * A * s),
            B=_stagewise(self.B, lambda B: si[:, None] * B * d),
            c=_stagewise(self.c, lambda off: off * si),
            Q=_stagewise(self.Q, lambda Q: s[:, None] * Q * s / c),
            P=_stagewise(self.P, lambda P: s[:, None] * P * d / c),
            R=_stagewise(self.R, lambda R: d[:, None] * R * d / c),
            gx=_stagewise(self.gx, lambda gx: gx * s / c),
            gu=_stagewise(self.gu, lambda gu: gu * d / c),
            const=_stagewise(self.const, lambda const: const / c),
            Qf=_read_only(s[:, None] * self.Qf * s / c),
            gf=_read_only(self.gf * s / c),
            constf=float(self.constf / c),
            noise_cov=_stagewise(self.noise_cov, lambda N: si[:, None] * N * si),
            x0_mean=_read_only(self.x0_mean * si),
            x0_cov=_read_only(si[:, None] * self.x0_cov * si),
        )
