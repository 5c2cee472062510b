"""Tasks of a comparison: id lookup, directory names, catalogue facts and the analytic agents tried on each.

The analytic agents themselves are the named agents of :mod:`lqr_gym.agents.registry` (shared with
``lqr-gym evaluate``); :func:`analytic_agents_for` picks which of them a comparison runs on a task.
"""

from __future__ import annotations

from typing import Any

from lqr_gym.agents.registry import NAMED_AGENTS, NamedAgent
from lqr_gym.errors import InvalidArgumentError

__all__ = ["ANALYTIC_AGENTS", "analytic_agents_for", "resolve_task", "task_info", "task_slug"]

#: The analytic agents a comparison can run (canonical name → registry entry).
ANALYTIC_AGENTS: dict[str, NamedAgent] = NAMED_AGENTS


def resolve_task(name: str) -> str:
    """The registered Gymnasium id of ``name`` (``LinearPendulum-v0`` → ``lqr_gym/LinearPendulum-v0``).

    Raises
    ------
    InvalidArgumentError
        For an id that is not registered (the message lists the registered lqr_gym tasks).
    """
    import gymnasium as gym

    import lqr_gym  # noqa: F401  (registers the tasks)
    from lqr_gym.envs.registration import TASKS

    for candidate in (name, f"lqr_gym/{name}"):
        if candidate in gym.registry:
            return candidate
    known = ", ".join(t.name for t in TASKS if t.id in gym.registry)
    raise InvalidArgumentError("env", f"unknown task {name!r}; registered lqr_gym tasks: {known}")


def task_slug(env_id: str) -> str:
    """A directory name for ``env_id`` (``lqr_gym/LinearPendulum-v0`` → ``LinearPendulum-v0``)."""
    if env_id.startswith("lqr_gym/"):
        return env_id.split("/", 1)[1]
    return env_id.replace("/", "__")


def task_info(env_id: str) -> Any:
    """The catalogue entry (:class:`lqr_gym.envs.registration.TaskInfo`) of ``env_id``, or ``None``."""
    from lqr_gym.envs.registration import TASKS

    for t in TASKS:
        if t.id == env_id:
            return t
    return None


def has_exact_optimum(env_id: str) -> bool:
    """Whether the catalogue says ``env_id`` has an exactly known optimum."""
    info = task_info(env_id)
    return bool(info is not None and info.exact_optimum)


def analytic_agents_for(env_id: str) -> list[str]:
    """The analytic agents tried on ``env_id``: LQR (exact and stationary) on exact tasks, iLQR elsewhere.

    An agent that cannot be built on the task (module missing, task not linear, not stabilisable) gives an
    ``unavailable`` unit, reported beside the table rather than failing the comparison.
    """
    info = task_info(env_id)
    if info is None:
        return []
    tracking = "Tracking" in info.name
    if info.exact_optimum:
        return ["lqr", "lqr_stationary"] + (["tracking_lqr"] if tracking else [])
    return ["lqr"] + (["tracking_lqr"] if tracking else []) + ["ilqr"]
