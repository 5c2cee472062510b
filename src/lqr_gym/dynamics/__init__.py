"""Nonlinear dynamics models with analytic derivatives, and linearisation of any user dynamics.

* :class:`DynamicsModel` — the interface (``step``, ``jacobians``, ``hessians``, ``rollout``).
* :class:`AffineModel` — ``x' = Ax + Bu + c`` (iLQR/DDP on the linear tasks).
* :class:`PendulumModel` — the notes' pendulum (2.1.2) with discretisation (2.1.3).
* :class:`CartPoleModel` — frictionless cart-pole (Barto et al. 1983 / Florian 2007).
* :mod:`lqr_gym.dynamics.linearize` — the notes' three linearisation methods (§2.4 step 2) and
  :class:`FunctionDynamics`, which wraps a user step function as a :class:`DynamicsModel`.
"""

from lqr_gym.dynamics.affine import AffineModel
from lqr_gym.dynamics.base import DynamicsModel, wrap_angle
from lqr_gym.dynamics.cartpole import CartPoleModel
from lqr_gym.dynamics.linearize import (
    FunctionDynamics,
    linearize_autodiff,
    linearize_finite_differences,
    linearize_statistical,
)
from lqr_gym.dynamics.pendulum import PendulumModel

__all__ = [
    "AffineModel",
    "CartPoleModel",
    "DynamicsModel",
    "FunctionDynamics",
    "PendulumModel",
    "linearize_autodiff",
    "linearize_finite_differences",
    "linearize_statistical",
    "wrap_angle",
]
