"""``lqr_gym/CartPoleBalance-v0``: keep a nonlinear cart-pole's pole upright with a bounded force."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from lqr_gym.costs import QuadraticCost
from lqr_gym.dynamics.base import as_positive_float
from lqr_gym.dynamics.cartpole import CartPoleModel
from lqr_gym.envs.nonlinear import NonlinearControlEnv
from lqr_gym.envs.rendering import draw_cartpole

__all__ = ["CARTPOLE_Q", "CARTPOLE_QF", "CARTPOLE_R", "CartPoleBalanceEnv"]

#: Cart-pole task weights on ``(x_c, ẋ_c, θ, θ̇)`` and ``F``: zero weight on the cart position — the notes'
#: PSD-not-PD example (§2.1: "we do not care much about where the cart is").
CARTPOLE_Q = np.diag([0.0, 0.01, 1.0, 0.1])
CARTPOLE_R = np.array([[0.01]])
CARTPOLE_QF = np.diag([0.0, 10.0, 100.0, 10.0])
for _w in (CARTPOLE_Q, CARTPOLE_R, CARTPOLE_QF):
    _w.flags.writeable = False


class CartPoleBalanceEnv(NonlinearControlEnv):
    r"""
    ## Description

    A pole hinged on a cart that a continuous horizontal force pushes along an unbounded, frictionless
    track (:class:`~lqr_gym.dynamics.cartpole.CartPoleModel`: Barto, Sutton & Anderson 1983 / Florian
    2007, Gymnasium ``CartPole-v1``'s parameters — cart 1 kg, pole 0.1 kg, pole half-length 0.5 m,
    ``g = 9.8`` — discretised with the second-order Taylor step of the notes (2.1.3), ``Δt = 0.05``). The
    pole starts near upright and must be kept there. LQR on the linearisation at the upright equilibrium is
    the local baseline; iLQR/DDP refine it.

    The cost does not care where the cart is: ``Q = diag(0, 0.01, 1, 0.1)`` on ``(x_c, ẋ_c, θ, θ̇)`` is
    positive semi-definite, not definite — the notes' own example (§2.1). (So the cart position is an
    undetectable mode of an infinite-horizon LQR; the task is finite-horizon, where this is harmless.)

    * horizon ``T = 200`` steps (10 s);
    * cost ``Σ_{t<T} (0.01 ẋ_c² + θ² + 0.1 θ̇² + 0.01 F²) + 10 ẋ_c,T² + 100 θ_T² + 10 θ̇_T²``, ``θ`` wrapped
      to ``(−π, π]``.

    ## Action Space

    ``Box(-10, 10, (1,), float32)``: the force on the cart in newtons (Gymnasium's ``force_mag``). The LQR
    policy (``F ≈ 0.8 ẋ_c + 26 θ + 6.5 θ̇``, std ≈ 1.4 N at ``t = 0``) stays far inside it under the
    documented start distribution. Clipped actions are counted in ``info``; NaN actions raise
    :class:`~lqr_gym.errors.InvalidArgumentError`.

    ## Observation Space

    ``Box(low, high, (4,), float64)``: the true state ``(x_c, ẋ_c, θ, θ̇)`` (m, m/s, rad, rad/s) with ``θ``
    wrapped to ``(−π, π]`` (bounds ``±π`` for ``θ``, the float32 maximum for the others); the same as
    ``env.unwrapped.state``. ``observe_time=True`` appends ``t/T``.

    ## Rewards

    ``r_t = −c(x_t, F_t)`` with the clipped force, plus ``−c_T(x_T)`` on the last step, so the return is
    exactly minus the cost of ``env.unwrapped.cost``. ``info`` carries ``stage_cost``, ``terminal_cost``,
    ``cost``, ``clipped``, ``n_clipped``, ``t``.

    ## Starting State

    ``x_0 ~ N(0, 0.05² I)`` from ``self.np_random`` (``x0_std`` sets the standard deviation);
    ``reset(options={"x0": x0})`` starts exactly at ``x0``.

    ## Episode End

    ``truncated=True`` after ``horizon`` steps; never ``terminated`` (no track limits, no angle limit).

    ## Arguments

    ```python
    gym.make("lqr_gym/CartPoleBalance-v0", horizon=200, action_bound=10.0, x0_std=0.05, m_cart=1.0,
             m_pole=0.1, half_length=0.5, g=9.8, dt=0.05, observe_time=False, render_mode=None)
    ```

    ## References

    Barto, Sutton & Anderson (1983); Florian (2007), "Correct equations for the dynamics of the cart-pole
    system"; notes §2.1 (PSD cost), §2.2, §2.4; Gymnasium's ``CartPole-v1`` for the look.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}  # noqa: RUF012
    frame_size: ClassVar[tuple[int, int]] = (600, 400)

    def __init__(
        self,
        horizon: int = 200,
        action_bound: float = 10.0,
        x0_std: float = 0.05,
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
            x0_mean=np.zeros(4),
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
