"""``lqr_gym/CartPoleBalance-v0``: keep a nonlinear cart-pole's pole upright with a bounded force."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from lqr_gym.costs import QuadraticCost
from lqr_gym.dynamics.cartpole import CartPoleModel
from lqr_gym.envs.nonlinear import NonlinearControlEnv
from lqr_gym.envs.rendering import draw_cartpole
from lqr_gym.validation import as_positive_float

__all__ = ["CARTPOLE_Q", "CARTPOLE_QF", "CARTPOLE_R", "OMEGA_LIMIT", "V_LIMIT", "X_LIMIT", "CartPoleBalanceEnv"]

X_LIMIT = 20.0
"""Default track half-length of the cart-pole tasks (m): leaving ``|x_c| ≤ 20`` ends the episode."""
V_LIMIT = 10.0
"""Default cart speed limit (m/s): leaving ``|ẋ_c| ≤ 10`` ends the episode."""
OMEGA_LIMIT = 25.0
"""Default pole angular-speed limit (rad/s, ≈ 4 turns per second): leaving ``|θ̇| ≤ 25`` ends the episode."""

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
    documented start distribution. Clipped actions are counted in ``info``; NaN, inf, complex or non-numeric actions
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
    ``c̄ ≈ 74.4`` and ``c̄_f ≈ 8237``, so every reward lies in ``[−23111, 0]`` whatever the policy does
    (no float32 overflow). The LQR closed loop from the documented start stays within centimetres of
    upright and rest, far inside the limits.

    ## Starting State

    ``x_0 ~ N(0, 0.05² I)`` from ``self.np_random`` (``x0_std`` sets the standard deviation);
    ``reset(options={"x0": x0})`` starts exactly at the *state* ``x0``
    (``(x_c, ẋ_c, θ, θ̇)``; one outside the limits is refused, a drawn one is clamped into them). Reset
    ``info`` is ``{}``.

    ## Episode End

    ``truncated=True`` after ``horizon`` steps (no registry ``TimeLimit``); ``terminated=True`` when the
    state leaves the limits (see *Rewards*). ``step`` before ``reset`` or after the end raises
    :class:`gymnasium.error.ResetNeeded`.

    ## Arguments

    ```python
    gym.make("lqr_gym/CartPoleBalance-v0", horizon=200, action_bound=10.0, x0_std=0.05, m_cart=1.0,
             m_pole=0.1, half_length=0.5, g=9.8, dt=0.05, x_limit=20.0, v_limit=10.0,
             omega_limit=25.0, observe_time=False, render_mode=None)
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
            x0_mean=np.zeros(4),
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
