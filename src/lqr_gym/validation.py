"""Argument checking shared by problems, envs and agents.

Each function either returns a clean float array or raises a typed error that names the argument.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError

__all__ = [
    "MAX_ALLOCATION_BYTES",
    "MAX_HORIZON",
    "MAX_NUM_ENVS",
    "MIN_ACTION_BOUND",
    "as_action_bound",
    "as_bool",
    "as_bounds",
    "as_finite_array",
    "as_horizon",
    "as_int",
    "as_num_envs",
    "as_positive_float",
    "as_psd_matrix",
    "as_scalar",
    "as_shaped_array",
    "as_stage_or_stack",
    "check_allocation",
    "check_positive_definite",
    "check_psd",
    "control_bounds",
    "symmetric_part",
]

FloatArray = NDArray[np.float64]


def as_finite_array(name: str, value: Any, *, ndim: int | tuple[int, ...] | None = None) -> FloatArray:
    """Convert ``value`` to a float64 array, refusing non-numeric input and NaN/inf.

    Parameters
    ----------
    name
        Argument name used in error messages.
    value
        Anything :func:`numpy.asarray` accepts that holds real numbers (integer, float, or complex with
        zero imaginary part). Refused with :class:`~lqr_gym.errors.ArgumentTypeError`: ``None``, strings,
        bools and bool arrays, datetime/timedelta, object arrays and masked arrays (their masked entries
        would silently become numbers).
    ndim
        Allowed number(s) of dimensions, or ``None`` for any.
    """
    allowed = None if ndim is None else ((ndim,) if isinstance(ndim, int) else ndim)
    if (type(value) is np.ndarray and value.dtype == np.float64 and (allowed is None or value.ndim in allowed)
            and np.isfinite(value).all()):
        return value.copy()  # fast path (the common case inside solvers); errors take the general path
    if value is None:
        raise ArgumentTypeError(name, "expected an array of real numbers, got None")
    if isinstance(value, (str, bytes, dict, set)):
        raise ArgumentTypeError(name, f"expected an array of real numbers, got {type(value).__name__}")
    _refuse_container(name, value)
    try:
        arr = np.asarray(value)
    except Exception as exc:  # ragged nested lists and the like
        raise InvalidArgumentError(name, f"could not be read as an array ({exc})") from None
    _refuse_dtype(name, arr.dtype)
    if np.iscomplexobj(arr):
        if np.any(np.imag(arr) != 0):
            raise ArgumentTypeError(name, "expected real numbers, got complex values")
        arr = np.real(arr)
    arr = arr.astype(np.float64, copy=True)
    if allowed is not None:
        if arr.ndim not in allowed:
            raise InvalidArgumentError(
                name, f"expected {' or '.join(map(str, allowed))} dimensions, got shape {arr.shape}"
            )
    if not np.all(np.isfinite(arr)):
        raise InvalidArgumentError(name, "contains NaN or inf")
    return arr


def as_int(name: str, value: Any, *, minimum: int | None = None) -> int:
    """Return ``value`` as an ``int``, refusing bools, floats with a fraction and other types."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Integral, np.integer)):
        if isinstance(value, (float, np.floating)) and float(value).is_integer():
            value = int(value)
        else:
            raise ArgumentTypeError(name, f"expected an integer, got {value!r}")
    out = int(value)
    if minimum is not None and out < minimum:
        raise InvalidArgumentError(name, f"must be >= {minimum}, got {out}")
    return out


def symmetric_part(M: FloatArray) -> FloatArray:
    """``(M + Mᵀ)/2`` over the last two axes: ``xᵀMx`` only sees this part (notes §2.1, exercise)."""
    return 0.5 * M + 0.5 * np.swapaxes(M, -1, -2)  # halves first: no overflow for entries near 1.8e308


def _tolerance(M: FloatArray) -> float:
    """``1e-10·max|M|``: relative, so a matrix and any positive multiple of it (1e-150 … 1e150) get the
    same verdict (a cost scaled as a whole describes the same problem)."""
    scale = float(np.max(np.abs(M))) if M.size else 0.0
    return 1e-10 * scale


def _eigvalsh(M: FloatArray) -> FloatArray:
    """Eigenvalues of the symmetric part, computed on ``M / 2^e`` (exact) so that entries near the ends of
    the float64 range neither overflow nor underflow inside LAPACK."""
    top = float(np.max(np.abs(M))) if M.size else 0.0
    e = int(np.frexp(top)[1]) if 0.0 < top < np.inf else 0
    return np.ldexp(np.linalg.eigvalsh(symmetric_part(np.ldexp(M, -e))), e)


def check_psd(name: str, M: FloatArray) -> None:
    """Raise unless every matrix in the stack ``M`` (..., n, n) is positive semi-definite."""
    if M.shape[-1] == 0:
        return
    eig = _eigvalsh(M)
    lowest = float(np.min(eig))
    if lowest < -_tolerance(M):
        where = ""
        if M.ndim == 3:
            where = f" (at t={int(np.argmin(eig.min(axis=-1)))})"
        raise InvalidArgumentError(
            name, f"must be positive semi-definite; smallest eigenvalue is {lowest:.6g}{where}"
        )


def check_positive_definite(name: str, M: FloatArray) -> None:
    """Raise unless every matrix in the stack ``M`` (..., n, n) is positive definite.

    "Positive definite" is relative: the smallest eigenvalue must exceed ``1e-12·max|M|``; a singular (or
    numerically singular) matrix is refused.
    """
    eig = _eigvalsh(M)
    lowest = float(np.min(eig))
    if lowest <= _tolerance(M) * 1e-2:
        where = ""
        if M.ndim == 3:
            where = f" (at t={int(np.argmin(eig.min(axis=-1)))})"
        raise InvalidArgumentError(
            name, f"must be positive definite; smallest eigenvalue is {lowest:.6g}{where}"
        )


# --------------------------------------------------------------------------- kinds of values refused as numbers
def _refuse_container(name: str, value: Any) -> None:
    """Refuse containers that :func:`numpy.asarray` would convert while silently losing information.

    A masked array converts to its raw data, masked entries included. (Bools, timedeltas and the like are
    caught by their dtype, in :func:`_refuse_dtype`.)
    """
    if isinstance(value, np.ma.MaskedArray):
        raise ArgumentTypeError(
            name, "masked arrays are not accepted (masked entries have no value); pass value.filled(x) or "
            "a plain array"
        )


def _refuse_dtype(name: str, dtype: np.dtype[Any]) -> None:
    """Refuse every dtype except integers, floats and complex numbers (bools and timedeltas included)."""
    if dtype.kind == "b":
        raise ArgumentTypeError(name, "expected real numbers, got booleans")
    if dtype.kind not in "iufc":  # m/M: timedelta/datetime, O: objects, U/S/V: text and records
        raise ArgumentTypeError(name, f"expected real numbers, got dtype {dtype}")


# =========================================================================== scalars, flags, bounds and sizes
# (envs, dynamics parameters, references; kept in one block, apart from the array and matrix checks above)
MIN_ACTION_BOUND = float(np.finfo(np.float32).tiny)
"""Smallest accepted action bound (``float32``'s smallest normal number, ≈ 1.2e-38): the action Box is
``float32``, and a bound below it would round to a zero-width (or subnormal) Box."""

MAX_FLOAT32 = float(np.finfo(np.float32).max)
"""Largest accepted action bound (≈ 3.4e38): every Box bound must be finite in ``float32``."""

MAX_HORIZON = 100_000
"""Largest accepted episode length ``T`` of an env (500× the default 200 steps). Every finite-horizon
solution has ``T`` gains and value matrices, and a linear env precomputes one packed step matrix per step,
so a longer horizon means gigabytes; refused up front with a typed error instead of a ``MemoryError``."""

MAX_NUM_ENVS = 1_000_000
"""Largest accepted ``num_envs`` of a native vector env (its state is ``(p, num_envs)`` floats)."""

MAX_ALLOCATION_BYTES = 2 * 1024**3
"""Largest array budget (bytes) an env may precompute (per-step matrices, noise blocks, vector state)."""


def as_bool(name: str, value: Any) -> bool:
    """Return ``value`` if it is a ``bool`` (or ``numpy.bool_``), else raise :class:`ArgumentTypeError`."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ArgumentTypeError(name, f"expected True or False, got {value!r}")


def as_scalar(name: str, value: Any, *, minimum: float | None = None, strict: bool = False) -> float:
    """A finite real scalar (anything :func:`as_finite_array` reads with shape ``()``), optionally
    ``>= minimum`` (``> minimum`` with ``strict=True``)."""
    arr = as_finite_array(name, value)
    if arr.shape != ():
        raise InvalidArgumentError(name, f"expected a scalar, got shape {arr.shape}")
    out = float(arr)
    if minimum is not None and (out <= minimum if strict else out < minimum):
        raise InvalidArgumentError(name, f"must be {'>' if strict else '>='} {minimum:g}, got {out:g}")
    return out


def as_positive_float(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """A Python or NumPy real number (not a bool, not an array) that is finite and ``> 0`` (``>= 0`` with
    ``allow_zero``), as a ``float``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ArgumentTypeError(name, f"expected a real number, got {value!r}")
    out = float(value)
    if not np.isfinite(out):
        raise InvalidArgumentError(name, f"must be finite, got {out}")
    if out < 0 or (out == 0 and not allow_zero):
        raise InvalidArgumentError(name, f"must be {'>= 0' if allow_zero else '> 0'}, got {out}")
    return out


def as_bounds(
    lower: Any, upper: Any, m: int, *, names: tuple[str, str] = ("lower", "upper")
) -> tuple[FloatArray, FloatArray]:
    """The one check of box limits ``lower ≤ u ≤ upper`` on an ``m``-vector (control limits, box-QP bounds).

    Each limit is ``None`` (unbounded: ``∓inf``), a scalar or ``(m,)`` real numbers; NaN is refused, ``±inf``
    allowed, and ``lower ≤ upper`` elementwise. ``names`` are the argument names the errors use.

    Returns
    -------
    lower, upper
        ``(m,)`` float64 arrays.
    """
    out: list[FloatArray] = []
    for name, value, default in ((names[0], lower, -np.inf), (names[1], upper, np.inf)):
        if value is None:
            out.append(np.full(m, default))
            continue
        if isinstance(value, (str, bytes)):
            raise ArgumentTypeError(name, f"expected real numbers, got {value!r}")
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise ArgumentTypeError(name, f"expected real numbers, got {value!r}") from None
        if arr.ndim == 0:
            arr = np.full(m, float(arr))
        if arr.shape != (m,):
            raise InvalidArgumentError(name, f"expected a scalar or shape ({m},), got {arr.shape}")
        if np.isnan(arr).any():
            raise InvalidArgumentError(name, "contains NaN")
        out.append(arr)
    lo, hi = out
    if np.any(lo > hi):
        i = int(np.argmax(lo > hi))
        raise InvalidArgumentError(
            f"{names[0]}, {names[1]}", f"inverted limits in dimension {i}: {names[0]}={lo[i]} > {names[1]}={hi[i]}"
        )
    return lo, hi


def control_bounds(
    lower: Any, upper: Any, m: int
) -> tuple[FloatArray | None, FloatArray | None]:
    """:func:`as_bounds` for control limits, with ``(None, None)`` when no limit is finite (an unconstrained solve)."""
    lo, hi = as_bounds(lower, upper, m)
    if np.all(np.isinf(lo)) and np.all(np.isinf(hi)):
        return None, None
    return lo, hi


def as_action_bound(value: Any, m: int, name: str = "action_bound") -> FloatArray:
    """The one check of an env's symmetric action bound ``b``: the Box is ``[−b, b]`` in ``float32``.

    ``value`` is a scalar or ``(m,)``; each entry must lie in ``[MIN_ACTION_BOUND, MAX_FLOAT32]``
    (so the ``float32`` Box has a normal, non-zero width and finite edges). Returns ``(m,)`` float64 values
    rounded to ``float32``, so the Box and the env's clipping agree exactly.
    """
    b = as_finite_array(name, value, ndim=(0, 1))
    if b.ndim == 0:
        b = np.full(m, float(b))
    if b.shape != (m,):
        raise InvalidArgumentError(name, f"expected a scalar or shape ({m},), got {b.shape}")
    if np.any(b <= 0.0):
        raise InvalidArgumentError(name, f"must be positive, got {b.tolist()}")
    if np.any(b < MIN_ACTION_BOUND):
        raise InvalidArgumentError(
            name, f"must be >= {MIN_ACTION_BOUND:.3g} (float32's smallest normal number: below it the "
            f"float32 action Box has no width), got {b.tolist()}"
        )
    if np.any(b > MAX_FLOAT32):
        raise InvalidArgumentError(name, f"must be finite in float32 (<= {MAX_FLOAT32:.3g}), got {b.tolist()}")
    out: FloatArray = b.astype(np.float32).astype(np.float64)
    return out


def as_horizon(value: Any, name: str = "horizon") -> int:
    """An episode length ``1 <= T <= MAX_HORIZON`` (:func:`as_int` rules)."""
    T = as_int(name, value, minimum=1)
    if T > MAX_HORIZON:
        raise InvalidArgumentError(name, f"must be <= {MAX_HORIZON} (lqr_gym.validation.MAX_HORIZON), got {T}")
    return T


def as_num_envs(value: Any, name: str = "num_envs") -> int:
    """A number of sub-envs ``1 <= N <= MAX_NUM_ENVS`` (:func:`as_int` rules)."""
    N = as_int(name, value, minimum=1)
    if N > MAX_NUM_ENVS:
        raise InvalidArgumentError(name, f"must be <= {MAX_NUM_ENVS} (lqr_gym.validation.MAX_NUM_ENVS), got {N}")
    return N


def check_allocation(name: str, n_values: int, what: str) -> None:
    """Refuse (naming ``name``) an allocation of ``n_values`` float64 beyond :data:`MAX_ALLOCATION_BYTES`."""
    n_bytes = 8 * int(n_values)
    if n_bytes > MAX_ALLOCATION_BYTES:
        raise InvalidArgumentError(
            name, f"would need {n_bytes / 1024**3:.3g} GiB for {what} (limit "
            f"{MAX_ALLOCATION_BYTES / 1024**3:g} GiB, lqr_gym.validation.MAX_ALLOCATION_BYTES)"
        )


def as_shaped_array(name: str, value: Any, shape: tuple[int, ...], *, default: Any = None) -> FloatArray:
    """:func:`as_finite_array` of exactly ``shape``; ``None`` gives ``default`` (or is refused when there is none)."""
    if value is None:
        if default is None:
            raise InvalidArgumentError(name, "is required")
        return np.array(default, dtype=np.float64)
    arr = as_finite_array(name, value)
    if arr.shape != shape:
        raise InvalidArgumentError(name, f"expected shape {shape}, got {arr.shape}")
    return arr


def as_stage_or_stack(
    name: str, value: Any, shape: tuple[int, ...], T: int | None, *, default: Any = None
) -> tuple[FloatArray, bool]:
    """One array of ``shape`` (time-invariant) or a stack ``(T, *shape)`` (time-varying): ``(array, stacked)``.

    :func:`as_finite_array` rules; ``None`` gives ``default`` (or is refused when there is none). While ``T``
    is ``None`` (not known yet) a stack of any length is accepted; the caller checks it later.
    """
    if value is None:
        if default is None:
            raise InvalidArgumentError(name, "is required")
        value = default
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


def as_psd_matrix(name: str, value: Any, n: int) -> FloatArray:
    """A symmetric PSD ``(n, n)`` matrix (its symmetric part: ``xᵀMx`` only sees it); ``None`` gives zeros."""
    M = symmetric_part(as_shaped_array(name, value, (n, n), default=np.zeros((n, n))))
    check_psd(name, M)
    return M
