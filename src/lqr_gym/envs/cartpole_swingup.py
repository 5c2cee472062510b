"""``lqr_gym/CartPoleSwingUp-v0``: swing a nonlinear cart-pole's pole up from hanging with a weak force."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from lqr_gym.costs import QuadraticCost
from lqr_gym.dynamics.cartpole import CartPoleModel
from lqr_gym.envs.cartpole_balance import CARTPOLE_Q, CARTPOLE_QF, CARTPOLE_R, OMEGA_LIMIT, V_LIMIT, X_LIMIT
from lqr_gym.envs.nonlinear import NonlinearControlEnv
from lqr_gym.envs.rendering import draw_cartpole
from lqr_gym.validation import as_positive_float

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
    (``info["clipped"]``, ``info["n_clipped"]``); NaN, inf, complex or non-numeric actions
    raise :class:`~lqr_gym.errors.InvalidArgumentError` / ``ArgumentTypeError`` naming ``action``.

    ## Observation Space

    ``Box([-20, -10, -1, -1, -25], [20, 10, 1, 1, 25], (5,), float64)``: ``[x_c, ẋ_c, cos θ, sin θ, θ̇]``
    (m, m/s, –, –, rad/s; ``θ = 0`` upright) — the pole angle observed as ``(cos θ, sin θ)`` like
    ``Pendulum-v1``'s, the bounds the env's track and speed limits (``x_limit``, ``v_limit``,
    ``omega_limit``). ``observe_time=True`` appends ``t/T`` (bounds ``[0, 1]``). ``env.unwrapped.state``
    is the true state ``(x_c, ẋ_c, θ, θ̇)`` with ``θ`` wrapped to ``(−π, π]``;
    ``env.unwrapped.observation_map`` (an :class:`~lqr_gym.observations.AngleObservation`) and
    ``env.unwrapped.state_from_observation(obs)`` map observations back (``θ = atan2(sin θ, cos θ)``).

    ## Rewards

    ``r_t = −c(x_t, F_t)`` with the clipped force, plus ``−c_T(x_T)`` on the last step, so the return of an
    episode that stays in the limits is exactly minus the cost of ``env.unwrapped.cost``. ``info`` carries
    ``t`` (the index of the stage just paid), ``stage_cost``, ``terminal_cost``, ``cost``, ``clipped``,
    ``n_clipped``.

    **Leaving the limits.** As ``CartPole-v1`` does, a step that takes the state out of the box
    ``|x_c| ≤ x_limit``, ``|ẋ_c| ≤ v_limit``, ``|θ̇| ≤ omega_limit`` (defaults 20 m, 10 m/s, 25 rad/s) ends
    the episode with ``terminated=True``. Its reward also pays the penalty ``P_t = (T − 1 − t)·c̄ + c̄_f``
    (``env.unwrapped.exit_penalty(t)``, reported as that step's ``terminal_cost``), where ``c̄`` and ``c̄_f``
    bound every stage and terminal cost inside the box (``c̄ = 0.01·v² + π² + 0.1·ω² + 0.01·F²``,
    ``c̄_f = 10·v² + 100π² + 10·ω²`` at the limits): ending an episode early never pays. With the defaults
    ``c̄ ≈ 73.6`` and ``c̄_f ≈ 8237``, so every reward lies in ``[−19280, 0]`` whatever the policy does
    (no float32 overflow). The iLQR swing-up peaks at ``|x_c| ≈ 6`` m, ``|ẋ_c| ≈ 2.7`` m/s,
    ``|θ̇| ≈ 7.5`` rad/s, inside the limits.

    ## Starting State

    ``x_0 = (0, 0, π, 0) + ε``, ``ε ~ N(0, 0.01² I)`` from ``self.np_random`` (``x0_std`` sets the
    standard deviation, ``0`` removes it); ``reset(options={"x0": x0})`` starts exactly at the *state* ``x0``
    (``(x_c, ẋ_c, θ, θ̇)``; one outside the limits is refused, a drawn one is clamped into them). Reset
    ``info`` is ``{}``.

    ## Episode End

    ``truncated=True`` after ``horizon`` steps (no registry ``TimeLimit``); ``terminated=True`` when the
    state leaves the limits (see *Rewards*). ``step`` before ``reset`` or after the end raises
    :class:`gymnasium.error.ResetNeeded`.

    ## Arguments

    ```python
    gym.make("lqr_gym/CartPoleSwingUp-v0", horizon=150, action_bound=5.0, x0_std=0.01, m_cart=1.0,
             m_pole=0.1, half_length=0.5, g=9.8, dt=0.05, x_limit=20.0, v_limit=10.0,
             omega_limit=25.0, observe_time=False, render_mode=None)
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
        x_limit: float = X_LIMIT,
        v_limit: float = V_LIMIT,
        omega_limit: float = OMEGA_LIMIT,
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
            state_bound=[as_positive_float("x_limit", x_limit), as_positive_float("v_limit", v_limit), np.inf,
                         as_positive_float("omega_limit", omega_limit)],
            bound_mode="terminate",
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
