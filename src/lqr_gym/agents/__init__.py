"""Agents behind SB3's ``PolicyPredictor`` (``predict(obs, state, episode_start)``).

* :class:`BaseAgent` — the abstract interface: shape handling, the per-env time index kept in ``state``,
  safe ``.npz`` save/load (:meth:`BaseAgent.load` dispatches on the stored class name).
* :class:`LinearFeedbackAgent` — ``u_t = K_t x_t + k_t`` (stationary or time-varying), the base of every
  agent with a linear-affine closed loop.
* :class:`LQRAgent` — the exact finite-horizon optimum of an LQ task, or its stationary DARE policy.
* :class:`ILQRAgent`, :class:`DDPAgent` — iLQR / DDP (notes §2.4, §2.5) on any task with a model: closed-loop
  plans from the observed start state, optionally receding-horizon (:mod:`lqr_gym.agents.ilqr`).
* :class:`CertaintyEquivalentAgent` — certainty-equivalent ("nominal") control: least-squares ``(A, B[, c])``
  from Gaussian excitation, then the LQR of the estimate with the task's known cost
  (:mod:`lqr_gym.agents.certainty_equivalent`); ``learn``/``predict``/``save``/``load`` like an SB3 model.
* :class:`TrackingLQRAgent`, :class:`ReplayAgent` — LQR tracking of a reference (2.3.6)–(2.3.11) and
  open-loop replay of its controls (:mod:`lqr_gym.agents.tracking`).

Any of them plugs into ``stable_baselines3.common.evaluation.evaluate_policy`` unchanged.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from lqr_gym.agents.base import AgentState, BaseAgent, EnvInfo, LinearFeedbackAgent, read_env

if TYPE_CHECKING:
    from lqr_gym.agents.certainty_equivalent import CertaintyEquivalentAgent, CertaintyEquivalentModel
    from lqr_gym.agents.ilqr import DDPAgent, ILQRAgent
    from lqr_gym.agents.lqr import LQRAgent
    from lqr_gym.agents.tracking import ReplayAgent, TrackingLQRAgent

_LAZY: dict[str, str] = {
    "CertaintyEquivalentAgent": "certainty_equivalent",
    "CertaintyEquivalentModel": "certainty_equivalent",
    "DDPAgent": "ilqr",
    "ILQRAgent": "ilqr",
    "LQRAgent": "lqr",
    "ReplayAgent": "tracking",
    "TrackingLQRAgent": "tracking",
}
"""Agent classes imported on first access (PEP 562): ``lqr-gym solve`` needs LQRAgent, not iLQR's stack."""

__all__ = [
    "AgentState",
    "BaseAgent",
    "CertaintyEquivalentAgent",
    "CertaintyEquivalentModel",
    "DDPAgent",
    "EnvInfo",
    "ILQRAgent",
    "LQRAgent",
    "LinearFeedbackAgent",
    "ReplayAgent",
    "TrackingLQRAgent",
    "import_all",
    "read_env",
]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


def import_all() -> None:
    """Import every agent module, so that each agent class is registered with :meth:`BaseAgent.load`."""
    for module in sorted(set(_LAZY.values())):
        importlib.import_module(f"{__name__}.{module}")
