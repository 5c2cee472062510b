"""lqr_gym: Gymnasium tasks with exactly known optima and analytic baselines (LQR, tracking LQR, iLQR, DDP).

``import lqr_gym`` registers every task under the ``lqr_gym`` namespace::

    import gymnasium as gym
    import lqr_gym
    env = gym.make("lqr_gym/LinearPendulum-v0")
"""

from lqr_gym.envs.registration import register_envs
from lqr_gym.errors import (
    ArgumentTypeError,
    ConvergenceError,
    InvalidArgumentError,
    LQRGymError,
    NotStabilisableError,
    SolverError,
)
from lqr_gym.problems import LQProblem

__version__ = "0.1.0"

__all__ = [
    "ArgumentTypeError",
    "ConvergenceError",
    "InvalidArgumentError",
    "LQProblem",
    "LQRGymError",
    "NotStabilisableError",
    "SolverError",
    "__version__",
]

register_envs()
