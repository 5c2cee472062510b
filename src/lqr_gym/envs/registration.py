"""Registration of every lqr_gym task under the ``lqr_gym`` namespace (run on ``import lqr_gym``).

No registry ``TimeLimit`` is added (``max_episode_steps=None``): every env truncates itself after its own
``horizon``, so a ``horizon=...`` kwarg is never cut short. Linear tasks also register a native vector
version (``vector_entry_point``) so ``gym.make_vec(id, num_envs=N)`` steps all N systems in one NumPy call.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym

__all__ = ["TASKS", "TaskInfo", "register_envs"]


@dataclass(frozen=True)
class TaskInfo:
    """One catalogue row: the id (without namespace), entry points and whether ``J*`` is exact."""

    name: str
    entry_point: str
    vector_entry_point: str | None
    exact_optimum: bool
    summary: str

    @property
    def id(self) -> str:
        """Full Gymnasium id, e.g. ``lqr_gym/LinearPendulum-v0``."""
        return f"lqr_gym/{self.name}"


_L = "lqr_gym.envs"


def _vec(module: str, env_class: str) -> str:
    """Per-task vector entry point ``module:<Task>VectorEnv``.

    ``make_vec`` passes the vector entry point only the kwargs (not the id), so one shared vector class
    could not know which task to build; each linear task module defines a one-line subclass of
    :class:`~lqr_gym.envs.linear_quadratic.LinearQuadraticVectorEnv` with ``env_class`` set.
    """
    return f"{_L}.{module}:{env_class.removesuffix('Env')}VectorEnv"


TASKS: tuple[TaskInfo, ...] = (
    TaskInfo("LinearQuadratic-v0", f"{_L}.linear_quadratic:LinearQuadraticEnv",
             _vec("linear_quadratic", "LinearQuadraticEnv"), True,
             "any LQ system from kwargs (time-varying stacks allowed)"),
    TaskInfo("LinearPendulum-v0", f"{_L}.linear_pendulum:LinearPendulumEnv",
             _vec("linear_pendulum", "LinearPendulumEnv"), True,
             "inverted pendulum linearised at upright (2.1.3)"),
    TaskInfo("AffinePendulum-v0", f"{_L}.affine_pendulum:AffinePendulumEnv",
             _vec("affine_pendulum", "AffinePendulumEnv"), True,
             "linear pendulum with a constant disturbance torque (2.3.5)"),
    TaskInfo("StochasticPendulum-v0", f"{_L}.stochastic_pendulum:StochasticPendulumEnv",
             _vec("stochastic_pendulum", "StochasticPendulumEnv"), True,
             "linear pendulum with Gaussian process noise (2.5.2)"),
    TaskInfo("TimeVaryingPendulum-v0", f"{_L}.time_varying_pendulum:TimeVaryingPendulumEnv",
             _vec("time_varying_pendulum", "TimeVaryingPendulumEnv"), True,
             "pendulum whose length is reeled in: A_t, B_t vary (2.3.1)"),
    TaskInfo("DelayedPendulum-v0", f"{_L}.delayed_pendulum:DelayedPendulumEnv",
             _vec("delayed_pendulum", "DelayedPendulumEnv"), True,
             "one-step actuation latency, last command in the state (2.4.1)"),
    TaskInfo("SmoothPendulum-v0", f"{_L}.smooth_pendulum:SmoothPendulumEnv",
             _vec("smooth_pendulum", "SmoothPendulumEnv"), True,
             "cost on control changes, previous control in the state (cross term P)"),
    TaskInfo("BrokenMotorPendulums-v0", f"{_L}.broken_motor_pendulums:BrokenMotorPendulumsEnv",
             _vec("broken_motor_pendulums", "BrokenMotorPendulumsEnv"), True,
             "two pendulums, one motor broken: not stabilisable (§2.2)"),
    TaskInfo("Laplacian-v0", f"{_L}.laplacian:LaplacianEnv",
             _vec("laplacian", "LaplacianEnv"), True,
             "Dean et al. 2017 / Recht 2018 graph-Laplacian benchmark"),
    TaskInfo("RandomLQR-v0", f"{_L}.random_lqr:RandomLQREnv",
             _vec("random_lqr", "RandomLQREnv"), True,
             "seeded random stabilisable system of any (n, m)"),
    TaskInfo("LinearTracking-v0", f"{_L}.linear_tracking:LinearTrackingEnv",
             _vec("linear_tracking", "LinearTrackingEnv"), True,
             "linear pendulum following a reference (2.3.6)-(2.3.11)"),
    TaskInfo("PendulumBalance-v0", f"{_L}.pendulum_balance:PendulumBalanceEnv", None, False,
             "nonlinear pendulum near upright (2.1.2)"),
    TaskInfo("PendulumSwingUp-v0", f"{_L}.pendulum_swingup:PendulumSwingUpEnv", None, False,
             "nonlinear pendulum from hanging, |u| <= 3"),
    TaskInfo("CartPoleBalance-v0", f"{_L}.cartpole_balance:CartPoleBalanceEnv", None, False,
             "nonlinear cart-pole near upright, force limit"),
    TaskInfo("CartPoleSwingUp-v0", f"{_L}.cartpole_swingup:CartPoleSwingUpEnv", None, False,
             "nonlinear cart-pole from hanging, force limit"),
    TaskInfo("PendulumTracking-v0", f"{_L}.pendulum_tracking:PendulumTrackingEnv", None, False,
             "nonlinear pendulum tracking a swing-up demo under model mismatch and noise"),
)


def register_envs() -> None:
    """Register every task of :data:`TASKS` (idempotent)."""
    for task in TASKS:
        if task.id in gym.registry:
            continue
        gym.register(
            id=task.id,
            entry_point=task.entry_point,
            vector_entry_point=task.vector_entry_point,
            max_episode_steps=None,
        )
