"""``lqr_gym/CartPoleSwingUp-v0``: swing a nonlinear cart-pole's pole up from hanging with a weak force."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from lqr_gym.costs import QuadraticCost
from lqr_gym.dynamics.base import as_positive_float
from lqr_gym.dynamics.cartpole import CartPoleModel
from lqr_gym.envs.cartpole_balance import CARTPOLE_Q, CARTPOLE_QF, CARTPOLE_R
from lqr_gym.envs.nonlinear import NonlinearControlEnv
from lqr_gym.envs.rendering import draw_cartpole

__all__ = ["CartPoleSwingUpEnv"]


class CartPoleSwingUpEnv(NonlinearControlEnv):
    r"""
    ## Description

    The cart-pole of ``CartPoleBalance-v0`` (:class:`~lqr_gym.dynamics.cartpole.CartPoleModel`: Barto,
    Sutton & Anderson 1983 / Florian 2007, frictionless, cart 1 kg, pole 0.1 kg, half-length 0.5 m,
    ``g = 9.8``, second-order Taylor step ``Δt = 0.05``), started with the pole hanging straight down. The
    force limit ``|F| ≤ 5 N`` is too weak to flip the pole up in one push: the cart has to rock back and
    forth to pump energy in (the iLQR solution reverses the pole's swing three times before the top), then
    catch and balance it. The horizon (150 steps, 7.5 s) leaves time to settle. There is no track limit,
    and the cost does not care where the cart is (``Q_{x_c} = 0``: the notes' PSD-not-PD example, §2.1), so
    the cart may travel several metres.

    * horizon ``T = 150`` steps;
    * cost ``Σ_{t<T} (0.01 ẋ_c² + θ² + 0.1 θ̇² + 0.01 F²) + 10 ẋ_c,T² + 100 θ_T² + 10 θ̇_T²``, ``θ`` wrapped
      to ``(−π, π]`` — the same weights as ``CartPoleBalance-v0``.

    The optimum is not known in closed form; iLQR/DDP (notes §2.4, §2.5) find a local one.

    ## Action Space

    ``Box(-5, 5, (1,), float32)``: the force on the cart in newtons. Actions outside are clipped
    (``info["clipped"]``, ``info["n_clipped"]``); NaN actions raise
    :class:`~lqr_gym.errors.InvalidArgumentError`.

    ## Observation Space

    ``Box(low, high, (4,), float64)``: the true state ``(x_c, ẋ_c, θ, θ̇)`` (m, m/s, rad, rad/s), ``θ``
    wrapped to ``(−π, π]`` (bounds ``±π``; the float32 maximum for the others), the same as
    ``env.unwrapped.state``. A planner comparing states with a nominal trajectory should wrap the angle
    difference. ``observe_time=True`` appends ``t/T``.

    ## Rewards

    ``r_t = −c(x_t, F_t)`` with the clipped force, plus ``−c_T(x_T)`` on the last step, so the return is
    exactly minus the cost of ``env.unwrapped.cost``. ``info`` carries ``stage_cost``, ``terminal_cost``,
    ``cost``, ``clipped``, ``n_clipped``, ``t``.

    ## Starting State

    ``x_0 = (0, 0, π, 0) + ε``, ``ε ~ N(0, 0.01² I)`` from ``self.np_random`` (``x0_std`` sets the
    standard deviation, ``0`` removes it); ``reset(options={"x0": x0})`` starts exactly at ``x0``.

    ## Episode End

    ``truncated=True`` after ``horizon`` steps; never ``terminated``.

    ## Arguments

    ```python
    gym.make("lqr_gym/CartPoleSwingUp-v0", horizon=150, action_bound=5.0, x0_std=0.01, m_cart=1.0,
             m_pole=0.1, half_length=0.5, g=9.8, dt=0.05, observe_time=False, render_mode=None)
    ```

    ## References

    Barto, Sutton & Anderson (1983); Florian (2007), "Correct equations for the dynamics of the cart-pole
    system"; notes §2.1, §2.4, §2.5; Gymnasium's ``CartPole-v1`` for the look.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}  # noqa: RUF012
    frame_size: ClassVar[tuple[int, int]] = (600, 400)

    def __init__(
        self,
        horizon: int = 150,
        action_bound: float = 5.0,
        x0_std: float = 0.01,
        m_cart: float = 1.0,
        m_pole: float = 0.1,
        half_length: float = 0.5,
        g: float = 9.8,
        dt: float = 0.05,
        observe_time: bool = False,
        render_mode: str | None = None,
    ) -> None:
        std = as_positive_float("x0_std", x0_std, allow_zero=True)
        super().__init__(
            CartPoleModel(m_cart=m_cart, m_pole=m_pole, half_length=half_length, g=g, dt=dt),
            QuadraticCost(Q=CARTPOLE_Q, R=CARTPOLE_R, Qf=CARTPOLE_QF, wrap=(2,)),
            horizon=horizon,
            x0_mean=[0.0, 0.0, np.pi, 0.0],
            x0_cov=std**2 * np.eye(4),
            action_bound=action_bound,
            angle_indices=(2,),
            observe_time=observe_time,
            render_mode=render_mode,
        )

    def _draw(self, pg: Any, surface: Any) -> None:
        model = self.model
        assert isinstance(model, CartPoleModel)
        draw_cartpole(
            pg,
            surface,
            float(self.state[0]),
            float(self.state[2]),
            float(self.last_u[0]) / self.action_bound,
            pole_length=2.0 * model.half_length,
        )
