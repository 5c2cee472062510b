r"""Gymnasium environments for linear-quadratic problems, and their native vector versions.

:class:`LinearQuadraticEnv` turns any :class:`~lqr_gym.problems.LQProblem` into an episodic Gymnasium env
whose return is exactly minus the problem's cost, so the analytic optimum of :mod:`lqr_gym.solvers` is the
optimum of the env. Every linear task of the catalogue (``LinearPendulum-v0``, ``Laplacian-v0``, ...)
is a subclass that builds its problem from documented physical defaults.
:class:`LinearQuadraticVectorEnv` steps ``N`` copies of a task in one NumPy operation and reproduces,
sub-env by sub-env, what ``SyncVectorEnv`` over the single env would do.

Conventions shared by every linear env
--------------------------------------
* Dynamics (2.3.5), (2.5.2): ``x_{t+1} = A_t x_t + B_t u_t + c_t + ε_t``, ``ε_t ~ N(0, Σ_t)``, with
  ``ε_t = L_t e_t``, ``L_t L_tᵀ = Σ_t`` (a factor from ``eigh``, so singular PSD covariances are fine) and
  ``e_t ~ N(0, I)`` from the env's ``np_random`` only. The ``e_t`` are drawn in blocks of
  ``min(T, 4096 // n)`` steps — the first right after ``x_0`` in ``reset``, the next when a block is used
  up — so the vector env, drawing the same blocks from each sub-env's generator, needs no per-step loop.
* Units (``units="rl"`` or ``"physical"``, :mod:`lqr_gym.envs.scaling`): env units are a linear change of
  the physical ones, ``x_phys = S x``, ``u_phys = u_scale ⊙ u``, ``cost_phys = c · cost``
  (``env.unwrapped.scales``). Registered tasks default to ``"rl"``, where the scales come from the exact
  optimum (:func:`~lqr_gym.envs.scaling.rl_scales`: optimal state RMS 1, optimal action's 1σ ≈ 0.14 of the
  Box, largest expected optimal per-step cost 1 with ``J* ≤ 100``); ``LinearQuadratic-v0`` defaults to
  ``"physical"`` (the user's own units). ``scales=Scales(...)`` overrides the automatic RL scales.
  ``env.unwrapped.problem`` is ALWAYS the problem in env units — what the env steps, what agents solve and
  what ``J*`` (``env.unwrapped.optimal_cost``) comes from; ``env.unwrapped.physical_problem`` is the task in
  physical units. **A registered task's units are fixed**: the scales and the region's half-width ``b`` are
  computed once per process from the task's default configuration (:func:`task_units`, cached per class)
  and kept whatever the kwargs — ``horizon``, ``x0_cov``, ``Q``, ... change the problem, not the units, so
  every configuration has bit-identical observation and action Boxes and a model trained on one (e.g. the
  zoo's 20-step training episodes) loads for another (SB3 and :mod:`lqr_gym.rl.sb3_io` compare the spaces).
  Only kwargs that pick another system of the family (``RandomLQR-v0``'s ``n, m, system_seed,
  spectral_radius``; ``LinearTracking-v0``'s ``cost`` form and ``profile``) have their own units, those of
  their default configuration. ``LinearQuadratic-v0`` with ``units="rl"`` has no defaults: its units come
  from the given system and so depend on its kwargs, ``horizon`` included. ``region=b`` overrides ``b``.
* Reward ``r_t = −c_t(x_t, u_t)`` of the problem (appendix half form, i.e. exactly the cost the solvers
  optimise); the terminal cost ``c_T(x_T)`` is added to the last step's reward. Horizon ``T`` means ``T``
  stage costs: the episode ends with ``truncated=True`` after exactly ``T`` steps.
* Divergence region: ``|x_i| ≤ region_i`` (``env.unwrapped.region``, the same physical set in both unit
  systems, :func:`~lqr_gym.envs.scaling.divergence_region`), chosen so that the union bound on the
  probability that the optimal closed loop ever leaves it is ``≤ 0.5·10⁻⁹`` in the task's default
  configuration. Every env computes, for its OWN configuration, the union bounds on the probability that
  its optimal policy leaves the region (``env.unwrapped.region_exit_bound``) or reaches the action Box's
  edge (``clip_probability_bound``) and their sum ``exit_probability_bound`` (``≤ 10⁻⁹`` by construction
  for the default configuration in RL units); above ``10⁻⁹`` it warns (gymnasium logger) and suggests
  ``scales=``/``region=`` or ``units="physical"`` (in physical units only the region part warns: the
  action Box is then the task's own bound). When the next state ``x_τ`` (``τ < T``) leaves it, the episode
  ends with ``terminated=True`` and the reward includes the **exit penalty** ``J*_τ(x_τ) = ½x_τᵀV_τx_τ +
  G_τᵀx_τ + W_τ``, the optimal expected cost-to-go (noise trace terms included): leaving hands the rest of
  the episode over to the optimal controller. By optional stopping the optimal policy's expected return is
  still exactly ``−J*``, every policy's expected cost is ``≥ J*``, and the return is still minus the cost
  of the (stopped) policy. (At ``τ = T`` the terminal cost is that value already; ``terminated`` is then
  set beside ``truncated``.) Nothing can overflow ``float32`` whatever the policy does.
* Observation = the true state, ``float64``: the analytic agents must see the exact state
  (``env.unwrapped.state``), which float32 would round (both checkers accept float64 without a warning);
  with ``observe_time=True`` the normalised time ``t/T ∈ [0, 1]`` is appended. The observation Box IS the
  divergence region. The observation returned at an exit step (or by ``reset`` from a drawn start outside
  the region) is clipped into the Box; ``env.unwrapped.state`` keeps the true state. A given start
  ``options={"x0": ...}`` outside the region is refused (:class:`~lqr_gym.errors.InvalidArgumentError` naming
  ``x0``): the env would otherwise return an observation outside its own observation space.
* Action = the control ``u`` in env units. The Box is ``float32``, symmetric, ``[−b, b]`` with ``b =
  action_bound`` in env units (default 1: in RL units the optimal action reaches it with probability
  ``≤ 0.5·10⁻⁹``; in physical units 1 is the task's own bound); the env clips to it and counts clips in
  ``info``. Other bounds work, with a "normalise your action space" checker warning. The bound is stored
  rounded to ``float32`` so the Box and the clipping agree exactly.
* ``render_mode="rgb_array"`` (needs pygame): pendulum tasks draw their pendulum(s), others the state as
  bars. It is accepted so tools that ask for it by default (SB3's ``make_vec_env``) work unchanged.
* ``info`` of ``step``: the contract of every env (:mod:`lqr_gym.envs.episode`: ``stage_cost``,
  ``terminal_cost``, ``cost`` ``= −reward``, ``t`` the index of the stage just paid, ``clipped``,
  ``n_clipped``) plus ``exit_cost`` (the exit penalty, 0 unless the step left the region; ``cost`` is the sum
  of the three costs) and ``excess_cost``. ``reset`` returns an empty ``info``. Horizon, action checks and
  clipping, reset options and ``ResetNeeded`` come from :class:`~lqr_gym.envs.episode.EpisodeEnv`; the
  step's hot loop stays here.
* ``info["excess_cost"]`` is the exact optimal advantage of the action applied (after clipping),
  ``A*_t(x_t, u_t) = ½ δuᵀ(R_t + B_tᵀV_{t+1}B_t)δu``, ``δu = u_t − K_t x_t − k_t`` (half form; equal to the
  standard form ``(u − Kx − k)ᵀ(R + BᵀVB)(u − Kx − k)``, cross terms included through ``K``), plus, on an
  exit step, ``penalty − J*_τ(x_τ)`` (0 for the penalty above). By the performance-difference lemma its
  episode sum is an unbiased estimate of ``J^π − J*`` for ANY policy (neural, stochastic, recurrent, under
  noise) and exactly 0 for the optimal one; each term is ``≥ 0``, so its variance is far below that of a
  difference of Monte Carlo costs. The gains come from one ``solve_lqr`` per env
  (``env.unwrapped.optimal_solution``) and are folded into the step's single matrix product.

Subclassing
-----------
A task builds its :class:`LQProblem` in ``__init__`` and calls ``super().__init__(problem,
action_bound=..., observe_time=..., render_mode=...)``. Its vector version is one line::

    class MyTaskVectorEnv(LinearQuadraticVectorEnv):
        env_class = MyTaskEnv

and registering ``vector_entry_point="...:MyTaskVectorEnv"`` makes ``gym.make_vec(id, num_envs=N, **kw)``
build ``N`` copies of ``MyTaskEnv(**kw)``. The vector env reproduces the base class's step; a subclass that
changes what ``step`` does (not just the problem) must also provide its own vector step.
"""

from __future__ import annotations

import contextvars
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from numpy.typing import ArrayLike, NDArray

from lqr_gym.envs.episode import EpisodeEnv
from lqr_gym.envs.pendulum_params import linear_pendulum_problem
from lqr_gym.envs.scaling import (
    TOTAL_TAIL,
    Scales,
    as_scales,
    clip_union_bound,
    closed_loop_moments,
    divergence_region,
    region_union_bound,
    rl_scales,
)
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.problems import LQProblem
from lqr_gym.solvers import (
    LQSolution,
    _homogeneous_cost,
    _homogeneous_dynamics,
    _terminal_value,
    expected_cost,
    solve_lqr,
)
from lqr_gym.validation import (
    as_finite_array,
    as_horizon,
    as_num_envs,
    as_scalar,
    check_allocation,
)

__all__ = [
    "DEFAULT_HORIZON",
    "OBSERVATION_BOUND",
    "UNITS",
    "LinearQuadraticEnv",
    "LinearQuadraticVectorEnv",
    "TaskUnits",
    "psd_factor",
    "task_units",
]

FloatArray = NDArray[np.float64]

DEFAULT_HORIZON = 200
"""Horizon used when ``LinearQuadratic-v0`` gets only time-invariant matrices and no ``horizon``."""

OBSERVATION_BOUND = float(np.finfo(np.float32).max)
"""Largest value any observation bound may take (float32-representable)."""

UNITS = ("rl", "physical")
"""The unit systems of every linear env (see :mod:`lqr_gym.envs.scaling`)."""


def as_units(value: Any) -> str:
    """Validate ``units`` (``"rl"`` or ``"physical"``)."""
    if not isinstance(value, str):
        raise ArgumentTypeError("units", f"expected 'rl' or 'physical', got {value!r}")
    if value not in UNITS:
        raise InvalidArgumentError("units", f"must be 'rl' or 'physical', got {value!r}")
    return value


def psd_factor(S: FloatArray) -> FloatArray:
    """``L`` with ``L Lᵀ = S`` for a symmetric PSD ``S`` (..., n, n), from ``eigh`` (valid when singular).

    Returns zeros for a zero matrix; tiny negative round-off eigenvalues are set to zero.
    """
    w, U = np.linalg.eigh(S)
    w = np.maximum(w, 0.0)
    return np.ascontiguousarray(U * np.sqrt(w)[..., None, :])


# --------------------------------------------------------------------------- the precomputed kernel
_NOISE_BLOCK_VALUES = 4096
"""Process noise is pre-drawn in blocks of ``max(1, min(T, 4096 // n))`` steps (same in single and vector envs)."""


def _kernel_values_per_step(n: int, m: int) -> int:
    """Float64 values a linear env precomputes per time step: the solution (``V, G, W, K, k``), the
    kernel's ``G1``/``GV`` step matrices and its value copies (the problem's own stacks come on top)."""
    p = 2 * n + 1 + m
    return 2 * (n + p + m) * p + 2 * (n * n + n + 1) + m * n + m + 4 * n * n + 3 * n * m + m * m


def _check_kernel_size(problem: LQProblem) -> None:
    """Refuse (naming ``horizon``) a configuration whose per-step precomputation exceeds the memory budget."""
    check_allocation(
        "horizon", (problem.horizon + 1) * _kernel_values_per_step(problem.n, problem.m),
        f"the per-step gains and step matrices of T={problem.horizon} steps (n={problem.n}, m={problem.m})",
    )


@dataclass(frozen=True, eq=False)
class _Kernel:
    """Everything ``step`` needs, precomputed once from a problem and its optimum (single and vector envs).

    The step works on the packed vector ``z = [x; 1; u; e]`` of length ``p`` (the homogeneous packing of
    :mod:`lqr_gym.solvers`, (2.3.7), extended by the standard-normal noise draw ``e`` when the problem is
    stochastic)::

        x_{t+1} = [A_t, c_t, B_t, L_t] z,      c_t(x, u) = zᵀ C_t z,      c_T(x) = x̃ᵀ F x̃,  x̃ = [x; 1]
        A*_t(x, u) = |D_t z|²,   D_t = √½ Lₕ,tᵀ [−K_t, −k_t, I, 0],   Lₕ,t Lₕ,tᵀ = R_t + B_tᵀV_{t+1}B_t

    with ``L_t L_tᵀ = Σ_t``, ``C_t`` half the homogeneous cost Hessian (zero on the noise block) and ``D_t``
    the optimal advantage's factor (``u − K_t x − k_t`` is linear in ``z``). ``G1[t] = [[A c B L], [C], [D]]``
    (``(n+p+m, p)``) gives all three in one product for the single env; ``GV[t] = [[A c B L], [C₁ 0], [D]]``
    (``(n+nz+m, p)``, ``nz = n+1+m``, ``C₁`` the non-zero rows of ``C``) does the same for a feature-major batch
    ``Zt`` (p, N) in the vector env. Stacks have ``T`` entries (the gains vary with ``t``).
    """

    T: int
    n: int
    m: int
    p: int
    G1: FloatArray  # (T, n+p+m, p)
    GV: FloatArray  # (T, n+nz+m, p)
    F: FloatArray  # (n+1, n+1)
    has_terminal: bool
    noisy: bool
    block: int  # noise block length (steps)
    x0_mean: FloatArray
    L0: FloatArray | None  # (n, n) factor of x0_cov, None when x0 is deterministic
    time_invariant: bool
    V: FloatArray  # (T+1, n, n) half-form optimal value J*_t(x) = ½xᵀV_t x + G_tᵀx + W_t
    Gv: FloatArray  # (T+1, n)
    Wv: FloatArray  # (T+1,)
    region: FloatArray  # (n,) half-widths of the divergence region

    @classmethod
    def build(cls, problem: LQProblem, solution: LQSolution, region: FloatArray) -> _Kernel:
        T, n, m = problem.horizon, problem.n, problem.m
        S = 1 if problem.time_invariant else T
        noisy = problem.is_stochastic
        nz = n + 1 + m
        p = nz + (n if noisy else 0)
        Mh = _homogeneous_dynamics(problem.A[:S], problem.B[:S], problem.c[:S])  # (S, n+1, nz), [x,1,u]
        Ch = _homogeneous_cost(
            problem.Q[:S], problem.P[:S], problem.R[:S], problem.gx[:S], problem.gu[:S], problem.const[:S]
        )
        Mfull = np.zeros((S, p, p))
        Mfull[:, : n + 1, :nz] = Mh
        if noisy:
            Mfull[:, :n, nz:] = psd_factor(problem.noise_cov[:S])
        C = np.zeros((S, p, p))
        C[:, :nz, :nz] = 0.5 * Ch
        # Optimal advantage rows: √½ Lₕᵀ (u − K x − k), Lₕ the Cholesky factor of Quu = R + BᵀV'B.
        Quu = problem.R + np.swapaxes(problem.B, 1, 2) @ solution.V[1:] @ problem.B  # (T, m, m)
        Lh = np.linalg.cholesky(0.5 * (Quu + np.swapaxes(Quu, 1, 2)))
        Dz = np.zeros((T, m, p))
        Dz[:, :, :n] = -solution.K
        Dz[:, :, n] = -solution.k
        Dz[:, :, n + 1 : nz] = np.eye(m)
        D = math.sqrt(0.5) * np.swapaxes(Lh, 1, 2) @ Dz
        G1 = np.empty((T, n + p + m, p))
        G1[:, :n] = Mfull[:, :n, :]
        G1[:, n : n + p] = C
        G1[:, n + p :] = D
        GV = np.empty((T, n + nz + m, p))
        GV[:, :n] = Mfull[:, :n, :]
        GV[:, n : n + nz] = C[:, :nz, :]
        GV[:, n + nz :] = D
        F = 0.5 * _terminal_value(problem.Qf, problem.gf, problem.constf)
        L0 = psd_factor(problem.x0_cov) if np.any(problem.x0_cov) else None
        return cls(
            T=T, n=n, m=m, p=p, G1=G1, GV=GV, F=np.ascontiguousarray(F), has_terminal=bool(np.any(F)),
            noisy=noisy, block=max(1, min(T, _NOISE_BLOCK_VALUES // n)), x0_mean=np.array(problem.x0_mean),
            L0=L0, time_invariant=problem.time_invariant, V=np.array(solution.V), Gv=np.array(solution.G),
            Wv=np.array(solution.W), region=np.array(region, dtype=np.float64),
        )

    def optimal_value(self, t: int, x: FloatArray) -> float:
        """``J*_t(x) = ½xᵀV_t x + G_tᵀx + W_t`` (half form, ``W`` holds the noise trace terms (2.5.8))."""
        return float(0.5 * x.dot(self.V[t].dot(x)) + self.Gv[t].dot(x) + self.Wv[t])

    def optimal_values(self, ts: NDArray[np.int64], X: FloatArray) -> FloatArray:
        """Row-wise ``J*_{t_i}(x_i)`` for ``X`` (N, n)."""
        V = self.V[ts]
        out: FloatArray = 0.5 * np.einsum("ni,nij,nj->n", X, V, X) + np.einsum("ni,ni->n", self.Gv[ts], X)
        return out + self.Wv[ts]

    def sample_x0(self, rng: np.random.Generator) -> FloatArray:
        """``x_0 ~ N(x0_mean, x0_cov)`` drawn from ``rng`` (no draw when the covariance is zero)."""
        if self.L0 is None:
            return self.x0_mean.copy()
        out: FloatArray = self.x0_mean + self.L0.dot(rng.standard_normal(self.n))
        return out

    def noise_block(self, rng: np.random.Generator, t: int) -> FloatArray:
        """Standard-normal draws for steps ``t .. t+block-1`` (fewer at the end of the episode)."""
        return rng.standard_normal((min(self.block, self.T - t), self.n))

    def check_x0(self, value: Any, name: str = "x0") -> FloatArray:
        x0 = as_finite_array(name, value)
        if x0.shape != (self.n,):
            raise InvalidArgumentError(name, f"expected shape ({self.n},), got {x0.shape}")
        return x0


# --------------------------------------------------------------------------- the task's units
@dataclass(frozen=True)
class TaskUnits:
    """The fixed RL units of a registered task: its scales and its region's half-width ``b``.

    Attributes
    ----------
    scales
        :func:`~lqr_gym.envs.scaling.rl_scales` of the task's default configuration.
    region_halfwidth
        :func:`~lqr_gym.envs.scaling.divergence_region` of the default configuration (a nice number: the
        region is ``|x_env,i| ≤ b`` exactly in RL units).
    exit_probability_bound
        The default configuration's union bound on ``P(the optimum clips or leaves the region)``.
    """

    scales: Scales
    region_halfwidth: float
    exit_probability_bound: float


_BUILDING_TASK_UNITS: contextvars.ContextVar[bool] = contextvars.ContextVar("_BUILDING_TASK_UNITS", default=False)
"""True while :func:`task_units` builds a default configuration (whose units are then its own)."""


@functools.cache
def task_units(cls: type[LinearQuadraticEnv], key: tuple[tuple[str, Any], ...] = ()) -> TaskUnits:
    """The units of task ``cls``: computed once (per process) from ``cls(**dict(key))``, its defaults.

    Kwargs change the problem, not the units: every configuration of a task observes, acts and is rewarded
    in these units and has the same observation and action Boxes, so a model trained on one configuration
    (e.g. short training episodes) loads for another. Computed lazily on the first construction.
    """
    token = _BUILDING_TASK_UNITS.set(True)
    try:
        env = cls(units="rl", **dict(key))
    finally:
        _BUILDING_TASK_UNITS.reset(token)
    return TaskUnits(env.rl_scales, env.region_halfwidth, env.exit_probability_bound)


def _is_stack(value: Any, base_ndim: int) -> bool:
    return value is not None and np.ndim(value) == base_ndim + 1


# --------------------------------------------------------------------------- the single env
class LinearQuadraticEnv(EpisodeEnv):
    r"""Any linear-quadratic problem as a Gymnasium environment (``lqr_gym/LinearQuadratic-v0``).

    ## Description

    A linear (possibly time-varying, affine, stochastic) system with a quadratic cost, the general problem
    of the notes' appendix (2.7): ``x_{t+1} = A_t x_t + B_t u_t + c_t + ε_t`` (2.3.5), (2.5.2), stage cost
    ``c_t = xᵀQ_t x + 2xᵀP_t u + uᵀR_t u + ...`` in the chapter-2.2 (standard) form (2.1.1), over a
    finite horizon ``T``. Its optimal policy ``u = K_t x + k_t`` and optimal expected cost are known
    exactly (:func:`lqr_gym.solvers.solve_lqr`, :func:`lqr_gym.solvers.expected_cost`).

    ## Action Space

    ``Box(-b, b, (m,), float32)``: the control ``u`` in the system's own units, clipped to the bound
    ``b = action_bound`` (default 1). Clipped actions are counted in ``info``.

    ## Observation Space

    ``Box(-region, region, (n,), float64)``: the state ``x`` (exactly ``env.unwrapped.state``, clipped into
    the Box only at an exit); with ``observe_time=True`` one more entry ``t/T ∈ [0, 1]``. A subclass may
    observe known per-step features between the two (``LinearTracking-v0``'s ``observe_reference``);
    ``env.unwrapped.extra_features`` counts the entries after the state.

    ## Rewards

    ``r_t = −c_t(x_t, u_t)`` for the clipped ``u_t``, with the terminal cost ``c_T(x_T)`` (``Qf``, default 0)
    added in the last step. The undiscounted return is minus the episode cost.

    ## Starting State

    ``x_0 ~ N(x0_mean, x0_cov)`` from ``self.np_random`` (default ``N(0, I)`` when the system is given by
    kwargs). ``reset(options={"x0": x})`` starts from ``x`` exactly (refused outside the observation Box).

    ## Episode End

    Truncation after exactly ``T`` steps (``truncated=True``); ``terminated=True`` (with the exit penalty
    ``J*_τ(x_τ)`` in the reward) when the state leaves the divergence region (module docstring).

    ## Arguments

    ``gym.make("lqr_gym/LinearQuadratic-v0", A=..., B=..., Q=..., R=..., ...)``.

    * ``problem``: an :class:`~lqr_gym.problems.LQProblem` (then no matrix kwargs); ``horizon`` may still be
      given for a time-invariant problem.
    * ``A, B, Q, R`` (required together), ``P``, ``gx``, ``gu``, ``const``, ``offset``, ``noise_cov``,
      ``Qf``, ``gf``, ``constf``: matrices, or stacks of ``T`` matrices for time-varying ones, in the
      standard form of :meth:`LQProblem.create`. A non-symmetric ``Q``/``R``/``Qf`` is replaced by its
      symmetric part (``xᵀQx`` only sees it). With no matrices at all the env is ``LinearPendulum-v0``'s
      problem, so the id works out of the box.
    * ``horizon``: ``1 <= T <=`` :data:`~lqr_gym.validation.MAX_HORIZON`; default the stacks' length, or 200
      when everything is time-invariant.
    * ``x0_mean`` (default 0), ``x0_cov`` (default ``I``): the initial distribution.
    * ``action_bound``: ``b >=`` :data:`~lqr_gym.validation.MIN_ACTION_BOUND` (float32's smallest normal
      number), scalar or ``(m,)``, default 1.
    * ``observe_time``: append ``t/T`` to the observation (default ``False``).
    * ``render_mode``: ``None`` or ``"rgb_array"``.
    * ``units``: ``"physical"`` (default here: the matrices' own units) or ``"rl"`` (automatic RL scale of
      THIS system: with no default configuration, its units depend on the kwargs, ``horizon`` included).
    * ``scales``: an explicit :class:`~lqr_gym.envs.scaling.Scales` (with ``units="rl"``).
    * ``region``: the divergence region's half-width ``b > 0`` in RL coordinates (default: the automatic
      one, :func:`~lqr_gym.envs.scaling.divergence_region`).

    Bad values raise :class:`~lqr_gym.errors.InvalidArgumentError` (a ``ValueError``) naming the argument.

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}  # noqa: RUF012

    pendulum_angles: ClassVar[tuple[int, ...]] = ()
    """State indices of pendulum angles to draw as pendulums; empty: draw the state as bars."""

    fixed_units: ClassVar[bool] = False
    """True for a task with a default configuration: its RL units and region are the task's units
    (:func:`task_units`), whatever the kwargs. False here: ``LinearQuadratic-v0``'s units come from the given
    system (so they depend on its kwargs, ``horizon`` included)."""

    def __init__(
        self,
        problem: LQProblem | None = None,
        *,
        A: ArrayLike | None = None,
        B: ArrayLike | None = None,
        Q: ArrayLike | None = None,
        R: ArrayLike | None = None,
        P: ArrayLike | None = None,
        gx: ArrayLike | None = None,
        gu: ArrayLike | None = None,
        const: ArrayLike | None = None,
        offset: ArrayLike | None = None,
        noise_cov: ArrayLike | None = None,
        Qf: ArrayLike | None = None,
        gf: ArrayLike | None = None,
        constf: float = 0.0,
        x0_mean: ArrayLike | None = None,
        x0_cov: ArrayLike | None = None,
        horizon: int | None = None,
        action_bound: ArrayLike = 1.0,
        observe_time: bool = False,
        render_mode: str | None = None,
        units: str = "physical",
        scales: Scales | None = None,
        region: float | None = None,
    ) -> None:
        matrices = {
            "A": A, "B": B, "Q": Q, "R": R, "P": P, "gx": gx, "gu": gu, "const": const, "offset": offset,
            "noise_cov": noise_cov, "Qf": Qf, "gf": gf, "x0_mean": x0_mean, "x0_cov": x0_cov,
        }
        given = [name for name, v in matrices.items() if v is not None]
        if constf != 0.0:
            given.append("constf")
        if problem is not None:
            if not isinstance(problem, LQProblem):
                raise ArgumentTypeError("problem", f"expected an LQProblem, got {type(problem).__name__}")
            if given:
                raise InvalidArgumentError(
                    "problem", f"give either a problem or matrices, not both (also got {', '.join(given)})"
                )
            if horizon is not None and as_horizon(horizon) != problem.horizon:
                problem = problem.with_horizon(horizon)
        elif not given:
            # The registry-level default (LinearPendulum-v0's problem), from the neutral pendulum module.
            problem = linear_pendulum_problem(horizon=DEFAULT_HORIZON if horizon is None else horizon)
        else:
            for name in ("A", "B", "Q", "R"):
                if matrices[name] is None:
                    raise InvalidArgumentError(name, "is required when the system is given by matrices")
            if horizon is None:
                stacked = any(
                    _is_stack(v, d) for v, d in ((A, 2), (B, 2), (Q, 2), (R, 2), (P, 2), (gx, 1), (gu, 1),
                                                 (const, 0), (offset, 1), (noise_cov, 2))
                )
                horizon = None if stacked else DEFAULT_HORIZON
            if horizon is not None:
                horizon = as_horizon(horizon)  # before LQProblem.create allocates T-step stacks
            n = as_finite_array("A", A, ndim=(2, 3)).shape[-1]
            problem = LQProblem.create(
                A, B, Q, R, horizon=horizon, P=P, gx=gx, gu=gu, const=const, offset=offset,  # type: ignore[arg-type]
                noise_cov=noise_cov, Qf=Qf, gf=gf, constf=constf, x0_mean=x0_mean,
                x0_cov=np.eye(n) if x0_cov is None else x0_cov,
            )
        self._setup(problem, action_bound, observe_time, render_mode, units, scales, region)

    # ------------------------------------------------------------------ construction
    def _task_units(self) -> TaskUnits | None:
        """The units of this env's task, or ``None`` when they come from the given system.

        ``None`` for :class:`LinearQuadraticEnv` itself (``LinearQuadratic-v0``: no default configuration)
        and for subclasses with ``fixed_units = False``; else :func:`task_units` of the class and
        :meth:`_units_key`.
        """
        cls = type(self)
        if not cls.fixed_units or _BUILDING_TASK_UNITS.get():
            return None
        return task_units(cls, self._units_key())  # type: ignore[arg-type]  # classes hash fine

    def _units_key(self) -> tuple[tuple[str, Any], ...]:
        """Kwargs that select a different system of the task family, with its own units (default none).

        A task whose kwargs can change the state or action dimension (``RandomLQR-v0``'s ``n``, ``m``,
        ``system_seed``) returns them here (set on ``self`` before ``super().__init__``): its units are those
        of the default configuration with these kwargs.
        """
        return ()

    def _setup(self, problem: LQProblem, action_bound: ArrayLike, observe_time: bool,
               render_mode: str | None, units: str = "rl", scales: Scales | None = None,
               region: float | None = None) -> None:
        """Build the env from its problem in PHYSICAL units (subclasses call it through ``__init__``)."""
        self._init_episode(horizon=problem.horizon, observe_time=observe_time, action_bound=action_bound,
                           m=problem.m, render_mode=render_mode)
        _check_kernel_size(problem)
        self.action_bound: FloatArray = self._bound_array
        """Clipping bound ``b`` of each control, ``(m,)`` float64 (float32-representable)."""
        self.units: str = as_units(units)
        """``"rl"`` or ``"physical"``: the unit system of observations, actions and rewards."""
        self._renderer: Any = None
        self.physical_problem: LQProblem = problem
        """The task in physical units (``x_phys = scales.state ⊙ x``, ...)."""
        sol_phys = solve_lqr(problem)
        units_of_task = self._task_units()
        if units_of_task is None:
            rl, b_own = rl_scales(problem, sol_phys), None
        else:
            rl, b_own = units_of_task.scales.check(problem.n, problem.m, "problem"), units_of_task.region_halfwidth
        self.rl_scales: Scales = rl
        """The RL scales: the task's units (:meth:`task_units`) for a registered task, else
        :func:`lqr_gym.envs.scaling.rl_scales` of the given system (whatever ``units`` is)."""
        if scales is not None:
            if self.units != "rl":
                raise InvalidArgumentError("scales", "explicit scales replace the RL ones: use units='rl'")
            env_scales = as_scales(scales, problem.n, problem.m)
        else:
            env_scales = self.rl_scales if self.units == "rl" else Scales.ones(problem.n, problem.m)
        self.scales: Scales = env_scales
        """Env units in physical ones: ``x_phys = state ⊙ x_env``, ``u_phys = action ⊙ u_env``, ``cost_phys =
        cost · cost_env`` (all ones in physical units)."""
        if region is not None:
            b = as_scalar("region", region, minimum=0.0, strict=True)
        elif b_own is not None:
            b = b_own
        else:
            b = divergence_region(problem, sol_phys, rl.state)[0]
        self.region_halfwidth: float = b
        """Half-width ``b`` of the divergence region in RL coordinates (``|x_phys,i| ≤ b · rl_scales.state_i``)."""
        if env_scales is rl or (np.array_equal(env_scales.state, rl.state)):
            region_env = np.full(problem.n, b)  # exactly b: identical Boxes across configurations of a task
        else:
            region_env = b * rl.state / env_scales.state
        if np.any(region_env > OBSERVATION_BOUND):
            raise InvalidArgumentError("scales", "the divergence region overflows float32 in these units")
        self.region: FloatArray = region_env
        """``(n,)`` half-widths of the divergence region ``|x_i| ≤ region_i`` in env units (the observation Box)."""
        if env_scales.is_identity:
            env_problem, sol = problem, sol_phys
        else:
            env_problem = env_scales.apply(problem)
            sol = solve_lqr(env_problem)
        self.problem: LQProblem = env_problem
        """The :class:`LQProblem` in the env's own units: what the env steps and the agents solve."""
        self.optimal_solution: LQSolution = sol
        """``solve_lqr(problem)``: the optimal gains and value (half form) in env units."""
        self.optimal_cost: float = expected_cost(env_problem, sol)
        """``J*``: the analytic optimal expected episode cost of the env's protocol, in env units."""
        kern = _Kernel.build(env_problem, sol, region_env)
        self._kernel = kern
        mom = closed_loop_moments(problem, sol_phys.K, sol_phys.k)  # physical: the probabilities are unit-free
        self.region_exit_bound: float = region_union_bound(mom, b * rl.state)
        """Union bound on ``P(the optimal policy of THIS configuration ever leaves the region)``."""
        self.clip_probability_bound: float = clip_union_bound(mom, self.action_bound * env_scales.action)
        """Union bound on ``P(the optimal policy of THIS configuration ever reaches the action Box's edge)``."""
        self.exit_probability_bound: float = self.region_exit_bound + self.clip_probability_bound
        """Union bound on ``P(the optimal policy clips or leaves the region)`` for this configuration (≤ 10⁻⁹
        for a task's default configuration in RL units; a warning is given above that)."""
        # In physical units the action Box is the task's own bound: only leaving the region is a warning there.
        at_risk = self.exit_probability_bound if self.units == "rl" else self.region_exit_bound
        if at_risk > TOTAL_TAIL and not _BUILDING_TASK_UNITS.get():
            gym.logger.warn(
                f"{type(self).__name__}: with these kwargs the optimal policy may clip or leave the divergence "
                f"region (union bound {self.exit_probability_bound:.3g} > {TOTAL_TAIL:g}: clip "
                f"{self.clip_probability_bound:.3g}, exit {self.region_exit_bound:.3g}); the task's units "
                "(scales and region) are those of its default configuration. "
                + ("Pass scales=Scales(...) or region=b, or use units='physical', " if self.units == "rl"
                   else "Pass region=b ")
                + "if this configuration needs other ones."
            )
        self._observe_features()
        # Per-step list (indexing a list is far cheaper than slicing a stack on the hot path).
        self._G: list[FloatArray] = list(kern.G1)
        self._region_list: list[float] = region_env.tolist()
        self._np_region_check = kern.n > 8
        self._n = kern.n
        self._n1 = kern.n + 1
        self._nz = kern.n + 1 + kern.m
        self._m1 = kern.m == 1
        self._p = kern.n + kern.p
        self._b0 = self._bounds[0]
        self._noisy = kern.noisy
        self._block = kern.block
        self._eps = np.zeros((0, kern.n))
        self._z = np.zeros(kern.p)  # [x; 1; u; e], the state lives in z[:n]
        self._z[kern.n] = 1.0

    # ------------------------------------------------------------------ public state
    @property
    def state(self) -> FloatArray:
        """The true state ``x_t`` (float64 copy); assigning validates the shape and finiteness."""
        return self._z[: self._n].copy()

    @state.setter
    def state(self, value: ArrayLike) -> None:
        self._z[: self._n] = self._kernel.check_x0(value, "state")

    def _observe_features(self, table: ArrayLike | None = None, high: ArrayLike | None = None) -> None:
        """Set the observation ``[x_t, table[t], t/T]`` and its Box (the state part's is the divergence region).

        ``table`` ``(T+1, f)`` holds known per-step features observed after the state (a subclass's, e.g. the
        tracking reference), bounded by ``|table[t]| ≤ high`` ``(f,)``; ``t/T`` (``observe_time``) is one
        more column. The whole feature block of step ``t`` is the row ``features[t]``, so the single and the
        vector env read the same numbers. ``_setup`` calls it without a table; a subclass calls it again.
        """
        T = self._T
        cols: list[FloatArray] = []
        bound: FloatArray = np.zeros(0)
        if table is not None:
            tab = np.asarray(table, dtype=np.float64)
            bound = np.asarray(high, dtype=np.float64).reshape(-1)
            if tab.ndim != 2 or tab.shape[0] != T + 1 or bound.shape != (tab.shape[1],):
                raise InvalidArgumentError("table", f"expected ({T + 1}, f) features and (f,) bounds, got "
                                           f"{tab.shape} and {bound.shape}")
            cols.append(tab)
        if self.observe_time:
            cols.append((np.arange(T + 1) / T)[:, None])  # bit-identical to t / T
        self.observation_space = self._observation_box(self.region, bound)
        features = np.hstack(cols) if cols else np.zeros((T + 1, 0))
        features.setflags(write=False)
        self._features: FloatArray = features

    @property
    def observed_features(self) -> FloatArray:
        """``(T+1, extra_features)`` read-only: the entries observed after the state at each step ``t = 0..T``
        (a task's features, then ``t/T``). A policy ``u = K_x x + K_f f_t + k`` on the observation is thus the
        time-varying affine policy ``u = K_x x + (K_f f_t + k)`` of the problem."""
        return self._features

    def _observation(self, x: FloatArray, t: int) -> FloatArray:
        if not self.extra_features:
            return x
        n = self._n
        obs = np.empty(n + self.extra_features)
        obs[:n] = x
        obs[n:] = self._features[t]
        return obs

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Start an episode: ``x_0 ~ N(x0_mean, x0_cov)`` from ``np_random``, or ``options["x0"]`` exactly.

        The process noise of the first steps is drawn here too, right after ``x_0`` (see the module notes).
        """
        super().reset(seed=seed)
        x0 = self._reset_options(options)
        region = self._kernel.region
        if x0 is not None:
            x0 = self._kernel.check_x0(x0)
            self._check_start(x0, -region, region, "the divergence region (the observation Box)")
        rng = self.np_random
        if x0 is None:
            x0 = self._kernel.sample_x0(rng)
        if self._noisy:
            self._eps = self._kernel.noise_block(rng, 0)
        self._z[: self._n] = x0
        self._begin_episode()
        if np.any(np.abs(x0) > region):  # a drawn start outside the region: observe it clipped into the Box
            return self._observation(np.clip(x0, -region, region), 0), {}
        return self._observation(x0.copy(), 0), {}

    def step(self, action: Any) -> tuple[FloatArray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Apply ``u_t`` (clipped to the bound), pay ``c_t(x_t, u_t)``, move to ``x_{t+1}``.

        Raises
        ------
        InvalidArgumentError
            Naming ``action``: wrong shape, NaN or inf.
        gymnasium.error.ResetNeeded
            When the episode is over (or was never started).
        """
        t = self._t
        if t >= self._T:
            raise ResetNeeded("the episode is over (or has not started): call reset() before step()")
        u = self._action_list(action)
        z = self._z
        if self._m1:  # scalar fast path of _clip (the per-step cost of every 1-control task)
            clipped = False
            u0 = u[0]
            if not -math.inf < u0 < math.inf:  # False for NaN too
                raise InvalidArgumentError("action", f"contains NaN or inf: {u}")
            b = self._b0
            if u0 > b:
                u0, clipped = b, True
            elif u0 < -b:
                u0, clipped = -b, True
            if clipped:
                self._n_clipped += 1
            z[self._n1] = u0
        else:
            clipped = self._clip(u)
            z[self._n1 : self._nz] = u
        if self._noisy:
            j = t % self._block
            if j == 0 and t > 0:
                self._eps = self._kernel.noise_block(self.np_random, t)
            z[self._nz :] = self._eps[j]
        n = self._n
        p = self._p
        w = self._G[t].dot(z)
        x = w[:n]
        stage = float(z.dot(w[n:p]))
        if self._m1:
            e = float(w[p])
            excess = e * e
        else:
            e_ = w[p:]
            excess = float(e_.dot(e_))
        z[:n] = x
        t += 1
        self._t = t
        if self._np_region_check:
            exited = bool(np.any(np.abs(x) > self._kernel.region))
        else:
            exited = False
            for xi, bi in zip(x.tolist(), self._region_list, strict=True):
                if xi > bi or xi < -bi:
                    exited = True
                    break
        terminal = 0.0
        exit_cost = 0.0
        truncated = t == self._T
        if truncated:
            if self._kernel.has_terminal:
                zx = z[: self._n1]
                terminal = float(zx.dot(self._kernel.F.dot(zx)))
        elif exited:
            # Hand-over to the optimal controller: pay its expected cost-to-go from the exit state.
            exit_cost = self._exit_penalty(t, x)
            excess += exit_cost - self._kernel.optimal_value(t, x)
        if exited:
            self._t = self._T  # the episode is over
            x = np.clip(x, -self._kernel.region, self._kernel.region)
        cost = stage + terminal + exit_cost
        info = {
            "stage_cost": stage, "terminal_cost": terminal, "exit_cost": exit_cost, "cost": cost,
            "excess_cost": excess, "t": t - 1, "clipped": clipped, "n_clipped": self._n_clipped,
        }
        return self._observation(x, t), -cost, exited, truncated, info

    def _exit_penalty(self, t: int, x: FloatArray) -> float:
        """Cost paid when the state leaves the region at time ``t < T``: ``J*_t(x)`` (the optimal cost-to-go).

        ``info["excess_cost"]`` adds ``penalty − J*_t(x)`` (0 here), so it stays the exact per-step gap
        for a subclass that changes the penalty.
        """
        return self._kernel.optimal_value(t, x)

    # ------------------------------------------------------------------ rendering
    def render(self) -> NDArray[np.uint8] | None:
        """An ``(H, W, 3)`` uint8 frame (``render_mode="rgb_array"``; needs pygame, ``lqr_gym[render]``).

        Pendulum tasks draw their pendulum(s) with the applied torque as an arrow (the default initial
        spread is a few milliradians, so they look upright); other systems draw the state as bars scaled
        to five initial standard deviations.
        """
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; make the env with render_mode='rgb_array'")
            return None
        from lqr_gym.envs.rendering import Renderer

        if self._renderer is None:
            self._renderer = Renderer("rgb_array", 500, 500, self.metadata["render_fps"], type(self).__name__)
        text = f"t = {min(self._t, self._T)}/{self._T}"
        frame: NDArray[np.uint8] | None = self._renderer.frame(self._draw, text)
        return frame

    def _draw(self, pg: Any, surf: Any) -> None:
        x = self._z[: self._n]
        u = self._z[self._n1 : self._nz] / self.action_bound if self._t > 0 else np.zeros(self._kernel.m)
        if self.pendulum_angles:
            from lqr_gym.envs.rendering import draw_pendulum

            w, h = surf.get_size()
            cols = len(self.pendulum_angles)
            for j, i in enumerate(self.pendulum_angles):
                sub = surf.subsurface((j * w // cols, 0, w // cols, h))
                draw_pendulum(pg, sub, float(x[i]), float(u[j]) if j < len(u) else 0.0)
            return
        w, h = surf.get_size()
        scale = 5.0 * np.sqrt(np.maximum(np.diag(self.problem.x0_cov), 0.0))
        scale[scale == 0.0] = 1.0
        values = np.clip(x / scale, -1.0, 1.0)
        width = w / (2 * len(values) + 1)
        pg.draw.line(surf, (90, 90, 90), (0, h / 2), (w, h / 2), 1)
        for i, v in enumerate(values):
            top = h / 2 + max(v, 0.0) * 0.45 * h
            height = abs(v) * 0.45 * h
            pg.draw.rect(surf, (204, 77, 77), pg.Rect(width * (2 * i + 1), top - height, width, max(height, 1)))


    def __repr__(self) -> str:
        p = self.problem
        return f"{type(self).__name__}(n={p.n}, m={p.m}, horizon={p.horizon})"


# --------------------------------------------------------------------------- the vector env
class LinearQuadraticVectorEnv(VectorEnv[FloatArray, FloatArray, NDArray[Any]]):
    r"""``num_envs`` copies of a linear task stepped in one NumPy operation.

    Built from the same kwargs as the single env (``env_class(**kwargs)``, default
    :class:`LinearQuadraticEnv`; each task registers a subclass that sets ``env_class``, so
    ``gym.make_vec(id, num_envs=N, **kwargs)`` builds the right task). Sub-env ``i`` behaves exactly as env
    ``i`` of ``SyncVectorEnv([lambda: env_class(**kwargs)] * N)``:

    * ``reset(seed=s)`` seeds sub-env ``i`` with ``s + i`` (its own ``numpy.random.Generator``, made as
      ``Env.reset`` makes it); ``seed=None`` keeps existing generators (random ones the first time); a list
      gives one seed per sub-env. ``options={"x0": x}`` with ``x`` of shape ``(n,)`` or ``(N, n)``, and
      ``options={"reset_mask": mask}`` resets only the masked sub-envs.
    * Autoreset :attr:`AutoresetMode.NEXT_STEP` (Gymnasium's default): the step after a sub-env's episode
      ends resets it and returns its reset observation with reward 0, ``terminated = truncated = False``,
      and no info entries (``_key`` masks ``False``), as ``SyncVectorEnv`` does with an empty reset info.
    * Infos are Gymnasium's vector dict: each single-env key holds an ``(N,)`` array, with a ``_key`` mask
      (fresh every step; within a step all keys share one mask array, since they are present together).

    ``step`` is one matrix product for all sub-envs (the state is stored feature-major, ``(p, N)``). It
    never loops over sub-envs except to reset them and, for stochastic tasks, to draw each one's next block
    of noise from its own generator (once per block of steps, as the single env does). Trajectories agree
    with the single envs up to floating-point summation order (~1e-16 relative).

    Attributes
    ----------
    problem
        The shared :class:`LQProblem`.
    state
        ``(N, n)`` copy of the true states.
    t
        ``(N,)`` copy of the time indices.
    """

    env_class: ClassVar[type[LinearQuadraticEnv]] = LinearQuadraticEnv
    metadata = {  # noqa: RUF012
        "render_modes": ["rgb_array"], "render_fps": 20, "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(self, num_envs: int = 1, *, env_class: type[LinearQuadraticEnv] | None = None,
                 **kwargs: Any) -> None:
        N = as_num_envs(num_envs)
        cls = type(self).env_class if env_class is None else env_class
        if not (isinstance(cls, type) and issubclass(cls, LinearQuadraticEnv)):
            raise ArgumentTypeError("env_class", f"expected a LinearQuadraticEnv subclass, got {cls!r}")
        template = cls(**kwargs)
        kt = template._kernel
        per_env = 3 * kt.p + 4 * kt.n + 2 * kt.m + 8 + (kt.block * kt.n if kt.noisy else 0)
        check_allocation("num_envs", N * per_env, f"the state, buffers and noise blocks of {N} sub-envs")
        self.template_env_class = cls
        self.num_envs = N
        self.problem: LQProblem = template.problem
        self.physical_problem: LQProblem = template.physical_problem
        self.units: str = template.units
        self.scales: Scales = template.scales
        self.rl_scales: Scales = template.rl_scales
        self.region: FloatArray = template.region
        self.region_halfwidth: float = template.region_halfwidth
        self.exit_probability_bound: float = template.exit_probability_bound
        self.region_exit_bound: float = template.region_exit_bound
        self.clip_probability_bound: float = template.clip_probability_bound
        self.optimal_solution: LQSolution = template.optimal_solution
        self.optimal_cost: float = template.optimal_cost
        self.observe_time: bool = template.observe_time
        self.extra_features: int = template.extra_features
        self._features = template._features
        self.observed_features: FloatArray = template.observed_features
        """The single env's :attr:`LinearQuadraticEnv.observed_features` (shared by every sub-env)."""
        self.action_bound: FloatArray = template.action_bound
        self.render_mode = template.render_mode
        self._template = template
        self.metadata = dict(type(self).metadata)
        self.single_observation_space = template.observation_space
        self.single_action_space = template.action_space
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, N)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, N)
        kern = template._kernel
        self._kernel = kern
        self._T = kern.T
        self._n = kern.n
        self._m = kern.m
        self._nz = kern.n + 1 + kern.m
        self._lo = -self.action_bound
        self._hi = self.action_bound
        self._hi0 = float(self.action_bound.min())
        p = kern.p
        # Feature-major state: Zt (p, N) is the packed [x; 1; u; e] of every sub-env; one product with
        # GV gives [x_next; C z] for all of them in W (n+nz, N).
        self._Zt = np.zeros((p, N))
        self._Zt[kern.n] = 1.0
        self._W = np.empty((kern.n + self._nz + kern.m, N))
        self._region_col = np.ascontiguousarray(kern.region[:, None])
        self._absbuf = np.empty((kern.n, N))
        self._gtbuf = np.empty((kern.n, N), dtype=np.bool_)
        self._tmp = np.empty((self._nz, N))
        self._ones = np.ones(self._nz)
        self._true = np.ones(N, dtype=np.bool_)
        self._eps = np.zeros((kern.block if kern.noisy else 0, kern.n, N))  # noise blocks, (B, n, N)
        self._rngs: list[np.random.Generator | None] = [None] * N
        self._seeds: list[int | None] = [None] * N
        self._ts = np.full(N, kern.T, dtype=np.int64)
        self._t_sync = kern.T  # common time index of all sub-envs, or -1 when they differ
        self._n_clipped = np.zeros(N, dtype=np.int64)
        self._false = np.zeros(N, dtype=np.bool_)  # read-only by convention: the "nobody resets" flags
        self._autoreset = self._false
        self._any_autoreset = False
        self._started = False

    # ------------------------------------------------------------------ attributes
    @property
    def state(self) -> FloatArray:
        """``(N, n)`` copy of the true states."""
        return np.ascontiguousarray(self._Zt[: self._n].T)

    @property
    def t(self) -> NDArray[np.int64]:
        """``(N,)`` copy of the time indices."""
        return self._ts.copy()

    @property
    def horizon(self) -> int:
        """Episode length ``T``."""
        return self._T

    @property  # type: ignore[misc]
    def np_random(self) -> tuple[np.random.Generator, ...]:  # type: ignore[override]
        """The sub-envs' generators (created with random seeds if never seeded), like ``SyncVectorEnv``."""
        return tuple(self._rng(i) for i in range(self.num_envs))

    @property
    def np_random_seed(self) -> tuple[int | None, ...]:  # type: ignore[override]
        """The sub-envs' seeds (``SeedSequence`` entropy for randomly seeded ones)."""
        for i in range(self.num_envs):
            self._rng(i)
        return tuple(self._seeds)

    def _rng(self, i: int) -> np.random.Generator:
        rng = self._rngs[i]
        if rng is None:
            rng, self._seeds[i] = seeding.np_random()
            self._rngs[i] = rng
        return rng

    # ------------------------------------------------------------------ helpers
    def _observations(self, Xt: FloatArray) -> FloatArray:
        """``(N, n + extra_features)`` C-ordered observations from the feature-major states ``Xt`` (n, N)."""
        n = self._n
        obs = np.empty((self.num_envs, n + self.extra_features))
        if n <= 16:
            for i in range(n):  # n strided 1-D copies beat one transposing 2-D copy for small n
                obs[:, i] = Xt[i]
        else:
            obs[:, :n] = Xt.T
        if self.extra_features:  # the single env's feature rows (LinearQuadraticEnv._observe_features)
            obs[:, n:] = self._features[self._t_sync] if self._t_sync >= 0 else self._features[self._ts]
        return obs

    def _reset_rows(self, rows: NDArray[np.intp], x0: FloatArray | None) -> None:
        """Reset the given sub-envs: draw (or set) ``x_0``, draw the first noise block, zero the counters."""
        kern = self._kernel
        Zt = self._Zt
        n = self._n
        for j, i in enumerate(rows.tolist()):
            rng = self._rng(i)
            Zt[:n, i] = kern.sample_x0(rng) if x0 is None else x0[j]
            if kern.noisy:
                block = kern.noise_block(rng, 0)
                self._eps[: len(block), :, i] = block
        self._ts[rows] = 0
        self._n_clipped[rows] = 0
        self._autoreset[rows] = False
        self._any_autoreset = bool(self._autoreset.any())

    def _refill_noise(self, rows: NDArray[np.intp] | range) -> None:
        """Draw the next noise block of each sub-env in ``rows`` (their ``t`` is a multiple of the block)."""
        kern = self._kernel
        for i in rows:
            block = kern.noise_block(self._rng(int(i)), int(self._ts[i]))
            self._eps[: len(block), :, i] = block

    def _update_sync(self) -> None:
        ts = self._ts
        t0 = int(ts[0])
        self._t_sync = t0 if bool(np.all(ts == t0)) else -1

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Reset all sub-envs (or those in ``options["reset_mask"]``); see the class docstring for seeding."""
        N = self.num_envs
        if isinstance(seed, bool):
            raise ArgumentTypeError("seed", f"expected an int, a list of ints or None, got {seed!r}")
        if seed is None:
            seeds: list[int | None] = [None] * N
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(N)]
        else:
            seeds = list(seed)
            if len(seeds) != N:
                raise InvalidArgumentError("seed", f"a list of seeds must have num_envs={N} entries, got {len(seeds)}")
        opts = dict(options) if options else {}
        mask = opts.pop("reset_mask", None)
        unknown = set(opts) - {"x0"}
        if unknown:
            raise InvalidArgumentError("options", f"unknown keys {sorted(unknown)}; only 'x0' and 'reset_mask'")
        if mask is None:
            rows = np.arange(N)
        else:
            mask = np.asarray(mask)
            if mask.shape != (N,) or mask.dtype != np.bool_:
                raise InvalidArgumentError("reset_mask", f"expected a bool array of shape ({N},)")
            if not mask.any():
                raise InvalidArgumentError("reset_mask", "must select at least one sub-env")
            if not self._started and not mask.all():
                raise InvalidArgumentError("reset_mask", "the first reset must reset every sub-env")
            rows = np.flatnonzero(mask)
        x0 = None
        if opts.get("x0") is not None:
            x0v = as_finite_array("x0", opts["x0"])
            if x0v.shape == (self._n,):
                x0 = np.broadcast_to(x0v, (len(rows), self._n))
            elif x0v.shape == (N, self._n):
                x0 = x0v[rows]
            else:
                raise InvalidArgumentError("x0", f"expected shape ({self._n},) or ({N}, {self._n}), got {x0v.shape}")
            EpisodeEnv._check_start(x0, -self.region, self.region, "the divergence region (the observation Box)")
        for i in rows.tolist():
            s = seeds[i]
            if s is not None:
                self._rngs[i], self._seeds[i] = seeding.np_random(s)
        self._reset_rows(rows, x0)
        self._started = True
        self._update_sync()
        obs = self._observations(self._Zt[: self._n])
        obs[:, : self._n] = np.clip(obs[:, : self._n], -self.region, self.region)
        return obs, {}

    def _load_actions(self, actions: Any) -> NDArray[np.bool_] | None:
        """Validate the ``(N, m)`` actions, clip them and write them into the packed state's ``u`` rows.

        Returns the per-env clip flags, or ``None`` when nothing was clipped (the fast path).
        """
        N, m, n = self.num_envs, self._m, self._n
        rows = self._Zt[n + 1 : n + 1 + m]
        if type(actions) is np.ndarray and actions.shape == (N, m) and actions.dtype.kind == "f":
            if m <= 8:
                for i in range(m):
                    rows[i] = actions[:, i]
            else:
                rows[:] = actions.T
            # Every entry within the smallest bound? (False for NaN, so NaN/inf and anything that may need
            # clipping fall through to the exact check below.)
            if rows.max() <= self._hi0 and rows.min() >= -self._hi0:
                return None
            U = np.asarray(actions, dtype=np.float64)
        else:
            U = as_finite_array("actions", actions)
            if U.shape == (N,) and m == 1:
                U = U.reshape(N, 1)
            if U.shape != (N, m):
                raise InvalidArgumentError("actions", f"expected shape ({N}, {m}), got {U.shape}")
        if not np.isfinite(U).all():
            raise InvalidArgumentError("actions", "contains NaN or inf")
        Uc = np.minimum(np.maximum(U, self._lo), self._hi)
        rows[:] = Uc.T
        flags: NDArray[np.bool_] = (Uc != U).any(axis=1)
        return flags

    def step(
        self, actions: Any
    ) -> tuple[FloatArray, NDArray[Any], NDArray[Any], NDArray[Any], dict[str, Any]]:
        """Step every sub-env (autoresetting those whose episode ended at the previous step)."""
        if not self._started:
            raise ResetNeeded("call reset() before step()")
        clip_flags = self._load_actions(actions)
        kern = self._kernel
        N, n, nz, T = self.num_envs, self._n, self._nz, self._T
        Zt = self._Zt
        ts = self._ts
        resetting = self._any_autoreset
        rows: NDArray[np.intp] | None = None
        stepped: NDArray[np.bool_] | None = None
        if resetting:
            rows = np.flatnonzero(self._autoreset)  # sub-envs that reset instead of stepping
            stepped = ~self._autoreset
            stepping = len(rows) < N
        else:
            stepping = True
        synced = self._t_sync >= 0 and not resetting
        terminal = None
        exited: NDArray[np.bool_]
        if stepping:
            if kern.noisy:
                B = kern.block
                if synced:
                    j = self._t_sync % B
                    if j == 0 and self._t_sync > 0:
                        self._refill_noise(range(N))
                    Zt[nz:] = self._eps[j]
                else:
                    live = ts < T
                    due = np.flatnonzero(live & (ts % B == 0) & (ts > 0))
                    if due.size:
                        self._refill_noise(due)
                    Zt[nz:] = self._eps[np.where(live, ts, 0) % B, :, np.arange(N)].T
            W = self._W
            if synced:
                np.dot(kern.GV[self._t_sync], Zt, out=W)
            elif kern.time_invariant:
                # Sub-envs at different times (after an exit, a partial reset, or while some reset): shared
                # dynamics and cost rows, each sub-env's own optimal-advantage rows D_t.
                np.dot(kern.GV[0, : n + nz], Zt, out=W[: n + nz])
                D_t = kern.GV[np.minimum(ts, T - 1), n + nz :]  # (N, m, p)
                W[n + nz :] = np.einsum("nkp,pn->kn", D_t, Zt)
            else:
                GV = kern.GV[np.minimum(ts, T - 1)]  # (N, n+nz+m, p): every matrix is the sub-env's own
                W[:] = np.matmul(GV, Zt.T[:, :, None])[:, :, 0].T
            np.multiply(W[n : n + nz], Zt[:nz], out=self._tmp)
            stage = self._ones.dot(self._tmp)
            D = W[n + nz :]
            excess = np.einsum("ij,ij->j", D, D) if self._m > 1 else D[0] * D[0]
            Zt[:n] = W[:n]  # rows of resetting sub-envs hold garbage until _reset_rows rewrites them
            np.abs(W[:n], out=self._absbuf)
            np.greater(self._absbuf, self._region_col, out=self._gtbuf)
            if self._gtbuf.any():
                exited = np.asarray(self._gtbuf.any(axis=0), dtype=np.bool_)
                if rows is not None:
                    exited[rows] = False
                any_exit = bool(exited.any())
            else:
                exited = np.zeros(N, dtype=np.bool_)
                any_exit = False
        else:
            stage = np.zeros(N)
            excess = np.zeros(N)
            exited = np.zeros(N, dtype=np.bool_)
            any_exit = False
        ts += 1
        if synced:
            any_truncated = self._t_sync + 1 == T
            truncated = self._true.copy() if any_truncated else np.zeros(N, dtype=np.bool_)
        else:
            truncated = ts == T
            any_truncated = bool(truncated.any())
        if stepping and kern.has_terminal and any_truncated:
            Xt = Zt[: n + 1]
            terminal = np.where(truncated, self._ones[: n + 1].dot(kern.F.dot(Xt) * Xt), 0.0)
            cost = stage + terminal
        else:
            cost = stage.copy()
        exit_cost = np.zeros(N)
        if any_exit:
            early = np.flatnonzero(exited & ~truncated)
            if early.size:
                Xe = np.ascontiguousarray(Zt[:n, early].T)
                te = ts[early]
                pen = self._exit_penalties(te, Xe)
                exit_cost[early] = pen
                cost[early] += pen
                excess[early] += pen - kern.optimal_values(te, Xe)
        clipped = np.zeros(N, dtype=np.bool_) if clip_flags is None else clip_flags
        if rows is not None:
            clipped[rows] = False
            stage[rows] = 0.0
            excess[rows] = 0.0
            cost[rows] = 0.0
            if terminal is not None:
                terminal[rows] = 0.0
            truncated[rows] = False
            self._n_clipped += clipped
            self._reset_rows(rows, None)
            self._update_sync()
        else:
            if clip_flags is not None:
                self._n_clipped += clipped
            if self._t_sync >= 0:
                self._t_sync += 1
        if any_exit:
            self._autoreset = truncated | exited
            self._any_autoreset = True
        else:
            self._autoreset = truncated.copy() if any_truncated else self._false
            self._any_autoreset = any_truncated
        infos: dict[str, Any] = {}
        if stepping:
            mask = self._true.copy() if stepped is None else stepped
            t_info = ts - 1
            if rows is not None:
                t_info[rows] = 0
            # One fresh mask per step, shared by every key (all keys are present for the same sub-envs).
            infos = {
                "stage_cost": stage, "_stage_cost": mask,
                "terminal_cost": np.zeros(N) if terminal is None else terminal, "_terminal_cost": mask,
                "exit_cost": exit_cost, "_exit_cost": mask, "cost": cost, "_cost": mask,
                "excess_cost": excess, "_excess_cost": mask, "t": t_info, "_t": mask,
                "clipped": clipped, "_clipped": mask, "n_clipped": self._n_clipped.copy(), "_n_clipped": mask,
            }
        obs = self._observations(Zt[:n])
        if any_exit or rows is not None:
            ex = np.flatnonzero(exited) if rows is None else np.union1d(np.flatnonzero(exited), rows)
            obs[ex, :n] = np.clip(obs[ex, :n], -self.region, self.region)
        return obs, -cost, exited, truncated, infos

    def _exit_penalties(self, ts: NDArray[np.int64], X: FloatArray) -> FloatArray:
        """Exit penalty of each exiting sub-env (``X`` (N_exit, n) at times ``ts``), as the single env's."""
        penalties: FloatArray = self._kernel.optimal_values(ts, X)
        return penalties

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        """One frame per sub-env (``render_mode="rgb_array"``), drawn like the single env draws."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; use render_mode='rgb_array'")
            return None
        tmpl = self._template
        Zt = self._Zt
        frames = []
        for i in range(self.num_envs):
            tmpl._z[:] = Zt[:, i]
            tmpl._t = int(self._ts[i])
            frame = tmpl.render()
            assert frame is not None
            frames.append(frame)
        return tuple(frames)

    def close_extras(self, **kwargs: Any) -> None:
        """Release the renderer (if any)."""
        self._template.close()

    def __repr__(self) -> str:
        name = self.spec.id if self.spec is not None else self.template_env_class.__name__
        return f"{type(self).__name__}({name}, num_envs={self.num_envs})"
