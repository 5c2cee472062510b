"""Safe ``.npz`` files for agents: arrays plus one JSON header, never pickle.

An agent file is an ordinary NumPy ``.npz`` archive (uncompressed zip of ``.npy`` members) holding

* the agent's arrays (``float64`` unless the agent declares otherwise), and
* one 0-d unicode array under :data:`HEADER_KEY`: a JSON object ::

      {"format": "lqr_gym.agent", "format_version": 1, "class": "LQRAgent",
       "lqr_gym_version": "0.1.0", "arrays": ["K", "k", ...], "metadata": {...}}

Reading never runs code: the zip directory is checked first (only ``.npy`` members, bounded size), then
:func:`numpy.load` is called with ``allow_pickle=False`` (object arrays are refused by NumPy itself), and
the header is parsed with :func:`json.loads`. Anything that does not look exactly like an agent file —
random bytes, a truncated download, a plain ``np.savez`` of other arrays, a zip that is not an ``.npz``,
a stable-baselines3 ``.zip`` model — raises :class:`~lqr_gym.errors.InvalidArgumentError` naming ``path``.

This module also (de)serialises an :class:`~lqr_gym.problems.LQProblem` into such arrays so that an agent
can carry the problem it was solved for.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lqr_gym.errors import InvalidArgumentError
from lqr_gym.problems import LQProblem

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "HEADER_KEY",
    "MAX_DECLARED_BYTES",
    "MAX_FILE_BYTES",
    "check_declared_size",
    "problem_from_arrays",
    "problem_to_arrays",
    "read_agent_file",
    "resolve_read_path",
    "resolve_write_path",
    "write_agent_file",
]

FORMAT = "lqr_gym.agent"
"""Format marker stored in every agent file's header."""
FORMAT_VERSION = 1
"""Current header version; files with a newer version are refused."""
HEADER_KEY = "__lqr_gym_header__"
"""Name of the 0-d unicode array holding the JSON header."""
MAX_FILE_BYTES = 1 << 30
"""Refuse files (and archives whose members would expand) beyond 1 GiB."""
MAX_DECLARED_BYTES = 1 << 26
"""Limit (64 MiB) on what a size declared in a header, and backed by no stored array of that size, may make
:meth:`~lqr_gym.agents.base.BaseAgent.load` allocate (e.g. a stationary policy's time-invariant problem
repeated over its declared horizon). Sizes backed by stored arrays are checked against them instead."""
_MAX_HEADER_CHARS = 1 << 20

PathLike = str | os.PathLike[str]


def resolve_write_path(path: PathLike) -> Path:
    """``path`` with ``.npz`` appended unless it already ends with it (as :func:`numpy.savez` does)."""
    if not isinstance(path, (str, os.PathLike)):
        raise InvalidArgumentError("path", f"expected a file path, got {type(path).__name__}")
    p = Path(path)
    if p.name == "":
        raise InvalidArgumentError("path", f"{str(path)!r} is not a file name")
    return p if p.suffix == ".npz" else p.with_name(p.name + ".npz")


def resolve_read_path(path: PathLike) -> Path:
    """The existing file ``path``, or ``path + ".npz"`` when only that exists."""
    if not isinstance(path, (str, os.PathLike)):
        raise InvalidArgumentError("path", f"expected a file path, got {type(path).__name__}")
    p = Path(path)
    if str(path) == "" or p.name in ("", ".", ".."):
        raise InvalidArgumentError("path", f"{str(path)!r} is not a file name")
    if p.is_file():
        return p
    if p.suffix != ".npz":
        with_suffix = p.with_name(p.name + ".npz")
        if with_suffix.is_file():
            return with_suffix
    raise InvalidArgumentError("path", f"no such file: {str(p)!r}")


def write_agent_file(
    path: PathLike, arrays: Mapping[str, NDArray[Any]], *, cls_name: str, metadata: Mapping[str, Any],
    version: str,
) -> Path:
    """Write ``arrays`` and a JSON header to one ``.npz`` file (atomically); return the path written.

    Parameters
    ----------
    path
        Destination; ``.npz`` is appended if missing.
    arrays
        Name → array; names must not start with ``__``.
    cls_name
        Registered agent class name stored in the header.
    metadata
        JSON-serialisable constructor metadata.
    version
        ``lqr_gym.__version__`` of the writer.
    """
    target = resolve_write_path(path)
    for name in arrays:
        if name.startswith("__") or "/" in name:
            raise InvalidArgumentError("arrays", f"reserved or invalid array name {name!r}")
    header = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "class": cls_name,
        "lqr_gym_version": version,
        "arrays": sorted(arrays),
        "metadata": dict(metadata),
    }
    try:
        text = json.dumps(header, allow_nan=False, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError("metadata", f"must be JSON-serialisable without NaN/inf ({exc})") from None
    payload: dict[str, NDArray[Any]] = {name: np.array(arr, order="C") for name, arr in arrays.items()}
    payload[HEADER_KEY] = np.array(text)
    directory = target.parent if str(target.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, allow_pickle=False, **payload)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def _refuse(path: Path, why: str) -> InvalidArgumentError:
    return InvalidArgumentError("path", f"{str(path)!r} is not an lqr_gym agent file: {why}")


def read_agent_file(path: PathLike) -> tuple[dict[str, NDArray[Any]], dict[str, Any], Path]:
    """Read and check an agent file; return ``(arrays, header, resolved_path)``.

    Checks, in order: the file exists (with or without ``.npz``) and is at most :data:`MAX_FILE_BYTES`;
    it is a zip whose members are all ``.npy`` files with bounded expanded size; NumPy can read every
    member with ``allow_pickle=False``; the header is a JSON object with the right format marker, a
    supported version, a class name, and an ``arrays`` list equal to the arrays actually present.
    Per-array dtype/shape/finiteness checks are the agent class's job (see
    :meth:`lqr_gym.agents.base.BaseAgent.load`).

    Raises
    ------
    InvalidArgumentError
        Naming ``path``, for anything that is not a well-formed agent file.
    """
    p = resolve_read_path(path)
    size = p.stat().st_size
    if size > MAX_FILE_BYTES:
        raise _refuse(p, f"file is {size} bytes, more than the {MAX_FILE_BYTES} allowed")
    if not zipfile.is_zipfile(p):
        raise _refuse(p, "not an .npz (zip) archive — random, truncated or foreign data")
    try:
        with zipfile.ZipFile(p) as zf:
            infos = zf.infolist()
            bad = zf.testzip()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError) as exc:
        raise _refuse(p, f"damaged zip archive ({exc})") from None
    if bad is not None:
        raise _refuse(p, f"damaged zip member {bad!r} (CRC mismatch)")
    names = [info.filename for info in infos]
    if len(set(names)) != len(names):
        raise _refuse(p, "duplicate members in the archive")
    foreign = [n for n in names if not n.endswith(".npy") or "/" in n]
    if foreign:
        raise _refuse(p, f"unexpected archive members {foreign[:5]} (an .npz holds only .npy arrays)")
    if sum(info.file_size for info in infos) > MAX_FILE_BYTES:
        raise _refuse(p, "archive members expand beyond the size limit")
    if f"{HEADER_KEY}.npy" not in names:
        raise _refuse(p, f"no {HEADER_KEY!r} header (a plain numpy.savez file or another program's archive)")

    arrays: dict[str, NDArray[Any]] = {}
    try:
        with np.load(p, allow_pickle=False) as npz:
            for name in npz.files:
                arrays[name] = np.asarray(npz[name])
    except Exception as exc:  # NumPy raises many types for damaged data; none of them may escape
        raise _refuse(p, f"unreadable array data ({type(exc).__name__}: {exc})") from None

    raw = arrays.pop(HEADER_KEY)
    if raw.dtype.kind != "U" or raw.ndim != 0 or len(str(raw[()])) > _MAX_HEADER_CHARS:
        raise _refuse(p, "the header is not a JSON string")
    try:
        header = json.loads(str(raw[()]), parse_constant=_refuse_constant, parse_float=_finite_float)
    except ValueError as exc:
        raise _refuse(p, f"the header is not valid JSON ({exc})") from None
    except RecursionError:
        raise _refuse(p, "the header nests too deeply") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise _refuse(p, f"wrong format marker (expected {FORMAT!r})")
    version = header.get("format_version")
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= FORMAT_VERSION:
        raise _refuse(p, f"unsupported format_version {version!r} (this lqr_gym reads 1..{FORMAT_VERSION})")
    if not isinstance(header.get("class"), str):
        raise _refuse(p, "the header names no agent class")
    if not isinstance(header.get("metadata"), dict):
        raise _refuse(p, "the header has no metadata object")
    listed = header.get("arrays")
    if not isinstance(listed, list) or sorted(map(str, listed)) != sorted(arrays):
        raise _refuse(p, f"the header lists arrays {listed!r} but the archive holds {sorted(arrays)}")
    return arrays, header, p


def check_declared_size(
    argument: str, value: int, elements_per_unit: int, *, limit: int = MAX_DECLARED_BYTES
) -> None:
    """Refuse a header size ``value`` whose allocation (``value * elements_per_unit`` float64 entries) would
    exceed ``limit`` bytes — before anything is allocated.

    For sizes a file declares without storing arrays of that size (e.g. a replay agent's observation width,
    whose zero gains are rebuilt on load); the default limit is :data:`MAX_DECLARED_BYTES`.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidArgumentError(argument, f"expected an integer >= 1, got {value!r}")
    need = int(value) * max(1, int(elements_per_unit)) * 8
    if need > limit:
        raise InvalidArgumentError(
            argument, f"{value} would make loading allocate {need} bytes that the file does not store, beyond "
            f"the {limit}-byte limit",
        )


def _refuse_constant(text: str) -> Any:
    """``json.loads`` hook: the non-standard ``NaN``, ``Infinity``, ``-Infinity`` are not valid in a header."""
    raise ValueError(f"{text} is not a valid number in an agent file (headers hold finite numbers only)")


def _finite_float(text: str) -> float:
    """``json.loads`` hook: a float literal, refused if it overflows to inf (``1e400``)."""
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"{text} is out of the float range")
    return value


# --------------------------------------------------------------------------- problems
_PROBLEM_STAGE = ("A", "B", "c", "Q", "P", "R", "gx", "gu", "const", "noise_cov")
_PROBLEM_ONCE = ("Qf", "gf", "constf", "x0_mean", "x0_cov")
PROBLEM_FIELDS = _PROBLEM_STAGE + _PROBLEM_ONCE


def problem_to_arrays(problem: LQProblem, prefix: str = "problem.") -> tuple[dict[str, NDArray[Any]], bool]:
    """The half-form fields of ``problem`` as arrays ``{prefix + field: array}``, plus ``time_invariant``.

    A time-invariant problem stores one matrix per stage quantity (and is rebuilt with the same horizon);
    a time-varying one stores the full stacks.
    """
    out: dict[str, NDArray[Any]] = {}
    ti = problem.time_invariant
    for name in _PROBLEM_STAGE:
        arr = np.asarray(getattr(problem, name), dtype=np.float64)
        out[prefix + name] = np.array(arr[0] if ti else arr)
    for name in _PROBLEM_ONCE:
        out[prefix + name] = np.array(getattr(problem, name), dtype=np.float64)
    return out, ti


def problem_from_arrays(
    arrays: Mapping[str, NDArray[Any]], *, horizon: int, time_invariant: bool, prefix: str = "problem.",
    max_expansion_bytes: int = MAX_DECLARED_BYTES,
) -> LQProblem:
    """Rebuild (re-validating, via :meth:`LQProblem.create`) a problem saved by :func:`problem_to_arrays`.

    The declared ``horizon`` is checked against the arrays before anything is allocated: a time-varying
    problem's stacks must have exactly ``horizon`` stages, and a time-invariant one (one stored stage,
    repeated ``horizon`` times) may not expand beyond ``max_expansion_bytes`` (default
    :data:`MAX_DECLARED_BYTES`; a caller that has checked ``horizon`` against other stored arrays, such as a
    time-varying policy's gains, may allow up to :data:`MAX_FILE_BYTES`).
    """
    missing = [prefix + n for n in PROBLEM_FIELDS if prefix + n not in arrays]
    if missing:
        raise InvalidArgumentError("arrays", f"missing problem arrays {missing}")
    a = {n: arrays[prefix + n] for n in PROBLEM_FIELDS}
    if not time_invariant and a["A"].ndim != 3:
        raise InvalidArgumentError("A", "a time-varying problem stores (T, n, n) stacks")
    if time_invariant:  # one stored stage, repeated `horizon` times
        check_declared_size("problem_horizon", horizon, sum(max(1, a[n].size) for n in _PROBLEM_STAGE),
                            limit=max_expansion_bytes)
    else:
        wrong = {n: a[n].shape for n in _PROBLEM_STAGE if a[n].ndim < 1 or a[n].shape[0] != horizon}
        if wrong:
            raise InvalidArgumentError(
                "problem_horizon", f"declares {horizon} stages but the stored stacks have shapes {wrong}"
            )
    if a["constf"].shape != ():
        raise InvalidArgumentError("constf", f"expected a scalar, got shape {a['constf'].shape}")
    return LQProblem.create(
        a["A"], a["B"], a["Q"], a["R"], horizon=horizon, P=a["P"], gx=a["gx"], gu=a["gu"],
        const=a["const"], offset=a["c"], noise_cov=a["noise_cov"], Qf=a["Qf"], gf=a["gf"],
        constf=float(a["constf"]),
        x0_mean=a["x0_mean"], x0_cov=a["x0_cov"], cost_form="half",
    )
