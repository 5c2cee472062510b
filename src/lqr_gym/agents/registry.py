"""The one table of named analytic agents, shared by ``lqr-gym evaluate --agent NAME`` and ``lqr-gym compare``.

Each :class:`NamedAgent` has a canonical name (an identifier: it names ``compare``'s unit files and the
``agent`` column of its results) and aliases (the CLI's historical spellings, still accepted)::

    lqr              finite-horizon LQR, the exact optimum of an LQ task
    lqr_stationary   stationary DARE policy            (alias: lqr-inf)
    tracking_lqr     LQR tracking of the reference      (alias: tracking)
    replay           open-loop replay of the reference controls
    ilqr, ddp        iLQR / DDP plans, closed loop (any task with time-invariant dynamics; LQR's gains on LQ tasks)

To add an agent, add one entry to :data:`NAMED_AGENTS`: ``evaluate`` and ``compare`` (and their ``--help``)
pick it up. Nothing here imports an agent module until :meth:`NamedAgent.build` is called.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from lqr_gym.errors import InvalidArgumentError

__all__ = ["NAMED_AGENTS", "NamedAgent", "agent_names_help", "get_agent", "resolve_agent_name"]


@dataclass(frozen=True)
class NamedAgent:
    """An analytic agent buildable from an env by name.

    Attributes
    ----------
    name
        Canonical name (identifier).
    label
        Row label of the gap table.
    summary
        One-line description (CLI help).
    description
        What ``evaluate`` prints about the built agent (``{T}`` is replaced by the agent's horizon).
    target
        ``module:Class`` with a ``from_env(env, **kwargs)`` constructor.
    kwargs
        Keyword arguments of ``from_env``.
    aliases
        Other accepted spellings.
    scope
        Tasks it applies to: ``"lq"`` (linear-quadratic), ``"tracking"``, ``"nonlinear"`` or ``"any"``.
    cost_takes_problem
        Its ``expected_cost`` needs the task's :class:`~lqr_gym.problems.LQProblem` (tracking agents, iLQR/DDP:
        an exact expected cost exists only on an LQ task; elsewhere the agent has none).
    """

    name: str
    label: str
    summary: str
    description: str
    target: str
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    aliases: tuple[str, ...] = ()
    scope: str = "lq"
    cost_takes_problem: bool = False

    @property
    def spellings(self) -> tuple[str, ...]:
        """The canonical name, then the aliases."""
        return (self.name, *self.aliases)

    def agent_class(self) -> type[Any]:
        """The agent class (imported now)."""
        module, cls_name = self.target.split(":")
        cls: type[Any] = getattr(importlib.import_module(module), cls_name)
        return cls

    def build(self, env: Any) -> Any:
        """``Class.from_env(env, **kwargs)``."""
        return self.agent_class().from_env(env, **dict(self.kwargs))


NAMED_AGENTS: dict[str, NamedAgent] = {
    a.name: a
    for a in (
        NamedAgent("lqr", "LQR (exact optimum)", "finite-horizon optimum",
                   "finite-horizon LQR (time-varying K_t, T={T})", "lqr_gym.agents.lqr:LQRAgent"),
        NamedAgent("lqr_stationary", "LQR (stationary, DARE)", "stationary DARE policy",
                   "stationary LQR (DARE gain K∞)", "lqr_gym.agents.lqr:LQRAgent",
                   {"infinite_horizon": True}, aliases=("lqr-inf",)),
        NamedAgent("tracking_lqr", "tracking LQR", "tracking tasks: time-varying LQR around the reference",
                   "time-varying LQR around the reference (2.3.10)", "lqr_gym.agents.tracking:TrackingLQRAgent",
                   aliases=("tracking",), scope="tracking", cost_takes_problem=True),
        NamedAgent("replay", "open-loop replay", "tracking tasks: open-loop replay of the reference controls",
                   "open-loop replay of the reference controls u*_t", "lqr_gym.agents.tracking:ReplayAgent",
                   scope="tracking", cost_takes_problem=True),
        NamedAgent("ilqr", "iLQR", "iLQR plan, closed loop (LQR's gains on LQ tasks)",
                   "iLQR plan, closed loop u = ū + k + K(x − x̄) (on a nonlinear task a local optimum, replanned "
                   "from the observed start; on an LQ task the exact LQR law)", "lqr_gym.agents.ilqr:ILQRAgent",
                   scope="any", cost_takes_problem=True),
        NamedAgent("ddp", "DDP", "DDP plan, closed loop (LQR's gains on LQ tasks)",
                   "DDP plan (on a nonlinear task: iLQR screening, DDP polish), closed loop",
                   "lqr_gym.agents.ilqr:DDPAgent", scope="any", cost_takes_problem=True),
    )
}
"""Canonical name → :class:`NamedAgent`."""

_BY_SPELLING: dict[str, str] = {s: a.name for a in NAMED_AGENTS.values() for s in a.spellings}


def resolve_agent_name(name: str) -> str | None:
    """The canonical name of ``name`` (a canonical name or an alias), or ``None`` if it names no agent."""
    return _BY_SPELLING.get(name)


def get_agent(name: str) -> NamedAgent:
    """The :class:`NamedAgent` called ``name`` (canonical or alias).

    Raises
    ------
    InvalidArgumentError
        For an unknown name (the message lists the known ones).
    """
    canonical = resolve_agent_name(name)
    if canonical is None:
        raise InvalidArgumentError("agent", f"unknown agent {name!r}; named agents: {agent_names_help()}")
    return NAMED_AGENTS[canonical]


def agent_names_help(*, aliases: bool = True) -> str:
    """``"lqr (finite-horizon optimum), lqr-inf or lqr_stationary (stationary DARE policy), ..."``."""
    parts = []
    for a in NAMED_AGENTS.values():
        names = " or ".join((*a.aliases, a.name) if aliases else (a.name,))
        parts.append(f"{names} ({a.summary})")
    return ", ".join(parts)
