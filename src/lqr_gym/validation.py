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
    "as_finite_array",
    "as_int",
    "check_positive_definite",
    "check_psd",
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
