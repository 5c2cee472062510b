"""Gymnasium environments of lqr_gym; see :data:`lqr_gym.envs.registration.TASKS` for the catalogue."""

from lqr_gym.envs.registration import TASKS, TaskInfo, register_envs

__all__ = ["TASKS", "TaskInfo", "register_envs"]
