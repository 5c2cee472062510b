"""Where units run: in-process, in a pool of spawned processes, or as Ray tasks.

Every backend takes the units, an ``execute(spec, reporter) -> UnitOutcome`` function (normally
:func:`lqr_gym.rl.units.execute_unit`) and a ``done(spec, outcome_or_exception)`` callback called in the
driver as each unit finishes. Workers return results and model bytes; only the driver writes, so a Ray
cluster needs no shared filesystem.

Pool workers (``spawn`` context, torch single-threaded) and the progress manager process **die with the
driver**: on Linux ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` through ``ctypes`` (the kernel kills them when the
driver dies, even by SIGKILL), elsewhere a watchdog thread polling ``os.getppid()``. A worker whose driver
died before the initializer ran exits at once.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import multiprocessing as mp
import os
import queue as queue_mod
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from multiprocessing.managers import SyncManager
from typing import Any

from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl.units import Executor, UnitOutcome, UnitReporter, UnitSpec

__all__ = ["Done", "die_with_parent", "run_pool", "run_ray", "run_serial"]

#: ``done(spec, outcome or the exception it raised)``, called in the driver.
Done = Callable[[UnitSpec, UnitOutcome | BaseException], None]

_PR_SET_PDEATHSIG = 1


def _watch_parent(parent_pid: int, interval: float) -> None:
    while True:
        time.sleep(interval)
        if os.getppid() != parent_pid:
            os._exit(1)


def die_with_parent(parent_pid: int, *, interval: float = 0.5) -> None:
    """Make this process exit when ``parent_pid`` (its parent) dies.

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``. Elsewhere (or if prctl fails): a daemon thread checking
    ``os.getppid()`` every ``interval`` seconds. Exits now if the parent is already gone.
    """
    armed = False
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
        except (OSError, AttributeError):  # pragma: no cover - no libc prctl
            armed = False
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os._exit(1)
    if not armed:  # pragma: no cover - non-Linux
        threading.Thread(target=_watch_parent, args=(parent_pid, interval), daemon=True,
                         name="lqr_gym-parent-watchdog").start()


def _worker_init(parent_pid: int) -> None:
    die_with_parent(parent_pid)
    import torch

    torch.set_num_threads(1)


class _QueueReporter:
    """Picklable reporter for pool workers: puts progress messages on a manager queue."""

    def __init__(self, q: Any) -> None:
        self.q = q

    def __call__(self, key: str, phase: str, done: int, total: int) -> None:
        try:
            self.q.put_nowait((key, phase, done, total))
        except Exception:  # pragma: no cover - progress is best effort
            pass


def _pool_run(execute: Executor, spec: UnitSpec, q: Any) -> UnitOutcome:
    return execute(spec, _QueueReporter(q) if q is not None else None)


def run_serial(units: Sequence[UnitSpec], execute: Executor, done: Done, reporter: UnitReporter | None) -> None:
    """Run the units one after the other in this process (``KeyboardInterrupt`` propagates)."""
    for spec in units:
        try:
            outcome = execute(spec, reporter)
        except Exception as exc:
            done(spec, exc)
        else:
            done(spec, outcome)


def run_pool(
    units: Sequence[UnitSpec], jobs: int, execute: Executor, done: Done, reporter: UnitReporter | None
) -> None:
    """Run the units on ``jobs`` spawned worker processes (``execute`` must be picklable)."""
    ctx = mp.get_context("spawn")
    manager: SyncManager | None = None
    q = None
    if reporter is not None:
        manager = SyncManager(ctx=ctx)
        manager.start(die_with_parent, (os.getpid(),))
        q = manager.Queue()

    def drain() -> None:
        if q is None or reporter is None:
            return
        while True:
            try:
                msg = q.get_nowait()
            except (queue_mod.Empty, EOFError, OSError):
                return
            reporter(*msg)

    pool = cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_worker_init,
                                  initargs=(os.getpid(),))
    try:
        futures = {pool.submit(_pool_run, execute, spec, q): spec for spec in units}
        pending = set(futures)
        while pending:
            finished, pending = cf.wait(pending, timeout=0.25, return_when=cf.FIRST_COMPLETED)
            drain()
            for fut in finished:
                exc = fut.exception()
                done(futures[fut], exc if exc is not None else fut.result())
        drain()
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    else:
        pool.shutdown(wait=True)
    finally:
        if manager is not None:
            manager.shutdown()


def _ray_run(execute: Executor, spec: UnitSpec) -> UnitOutcome:
    import torch

    torch.set_num_threads(1)
    return execute(spec, None)


def run_ray(units: Sequence[UnitSpec], address: str | None, execute: Executor, done: Done) -> None:
    """Run each unit as a Ray task (one CPU each); ``address`` ``None``/``"local"`` starts a local Ray."""
    try:
        import ray
    except ImportError:  # pragma: no cover - ray is in the dev extra
        raise InvalidArgumentError("ray_address", "the Ray backend needs `pip install ray`") from None
    started = False
    if not ray.is_initialized():
        if address in (None, "", "local"):
            ray.init(include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(_ray_run)
        refs = {remote.remote(execute, spec): spec for spec in units}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                try:
                    outcome = ray.get(ref)
                except Exception as exc:
                    done(refs[ref], exc)
                else:
                    done(refs[ref], outcome)
    finally:
        if started:
            ray.shutdown()
