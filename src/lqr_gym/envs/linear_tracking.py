r"""``LinearTracking-v0``: the linear pendulum following a time-varying reference (notes (2.3.6)–(2.3.11)).

The reference ``(x*_t, u*_t)`` enters the :class:`~lqr_gym.problems.LQProblem` as linear and constant cost
terms — the notes' homogeneous ``Q̃_t = [[Q, −q_t], [−q_tᵀ, d_t]]`` (``q_t = Qx*_t``, ``d_t = x*_tᵀQx*_t``)
and, for (2.3.8), the same expansion of ``(u − u*_t)ᵀR(u − u*_t)`` (see
:func:`lqr_gym.reference.tracking_cost_terms`) — so the task is an ordinary time-varying LQ problem whose
exact optimum any LQ solver finds: the generic :class:`~lqr_gym.agents.LQRAgent` solves it, and so does
:class:`~lqr_gym.agents.tracking.TrackingLQRAgent`, which builds the notes' transformed problem (2.3.10)
instead (a test checks they agree).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from lqr_gym.envs.linear_pendulum import PendulumParams, pendulum_defaults, pendulum_matrices
from lqr_gym.envs.linear_quadratic import LinearQuadraticEnv, LinearQuadraticVectorEnv
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.problems import LQProblem
from lqr_gym.reference import (
    ProfileKind,
    Reference,
    TrackingCostForm,
    linear_pendulum_reference,
    normalise_cost_form,
    tracking_cost_terms,
)
from lqr_gym.validation import as_bool, as_finite_array, as_horizon

__all__ = ["LinearTrackingEnv", "LinearTrackingVectorEnv", "linear_tracking_problem"]


def linear_tracking_problem(
    reference: Reference,
    *,
    g: float = 10.0,
    l: float = 1.0,
    m: float = 1.0,
    dt: float = 0.05,
    Q: ArrayLike | None = None,
    R: ArrayLike | None = None,
    Qf: ArrayLike | None = None,
    cost: str = "2.3.8",
    x0_mean: ArrayLike | None = None,
    x0_cov: ArrayLike | None = None,
    noise_cov: ArrayLike | None = None,
) -> LQProblem:
    """The :class:`LQProblem` of ``LinearTracking-v0``: the linear pendulum (2.1.3), tracking cost (2.3.8)/(2.3.9).

    Weights default to ``LinearPendulum-v0``'s (``Q = diag(1, 0.1)/σ₀²``, ``R = 0.01/σ₀²``, no ``Qf``); the
    initial state defaults to ``N(x*_0, σ₀² I)`` (``σ₀ = 0.002``).
    """
    if not isinstance(reference, Reference):
        raise ArgumentTypeError("reference", f"expected a Reference, got {type(reference).__name__}")
    if (reference.n, reference.m) != (2, 1):  # the control dimension; ``m`` alone is the bob mass here
        raise InvalidArgumentError("reference", f"expected a (θ, θ̇) / τ reference, got {reference.n} states "
                                   f"and {reference.m} controls")
    A, B = pendulum_matrices(g, l, m, dt)
    d = pendulum_defaults(2, Q, R, reference.x[0] if x0_mean is None else x0_mean, x0_cov)
    terms = tracking_cost_terms(d["Q"], d["R"], reference.x, reference.u, Qf=Qf, cost=cost)
    return LQProblem.create(
        A, B, d["Q"], d["R"], horizon=reference.horizon, gx=terms["gx"], gu=terms["gu"], const=terms["const"],
        Qf=Qf, gf=terms["gf"], constf=float(terms["constf"]), noise_cov=noise_cov, x0_mean=d["x0_mean"],
        x0_cov=d["x0_cov"],
    )


class LinearTrackingEnv(LinearQuadraticEnv):
    r"""Make the linearised inverted pendulum follow a time-varying reference ``(x*_t, u*_t)``.

    ## Description

    The ``LinearPendulum-v0`` system (2.1.3) — ``x = (θ, θ̇)``, ``A = [[1 + ½Δt²α, Δt], [αΔt, 1]]``,
    ``B = [[½Δt²], [Δt]]/(ml²)``, ``α = g/l``, ``g = 10``, ``l = 1``, ``ml² = 1``, ``Δt = 0.05`` — must follow a
    reference trajectory, the setting of the notes' "Tracking" section (2.3.8)–(2.3.11). The default reference
    is a smooth angle profile (:func:`~lqr_gym.reference.angle_profile`): ``θ*(t) = ½a(1 − cos 2πt/P)``,
    ``a = 0.06`` rad, ``P = 4`` s (the pendulum starts at rest upright and sways to 3.4° and back every 4 s),
    with ``θ̇*`` its derivative and ``u*_t`` the torque of the continuous-time inverse dynamics
    ``u* = ml²(θ̈* − αθ*)`` (consistent with the discrete model up to ``O(Δt²)``: a realistic, imperfect
    "expert" reference). Any reference can be given instead.

    The optimum is exact: the reference appears in :attr:`problem` as the linear and constant cost terms of
    the notes' homogeneous ``Q̃_t`` (and of ``(u − u*)ᵀR(u − u*)`` for (2.3.8)), so ``J*`` is analytic
    (``LQRAgent.from_env(env).expected_cost()`` or ``TrackingLQRAgent.from_env(env).expected_cost()``).

    ## Action Space

    ``Box(-1, 1, (1,), float32)`` in the default RL units: the action ``a`` is the torque τ (N·m) divided by the
    action scale ``u_scale = scales.action``, so the Box allows ``|u_phys| ≤ u_scale`` (numbers under Units);
    actions outside are clipped to ``±action_bound`` and counted in ``info``.

    With ``units="physical"``: ``Box(-1, 1, (1,), float32)``: the torque ``τ`` (N·m), clipped to ``±action_bound``
    (default 1; the default reference needs at most ≈ 0.67 N·m and the optimal feedback adds ≈ 0.01, so the optimum
    never clips).

    ## Observation Space

    ``Box(-b, b, (2,), float64)`` with ``b = region_halfwidth`` in the default RL units: the physical state divided
    by the state scale ``s = scales.state``, i.e. (θ (rad)/s_1, θ̇ (rad/s)/s_2), plus ``t/T ∈ [0, 1]`` with
    ``observe_time=True``. The Box is the divergence region.

    With ``units="physical"``: ``(θ, θ̇)`` float64 (plus ``t/T`` with ``observe_time=True``, which a learned policy
    needs to know where on the reference it is). The reference itself is ``env.unwrapped.reference`` (``x_ref, u_ref
    = ...``).

    With ``observe_reference=True`` the observation also shows the target, as RL tracking tasks usually do:
    ``[x_t (2), x*_t (2), u*_t (1)]`` float64, then ``t/T`` last if ``observe_time=True`` too (6 entries) — all
    in env units (``x*_t`` divided by ``s``, ``u*_t`` by ``u_scale``: the rows of ``env.unwrapped.reference``).
    At ``t = T`` (the final observation) the entries are ``x*_T`` and the last control ``u*_{T-1}``. The Box
    bounds the reference entries by the region's half-width ``b`` in RL coordinates, as the state's: ``|x*_i| ≤
    region_i`` and ``|u*| ≤ b·u_scale_rl/u_scale`` (``b`` in RL units), each widened to the reference's own
    largest ``|x*_i|``, ``|u*|`` for a reference outside them. The default references are inside (``|x*_i| ≤
    1``; ``|u*| < 1`` with ``cost="2.3.8"``, ``≈ 1.82`` with ``"2.3.9"``, whose action scale is its optimum's
    smaller torque), so every configuration of a task variant (any ``horizon``) has the same Box, in RL units
    ``[−2, 2]⁵`` (plus ``[0, 1]``). The dynamics, costs, ``J*`` and ``info["excess_cost"]`` do not change; the optimum
    is then (almost exactly) linear in the observation: the stationary gain ``K`` and a feedforward linear in
    ``(x*_t, u*_t)`` come within ~1e-6 of ``J*`` on the default task, whereas from ``(x, t/T)`` a learned
    policy must learn ``k_t`` as an arbitrary function of time. The analytic agents built ``from_env`` drop the
    reference entries (``env.unwrapped.extra_features`` counts the entries after the state).

    ## Rewards

    In the default RL units ``r_t = −c_t(x_t, u_t)/c`` with ``c = scales.cost``: the physical cost below divided by
    ``c``, so the optimal expected return is ``−J*`` (``env.unwrapped.optimal_cost``). A state that leaves the
    region ends the episode (``terminated=True``) with the exit penalty ``J*_τ(x_τ)`` in the reward; the union bound
    on the probability that the optimal policy leaves the region or reaches the action Box's edge is
    ``env.unwrapped.exit_probability_bound`` (numbers under Units).

    With ``units="physical"``: ``r_t = −c_t(x_t, u_t)``, the tracking cost in the standard form of chapter 2.2: *
    ``cost="2.3.8"`` (alias ``"deviation"``, default): ``(x − x*_t)ᵀQ(x − x*_t) + (u − u*_t)ᵀR(u − u*_t)``; *
    ``cost="2.3.9"`` (alias ``"control"``): ``(x − x*_t)ᵀQ(x − x*_t) + uᵀRu``. ``Q = diag(1, 0.1)/σ₀²``, ``R =
    0.01/σ₀²`` with ``σ₀ = 0.002`` (``LinearPendulum-v0``'s weights). The two costs have different optima: with
    (2.3.8) the optimum follows the reference closely (the default episode costs ≈ 25, the regulator's cost plus the
    reference's small inconsistency); with (2.3.9) every N·m the reference needs is penalised, so the optimum lets
    gravity do part of the work — it uses less than half the reference's peak torque (≈ 0.32 vs 0.67 N·m) and pays a
    visible tracking error (J* ≈ 3.5·10⁴). The feedback gains ``K_t`` of the two are identical (same ``Q``, ``R``);
    the feedforward ``k_t`` differs. Optional terminal cost ``(x_T − x*_T)ᵀQ_f(x_T − x*_T)``.

    ## Starting State

    ``x_0 ~ N(x*_0, σ₀² I)`` from ``np_random`` (``x0_mean``/``x0_cov`` override it;
    ``reset(options={"x0": x})`` sets it exactly).

    ## Episode End

    Truncated after ``T`` steps, the reference's horizon (default 200 = 10 s).

    ## Arguments

    ``gym.make("lqr_gym/LinearTracking-v0", cost="2.3.8", reference=None, profile="raised_cosine",
    amplitude=0.06, period=4.0, horizon=200, g=10.0, l=1.0, m=1.0, dt=0.05, Q=None, R=None, Qf=None,
    x0_mean=None, x0_cov=None, noise_cov=None, action_bound=1.0, observe_time=False, observe_reference=False)``

    * ``reference``: a :class:`~lqr_gym.reference.Reference` or a pair ``(x_ref (T+1, 2), u_ref (T, 1))``;
      then ``profile``/``amplitude``/``period``/``horizon`` must be left at their defaults.
    * ``profile``: ``"raised_cosine"``, ``"sine"`` or ``"smooth_step"`` (:func:`~lqr_gym.reference.angle_profile`);
      ``amplitude=0`` gives the zero reference, i.e. ``LinearPendulum-v0`` (same ``Q, R, T``).
    * ``noise_cov``: optional process noise ``Σ`` (2.5.2); the optimum stays exact (trace term (2.5.8)).
    * ``observe_time``: append ``t/T`` to the observation.
    * ``observe_reference``: observe the reference ``(x*_t, u*_t)`` after the state (Observation Space); a
      bool (anything else raises :class:`~lqr_gym.errors.ArgumentTypeError` naming ``observe_reference``).

    ## Units

    ``units="rl"`` (default): observations ``(θ, θ̇)`` divided by the state scale ``s``, actions in ``[−1, 1]``
    times ``u_scale``, costs divided by ``c`` (``env.unwrapped.scales``; automatic rule of
    :func:`lqr_gym.envs.scaling.rl_scales` applied once to the default configuration of the ``cost`` form and
    ``profile``). These are **the task's units**: other kwargs (``horizon``, ``x0_cov``, ``Q``, ...) change the
    problem, not the units, the region or the Boxes, so a model trained on one configuration loads for another; an
    env warns when its own configuration's bound ``exit_probability_bound`` exceeds 10⁻⁹
    (:mod:`lqr_gym.envs.linear_quadratic`). Numbers of the default configuration (read from ``env.unwrapped``; a
    test checks them to the printed precision): ``scales.state`` = (0.06, 0.0471), ``scales.action`` = (0.674),
    ``scales.cost`` = 6.28, ``optimal_cost`` = 4 (J* in physical units: 25.12), ``region_halfwidth`` = 2,
    ``exit_probability_bound`` = 1.2e-12. s is the reference's size and u_scale mostly the reference torque; b = 2
    is the floor of the region rule. ``units="physical"`` gives the task in the physical units described above (same
    region, ``env.unwrapped.physical_problem``); ``scales=Scales(...)`` and ``region=b`` override.

    ## Version History

    * v0: initial version.
    """

    fixed_units = True
    """The task's units are those of its default configuration (:func:`~lqr_gym.envs.linear_quadratic.task_units`)."""

    def __init__(
        self,
        *,
        cost: str = "2.3.8",
        reference: Reference | tuple[ArrayLike, ArrayLike] | None = None,
        profile: ProfileKind = "raised_cosine",
        amplitude: float = 0.06,
        period: float = 4.0,
        horizon: int | None = None,
        noise_cov: ArrayLike | None = None,
        observe_reference: bool = False,
        **kwargs: Any,
    ) -> None:
        show_reference = as_bool("observe_reference", observe_reference)
        form: TrackingCostForm = normalise_cost_form(cost)
        p = PendulumParams.from_kwargs(type(self).__name__, kwargs)
        g, l, m, dt = p.g, p.l, p.m, p.dt
        self._units_kwargs = (("cost", form), ("profile", profile))
        if reference is None:
            T = 200 if horizon is None else as_horizon(horizon)
            ref = linear_pendulum_reference(profile, horizon=T, dt=dt, amplitude=amplitude, period=period,
                                            g=g, l=l, m=m)
        else:
            if (profile, amplitude, period) != ("raised_cosine", 0.06, 4.0):
                raise InvalidArgumentError("reference", "give either a reference or profile/amplitude/period")
            if isinstance(reference, Reference):
                ref = reference
            elif isinstance(reference, (tuple, list)) and len(reference) == 2:
                ref = Reference(as_finite_array("x_ref", reference[0], ndim=2),
                                as_finite_array("u_ref", reference[1], ndim=2), dt=dt, name="user reference")
            else:
                raise ArgumentTypeError("reference", "expected a Reference or a pair (x_ref, u_ref)")
            if horizon is not None and as_horizon(horizon) != ref.horizon:
                raise InvalidArgumentError("horizon", f"is fixed by the reference (T={ref.horizon}), got {horizon}")
        problem = linear_tracking_problem(ref, g=g, l=l, m=m, dt=dt, Q=p.Q, R=p.R, Qf=p.Qf, cost=form,
                                          x0_mean=p.x0_mean, x0_cov=p.x0_cov, noise_cov=noise_cov)
        super().__init__(problem, **p.env_kwargs())
        sc = self.scales
        self.physical_reference: Reference = ref
        """The reference in physical units."""
        self.reference: Reference = ref if sc.is_identity else Reference(
            ref.x / sc.state, ref.u / sc.action, dt=ref.dt, wrap=ref.wrap, name=ref.name, meta=dict(ref.meta)
        )
        """The reference ``(x*, u*)`` in env units: ``x_ref (T+1, 2)``, ``u_ref (T, 1)`` (unpacks as a pair)."""
        self.tracking_cost_form: TrackingCostForm = form
        """``"2.3.8"`` or ``"2.3.9"``: the cost the rewards pay."""
        d = pendulum_defaults(2, p.Q, p.R, None, None)
        S, D = np.diag(sc.state), np.diag(sc.action)
        self.tracking_Q = S @ np.array(as_finite_array("Q", d["Q"])) @ S / sc.cost
        """State weight ``Q`` of (2.3.8)/(2.3.9) (standard form, env units: ``S Q S / c``)."""
        self.tracking_R = D @ np.array(as_finite_array("R", d["R"])).reshape(1, 1) @ D / sc.cost
        """Control weight ``R`` (standard form, env units: ``D R D / c``)."""
        self.tracking_Qf = None if p.Qf is None else S @ np.array(as_finite_array("Qf", p.Qf)) @ S / sc.cost
        """Terminal weight on ``x_T − x*_T`` or ``None`` (env units)."""
        self.observe_reference: bool = show_reference
        """Whether observations carry ``(x*_t, u*_t)`` after the state (Observation Space)."""
        if show_reference:
            x_ref, u_ref = self.reference.x, self.reference.u
            table = np.hstack([x_ref, np.vstack([u_ref, u_ref[-1:]])])  # at t = T: x*_T and the last u*
            # x* in the region's Box, u* in b RL action units (b: the region's half-width in RL coordinates,
            # as the region itself): fixed per task, so every horizon has the same Box.
            u_high = self.region_halfwidth * self.rl_scales.action / sc.action
            high = np.concatenate([np.maximum(self.region, np.abs(x_ref).max(axis=0)),
                                   np.maximum(u_high, np.abs(u_ref).max(axis=0))])
            self._observe_features(table, high)

    @property
    def x_ref(self) -> np.ndarray:
        """Reference states ``(T+1, 2)``."""
        return self.reference.x

    @property
    def u_ref(self) -> np.ndarray:
        """Reference controls ``(T, 1)``."""
        return self.reference.u

    def __repr__(self) -> str:
        return f"LinearTrackingEnv(cost={self.tracking_cost_form}, horizon={self.horizon})"


    def _units_key(self) -> tuple[tuple[str, Any], ...]:
        """``cost`` and ``profile`` select task variants (two optima, three reference shapes): each has its own
        units, those of its default configuration (``reference``, ``amplitude``, ``period``, ... do not)."""
        return self._units_kwargs


class LinearTrackingVectorEnv(LinearQuadraticVectorEnv):
    """Native vector version of :class:`LinearTrackingEnv` (``gym.make_vec("lqr_gym/LinearTracking-v0")``).

    The tracking cost lives entirely in the problem (time-varying linear and constant terms), so the base
    class's batched step is exactly the single env's.
    """

    env_class = LinearTrackingEnv

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        super().__init__(num_envs, **kwargs)
        template = LinearTrackingEnv(**kwargs)  # cheap; the base class does not keep its template
        self.reference: Reference = template.reference
        """The shared reference ``(x*, u*)``."""
        self.tracking_cost_form: TrackingCostForm = template.tracking_cost_form
        self.observe_reference: bool = template.observe_reference
        self.tracking_Q = template.tracking_Q
        self.tracking_R = template.tracking_R
        self.tracking_Qf = template.tracking_Qf
