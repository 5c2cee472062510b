"""Where a result was computed: interpreter, OS, CPU, thread settings and the versions of the numerical stack.

RL training is deterministic on one machine with one torch thread, but not across machines or package
versions (the README's demo section shows PPO seeds moving by a factor of 3 between two machines). Every
unit file and every ``results.json`` therefore records :func:`environment_info`, so that two results that
differ can be told apart by machine or by package drift. It is informational: it is not part of a unit's
``config_hash``, so a result computed elsewhere is still reused.

Nothing here imports the rest of :mod:`lqr_gym.rl`.
"""

from __future__ import annotations

import os
import platform
import sys
from collections.abc import Iterable, Mapping
from functools import lru_cache
from importlib import metadata
from typing import Any

__all__ = ["PACKAGES", "cpu_model", "describe", "environment_counts", "environment_info"]

#: Distributions whose versions change RL numbers (the solvers, the simulator, the learners, the tuner).
PACKAGES: tuple[str, ...] = (
    "lqr_gym", "numpy", "scipy", "gymnasium", "stable-baselines3", "sb3-contrib", "torch", "numba", "optuna",
)


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else :func:`platform.processor`), ``""`` if unknown."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


@lru_cache(maxsize=1)
def _static_info() -> dict[str, Any]:
    versions: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "packages": versions,
    }


def environment_info() -> dict[str, Any]:
    """A JSON-ready record of the interpreter, OS, CPU, thread settings and :data:`PACKAGES`' versions.

    ``packages`` maps each distribution to its installed version (``None`` if not installed).
    ``threads`` holds the thread-count environment variables (``OMP_NUM_THREADS`` etc., ``None`` if unset)
    and, if torch is already imported, ``torch.get_num_threads()``: read at call time, since training sets it.
    """
    threads: dict[str, Any] = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS",
                                                               "OPENBLAS_NUM_THREADS")}
    torch = sys.modules.get("torch")
    if torch is not None:
        threads["torch"] = int(torch.get_num_threads())
    info = dict(_static_info())
    info["packages"] = dict(info["packages"])
    info["threads"] = threads
    return info


def describe(info: Mapping[str, Any] | None) -> str:
    """One line for a report: CPU, Python and the stack's versions (without lqr_gym's own), e.g. ``"AMD EPYC;
    Python 3.11.7; numpy 2.4.6, scipy 1.17.1, ..."``; ``"not recorded"`` for ``None`` (older results)."""
    if not info:
        return "not recorded"
    packages = info.get("packages") or {}
    stack = ", ".join(f"{k} {v}" for k, v in packages.items() if v is not None and k != "lqr_gym")
    return f"{info.get('cpu') or 'unknown CPU'}; Python {info.get('python', '?')}; {stack}"


def environment_counts(results: Iterable[Mapping[str, Any]]) -> list[tuple[str, int]]:
    """How many RL unit results came from each :func:`describe` line, most frequent first.

    Analytic units are left out: their numbers do not depend on the machine beyond float rounding.
    """
    counts: dict[str, int] = {}
    for result in results:
        if result.get("kind") != "rl" or result.get("status") != "ok":
            continue
        line = describe(result.get("environment"))
        counts[line] = counts.get(line, 0) + 1
    return sorted(counts.items(), key=lambda item: (-item[1], item[0]))
