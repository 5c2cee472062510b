r"""``PendulumTracking-v0``: track a demonstrated swing-up on a pendulum that is not the one it was planned on.

The scenario of the notes' Figure 2.3.1 ("Tracking Trajectories with LQR", §2.3): an expert trajectory
``(x*_t, u*_t)`` swings the pendulum from hanging to upright, but replaying its controls "doesn't work in
practice due to modeling error — moreover, the same sequence of controls is unlikely to produce exactly the
same behavior when played twice on a real system". LQR *tracking* of the same reference does work.
"""

from __future__ import annotations

import math
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded
from numpy.typing import ArrayLike, NDArray

from lqr_gym.costs import Cost, swingup_cost
from lqr_gym.dynamics.pendulum import PendulumModel
from lqr_gym.envs.episode import EpisodeEnv
from lqr_gym.envs.pendulum_swingup import MAX_SPEED
from lqr_gym.envs.rendering import Renderer, draw_pendulum
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.observations import AngleObservation, ObservationMapMixin
from lqr_gym.reference import DEMO_SPEC, Reference, TrackingCost, normalise_cost_form, swingup_reference
from lqr_gym.validation import as_finite_array, as_int, as_scalar

__all__ = ["PendulumTrackingEnv"]

FloatArray = NDArray[np.float64]
_PI = math.pi
_TWO_PI = 2.0 * math.pi
GHOST = (200, 200, 200)

TRACKING_Q = np.diag([1.0, 0.1])
"""Default state weight on ``x − x*`` (the swing-up benchmark's ``θ² + 0.1θ̇²``)."""
TRACKING_R = np.array([[0.01]])
"""Default control weight (the swing-up benchmark's ``0.01u²``)."""
TRACKING_QF = np.diag([100.0, 10.0])
"""Default terminal weight on ``x_T − x*_T`` (the swing-up benchmark's ``100θ² + 10θ̇²``)."""


def _std2(name: str, value: Any) -> FloatArray:
    arr = as_finite_array(name, value, ndim=(0, 1))
    if arr.ndim == 0:
        arr = np.array([0.0, float(arr)]) if name == "noise_std" else np.full(2, float(arr))
    if arr.shape != (2,):
        raise InvalidArgumentError(name, f"expected a scalar or shape (2,), got {arr.shape}")
    if np.any(arr < 0):
        raise InvalidArgumentError(name, f"must be >= 0, got {arr}")
    return arr


class PendulumTrackingEnv(ObservationMapMixin, EpisodeEnv):
    r"""Follow an iLQR swing-up demonstration on a mismatched, noisy pendulum (notes Figure 2.3.1).

    ## Description

    The reference ``(x*_t, u*_t)`` is the swing-up benchmark (``DESIGN.md``) solved by iLQR on the
    **nominal** pendulum — the notes' point mass (2.1.2) with ``g = 10``, ``l = 1``, ``m = 1``, no friction,
    discretised with (2.1.3), ``Δt = 0.05`` — from hanging (``θ = π``) to upright (``θ = 0``) in 100 steps
    with ``|u*| ≤ 3`` N·m (:func:`lqr_gym.reference.load_swingup_demo`: computed once, shipped with the
    package, cached in-process), followed by ``hold_steps`` (default 60) steps holding upright with
    ``u* = 0``. The episode lasts ``T = 100 + hold_steps`` steps (8 s by default).

    The simulated ("true") pendulum is **not** the nominal one:

    * ``mass_scale`` (default 1.2): the bob is 20 % heavier, ``m = 1.2 kg``;
    * ``length_scale`` (default 1.1): the rod is 10 % longer, ``l = 1.1 m`` (so ``g/l`` and ``ml²`` change);
    * ``friction`` (default 0.1 N·m·s/rad): unmodelled viscous friction at the pivot,
      ``ml²θ̈ = mgl sin θ + τ − friction·θ̇``;
    * process noise (default ``noise_std = 0.02``): ``x_{t+1} = f_true(x_t, u_t) + ε_t``,
      ``ε_t ~ N(0, diag(σ_θ², σ_θ̇²))`` drawn from ``np_random``; a scalar ``noise_std`` is ``σ_θ̇``
      (``σ_θ = 0``: a random angular-velocity kick), a pair gives both.

    ``mass_scale = length_scale = 1``, ``friction = 0``, ``noise_std = 0``, ``x0_std = 0`` is the nominal
    model exactly, on which replaying the demonstration reproduces it. The nominal model and the reference
    are on ``env.unwrapped`` (``nominal_model``, ``reference``, ``x_ref``, ``u_ref``) for agents to plan
    with; the true model is ``env.unwrapped.true_model`` (agents should not use it).

    ## Action Space

    ``Box(-6, 6, (1,), float32)``: the torque ``τ`` (N·m) at the pivot, clipped to ``±action_bound``
    (default 6, twice the demo's limit: the heavier, longer pendulum needs headroom to be corrected;
    clipped actions are counted in ``info``).

    ## Observation Space

    ``Box([-1, -1, -8], [1, 1, 8], (3,), float64)``: ``[cos θ, sin θ, θ̇]`` as in Gymnasium's
    ``Pendulum-v1`` (``θ = 0`` upright), plus ``t/T`` ∈ [0, 1] with ``observe_time=True`` (a learned policy
    needs it: the reference is time-varying). ``env.unwrapped.state`` is the true state ``(θ, θ̇)`` with
    ``θ`` *not* wrapped (it runs continuously, like the reference's ``θ*``); ``env.unwrapped.observation_map``
    (an :class:`~lqr_gym.observations.AngleObservation`) and ``env.unwrapped.state_from_observation(obs)``
    map observations back (``θ = atan2(sin θ, cos θ) ∈ (−π, π]``, the agents compare it with ``θ*_t``
    modulo 2π).

    **Speed limit.** As ``Pendulum-v1`` does, the env clamps the true ``θ̇`` to ``±max_speed`` (default
    8 rad/s) after every step (after the noise). The demonstration peaks at ``|θ̇*| ≈ 4.8`` rad/s.

    ## Rewards

    ``r_t = −c_t(x_t, u_t)``, with ``cost=``

    * ``"2.3.8"`` (alias ``"deviation"``, default): the tracking cost (2.3.8) on deviations from the
      demonstration, ``dᵀQd + (u − u*_t)ᵀR(u − u*_t)``, ``d = x − x*_t`` with the angle error wrapped to
      ``(−π, π]``; terminal ``d_Tᵀ Q_f d_T`` added to the last reward. ``Q = diag(1, 0.1)``, ``R = 0.01``,
      ``Q_f = diag(100, 10)`` — the swing-up benchmark's weights, applied to deviations;
    * ``"2.3.9"`` (alias ``"control"``): (2.3.9), ``dᵀQd + uᵀRu`` (same terminal cost);
    * ``"swingup"``: the swing-up benchmark's own cost ``θ² + 0.1θ̇² + 0.01u²`` (``θ`` wrapped), terminal
      ``100θ² + 10θ̇²`` — how well the task is done, whatever the reference.

    ``Q``, ``R``, ``Qf`` override the tracking weights (standard form). ``env.unwrapped.cost`` is the cost as a
    :class:`~lqr_gym.costs.Cost`. Since ``|θ − θ*| ≤ π`` (wrapped), ``|θ̇| ≤ max_speed``, ``|u| ≤ action_bound``
    and the reference is bounded, every reward is finite and bounded whatever the policy does. ``info``
    carries ``t`` (the index of the stage just paid), ``stage_cost``, ``terminal_cost``, ``cost``,
    ``clipped``, ``n_clipped`` and ``theta_error`` (``θ_{t+1} − θ*_{t+1}`` wrapped).

    ## Starting State

    ``x_0 = x*_0 + N(0, diag(x0_std²))`` (``x*_0 = (π, 0)``, ``x0_std = 0.01``) from ``np_random``, ``θ̇_0``
    clamped to ``±max_speed``; ``reset(options={"x0": x})`` sets the *state* ``(θ, θ̇)`` exactly
    (``|θ̇| > max_speed`` is refused). Reset ``info`` is ``{}``.

    ## Episode End

    Truncated after ``T`` steps; never terminated. ``step`` before ``reset`` or after the end raises
    :class:`gymnasium.error.ResetNeeded`.

    ## Baselines

    :class:`~lqr_gym.agents.tracking.TrackingLQRAgent` (time-varying LQR about the reference, linearising
    the nominal model) reaches and holds upright; :class:`~lqr_gym.agents.tracking.ReplayAgent` (open-loop
    ``u*_t``) does not. Measured with the defaults (``scripts/plot_tracking.py``, 40 episodes): tracking costs
    ≈ 2.6 and ends within 0.02 rad of upright in every episode; replay costs ≈ 830 (≈ 320×) and ends hanging
    or swinging (mean final ``|θ|`` ≈ 1.6 rad). Even without mismatch replay fails here (≈ 920): the noise
    alone topples the open-loop pendulum from the unstable upright. There is no exact optimum (nonlinear,
    mismatched, noisy).

    ## Arguments

    ``gym.make("lqr_gym/PendulumTracking-v0", mass_scale=1.2, length_scale=1.1, friction=0.1,
    noise_std=0.02, x0_std=0.01, hold_steps=60, cost="2.3.8", Q=None, R=None, Qf=None, action_bound=6.0,
    max_speed=8.0, observe_time=False, render_mode=None)``

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}  # noqa: RUF012

    def __init__(
        self,
        *,
        mass_scale: float = 1.2,
        length_scale: float = 1.1,
        friction: float = 0.1,
        noise_std: ArrayLike = 0.02,
        x0_std: ArrayLike = 0.01,
        hold_steps: int = 60,
        cost: str = "2.3.8",
        Q: ArrayLike | None = None,
        R: ArrayLike | None = None,
        Qf: ArrayLike | None = None,
        action_bound: float = 6.0,
        max_speed: float = MAX_SPEED,
        observe_time: bool = False,
        render_mode: str | None = None,
    ) -> None:
        self.mass_scale = as_scalar("mass_scale", mass_scale, minimum=0.0, strict=True)
        self.length_scale = as_scalar("length_scale", length_scale, minimum=0.0, strict=True)
        self.friction = as_scalar("friction", friction, minimum=0.0)
        self.noise_std: FloatArray = _std2("noise_std", noise_std)
        """``(σ_θ, σ_θ̇)`` of the process noise."""
        self.x0_std: FloatArray = _std2("x0_std", x0_std)
        """``(σ_θ, σ_θ̇)`` of the initial perturbation."""
        s = DEMO_SPEC
        self.nominal_model = PendulumModel(g=s["g"], l=s["l"], mass=s["m"], dt=s["dt"], friction=s["friction"])
        """The demo's (and the agents') model: ``g = 10``, ``l = 1``, ``m = 1``, no friction."""
        self.model = self.nominal_model
        """Alias of :attr:`nominal_model`: the model agents plan with."""
        self.true_model = PendulumModel(g=s["g"], l=s["l"] * self.length_scale, mass=s["m"] * self.mass_scale,
                                        dt=s["dt"], friction=self.friction)
        """The simulated pendulum (mismatched)."""
        self.reference: Reference = swingup_reference(as_int("hold_steps", hold_steps, minimum=0))
        """The demonstration plus the hold: ``x_ref (T+1, 2)``, ``u_ref (T, 1)``, ``wrap = (0,)``."""
        if not isinstance(cost, str):
            raise ArgumentTypeError("cost", f"expected a string, got {cost!r}")
        self.tracking_cost_form: str = "swingup" if cost == "swingup" else normalise_cost_form(cost)
        """``"2.3.8"``, ``"2.3.9"`` or ``"swingup"``: the cost the rewards pay."""
        self.tracking_Q = np.array(TRACKING_Q if Q is None else as_finite_array("Q", Q))
        self.tracking_R = np.array(TRACKING_R if R is None else as_finite_array("R", R)).reshape(1, 1)
        self.tracking_Qf = np.array(TRACKING_QF if Qf is None else as_finite_array("Qf", Qf))
        self.cost: Cost
        if self.tracking_cost_form == "swingup":
            if Q is not None or R is not None or Qf is not None:
                raise InvalidArgumentError("Q", "the 'swingup' cost has fixed weights; Q/R/Qf apply to tracking")
            self.cost = swingup_cost()
        else:
            self.cost = TrackingCost(self.reference, self.tracking_Q, self.tracking_R, self.tracking_Qf,
                                     cost=self.tracking_cost_form)
        self._init_episode(horizon=self.reference.horizon, observe_time=observe_time,
                           action_bound=as_scalar("action_bound", action_bound), m=1, render_mode=render_mode)
        self.action_bound: FloatArray = self._bound_array
        """Torque limit ``(1,)`` (float32-representable)."""
        self.x0_mean: FloatArray = np.array(self.reference.x[0])
        """Mean initial state ``x*_0 = (π, 0)`` (read by planners such as ``ILQRAgent.from_env``)."""
        self.x0_cov: FloatArray = np.diag(self.x0_std**2)
        self.angle_indices: tuple[int, ...] = (0,)
        """``θ`` is an angle (observed as ``(cos θ, sin θ)``)."""
        self.observation_map = AngleObservation(2, self.angle_indices)
        """The observation ↔ state map (:class:`~lqr_gym.observations.AngleObservation`)."""
        vmax = as_scalar("max_speed", max_speed, minimum=0.0, strict=True)
        if vmax > float(np.finfo(np.float32).max):
            raise InvalidArgumentError("max_speed", "must be finite in float32 (<= 3.4e38)")
        self.max_speed = float(np.float32(vmax))
        """Clamp of ``|θ̇|`` (rad/s)."""
        self.observation_space = self._observation_box([1.0, 1.0, self.max_speed])
        self._setup_fast_path()
        self._th, self._om = float(self.reference.x[0, 0]), float(self.reference.x[0, 1])
        self._last_u = 0.0
        self._renderer: Renderer | None = None

    def _setup_fast_path(self) -> None:
        """Plain-float copies of the model, cost and reference for :meth:`step`."""
        from lqr_gym.optimizers import float_step

        fstep = float_step(self.true_model)  # the model's step on floats, checked against model.step
        if fstep is None:  # pragma: no cover - PendulumModel always has one
            model = self.true_model

            def fstep(x: list[float], u: list[float]) -> list[float]:
                return [float(v) for v in model.step(np.array(x), np.array(u))]

        self._fstep = fstep
        self._b = float(self.action_bound[0])
        self._noisy = bool(np.any(self.noise_std))
        T = self._T
        if self.tracking_cost_form == "swingup":
            Qc, Rc, Qfc = swingup_cost().Q, swingup_cost().R, swingup_cost().Qf
            xr, ur = np.zeros((T + 1, 2)), np.zeros(T)
        else:
            assert isinstance(self.cost, TrackingCost)
            Qc, Rc, Qfc = self.cost.Q, self.cost.R, self.cost.Qf
            xr = self.reference.x
            ur = self.reference.u[:, 0] if self.tracking_cost_form == "2.3.8" else np.zeros(T)
        self._w = (float(Qc[0, 0]), float(Qc[0, 1]), float(Qc[1, 1]), float(Rc[0, 0]))
        self._wf = (float(Qfc[0, 0]), float(Qfc[0, 1]), float(Qfc[1, 1]))
        self._xr0: list[float] = xr[:, 0].tolist()
        self._xr1: list[float] = xr[:, 1].tolist()
        self._ur: list[float] = np.asarray(ur, dtype=np.float64).tolist()

    # ------------------------------------------------------------------ public state
    @property
    def x_ref(self) -> FloatArray:
        """Reference states ``(T+1, 2)`` (unwrapped: ``θ*`` runs continuously from π to 0)."""
        return self.reference.x

    @property
    def u_ref(self) -> FloatArray:
        """Reference controls ``(T, 1)``."""
        return self.reference.u

    @property
    def state(self) -> FloatArray:
        """True state ``(θ, θ̇)`` (``θ`` not wrapped, a new array)."""
        return np.array([self._th, self._om])


    def _obs(self) -> FloatArray:
        # the map of self.observation_map, written out on floats (a test checks it against the map)
        th = self._th
        if self.observe_time:
            return np.array([math.cos(th), math.sin(th), self._om, self._t / self._T])
        return np.array([math.cos(th), math.sin(th), self._om])

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """``x_0 = x*_0 + N(0, diag(x0_std²))`` from ``np_random``, or ``options["x0"]`` exactly."""
        super().reset(seed=seed)
        x0 = self._reset_options(options)
        if x0 is not None:
            x0 = as_finite_array("x0", x0)
            if x0.shape != (2,):
                raise InvalidArgumentError("x0", f"expected shape (2,), got {x0.shape}")
            self._check_start(x0, [-np.inf, -self.max_speed], [np.inf, self.max_speed], "max_speed")
        if x0 is None:
            x0 = self.reference.x[0] + self.x0_std * self.np_random.standard_normal(2)
        self._th = float(x0[0])
        self._om = min(max(float(x0[1]), -self.max_speed), self.max_speed)
        self._begin_episode()
        self._last_u = 0.0
        if self.render_mode == "human":
            self.render()
        return self._obs(), {}

    def step(self, action: Any) -> tuple[FloatArray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Pay ``c_t(x_t, u_t)`` for the clipped torque, then move the *true* pendulum (plus noise)."""
        t = self._t
        if t >= self._T:
            raise ResetNeeded("the episode is over (or has not started): call reset() before step()")
        if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
            u = float(action[0])
        else:
            u = self._read_action(action)[0]
        if not -math.inf < u < math.inf:
            raise InvalidArgumentError("action", f"contains NaN or inf: {u}")
        b = self._b
        clipped = not -b <= u <= b
        if clipped:
            u = b if u > b else -b
            self._n_clipped += 1
        # Scalar fast path of self.cost.stage (a test checks it against it) and of self.true_model.step.
        th, om = self._th, self._om
        q00, q01, q11, r = self._w
        d0 = th - self._xr0[t]
        d0 = _PI - ((_PI - d0) % _TWO_PI)
        d1 = om - self._xr1[t]
        e = u - self._ur[t]
        stage = q00 * d0 * d0 + 2.0 * q01 * d0 * d1 + q11 * d1 * d1 + r * e * e
        nth, nom = self._fstep([th, om], [u])
        if self._noisy:
            w = self.np_random.standard_normal(2)
            nth += float(self.noise_std[0] * w[0])
            nom += float(self.noise_std[1] * w[1])
        vmax = self.max_speed
        if not -vmax <= nom <= vmax:
            nom = vmax if nom > vmax else -vmax
        self._th, self._om = nth, nom
        t += 1
        self._t = t
        truncated = t == self._T
        terminal = 0.0
        if truncated:
            f00, f01, f11 = self._wf
            d0 = nth - self._xr0[t]
            d0 = _PI - ((_PI - d0) % _TWO_PI)
            d1 = nom - self._xr1[t]
            terminal = f00 * d0 * d0 + 2.0 * f01 * d0 * d1 + f11 * d1 * d1
        self._last_u = u
        cost = stage + terminal
        err = nth - self._xr0[t]
        info = self._info(stage, terminal, cost, t - 1, clipped)
        info["theta_error"] = _PI - ((_PI - err) % _TWO_PI)
        if self.render_mode == "human":
            self.render()
        return self._obs(), -cost, False, truncated, info

    # ------------------------------------------------------------------ rendering
    def _draw(self, pg: Any, surface: Any) -> None:
        """The reference's pendulum as a grey ghost, the true one over it (shared look of the nonlinear envs)."""
        w, h = surface.get_size()
        cx, cy, r = w / 2.0, h / 2.0, min(w, h) / 2.0 / 1.25
        th_ref = float(self.reference.x[min(self._t, self._T), 0])
        tip = (round(cx + r * math.sin(th_ref)), round(cy + r * math.cos(th_ref)))
        pg.draw.line(surface, GHOST, (round(cx), round(cy)), tip, 7)
        pg.draw.circle(surface, GHOST, tip, 9)
        draw_pendulum(pg, surface, self._th, self._last_u / self._b)

    def render(self) -> NDArray[np.uint8] | None:
        """Draw the true pendulum over the reference's (grey): an ``(H, W, 3)`` frame or a window."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render mode; make the env with render_mode='rgb_array' "
                            "or render_mode='human'")
            return None
        if self._renderer is None:
            name = type(self).__name__ if self.spec is None else self.spec.id
            self._renderer = Renderer(self.render_mode, 500, 500, int(self.metadata["render_fps"]), name)
        return self._renderer.frame(self._draw, f"t = {self._t}/{self._T}  (grey: reference)")


    def __repr__(self) -> str:
        return (f"PendulumTrackingEnv(mass_scale={self.mass_scale}, length_scale={self.length_scale}, "
                f"friction={self.friction}, noise_std={self.noise_std.tolist()}, cost={self.tracking_cost_form})")
