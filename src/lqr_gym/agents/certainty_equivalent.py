"""Certainty-equivalent ("nominal") control: identify ``(A, B[, c])`` by least squares, then solve its LQR.

The model-based reference of the LQR-learning literature (Dean, Mania, Matni, Recht & Tu 2017/2019, "On the
sample complexity of the linear quadratic regulator", their *nominal* controller; Recht 2019, "A tour of
reinforcement learning: the view from continuous control", §"Model-based RL"):

1. **Excite.** Drive the env with i.i.d. Gaussian inputs ``u_t ~ N(0, σ_u² I)``, clipped to the action
   Box, ``σ_u = exploration_std ×`` the Box's half-width, and record every transition
   ``(x_t, u_t, x_{t+1})`` through the env's public ``reset``/``step`` API (a Gymnasium env or a
   stable-baselines3 ``VecEnv``). Rollouts are restarted (Dean et al.'s independent rollouts: an unstable
   open loop would otherwise grow the state without bound) every ``rollout_length`` steps, at every
   episode end, ``terminated`` or ``truncated``, and as soon as the observed state is beyond
   ``restart_fraction`` of the observation Box (the task's divergence region) in any coordinate. A
   transition that ends with ``truncated`` is kept (its next observation is the true next state); one that
   ends with ``terminated`` is dropped (the env stops a diverging episode with a penalty and clips its last
   observation into the Box, so it is not a dynamics step) but still counts as a sample taken.

   *Why the defaults, in RL units* (``σ_u = 0.3``, restart at half the region). The linear tasks' RL units
   put the optimal action's standard deviation at about 0.14 of the Box and the optimal state's RMS at 1
   inside a region of about ±6.5 (:mod:`lqr_gym.envs.scaling`). Inputs of 0.5 × the bound then move an
   unstable pendulum by about 3 state units per step, and open-loop rollouts leave the region within
   ~10 steps: 11–16% of the samples ended in exits on the pendulum tasks (measured, 2000 steps, 2 seeds).
   Dropping them is not only a waste: an exit is decided by ``x_{t+1}``, so keeping only the transitions
   that stayed inside selects on the noise and biases the least-squares fit (``B̂`` of
   ``StochasticPendulum-v0`` came out ~0.007 low at 20 000 steps, several standard errors). The restart
   box stops a rollout on the *current* state — a stopping time, which leaves the regression unbiased —
   before an exit is likely, and ``σ_u = 0.3`` (about twice the optimal action's spread, ~0.1% of the draws
   clipped) keeps a single step from jumping from inside half the region to outside it: ≥ 99% of the
   samples are kept on every pendulum task and the bias is gone (``scripts/ce_sample_efficiency.py``
   records the fraction). Restarts cost no samples (``reset`` is not a step). Tasks with a weak actuator
   and a nearly stable open loop (``Laplacian-v0``, no exits at all) gain from stronger inputs and long
   rollouts: the zoo (``agents/ce.yml``) sets those per task.
2. **Fit.** Ordinary least squares (:func:`numpy.linalg.lstsq`) of ``x_{t+1}`` on ``[x_t, u_t, 1]``:
   ``x_{t+1} = Â x_t + B̂ u_t + ĉ + w_t``, the offset ``ĉ`` of (2.3.5) only where the task is affine
   (``fit_offset=None`` reads ``env.unwrapped.problem.is_affine``: any offset or linear cost term; fitting a
   zero offset there only costs one regressor). The residual covariance is the noise estimate ``Σ̂``
   (it does not change the policy — certainty equivalence, (2.5.8) — only the agent's own cost estimate).
   **Time-varying tasks** (``TimeVaryingPendulum-v0``): one *stationary* model is fitted to all steps — the
   least-squares average of the ``A_t, B_t`` seen — so the CE policy is only as good as a time-invariant
   approximation of the task; its gap does not go to zero with more data. (A per-step fit would need
   ``n + m + 1`` whole episodes per time index and cannot use the short rollouts of step 1.)
3. **Solve.** The LQR of the estimate with the task's KNOWN cost (``Q, P, R, g_x, g_u``, terminal terms and
   horizon of ``env.unwrapped.problem``) through the package's one solver: :func:`lqr_gym.solvers.solve_lqr`
   (default, the finite-horizon optimum of the estimate, (2.2.11)/(2.7.15)–(2.7.24)) or, with
   ``infinite_horizon=True``, :func:`lqr_gym.solvers.stationary_lqr` (the DARE (2.2.15)).

**Not stabilisable.** After each fit the estimate is checked with :func:`lqr_gym.solvers.check_stabilisable`
(PBH) and for rank (fewer informative samples than regressors). A failing estimate is reported — a
:class:`NotStabilisableEstimateWarning`, a log record, ``stabilisable = False`` and an entry in
``fit_history`` — and the agent doubles its data (up to the ``learn`` budget) and refits. If the budget runs
out first, the finite-horizon solve is still valid (notes §2.2: finite-horizon problems need no
stabilisability) and is used with ``stabilisable`` left ``False``; the infinite-horizon variant raises
:class:`~lqr_gym.errors.NotStabilisableError` instead.

**Samples.** ``num_timesteps`` counts every env step taken, as in SB3; by default ``learn(N)`` takes all
``N`` (``initial_timesteps`` makes it start with fewer and stop as soon as the estimate is stabilisable).

>>> import gymnasium as gym, lqr_gym                                          # doctest: +SKIP
>>> from lqr_gym.agents import CertaintyEquivalentAgent
>>> env = gym.make("lqr_gym/Laplacian-v0")
>>> agent = CertaintyEquivalentAgent(env, seed=0).learn(2000)
>>> agent.expected_cost()   # exact cost of the CE policy on the TRUE task (not simulated)
>>> from stable_baselines3.common.evaluation import evaluate_policy
>>> evaluate_policy(agent, env, n_eval_episodes=100)

:class:`CertaintyEquivalentModel` is the same agent with stable-baselines3's constructor signature
``(policy, env, ...)``: the class ``lqr-gym compare --algos ce`` builds (registry ``lqr_gym.rl.zoo.ALGORITHMS``).
"""

from __future__ import annotations

import logging
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import DTypeLike, NDArray

from lqr_gym.agents import io
from lqr_gym.agents.base import LinearFeedbackAgent, _meta, read_env
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError, NotStabilisableError
from lqr_gym.problems import LQProblem
from lqr_gym.solvers import check_stabilisable, solve_lqr, stationary_lqr
from lqr_gym.validation import as_int

__all__ = [
    "CertaintyEquivalentAgent",
    "CertaintyEquivalentModel",
    "NotStabilisableEstimateWarning",
    "least_squares_model",
]

FloatArray = NDArray[np.float64]
logger = logging.getLogger(__name__)

DEFAULT_EXPLORATION_STD = 0.3
"""Default ``σ_u`` as a fraction of the action Box's half-width (≈0.1% of the draws are clipped)."""
DEFAULT_ROLLOUT_LENGTH = 50
"""Default rollout length: steps before the env is reset during excitation."""
DEFAULT_RESTART_FRACTION = 0.5
"""Default restart box: a rollout restarts once its state is beyond half the observation Box."""


class NotStabilisableEstimateWarning(UserWarning):
    """The least-squares estimate ``(Â, B̂)`` is not stabilisable (or not identifiable from the data yet)."""


def least_squares_model(
    x: FloatArray, u: FloatArray, x_next: FloatArray, *, fit_offset: bool
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, int]:
    """OLS fit ``x_{t+1} ≈ A x_t + B u_t (+ c)`` of ``N`` transitions; returns ``(A, B, c, Σ̂, rank)``.

    ``Σ̂ = EᵀE / max(N − p, 1)`` is the residual covariance (``p`` regressors), symmetrised and projected
    onto the PSD cone. ``rank < p`` means the data do not determine the model (too few or degenerate
    samples); the minimum-norm solution is returned then.
    """
    n, m = x.shape[1], u.shape[1]
    cols = [x, u] + ([np.ones((x.shape[0], 1))] if fit_offset else [])
    Z = np.hstack(cols)
    theta, _, rank, _ = np.linalg.lstsq(Z, x_next, rcond=None)
    A = np.ascontiguousarray(theta[:n].T)
    B = np.ascontiguousarray(theta[n:n + m].T)
    c = np.ascontiguousarray(theta[n + m]) if fit_offset else np.zeros(n)
    E = x_next - Z @ theta
    p = Z.shape[1]
    S = E.T @ E / max(x.shape[0] - p, 1)
    w, V = np.linalg.eigh(0.5 * (S + S.T))
    S = (V * np.clip(w, 0.0, None)) @ V.T
    return A, B, c, 0.5 * (S + S.T), int(rank)


class CertaintyEquivalentAgent(LinearFeedbackAgent):
    """Certainty-equivalent LQR: least-squares ``(Â, B̂[, ĉ])`` + the task's known cost (module docstring).

    Before :meth:`learn` the policy is ``u = 0``. After it, ``u_t = K_t x_t + k_t`` with the gains of the
    estimate's LQR: time-varying (``T`` = the task's horizon; ``predict`` keeps ``t`` in ``state``) by default,
    stationary with ``infinite_horizon=True``.

    Parameters
    ----------
    env
        The task: a Gymnasium env (wrappers allowed) or an SB3 ``VecEnv`` whose ``unwrapped``/sub-envs carry
        the LQ ``problem``. Only its cost, horizon and structure (``is_affine``) are read; the dynamics are
        learned from ``step``. May be ``None`` when ``problem`` is given (a loaded agent; see
        :meth:`set_env`).
    problem
        The task's problem, if no env is given (its dynamics are never used for the policy).
    exploration_std
        ``σ_u`` as a fraction of the action Box's half-width (default 0.3); draws are clipped to the Box.
    rollout_length
        Steps per excitation rollout before the env is reset (default 50; ``None``: only at episode ends).
    restart_fraction
        In ``(0, 1]``: a rollout also restarts once its observed state is beyond this fraction of the
        observation Box's half-width (from its centre) in any coordinate (default 0.5); ``None``: never.
        Coordinates with an infinite bound never trigger it.
    initial_timesteps
        Samples for the first fit (default: the whole ``learn`` budget). With fewer, the agent stops as
        soon as the estimate is stabilisable, doubling its data otherwise.
    fit_every
        Also fit and solve after every ``fit_every`` env steps of :meth:`learn` (and call its callback then),
        so a learning curve shows the CE policy of the first ``t`` samples; default ``None``: one fit at the
        end. The data, and so the final fit, are the same either way, and each intermediate policy is the one
        a fresh agent reaches with that budget. With ``infinite_horizon``, an intermediate estimate that is not
        stabilisable keeps the previous policy (no warning).
    fit_offset
        Fit the offset ``ĉ``; default (``None``) where ``problem.is_affine``.
    infinite_horizon
        Solve the estimate's DARE (stationary gains) instead of its finite-horizon LQR.
    seed
        Seed of the excitation inputs (and of the first ``reset`` of a Gymnasium env).
    verbose
        1: print each fit (samples, rank, stabilisable, ``‖Â−A‖``-free diagnostics) as SB3 does.
    observe_time, action_dtype, extra_features
        Override what is read from the env (see :class:`~lqr_gym.agents.base.BaseAgent`).

    Attributes
    ----------
    num_timesteps
        Env steps taken by :meth:`learn` (all of them count, including dropped terminal transitions).
    samples_used
        Transitions in the final fit (``num_timesteps − samples_used`` were dropped: exits, non-finite).
    A_hat, B_hat, c_hat, noise_cov_hat
        The estimate (``None`` before :meth:`learn`).
    estimated_problem
        The LQ problem solved: the estimate's dynamics with the task's cost.
    stabilisable
        Whether the final estimate passed the PBH test (``None`` before :meth:`learn`).
    fit_history
        One dict per fit: ``samples``, ``timesteps``, ``rank``, ``stabilisable``, ``message``.
    problem
        The TRUE task problem: :meth:`expected_cost` is the exact cost of the CE policy on the task.
    """

    def __init__(
        self,
        env: Any = None,
        *,
        problem: LQProblem | None = None,
        exploration_std: float = DEFAULT_EXPLORATION_STD,
        rollout_length: int | None = DEFAULT_ROLLOUT_LENGTH,
        restart_fraction: float | None = DEFAULT_RESTART_FRACTION,
        initial_timesteps: int | None = None,
        fit_every: int | None = None,
        fit_offset: bool | None = None,
        infinite_horizon: bool = False,
        seed: int | None = None,
        verbose: int = 0,
        observe_time: bool | None = None,
        action_dtype: DTypeLike | None = None,
        extra_features: int | None = None,
    ) -> None:
        env_observe_time, env_dtype, env_extra = False, np.dtype(np.float64), 0
        if env is not None:
            info = read_env(env)
            if problem is None:
                problem = info.problem
            env_observe_time, env_dtype, env_extra = info.observe_time, info.action_dtype, info.extra_features
        if not isinstance(problem, LQProblem):
            raise InvalidArgumentError(
                "env", "has no LQ problem (env.unwrapped.problem): certainty equivalence needs the task's "
                "quadratic cost and horizon (e.g. LinearPendulum-v0, Laplacian-v0)"
            )
        std = float(exploration_std)
        if not np.isfinite(std) or std <= 0:
            raise InvalidArgumentError("exploration_std", f"must be a positive number, got {exploration_std!r}")
        self.exploration_std = std
        self.rollout_length = None if rollout_length is None else as_int(
            "rollout_length", rollout_length, minimum=1)
        if restart_fraction is None:
            self.restart_fraction: float | None = None
        else:
            frac = float(restart_fraction)
            if not (np.isfinite(frac) and 0.0 < frac <= 1.0):
                raise InvalidArgumentError("restart_fraction",
                                           f"must be in (0, 1] or None, got {restart_fraction!r}")
            self.restart_fraction = frac
        self.initial_timesteps = None if initial_timesteps is None else as_int(
            "initial_timesteps", initial_timesteps, minimum=1)
        self.fit_every = None if fit_every is None else as_int("fit_every", fit_every, minimum=1)
        if fit_offset is not None and not isinstance(fit_offset, (bool, np.bool_)):
            raise ArgumentTypeError("fit_offset", f"expected a bool or None, got {fit_offset!r}")
        self.fit_offset = bool(problem.is_affine) if fit_offset is None else bool(fit_offset)
        if not isinstance(infinite_horizon, (bool, np.bool_)):
            raise ArgumentTypeError("infinite_horizon", f"expected a bool, got {infinite_horizon!r}")
        self.infinite_horizon = bool(infinite_horizon)
        if self.infinite_horizon and not problem.time_invariant:
            # the estimate is stationary, but the known cost must be too for a DARE
            if not _cost_time_invariant(problem):
                raise InvalidArgumentError(
                    "infinite_horizon", "the task's cost varies in time; use the finite-horizon solve"
                )
        self.seed = None if seed is None else as_int("seed", seed)
        self.verbose = as_int("verbose", verbose, minimum=0)
        self.rng = np.random.default_rng(self.seed)
        self.num_timesteps = 0
        self.samples_used = 0
        self.A_hat: FloatArray | None = None
        self.B_hat: FloatArray | None = None
        self.c_hat: FloatArray | None = None
        self.noise_cov_hat: FloatArray | None = None
        self.estimated_problem: LQProblem | None = None
        self.stabilisable: bool | None = None
        self.fit_history: list[dict[str, Any]] = []
        self.env: Any = None
        self._data: list[FloatArray] = []  # rows [x, u, x_next]
        self._rollout: dict[str, Any] | None = None
        self._logger: Any = None
        ot = env_observe_time if observe_time is None else observe_time
        # The env's layout unless observe_time is overridden (then extra_features follows it, or is given).
        ef = (env_extra if observe_time is None else None) if extra_features is None else extra_features
        dt = env_dtype if action_dtype is None else action_dtype
        T = None if self.infinite_horizon else problem.horizon
        K0 = np.zeros((problem.m, problem.n)) if T is None else np.zeros((T, problem.m, problem.n))
        super().__init__(K0, None, problem=problem, observe_time=ot, action_dtype=dt, extra_features=ef)
        self.problem: LQProblem = problem
        if env is not None:
            self.set_env(env)

    # ------------------------------------------------------------------ constructors / SB3 surface
    @classmethod
    def from_env(cls, env: Any, **kwargs: Any) -> CertaintyEquivalentAgent:
        """``cls(env, **kwargs)`` (unlearned: call :meth:`learn`)."""
        return cls(env, **kwargs)

    def set_env(self, env: Any) -> None:
        """Attach the env :meth:`learn` collects from; its problem must have this agent's ``(n, m, T)``."""
        p = read_env(env).problem
        if isinstance(p, LQProblem) and (p.n, p.m, p.horizon) != (self.problem.n, self.problem.m,
                                                                   self.problem.horizon):
            raise InvalidArgumentError(
                "env", f"has (n, m, T) = ({p.n}, {p.m}, {p.horizon}), the agent was built for "
                f"({self.problem.n}, {self.problem.m}, {self.problem.horizon})"
            )
        if hasattr(env, "obs_rms"):
            raise InvalidArgumentError(
                "env", "is a VecNormalize: the fit needs the task's own observations (drop 'normalize' from "
                "the zoo entry)"
            )
        self.env = env
        self._rollout = None

    def get_env(self) -> Any:
        """The env :meth:`learn` collects from (SB3's ``get_env``)."""
        return self.env

    def get_vec_normalize_env(self) -> None:
        """Always ``None``: the agent acts on the task's own observations (SB3's ``get_vec_normalize_env``)."""
        return None

    @property
    def logger(self) -> Any:
        """An SB3 ``Logger`` (no output unless ``verbose``) for SB3 callbacks; created on first use."""
        if self._logger is None:
            from stable_baselines3.common.logger import configure

            self._logger = configure(None, ["stdout"] if self.verbose else [])
        return self._logger

    # ------------------------------------------------------------------ excitation
    def _bounds(self) -> tuple[FloatArray, FloatArray]:
        space = getattr(self.env, "action_space", None)
        low = np.asarray(getattr(space, "low", -np.ones(self.action_dim)), dtype=np.float64).reshape(-1)
        high = np.asarray(getattr(space, "high", np.ones(self.action_dim)), dtype=np.float64).reshape(-1)
        if low.shape != (self.action_dim,) or not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise InvalidArgumentError("env", f"needs a bounded action Box of shape ({self.action_dim},)")
        return low, high

    def transitions(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The kept transitions ``(x, u, x_next)``, ``(N, n)``, ``(N, m)``, ``(N, n)``: the data of the fit."""
        n, m = self.observation_dim, self.action_dim
        D = np.asarray(self._data, dtype=np.float64).reshape(-1, 2 * n + m)
        return D[:, :n].copy(), D[:, n:n + m].copy(), D[:, n + m:].copy()

    def _state(self, obs: Any) -> FloatArray:
        return np.asarray(obs, dtype=np.float64)[..., : self.observation_dim]

    def _collect(self, n_steps: int) -> None:
        """Take ``n_steps`` env steps with Gaussian inputs, appending the kept transitions to the data."""
        if self.env is None:
            raise InvalidArgumentError("env", "no env to learn from: pass one to the constructor or set_env(env)")
        low, high = self._bounds()
        centre, half = 0.5 * (low + high), 0.5 * (high - low)
        sigma = self.exploration_std * half
        if hasattr(self.env, "step_async"):  # stable-baselines3 VecEnv
            self._collect_vec(n_steps, centre, sigma, low, high)
        else:
            self._collect_gym(n_steps, centre, sigma, low, high)

    def _restart_box(self) -> tuple[FloatArray, FloatArray] | None:
        """``(lo, hi)``: a rollout restarts once its observed state leaves this box (``None``: never).

        The observation Box's state part (the task's divergence region), shrunk towards its centre by
        ``restart_fraction``; coordinates with an infinite bound never trigger a restart.
        """
        if self.restart_fraction is None:
            return None
        space = getattr(self.env, "observation_space", None)
        low, high = getattr(space, "low", None), getattr(space, "high", None)
        if low is None or high is None:
            return None
        n = self.observation_dim
        low = np.asarray(low, dtype=np.float64).reshape(-1)[:n]
        high = np.asarray(high, dtype=np.float64).reshape(-1)[:n]
        if low.shape != (n,) or high.shape != (n,):
            return None
        finite = np.isfinite(low) & np.isfinite(high)
        mid = np.where(finite, 0.5 * (low + high), 0.0)
        half = np.where(finite, 0.5 * (high - low), np.inf)
        return mid - self.restart_fraction * half, mid + self.restart_fraction * half

    def _collect_gym(self, n_steps: int, centre: FloatArray, sigma: FloatArray, low: FloatArray,
                     high: FloatArray) -> None:
        env = self.env
        box = self._restart_box()
        ro = self._rollout
        taken = 0
        while taken < n_steps:
            if ro is None:
                first = not self.num_timesteps and not self._data and self.seed is not None
                obs, _ = env.reset(seed=self.seed if first else None)
                ro = {"x": self._state(obs), "len": 0}
            # the input as the env receives it (its dtype), so the regression sees exactly what was applied
            u = np.clip(centre + sigma * self.rng.standard_normal(self.action_dim), low, high)
            u = u.astype(env.action_space.dtype).astype(np.float64)
            obs, _, terminated, truncated, _ = env.step(u.astype(env.action_space.dtype))
            taken += 1
            self.num_timesteps += 1
            x_next = self._state(obs)
            if not terminated and np.all(np.isfinite(x_next)):
                self._data.append(np.concatenate([ro["x"], u, x_next]))
            ro["x"], ro["len"] = x_next, ro["len"] + 1
            if (terminated or truncated or (self.rollout_length is not None and ro["len"] >= self.rollout_length)
                    or (box is not None and _outside(x_next, box))):
                ro = None
        self._rollout = ro

    def _collect_vec(self, n_steps: int, centre: FloatArray, sigma: FloatArray, low: FloatArray,
                     high: FloatArray) -> None:
        venv = self.env
        n_envs = int(venv.num_envs)
        box = self._restart_box()
        ro = self._rollout
        if ro is None:
            if self.seed is not None and not self.num_timesteps:
                venv.seed(self.seed)
            ro = {"x": self._state(venv.reset()), "len": np.zeros(n_envs, dtype=np.int64)}
        taken = 0
        while taken < n_steps:
            u = np.clip(centre + sigma * self.rng.standard_normal((n_envs, self.action_dim)), low, high)
            u = u.astype(venv.action_space.dtype).astype(np.float64)
            obs, _, dones, infos = venv.step(u.astype(venv.action_space.dtype))
            taken += n_envs
            self.num_timesteps += n_envs
            obs = self._state(obs).copy()
            ro["len"] += 1
            for i in range(n_envs):
                x_next = obs[i]
                keep = True
                if dones[i]:
                    terminal = infos[i].get("terminal_observation")
                    truncated = bool(infos[i].get("TimeLimit.truncated", False))
                    keep = terminal is not None and truncated
                    x_next = self._state(terminal) if terminal is not None else x_next
                if keep and np.all(np.isfinite(x_next)):
                    self._data.append(np.concatenate([ro["x"][i], u[i], x_next]))
                if dones[i]:
                    ro["len"][i] = 0
                elif ((self.rollout_length is not None and ro["len"][i] >= self.rollout_length)
                      or (box is not None and _outside(obs[i], box))):
                    reset = venv.env_method("reset", indices=[i])[0]
                    obs[i] = self._state(reset[0] if isinstance(reset, tuple) else reset)
                    ro["len"][i] = 0
            ro["x"] = obs
        self._rollout = ro

    # ------------------------------------------------------------------ fit + solve
    def _fit(self) -> tuple[bool, str]:
        """Fit the model to all data and build the estimated problem; ``(ok, message)``."""
        n, m = self.observation_dim, self.action_dim
        D = np.asarray(self._data).reshape(-1, 2 * n + m)
        p = n + m + int(self.fit_offset)
        if D.shape[0] == 0:
            A, B, c, S, rank = np.zeros((n, n)), np.zeros((n, m)), np.zeros(n), np.zeros((n, n)), 0
        else:
            A, B, c, S, rank = least_squares_model(D[:, :n], D[:, n:n + m], D[:, n + m:],
                                                   fit_offset=self.fit_offset)
        self.A_hat, self.B_hat, self.c_hat, self.noise_cov_hat = A, B, c, S
        self.samples_used = int(D.shape[0])
        ok, message = True, "stabilisable"
        if rank < p:
            ok, message = False, (f"not identifiable: the {D.shape[0]} transitions determine only {rank} of the "
                                  f"{p} regressors [x, u{', 1' if self.fit_offset else ''}]")
        else:
            try:
                check_stabilisable(A, B, argument="A_hat, B_hat")
            except NotStabilisableError as exc:
                ok, message = False, f"the estimate is not stabilisable: {exc}"
        self.stabilisable = ok
        self.fit_history.append({"samples": self.samples_used, "timesteps": int(self.num_timesteps),
                                 "rank": rank, "stabilisable": ok, "message": message})
        line = (f"CE fit: {self.samples_used} transitions ({self.num_timesteps} env steps), rank {rank}/{p}, "
                f"{message}")
        logger.info(line)
        if self.verbose:
            print(line)
        return ok, message

    def _estimated_problem(self) -> LQProblem:
        """The estimate's dynamics with the task's KNOWN cost, horizon and initial distribution."""
        p = self.problem
        T = p.horizon
        assert self.A_hat is not None and self.B_hat is not None and self.c_hat is not None
        assert self.noise_cov_hat is not None
        if _cost_time_invariant(p):
            cost: dict[str, Any] = {"Q": p.Q[0], "P": p.P[0], "R": p.R[0], "gx": p.gx[0], "gu": p.gu[0],
                                    "const": p.const[0]}
        else:
            cost = {"Q": p.Q, "P": p.P, "R": p.R, "gx": p.gx, "gu": p.gu, "const": p.const}
        return LQProblem.create(
            self.A_hat, self.B_hat, cost.pop("Q"), cost.pop("R"), horizon=T, offset=self.c_hat,
            noise_cov=self.noise_cov_hat, Qf=p.Qf, gf=p.gf, constf=float(p.constf), x0_mean=p.x0_mean,
            x0_cov=p.x0_cov, cost_form="half", **cost,
        )

    def _solve(self) -> None:
        est = self._estimated_problem()
        self.estimated_problem = est
        if self.infinite_horizon:
            if not self.stabilisable:
                check_stabilisable(est.A[0], est.B[0], argument="A_hat, B_hat")  # raises, naming the mode
                raise InvalidArgumentError(
                    "total_timesteps", f"the estimate is not identifiable from {self.samples_used} transitions; "
                    "an infinite-horizon solve needs a stabilisable estimate (give learn() a larger budget)")
            sol = stationary_lqr(est, method="doubling")
            K, k = np.asarray(sol.K), np.asarray(sol.k)
        else:
            fin = solve_lqr(est)
            K, k = np.asarray(fin.K), np.asarray(fin.k)
        LinearFeedbackAgent.__init__(self, K, k, problem=self.problem, observe_time=self.observe_time,
                                     action_dtype=self.action_dtype, extra_features=self.extra_features)

    def learn(
        self,
        total_timesteps: int,
        callback: Any = None,
        log_interval: int | None = None,
        tb_log_name: str = "CE",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> CertaintyEquivalentAgent:
        """Excite, fit, solve (module docstring) with at most ``total_timesteps`` env steps; returns ``self``.

        Parameters
        ----------
        total_timesteps
            Budget of env steps. All are used unless ``initial_timesteps`` is smaller (then: that many,
            doubled while the estimate is not stabilisable).
        callback
            An SB3 callback (or list of them), called at the start (untrained policy), after every
            ``fit_every`` steps' fit (if set), once after the final fit, and at the end — there are no
            gradient steps in between.
        log_interval, tb_log_name, progress_bar
            Accepted for SB3 compatibility; unused.
        reset_num_timesteps
            ``True``: discard earlier data and start counting from 0; ``False``: keep the data and add
            ``total_timesteps`` more steps of budget.

        Warns
        -----
        NotStabilisableEstimateWarning
            Whenever a fit is not stabilisable / identifiable (and again if the budget ends that way).

        Raises
        ------
        NotStabilisableError
            With ``infinite_horizon=True``, if the final estimate is not stabilisable.
        """
        del log_interval, tb_log_name, progress_bar
        budget = as_int("total_timesteps", total_timesteps, minimum=1)
        if reset_num_timesteps:
            self._data, self.num_timesteps, self.fit_history, self._rollout = [], 0, [], None
        start = self.num_timesteps
        end = start + budget
        cb = _init_callback(callback, self)
        if cb is not None:
            cb.on_training_start(locals(), globals())
        target = min(budget, self.initial_timesteps or budget)
        if self.fit_every is not None:
            self._fit_along(start + target, cb)
        while True:
            self._collect(start + target - self.num_timesteps)
            ok, message = self._fit()
            if ok:
                break
            if self.num_timesteps >= end:
                warnings.warn(
                    f"certainty equivalence: {message} — budget of {budget} steps exhausted "
                    f"({self.samples_used} transitions); "
                    + ("solving the finite-horizon LQR of the estimate anyway (valid without stabilisability)"
                       if not self.infinite_horizon else "the infinite-horizon solve is impossible"),
                    NotStabilisableEstimateWarning, stacklevel=2)
                break
            new_target = min(2 * target, budget)
            warnings.warn(
                f"certainty equivalence: {message} — collecting more data ({target} -> {new_target} steps)",
                NotStabilisableEstimateWarning, stacklevel=2)
            target = new_target
        self._solve()
        if cb is not None:
            cb.update_locals(locals())
            cb.on_step()
            cb.on_training_end()
        return self

    def _fit_along(self, until: int, cb: Any) -> None:
        """Collect towards ``until`` env steps, fitting + solving every ``fit_every`` steps (learning curve).

        Collection continues the same rollouts and random stream, so the data equal one-shot collection's.
        """
        assert self.fit_every is not None
        while self.num_timesteps + self.fit_every < until:
            self._collect(self.fit_every)
            ok, _ = self._fit()
            if ok or not self.infinite_horizon:  # as at the end of learn(): a finite-horizon solve needs no
                self._solve()                    # stabilisability (a fresh agent with this budget does the same)
            if cb is not None:
                cb.update_locals(locals())
                cb.on_step()

    # ------------------------------------------------------------------ save / load
    def save(  # type: ignore[override]  # SB3's save also takes file objects (returns None then)
        self, path: io.PathLike | Any, exclude: Any = None, include: Any = None
    ) -> Path | None:
        """Write ONE ``.npz`` (arrays + JSON header, no pickle; see :meth:`BaseAgent.save`).

        ``path`` may also be a binary file object (as SB3's ``save`` allows; then ``None`` is returned).
        ``exclude``/``include`` are accepted for SB3 compatibility and ignored: nothing here is unpicklable.
        """
        del exclude, include
        if hasattr(path, "write"):
            with tempfile.TemporaryDirectory() as tmp:
                written = super().save(os.path.join(tmp, "agent.npz"))
                path.write(written.read_bytes())
            return None
        return super().save(path)

    def _state_arrays(self) -> dict[str, NDArray[Any]]:
        arrays = super()._state_arrays()
        if self.A_hat is not None:
            assert self.B_hat is not None and self.c_hat is not None and self.noise_cov_hat is not None
            arrays.update(A_hat=self.A_hat, B_hat=self.B_hat, c_hat=self.c_hat, noise_cov_hat=self.noise_cov_hat)
        return arrays

    def _state_metadata(self) -> dict[str, Any]:
        meta = super()._state_metadata()
        meta.update(
            fitted=self.A_hat is not None, exploration_std=self.exploration_std,
            rollout_length=self.rollout_length, restart_fraction=self.restart_fraction,
            initial_timesteps=self.initial_timesteps, fit_every=self.fit_every,
            fit_offset=self.fit_offset, infinite_horizon=self.infinite_horizon, seed=self.seed,
            num_timesteps=int(self.num_timesteps), samples_used=int(self.samples_used),
            stabilisable=self.stabilisable, fit_history=self.fit_history,
        )
        return meta

    @classmethod
    def _from_state(
        cls, arrays: dict[str, NDArray[Any]], metadata: dict[str, Any], **common: Any
    ) -> CertaintyEquivalentAgent:
        problem = cls._load_problem(arrays, metadata)
        if problem is None:
            raise InvalidArgumentError("metadata", "a CertaintyEquivalentAgent file must hold its problem")
        fitted = _meta(metadata, "fitted", bool)
        est = ("A_hat", "B_hat", "c_hat", "noise_cov_hat")
        cls._check_keys(arrays, ("K", "k", *est) if fitted else ("K", "k"), True)
        agent = CertaintyEquivalentAgent(
            problem=problem,
            exploration_std=_meta(metadata, "exploration_std", (float, int)),
            rollout_length=_meta(metadata, "rollout_length", (int, type(None))),
            restart_fraction=(_meta(metadata, "restart_fraction", (float, int, type(None)))
                              if "restart_fraction" in metadata else None),
            initial_timesteps=_meta(metadata, "initial_timesteps", (int, type(None))),
            fit_every=_meta(metadata, "fit_every", (int, type(None))) if "fit_every" in metadata else None,
            fit_offset=_meta(metadata, "fit_offset", bool),
            infinite_horizon=_meta(metadata, "infinite_horizon", bool),
            seed=_meta(metadata, "seed", (int, type(None))),
            **common,
        )
        agent.__class__ = cls  # the saved (sub)class, without its SB3-style constructor
        agent.num_timesteps = _meta(metadata, "num_timesteps", int)
        agent.samples_used = _meta(metadata, "samples_used", int)
        agent.stabilisable = _meta(metadata, "stabilisable", (bool, type(None)))
        history = _meta(metadata, "fit_history", list)
        agent.fit_history = [dict(h) for h in history if isinstance(h, dict)]
        if fitted:
            n, m = problem.n, problem.m
            shapes = {"A_hat": (n, n), "B_hat": (n, m), "c_hat": (n,), "noise_cov_hat": (n, n)}
            for name, shape in shapes.items():
                if arrays[name].shape != shape:
                    raise InvalidArgumentError(name, f"expected shape {shape}, got {arrays[name].shape}")
            agent.A_hat, agent.B_hat = arrays["A_hat"], arrays["B_hat"]
            agent.c_hat, agent.noise_cov_hat = arrays["c_hat"], arrays["noise_cov_hat"]
            agent.estimated_problem = agent._estimated_problem()
        if arrays["K"].shape != agent.K.shape or arrays["k"].shape != agent.k.shape:
            raise InvalidArgumentError("K", f"saved gains of shape {arrays['K'].shape} do not fit the problem "
                                            f"(expected {agent.K.shape})")
        LinearFeedbackAgent.__init__(agent, arrays["K"], arrays["k"], problem=problem, **common)
        return agent

    def __repr__(self) -> str:
        kind = "stationary" if self.infinite_horizon else f"T={self.horizon}"
        state = "unfitted" if self.A_hat is None else f"{self.samples_used} samples"
        return f"{type(self).__name__}(n={self.observation_dim}, m={self.action_dim}, {kind}, {state})"


class CertaintyEquivalentModel(CertaintyEquivalentAgent):
    """:class:`CertaintyEquivalentAgent` with stable-baselines3's constructor ``(policy, env, ...)``.

    What ``lqr-gym compare --algos ce`` / ``train_model`` build (``ALGORITHMS["ce"]``): ``policy`` (the zoo
    entry's ``policy``) must be ``"LinearPolicy"`` — the CE policy is linear-affine feedback — and
    ``tensorboard_log`` is accepted and ignored. Every other argument is the agent's.
    """

    def __init__(
        self,
        policy: str,
        env: Any,
        *,
        exploration_std: float = DEFAULT_EXPLORATION_STD,
        rollout_length: int | None = DEFAULT_ROLLOUT_LENGTH,
        restart_fraction: float | None = DEFAULT_RESTART_FRACTION,
        initial_timesteps: int | None = None,
        fit_every: int | None = None,
        fit_offset: bool | None = None,
        infinite_horizon: bool = False,
        seed: int | None = None,
        verbose: int = 0,
        tensorboard_log: str | None = None,
    ) -> None:
        del tensorboard_log
        if policy != "LinearPolicy":
            raise InvalidArgumentError("policy", f"the certainty-equivalent agent's policy is 'LinearPolicy' "
                                                 f"(linear-affine feedback), got {policy!r}")
        super().__init__(env, exploration_std=exploration_std, rollout_length=rollout_length,
                         restart_fraction=restart_fraction,
                         initial_timesteps=initial_timesteps, fit_every=fit_every, fit_offset=fit_offset,
                         infinite_horizon=infinite_horizon, seed=seed, verbose=verbose)


def _outside(x: FloatArray, box: tuple[FloatArray, FloatArray]) -> bool:
    """Whether the state ``x`` is outside ``box = (lo, hi)`` (the restart box)."""
    return bool(np.any(x < box[0]) or np.any(x > box[1]))


def _cost_time_invariant(p: LQProblem) -> bool:
    return p.constant_in_time("Q", "P", "R", "gx", "gu", "const")


def _init_callback(callback: Any, model: CertaintyEquivalentAgent) -> Any:
    """SB3's callback conversion (a list becomes a ``CallbackList``), initialised on ``model``."""
    if callback is None:
        return None
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    if isinstance(callback, list):
        callback = CallbackList(callback)
    if not isinstance(callback, BaseCallback):
        raise ArgumentTypeError("callback", f"expected an SB3 BaseCallback or a list, got {type(callback).__name__}")
    callback.init_callback(model)  # type: ignore[arg-type]  # the SB3 model surface callbacks use
    return callback
