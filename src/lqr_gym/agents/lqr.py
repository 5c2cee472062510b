"""The exact LQR agent: the finite-horizon optimum of an LQ task, or its stationary (DARE) policy.

>>> import gymnasium as gym, lqr_gym
>>> from lqr_gym.agents import LQRAgent
>>> env = gym.make("lqr_gym/LinearPendulum-v0")          # doctest: +SKIP
>>> agent = LQRAgent.from_env(env)                       # doctest: +SKIP
>>> agent.expected_cost()                                # J*: analytic, nothing simulated   # doctest: +SKIP
>>> from stable_baselines3.common.evaluation import evaluate_policy
>>> evaluate_policy(agent, env, n_eval_episodes=100)      # ≈ −J*   # doctest: +SKIP

All gains and values come from :mod:`lqr_gym.solvers` (the one backward pass); this module only wires
them to the agent interface of :mod:`lqr_gym.agents.base`.
"""

from __future__ import annotations

from typing import Any, get_args

import numpy as np
from numpy.typing import DTypeLike, NDArray

from lqr_gym.agents.base import LinearFeedbackAgent, _meta, read_env
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError, SolverError
from lqr_gym.problems import LQProblem
from lqr_gym.solvers import (
    DareMethod,
    LQSolution,
    StationaryLQR,
    check_stabilisable,
    evaluate_linear_policy,
    expected_cost,
    solve_lqr,
    stationary_lqr,
)

__all__ = ["DEFAULT_DARE_METHOD", "LQRAgent"]

FloatArray = NDArray[np.float64]
_METHODS: tuple[str, ...] = get_args(DareMethod)
DEFAULT_DARE_METHOD = "doubling"
"""DARE solver used by ``LQRAgent(..., infinite_horizon=True)`` unless ``method`` is given."""


def _require_stabilising(problem: LQProblem, solution: StationaryLQR) -> None:
    """The stationary policy must make ``A + BK`` Schur stable; otherwise say why (PBH names the mode).

    A guard on the agent's contract whatever the DARE method returns: an unstabilisable system raises
    :class:`~lqr_gym.errors.NotStabilisableError` from :func:`lqr_gym.solvers.check_stabilisable`.
    """
    A, B = problem.A[0], problem.B[0]
    rho = float(np.max(np.abs(np.linalg.eigvals(A + B @ solution.K))))
    if rho < 1.0:
        return
    check_stabilisable(A, B)
    raise SolverError(
        f"the DARE solver (method={solution.method!r}) returned a gain with spectral radius ρ(A+BK)={rho:.6g} >= 1 "
        "although (A, B) is stabilisable; try another method"
    )


def _linearised_env_problem(env: Any, base: Any) -> LQProblem | None:
    """The LQ expansion of a nonlinear env's ``(model, cost)`` at the cost's goal, in the env's observations.

    :func:`lqr_gym.optimizers.linearized_problem` gives the expansion in states ``x``; when the env observes
    ``z = φ(x)`` (``env.unwrapped.observation_map``, e.g. ``[cos θ, sin θ, θ̇]``) it is lifted to ``z`` with
    :meth:`lqr_gym.observations.AngleObservation.lift_problem` (first order in ``φ`` at the goal), so the
    agent's linear law reads the observations as they are. The lifted problem has the same optimal cost and,
    on the balance tasks (goal upright), the gains ``K_z = K E``: ``u = K_θ sin θ + K_θ̇ θ̇ (+ cart terms)``.
    Returns ``None`` if the env has no model/cost.
    """
    from lqr_gym.agents.base import env_attribute
    from lqr_gym.costs import Cost
    from lqr_gym.dynamics.base import DynamicsModel
    from lqr_gym.observations import AngleObservation
    from lqr_gym.optimizers import linearized_problem

    if env_attribute(env, "reference", base) is not None:
        # a tracking task's cost follows a reference in time: one expansion at the goal would be wrong
        raise InvalidArgumentError(
            "env", "is a tracking task (env.unwrapped.reference): its cost follows the reference in time, so "
            "an LQR at one point is not its baseline; use lqr_gym.agents.TrackingLQRAgent.from_env(env)"
        )
    model, cost = env_attribute(env, "model", base), env_attribute(env, "cost", base)
    horizon = env_attribute(env, "horizon", base)
    if not isinstance(model, DynamicsModel) or not isinstance(cost, Cost) or horizon is None:
        return None
    problem = linearized_problem(model, cost, int(horizon), x0_mean=env_attribute(env, "x0_mean", base),
                                 x0_cov=env_attribute(env, "x0_cov", base))
    obs_map = env_attribute(env, "observation_map", base)
    if obs_map is None:
        return problem
    if not isinstance(obs_map, AngleObservation) or obs_map.n != model.n:
        raise InvalidArgumentError("env", f"has an observation_map {obs_map!r} that is not for its n={model.n} states")
    goal = getattr(cost, "x_goal", None)
    x_bar = np.zeros(model.n) if goal is None else np.asarray(goal, dtype=np.float64)
    return obs_map.lift_problem(problem, x_bar)


class LQRAgent(LinearFeedbackAgent):
    """Optimal linear(-affine) feedback for an :class:`~lqr_gym.problems.LQProblem`.

    * ``infinite_horizon=False`` (default): the exact finite-horizon optimum, time-varying
      ``u_t = K_t x_t + k_t`` from :func:`lqr_gym.solvers.solve_lqr` — the regulator recursion (2.2.11), with
      the LTV (2.3.4), affine (2.3.7), stochastic (2.5.8) and cross-term/linear-term generalisation
      (2.7.15)–(2.7.24) of the appendix. Its :meth:`expected_cost` is the optimum ``J*`` of the task.
    * ``infinite_horizon=True``: the stationary policy ``u = K x + k`` of the DARE (2.2.15)
      (:func:`lqr_gym.solvers.stationary_lqr`); raises :class:`~lqr_gym.errors.NotStabilisableError` for a
      system that is not stabilisable (e.g. ``BrokenMotorPendulums-v0``). Its :meth:`expected_cost` is the
      exact cost of *that* policy over the task's finite horizon (≥ ``J*``).

    Parameters
    ----------
    problem
        The task's problem (``env.unwrapped.problem``).
    infinite_horizon
        Use the stationary DARE policy instead of the finite-horizon optimum.
    method
        DARE solver for ``infinite_horizon=True``: any :data:`lqr_gym.solvers.DareMethod`, default
        ``"doubling"`` (:data:`DEFAULT_DARE_METHOD`: quadratically convergent and accurate on the badly scaled
        pendulum weights, where the unbalanced Schur solve loses digits). ``method`` records the one used.
    observe_time, action_dtype, extra_features
        See :class:`~lqr_gym.agents.base.BaseAgent`; :meth:`from_env` reads them from the env.

    Attributes
    ----------
    solution
        :class:`~lqr_gym.solvers.LQSolution` (finite horizon) or :class:`~lqr_gym.solvers.StationaryLQR`.
    problem
        The problem solved.
    """

    def __init__(
        self,
        problem: LQProblem,
        *,
        infinite_horizon: bool = False,
        method: DareMethod | None = None,
        observe_time: bool = False,
        action_dtype: DTypeLike = np.float64,
        extra_features: int | None = None,
    ) -> None:
        if not isinstance(problem, LQProblem):
            raise ArgumentTypeError("problem", f"expected an LQProblem, got {type(problem).__name__}")
        if not isinstance(infinite_horizon, (bool, np.bool_)):
            raise ArgumentTypeError("infinite_horizon", f"expected a bool, got {infinite_horizon!r}")
        self.infinite_horizon = bool(infinite_horizon)
        if method is not None and method not in _METHODS:
            raise InvalidArgumentError(
                "method", f"must be one of {', '.join(map(repr, _METHODS))}, got {method!r}"
            )
        if not self.infinite_horizon and method is not None:
            raise InvalidArgumentError(
                "method", "selects the DARE solver; it only applies with infinite_horizon=True"
            )
        self.solution: LQSolution | StationaryLQR
        self.method: str | None = None
        if self.infinite_horizon:
            self.method = DEFAULT_DARE_METHOD if method is None else method
            self.solution = stationary_lqr(problem, method=self.method)  # type: ignore[arg-type]
            _require_stabilising(problem, self.solution)
        else:
            self.solution = solve_lqr(problem)
        super().__init__(self.solution.K, self.solution.k, problem=problem, observe_time=observe_time,
                         action_dtype=action_dtype, extra_features=extra_features)
        self.problem: LQProblem = problem
        sol = self.solution
        self._policy_value: LQSolution | None = sol if isinstance(sol, LQSolution) else None

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_problem(
        cls,
        problem: LQProblem,
        *,
        infinite_horizon: bool = False,
        method: DareMethod | None = None,
        observe_time: bool = False,
        action_dtype: DTypeLike = np.float64,
        extra_features: int | None = None,
    ) -> LQRAgent:
        """Build from a problem (same parameters as the constructor)."""
        return cls(problem, infinite_horizon=infinite_horizon, method=method, observe_time=observe_time,
                   action_dtype=action_dtype, extra_features=extra_features)

    @classmethod
    def from_env(
        cls, env: Any, *, infinite_horizon: bool = False, method: DareMethod | None = None
    ) -> LQRAgent:
        """Build from ``env.unwrapped.problem`` (an env, a wrapped env, a vector env or an SB3 ``VecEnv``).

        ``observe_time``, ``extra_features`` and the action dtype are read from the env, so ``predict`` accepts
        its observations as they are.

        Raises
        ------
        InvalidArgumentError
            If the env has no LQ problem (e.g. a nonlinear task).
        NotStabilisableError
            With ``infinite_horizon=True`` on a system that is not stabilisable.
        """
        info = read_env(env)
        problem = info.problem
        if not isinstance(problem, LQProblem):
            problem = _linearised_env_problem(env, info.unwrapped)
        if not isinstance(problem, LQProblem):
            raise InvalidArgumentError(
                "env", "has no LQ problem (env.unwrapped.problem) and no model/cost to linearise; LQRAgent "
                "needs a linear-quadratic task or a nonlinear one near its goal (e.g. PendulumBalance-v0)"
            )
        return cls(problem, infinite_horizon=infinite_horizon, method=method, **info.agent_kwargs)

    # ------------------------------------------------------------------ analytic quantities
    @property
    def V0(self) -> FloatArray:
        """Value matrix at ``t = 0`` in the package's half form, ``J_0(x) = ½xᵀV_0x + G_0ᵀx + W_0`` (2.7.2).

        Finite horizon: ``V_0`` of the backward recursion (2.2.11); stationary: the DARE solution ``V`` of
        (2.2.15). (The chapter-2.2 convention ``J = xᵀVx`` has half of this matrix.)
        """
        if isinstance(self.solution, LQSolution):
            return np.asarray(self.solution.V[0])
        return np.asarray(self.solution.V)

    @property
    def policy_solution(self) -> LQSolution:
        """Exact value of this agent's policy over the problem's horizon (= :attr:`solution` if finite)."""
        if self._policy_value is None:
            self._policy_value = evaluate_linear_policy(self.problem, self.K, self.k)
        return self._policy_value

    def closed_loop_eigenvalues(self, t: int = 0) -> NDArray[np.complex128]:
        """Eigenvalues of ``A_t + B_t K_t`` (the stationary ``A + BK`` for the DARE policy)."""
        K, _ = self.gain(t)
        ti = 0 if self.horizon is None else int(t)
        return np.asarray(np.linalg.eigvals(self.problem.A[ti] + self.problem.B[ti] @ K))

    @property
    def spectral_radius(self) -> float:
        """``max |λ(A + BK)|`` at ``t = 0``; ``< 1`` for the stabilising DARE policy."""
        return float(np.max(np.abs(self.closed_loop_eigenvalues(0))))

    def expected_cost(self, problem: LQProblem | None = None) -> float:
        """Analytic expected total cost of the task's evaluation protocol (finite ``T``, x0 distribution).

        Finite-horizon agent: ``solvers.expected_cost(problem, solve_lqr(problem))`` = ``J*``,
        ``E[½x₀ᵀV₀x₀ + G₀ᵀx₀ + W₀]`` with the trace terms of (2.5.7)/(2.5.8). Stationary agent:
        ``solvers.expected_cost(problem, evaluate_linear_policy(problem, K, k))`` — the exact cost of the DARE
        policy over the same finite horizon (value of a fixed policy, (2.7.15)–(2.7.17)). Not simulated.
        ``problem`` defaults to the agent's own; another problem evaluates these gains on it.
        """
        if problem is None or problem is self.problem:
            return expected_cost(self.problem, self.policy_solution)
        return super().expected_cost(problem)

    # ------------------------------------------------------------------ save / load
    def _state_metadata(self) -> dict[str, Any]:
        meta = super()._state_metadata()
        meta.update(infinite_horizon=self.infinite_horizon, method=self.method)
        return meta

    @classmethod
    def _from_state(
        cls, arrays: dict[str, NDArray[Any]], metadata: dict[str, Any], **common: Any
    ) -> LQRAgent:
        problem = cls._load_problem(arrays, metadata)
        if problem is None:
            raise InvalidArgumentError("metadata", "an LQRAgent file must hold its problem")
        cls._check_keys(arrays, ("K", "k"), True)
        infinite = _meta(metadata, "infinite_horizon", bool)
        method = _meta(metadata, "method", (str, type(None)))
        agent = cls(problem, infinite_horizon=infinite, method=method, **common)
        # The gains are re-derived from the saved problem; the saved ones must agree (corruption check).
        for name, saved, fresh in (("K", arrays["K"], agent.K), ("k", arrays["k"], agent.k)):
            if saved.shape != fresh.shape:
                raise InvalidArgumentError(
                    name, f"saved shape {saved.shape} does not match the problem's {fresh.shape}"
                )
            scale = max(1.0, float(np.max(np.abs(fresh), initial=0.0)))
            if not np.allclose(saved, fresh, rtol=1e-8, atol=1e-10 * scale):
                raise InvalidArgumentError(name, "the saved gains do not match the saved problem's solution")
        return agent

    def __repr__(self) -> str:
        kind = f"stationary ({self.method})" if self.infinite_horizon else f"finite horizon T={self.horizon}"
        return f"LQRAgent(n={self.observation_dim}, m={self.action_dim}, {kind})"
