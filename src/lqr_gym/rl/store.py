"""The results directory of ``lqr-gym compare``: atomic writes, the unit store and its lock.

* :func:`atomic_write_bytes` / :func:`atomic_write_text` — a temporary file in the same directory, fsync,
  ``os.replace``: a crash never leaves a half-written file.
* :class:`ResultStore` — finished units on disk. A unit file records the hash of its configuration
  (``config_hash``: what determines its numbers) and a **content digest** (``content_digest``: SHA-256 of the
  file's own JSON without that field, plus the SHA-256 of its model zip). :meth:`ResultStore.load` reuses a
  file only if both match and its fields are well formed; otherwise the unit is redone, with a
  :class:`UnitFileWarning` saying why. The digest detects edits and corruption, not a forger (who can
  recompute it).
* :class:`OutDirLock` — an advisory ``fcntl.flock`` on ``OUT/.lock``: a second ``compare`` on the same
  directory is refused at once with a message naming the holder's pid (it does not wait, so two
  sessions never silently queue or recompute the same units).

Nothing here imports the rest of :mod:`lqr_gym.rl`.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

from lqr_gym.errors import InvalidArgumentError

__all__ = [
    "LOCK_NAME",
    "OutDirLock",
    "ResultStore",
    "UnitFileWarning",
    "atomic_write_bytes",
    "atomic_write_text",
    "canonical_json",
    "content_digest",
    "current_umask",
]

LOCK_NAME = ".lock"

_FALLBACK_UMASK: int | None = None


def current_umask() -> int:
    """The process umask, read without changing it where possible.

    Linux: the ``Umask:`` line of ``/proc/self/status`` (read on every call, so a later ``os.umask`` is
    seen). Elsewhere: ``os.umask`` set and restored once, on the first call (never at import), then cached.
    """
    global _FALLBACK_UMASK
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    if _FALLBACK_UMASK is None:
        mask = os.umask(0o022)
        os.umask(mask)
        _FALLBACK_UMASK = mask
    return _FALLBACK_UMASK


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: a temporary file in the same directory, then ``os.replace``."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """:func:`atomic_write_bytes` for UTF-8 text."""
    atomic_write_bytes(path, text.encode("utf-8"))


def canonical_json(obj: Any) -> str:
    """Sorted, compact JSON (what hashes are taken of)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def content_digest(result: Mapping[str, Any]) -> str:
    """SHA-256 of ``result`` without its ``content_digest`` field (canonical JSON)."""
    body = {k: v for k, v in result.items() if k != "content_digest"}
    return hashlib.sha256(canonical_json(body).encode()).hexdigest()


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class UnitFileWarning(UserWarning):
    """A unit file that exists but is not reused (edited, corrupt, malformed); the unit is redone."""


class ResultStore:
    """Finished units under ``root``, written atomically and verified on load.

    Parameters
    ----------
    root
        The results directory.
    check
        ``check(result) -> reason | None``: a schema check of a unit result (``None``: well formed).
    """

    def __init__(self, root: Path, check: Callable[[Mapping[str, Any]], str | None] | None = None) -> None:
        self.root = root
        self.check = check
        self.rejected: dict[str, str] = {}
        """Unit paths whose files were not reused, with the reason (filled by :meth:`load`)."""

    def _reject(self, rel: str, reason: str) -> None:
        self.rejected[rel] = reason
        warnings.warn(f"{self.root / rel}: {reason}; the unit is recomputed", UnitFileWarning, stacklevel=3)

    def load(self, unit_path: str, config_hash: str) -> dict[str, Any] | None:
        """The finished result at ``unit_path`` if it is intact and has ``config_hash`` (else ``None``).

        A missing file or another configuration is silently ``None`` (the unit is simply not done); a file
        that fails its content digest, is unreadable, malformed or whose model is altered warns
        (:class:`UnitFileWarning`) and gives ``None``. A unit whose model zip is absent (a fresh clone: results
        are committed, models are not) is reused, marked ``model_available=False``.
        """
        path = self.root / unit_path
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError) as exc:
            self._reject(unit_path, f"unreadable ({exc})")
            return None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            self._reject(unit_path, f"not JSON ({exc})")
            return None
        if not isinstance(data, dict):
            self._reject(unit_path, "not a JSON object")
            return None
        if data.get("config_hash") != config_hash:
            return None
        digest = data.get("content_digest")
        if digest is None:
            self._reject(unit_path, "no content digest (written by an older lqr_gym)")
            return None
        if digest != content_digest(data):
            self._reject(unit_path, "content digest mismatch: the file was edited or corrupted")
            return None
        reason = self.check(data) if self.check is not None else None
        if reason is not None:
            self._reject(unit_path, f"malformed unit result ({reason})")
            return None
        model = data.get("model")
        if model is not None:
            try:
                blob = (self.root / str(model)).read_bytes()
            except FileNotFoundError:
                # Results are committed and model zips are not: a fresh clone has the numbers without the
                # models. The content digest vouches for the numbers, so the unit is reused (an ALTERED model
                # is still refused below); only re-scoring the policy needs the zip.
                return {**data, "model_available": False}
            except OSError:
                self._reject(unit_path, f"its model {model} is unreadable")
                return None
            if _sha256(blob) != data.get("model_sha256"):
                self._reject(unit_path, f"its model {model} does not match the recorded SHA-256")
                return None
        return data

    def save(self, unit_path: str, result: Mapping[str, Any], files: Mapping[str, bytes]) -> dict[str, Any]:
        """Write the unit's files, then its result (the completion marker), each atomically.

        Returns the result as written (with ``finished_at``, ``model_sha256`` and ``content_digest``).
        """
        for rel, blob in files.items():
            atomic_write_bytes(self.root / rel, blob)
        out = dict(result)
        model = out.get("model")
        if model is not None and model in files:
            out["model_sha256"] = _sha256(files[model])
        out["finished_at"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        out.pop("content_digest", None)
        out["content_digest"] = content_digest(out)
        atomic_write_text(self.root / unit_path, json.dumps(out, indent=1) + "\n")
        return out


class OutDirLock:
    """Advisory exclusive lock on a results directory (``fcntl.flock`` on ``OUT/.lock``), non-blocking.

    The lock is held by the open file, so it is released when the process exits in any way (even SIGKILL);
    a stale ``.lock`` file left behind locks nothing. Where ``fcntl`` does not exist (Windows) the lock is
    a no-op.

    Raises
    ------
    InvalidArgumentError
        (``argument="out"``) on entry, when another process holds the lock.
    """

    def __init__(self, out: Path) -> None:
        self.path = Path(out) / LOCK_NAME
        self._fd: int | None = None

    def acquire(self) -> None:
        """Take the lock or refuse at once."""
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(fd, 64, 0).decode("ascii", "replace").strip() or "?"
            os.close(fd)
            raise InvalidArgumentError(
                "out", f"{self.path.parent} is in use by another lqr-gym compare (pid {holder}); wait for it "
                "to finish or choose another --out"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        self._fd = fd

    def release(self) -> None:
        """Drop the lock (the file stays)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> OutDirLock:
        self.acquire()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.release()
