r"""iLQR and DDP agents (notes §2.4, §2.5) for every task with a model, behind SB3's ``predict`` interface.

>>> import gymnasium as gym, lqr_gym
>>> from lqr_gym.agents.ilqr import ILQRAgent
>>> env = gym.make("lqr_gym/PendulumSwingUp-v0")          # doctest: +SKIP
>>> agent = ILQRAgent.from_env(env)                        # plans from env.unwrapped.x0_mean   # doctest: +SKIP
>>> agent.plan_cost()                                      # the nominal plan's (locally optimal) cost  # doctest: +SKIP
>>> from stable_baselines3.common.evaluation import evaluate_policy
>>> evaluate_policy(agent, env, n_eval_episodes=10)         # doctest: +SKIP
>>> ILQRAgent.from_env(gym.make("lqr_gym/LinearPendulum-v0")).expected_cost()   # J*, exact  # doctest: +SKIP

Policy
------
At each episode start (``t = 0``, i.e. where ``episode_start`` is true or ``state`` is ``None``) the agent
plans from the *observed* state with :func:`lqr_gym.optimizers.ilqr` (warm-started from the nominal plan it
computed at construction from the env's ``x0_mean``; that one uses the multi-start strategy of
:func:`lqr_gym.optimizers.solve_multistart`) and then acts in closed loop::

    u_t = clip(ū_t + k_t + K_t (x_t − x̄_t), −bound, bound)

with the angle coordinates of ``x_t − x̄_t`` wrapped to ``(−π, π]`` (the env wraps ``θ``, the plan does
not). ``x_t`` is the state the agent reads off the observation with the task's
:class:`~lqr_gym.observations.AngleObservation` (``env.unwrapped.observation_map``: the nonlinear tasks
observe each angle as ``(cos θ, sin θ)``, and ``θ = atan2(sin θ, cos θ)``); the map is saved with the
agent, so a loaded agent reads the same observations without the env. Each env of a batch has its own
plan, keyed by its index in the batch and replaced when that env starts a new episode. With ``mpc=True``
the agent replans in a receding (shrinking) horizon every ``replan_every`` steps from the observed state
over the rest of the episode, warm-started from the shifted previous plan — the closed loop then corrects
for disturbances and model error that the fixed feedback law ``K_t`` only treats to first order.

Costs
-----
``plan_cost()`` is the cost of the nominal plan from ``x0_mean``: on a nonlinear task a *local* optimum of a
non-convex problem (not an exact optimum like LQR's), and not the expected cost of the evaluation protocol
(on the balance tasks the plan from the upright start costs 0; Monte Carlo gives ≈ 0.05).
``expected_cost()`` is the exact expected cost of the evaluation protocol, and exists only where it can be
computed: on the linear tasks (``J*``; the agent is built from ``env.unwrapped.problem`` through
:func:`lqr_gym.optimizers.lq_model_and_cost`, and its law reproduces ``solve_lqr``'s gains). On a nonlinear task it
raises :class:`~lqr_gym.errors.InvalidArgumentError`: estimate the cost by Monte Carlo.

``LQRAgent.from_env`` on the balance tasks uses :func:`lqr_gym.optimizers.linearized_problem` (the LQ
approximation at the upright equilibrium); this module's agents work on any task with a model and a cost.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from lqr_gym.agents import io
from lqr_gym.agents.base import BaseAgent, IntArray, LinearFeedbackAgent, _meta, env_attribute, read_env
from lqr_gym.costs import Cost, LQCost, QuadraticCost
from lqr_gym.dynamics.base import DynamicsModel, wrap_angle
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError, ModelSerializationError
from lqr_gym.observations import AngleObservation
from lqr_gym.optimizers import (
    ILQROptions,
    ILQRResult,
    ilqr,
    lq_model_and_cost,
    policy_rollout,
    solve_multistart,
)
from lqr_gym.problems import LQProblem
from lqr_gym.validation import as_finite_array, as_int, control_bounds

__all__ = ["DDPAgent", "ILQRAgent", "Plan"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Plan:
    """One env's current plan: nominal ``X (H+1, n)``, ``U (H, m)`` and gains for global times ``t0 .. t0+H-1``."""

    t0: int
    X: FloatArray
    U: FloatArray
    K: FloatArray
    k: FloatArray
    cost: float

    @classmethod
    def from_result(cls, result: ILQRResult, t0: int) -> Plan:
        """The plan of an :func:`~lqr_gym.optimizers.ilqr` solve started at time ``t0``."""
        return cls(t0, result.X, result.U, result.K, result.k, result.cost)


# --------------------------------------------------------------------------- (de)serialising models/costs
def _model_to_json(model: DynamicsModel | None) -> dict[str, Any] | None:
    """The model's own record (:meth:`~lqr_gym.dynamics.base.DynamicsModel.to_json`); raises, never drops."""
    return None if model is None else model.to_json()


def _model_from_json(spec: Any) -> DynamicsModel | None:
    """The model an agent file records, through the registry of model classes (nothing is imported)."""
    return None if spec is None else DynamicsModel.from_json(spec)


def _cost_arrays(cost: Cost | None) -> dict[str, FloatArray]:
    if type(cost) is not QuadraticCost:
        return {}
    assert isinstance(cost, QuadraticCost)
    return {"cost.Q": np.array(cost.Q), "cost.R": np.array(cost.R), "cost.Qf": np.array(cost.Qf),
            "cost.x_goal": np.array(cost.x_goal)}


def _time_invariant_dynamics(problem: LQProblem) -> bool:
    """Whether ``A_t, B_t, c_t`` are constant in ``t`` (what :func:`lqr_gym.optimizers.lq_model_and_cost` needs)."""
    return problem.constant_in_time("A", "B", "c")


def _env_name(env: Any, base: Any) -> str:
    """The env's Gymnasium id (``lqr_gym/TimeVaryingPendulum-v0``) for messages, else its class name."""
    for obj in (env, base):
        env_id = getattr(getattr(obj, "spec", None), "id", None)
        if env_id:
            return str(env_id)
    return type(base if base is not None else env).__name__


# --------------------------------------------------------------------------- the agent
class ILQRAgent(BaseAgent):
    """Closed-loop iLQR policy (or receding-horizon iLQR with ``mpc=True``); see the module docstring.

    Parameters
    ----------
    model, cost
        The task's dynamics and cost (``env.unwrapped.model``, ``.cost``). ``None`` for a plan-only agent
        (e.g. loaded from a file with an unknown model): it then always follows the stored nominal plan.
    horizon
        Episode length ``T``.
    x0_mean
        Start of the nominal plan (default: ``plan``'s, else required).
    action_bound
        Symmetric control limit (scalar or ``(m,)``); ``None`` for none.
    angle_indices
        State coordinates that are angles (deviations from the plan are wrapped). Default: the cost's
        ``wrap``.
    mpc, replan_every, mpc_max_iter
        Receding-horizon replanning every ``replan_every`` steps with at most ``mpc_max_iter`` iterations
        per replan (warm-started from the shifted plan).
    replan_at_start
        Plan from the observed initial state at every episode start (default). ``False``: always use the
        nominal plan from ``x0_mean`` (its feedback ``K_t`` absorbs small initial offsets).
    plan
        A precomputed nominal plan (:class:`~lqr_gym.optimizers.ILQRResult`); default: solve with
        :func:`~lqr_gym.optimizers.solve_multistart` from ``x0_mean`` (for DDP: the portfolio is screened with
        iLQR, then DDP polishes the winner — from the portfolio's starts DDP's own path ends in a worse
        basin on the swing-up, 510.7 vs 406.0).
    options
        :class:`~lqr_gym.optimizers.ILQROptions` for every solve; ``solver_options`` override single fields.
    observation_map
        How observations encode the state (:class:`~lqr_gym.observations.AngleObservation`,
        ``env.unwrapped.observation_map``); default: the observation is the state.
    observe_time, action_dtype, extra_features
        See :class:`~lqr_gym.agents.base.BaseAgent`.
    problem
        An :class:`~lqr_gym.problems.LQProblem` (a linear task): with ``model = cost = None`` the agent plans
        on :func:`lqr_gym.optimizers.lq_model_and_cost` of it, and :meth:`expected_cost` is exact. Its dynamics
        must be time-invariant (a model's ``step(x, u)`` has no time argument); the cost may vary in time.
        On an LQ problem the nominal plan is one iLQR/DDP solve from zero controls (the problem is convex;
        no multi-start).
    """

    second_order: ClassVar[bool] = False

    def __init__(
        self,
        model: DynamicsModel | None,
        cost: Cost | None,
        horizon: int,
        *,
        x0_mean: ArrayLike | None = None,
        action_bound: ArrayLike | None = None,
        angle_indices: tuple[int, ...] | None = None,
        mpc: bool = False,
        replan_every: int = 1,
        mpc_max_iter: int = 20,
        replan_at_start: bool = True,
        plan: ILQRResult | None = None,
        options: ILQROptions | None = None,
        observation_map: AngleObservation | None = None,
        observe_time: bool = False,
        action_dtype: DTypeLike = np.float64,
        extra_features: int | None = None,
        problem: LQProblem | None = None,
        **solver_options: Any,
    ) -> None:
        if problem is not None:
            if not isinstance(problem, LQProblem):
                raise ArgumentTypeError("problem", f"expected an LQProblem, got {type(problem).__name__}")
            if model is None and cost is None:
                model, cost = lq_model_and_cost(problem)
            elif model is None or cost is None or (model.n, model.m) != (problem.n, problem.m):
                raise InvalidArgumentError(
                    "problem", "give the problem alone (the model and cost are built from it), or a model and "
                    f"cost of its (n, m) = ({problem.n}, {problem.m})"
                )
            if as_int("horizon", horizon, minimum=1) != problem.horizon:
                raise InvalidArgumentError("horizon", f"is {horizon} but the problem's horizon is {problem.horizon}")
        if (model is None) != (cost is None):
            raise InvalidArgumentError("model, cost", "give both the model and the cost, or neither")
        if model is not None and not isinstance(model, DynamicsModel):
            raise ArgumentTypeError("model", f"expected a DynamicsModel, got {type(model).__name__}")
        if cost is not None and not isinstance(cost, Cost):
            raise ArgumentTypeError("cost", f"expected a Cost, got {type(cost).__name__}")
        T = as_int("horizon", horizon, minimum=1)
        if model is None and plan is None:
            raise InvalidArgumentError("plan", "a plan-only agent (no model) needs a plan")
        n = model.n if model is not None else plan.X.shape[1]  # type: ignore[union-attr]
        m = model.m if model is not None else plan.U.shape[1]  # type: ignore[union-attr]
        if not isinstance(mpc, (bool, np.bool_)):
            raise ArgumentTypeError("mpc", f"expected a bool, got {mpc!r}")
        self.mpc = bool(mpc)
        self.replan_every = as_int("replan_every", replan_every, minimum=1)
        self.mpc_max_iter = as_int("mpc_max_iter", mpc_max_iter, minimum=1)
        self.replan_at_start = bool(replan_at_start)
        if model is None and self.mpc:
            raise InvalidArgumentError("mpc", "receding-horizon replanning needs the model and the cost")
        opts = options if options is not None else ILQROptions()
        if solver_options:
            unknown = set(solver_options) - {f.name for f in fields(ILQROptions)}
            if unknown:
                raise InvalidArgumentError("solver_options", f"unknown iLQR option(s): {sorted(unknown)}")
            opts = replace(opts, **solver_options)
        if self.second_order != opts.second_order:
            opts = replace(opts, second_order=self.second_order)
        self.options = opts
        if action_bound is None:
            self.lower, self.upper = None, None
        else:
            bound = as_finite_array("action_bound", action_bound, ndim=(0, 1))
            if np.any(bound < 0):
                raise InvalidArgumentError("action_bound", f"must be >= 0, got {bound}")
            self.lower, self.upper = control_bounds(-bound, bound, m)
        if angle_indices is None:
            angle_indices = tuple(getattr(cost, "wrap", ()))
        self.angle_indices = tuple(as_int("angle_indices", i, minimum=0) for i in angle_indices)
        if any(i >= n for i in self.angle_indices):
            raise InvalidArgumentError("angle_indices", f"must be < n={n}, got {self.angle_indices}")
        obs_map = AngleObservation.identity(n) if observation_map is None else observation_map
        if not isinstance(obs_map, AngleObservation):
            raise ArgumentTypeError("observation_map", f"expected an AngleObservation, got {type(obs_map).__name__}")
        if obs_map.n != n:
            raise InvalidArgumentError("observation_map", f"is for n={obs_map.n} states, the model has n={n}")
        self.observation_map = obs_map
        super().__init__(observation_dim=obs_map.obs_dim, action_dim=m, horizon=T, observe_time=observe_time,
                         action_dtype=action_dtype, extra_features=extra_features)
        self.model = model
        self.cost = cost
        if plan is None:
            if x0_mean is None:
                raise InvalidArgumentError("x0_mean", "needed to compute the nominal plan")
            x0 = as_finite_array("x0_mean", x0_mean, ndim=1)
            assert model is not None and cost is not None
            if isinstance(cost, LQCost):
                # An LQ problem is convex: one iLQR (or DDP) solve from zero controls is its exact optimum,
                # the LQ subproblem of the first iteration being the problem itself (solve_lqr's gains).
                plan = ilqr(model, cost, x0, horizon=T, lower=self.lower, upper=self.upper, options=opts)
            else:
                # The initial-guess portfolio is screened with iLQR (cheaper per iteration, and from the
                # portfolio it finds the better basin on the swing-up); DDP then polishes the winner.
                plan = solve_multistart(model, cost, x0, horizon=T, lower=self.lower, upper=self.upper,
                                        options=replace(opts, second_order=False),
                                        lower_bound=0.0 if isinstance(cost, QuadraticCost) else None)
                if opts.second_order:
                    start = plan.start
                    plan = replace(ilqr(model, cost, x0, plan.U, lower=self.lower, upper=self.upper,
                                        options=opts), start=start)
        if plan.U.shape != (T, m) or plan.X.shape != (T + 1, n):
            raise InvalidArgumentError(
                "plan", f"expected X ({T + 1}, {n}) and U ({T}, {m}), got {plan.X.shape} and {plan.U.shape}"
            )
        self.nominal: Plan = Plan.from_result(plan, 0)
        self.x0_mean = np.array(plan.X[0]) if x0_mean is None else as_finite_array("x0_mean", x0_mean, ndim=1)
        self.problem: LQProblem | None = problem
        self._plans: dict[int, Plan] = {}

    # ------------------------------------------------------------------ construction from an env
    @classmethod
    def from_env(
        cls,
        env: Any,
        *,
        mpc: bool = False,
        replan_every: int = 1,
        mpc_max_iter: int = 20,
        replan_at_start: bool | None = None,
        **solver_options: Any,
    ) -> ILQRAgent:
        """Build from ``env.unwrapped``: its ``model`` and ``cost`` (nonlinear task) or its ``problem`` (linear).

        * Nonlinear task: ``model``, ``cost``, ``horizon``, ``x0_mean``, ``action_bound``, the angle
          coordinates and the observation map; the nominal plan is :func:`~lqr_gym.optimizers.solve_multistart`'s.
        * Linear task (``env.unwrapped.problem``, in the env's own units; the observation is the state): the
          agent plans on :func:`lqr_gym.optimizers.lq_model_and_cost` of the problem. Its affine law
          ``u_t = K_t x_t + (ū_t + k_t − K_t x̄_t)`` is then ``solve_lqr``'s (to ~1e-12 relative) and
          :meth:`expected_cost` is the exact ``J*``. The law is global, so ``replan_at_start`` defaults to
          ``False`` here (replanning from the observed start gives the same law); no control bound is given to
          the solver (the env clips, as for :class:`~lqr_gym.agents.LQRAgent`, whose gains these are).

        Works through wrappers, Gymnasium vector envs and stable-baselines3 ``VecEnv`` (also
        ``SubprocVecEnv``: the attributes are fetched with ``get_attr``). ``solver_options`` are
        :class:`~lqr_gym.optimizers.ILQROptions` fields (``max_iter=...``, ``regularization="control"``, ...).

        Raises
        ------
        InvalidArgumentError
            If the env has neither a model and cost nor an LQ problem, or (named ``env``, with the task's id)
            if its LQ problem has time-varying dynamics (e.g. ``TimeVaryingPendulum-v0``): iLQR/DDP models are
            time-invariant; :class:`~lqr_gym.agents.LQRAgent` solves those tasks exactly.
        """
        info = read_env(env)
        base = info.unwrapped

        def attr(name: str) -> Any:
            return env_attribute(env, name, base)

        model, cost, horizon = attr("model"), attr("cost"), attr("horizon")
        common: dict[str, Any] = {"mpc": mpc, "replan_every": replan_every, "mpc_max_iter": mpc_max_iter,
                                  **info.agent_kwargs}
        if not isinstance(model, DynamicsModel) or not isinstance(cost, Cost) or horizon is None:
            problem = info.problem
            if not isinstance(problem, LQProblem):
                raise InvalidArgumentError(
                    "env", "has neither a dynamics model and cost (env.unwrapped.model, .cost, .horizon) nor an "
                    "LQ problem (env.unwrapped.problem): iLQR needs one of them"
                )
            if not _time_invariant_dynamics(problem):
                raise InvalidArgumentError(
                    "env", f"{_env_name(env, base)} has time-varying dynamics A_t, B_t, c_t; iLQR/DDP plan on a "
                    "time-invariant model x' = f(x, u), so they do not apply to it: use LQRAgent.from_env(env) "
                    "(solve_lqr handles time-varying dynamics exactly)"
                )
            return cls(None, None, problem.horizon, x0_mean=problem.x0_mean, problem=problem,
                       replan_at_start=False if replan_at_start is None else replan_at_start,
                       **common, **solver_options)
        angles = attr("angle_indices")
        return cls(
            model, cost, int(horizon), x0_mean=attr("x0_mean"), action_bound=info.action_bound,
            angle_indices=None if angles is None else tuple(angles),
            replan_at_start=True if replan_at_start is None else replan_at_start,
            observation_map=attr("observation_map"), **common, **solver_options,
        )

    # ------------------------------------------------------------------ planning
    @property
    def can_plan(self) -> bool:
        """Whether the agent has a model and cost to (re)plan with."""
        return self.model is not None

    def plan_from(self, x0: ArrayLike, t: int = 0, warm_start: ArrayLike | None = None,
                  max_iter: int | None = None) -> Plan:
        """Plan from state ``x0`` at time ``t`` over the rest of the horizon (``T − t`` steps).

        Warm start: ``warm_start`` controls, else the nominal plan's from ``t`` on. The nominal plan itself
        is returned for ``t = 0`` and ``x0 = x0_mean``.
        """
        x = as_finite_array("x0", x0, ndim=1)
        assert self.horizon is not None
        T = self.horizon
        ti = as_int("t", t, minimum=0)
        if ti >= T:
            raise InvalidArgumentError("t", f"must be < horizon T={T}, got {ti}")
        if ti == 0 and warm_start is None and np.array_equal(x, self.nominal.X[0]):
            return self.nominal
        if self.model is None or self.cost is None:
            raise InvalidArgumentError("model", "this agent has no model to plan with (a plan-only agent)")
        if warm_start is None:  # the nominal's closed loop from x: stays near the nominal trajectory
            _, U0 = self._closed_loop_warm_start(self.nominal, x, ti)
        else:
            U0 = np.asarray(warm_start, dtype=np.float64)
        opts = self.options if max_iter is None else replace(self.options, max_iter=max_iter)
        res = ilqr(self.model, self.cost, x, U0, lower=self.lower, upper=self.upper, options=opts, t0=ti)
        return Plan.from_result(res, ti)

    def _closed_loop_warm_start(self, plan: Plan, x: FloatArray, t: int) -> tuple[FloatArray, FloatArray]:
        assert self.model is not None
        j = t - plan.t0
        xs = self._unwrap_like(x, plan.X[j])
        return policy_rollout(self.model, xs, plan.X[j:], plan.U[j:], plan.K[j:], plan.k[j:],
                              self.lower, self.upper)

    def reset_plans(self) -> None:
        """Forget every env's current plan (they are rebuilt at the next episode start)."""
        self._plans.clear()

    def _replan(self, i: int, x: FloatArray, t: int) -> Plan:
        if t == 0:
            if not self.replan_at_start or not self.can_plan:
                plan = self.nominal
            else:
                plan = self.plan_from(self._unwrap_like(x, self.nominal.X[0]))
        else:
            prev = self._plans.get(i, self.nominal)  # no plan yet (joined mid-episode): the nominal's
            _, warm = self._closed_loop_warm_start(prev, x, t)  # the shifted plan's closed loop from x
            plan = self.plan_from(x, t, warm_start=warm, max_iter=self.mpc_max_iter)
        self._plans[i] = plan
        return plan

    def _unwrap_like(self, x: FloatArray, ref: FloatArray) -> FloatArray:
        """``x`` with its angles moved to the branch nearest ``ref`` (same physical state)."""
        if not self.angle_indices:
            return x
        out = np.array(x, dtype=np.float64)
        idx = list(self.angle_indices)
        out[idx] = ref[idx] + wrap_angle(out[idx] - ref[idx])
        return out

    # ------------------------------------------------------------------ the policy
    def _act(self, x: FloatArray, t: IntArray | None) -> FloatArray:
        assert t is not None
        if not self.observation_map.is_identity:
            x = self.observation_map.state_from_observation(x)
        N = x.shape[0]
        out = np.empty((N, self.action_dim))
        for i in range(N):
            ti = int(t[i])
            xi = x[i]
            plan = self._plans.get(i)
            if ti == 0 or plan is None or ti >= plan.t0 + plan.U.shape[0]:
                plan = self._replan(i, xi, ti) if (ti == 0 or self.can_plan) else self.nominal
            elif self.mpc and (ti - plan.t0) >= self.replan_every:
                plan = self._replan(i, xi, ti)
            j = ti - plan.t0
            dx = xi - plan.X[j]
            if self.angle_indices:
                idx = list(self.angle_indices)
                dx[idx] = wrap_angle(dx[idx])
            out[i] = plan.U[j] + plan.k[j] + plan.K[j].dot(dx)
        if self.lower is not None and self.upper is not None:
            np.clip(out, self.lower, self.upper, out=out)
        return out

    # ------------------------------------------------------------------ costs
    def plan_cost(self) -> float:
        """Cost of the nominal plan from ``x0_mean`` (the noise-free open-loop trajectory ``x̄, ū``).

        On a nonlinear task a LOCAL optimum of a non-convex problem, not an exact ``J*``; and not the expected
        cost of the evaluation protocol either — that averages the closed loop over the random initial state
        (and noise): on the balance tasks the plan from the upright ``x0_mean`` costs 0 while Monte Carlo gives
        ≈ 0.05. On an LQ task the plan's cost is ``J_0(x0_mean)`` without the trace terms of (2.5.7)/(2.5.8).
        """
        return float(self.nominal.cost)

    def expected_cost(self, problem: LQProblem | None = None) -> float:
        """Exact expected cost of the evaluation protocol — only where it can be computed: on an LQ problem.

        ``solvers.expected_cost(problem, evaluate_linear_policy(problem, K, k))`` for the agent's affine law
        :meth:`as_linear_feedback` (value of a fixed policy (2.7.15)–(2.7.17), expectation (2.5.7) over the
        initial distribution with the process-noise trace term (2.5.8)); nothing is simulated. On a linear task
        (:meth:`from_env`) that is ``J*``. ``problem`` defaults to the agent's own.

        Raises
        ------
        InvalidArgumentError
            (named ``problem``) On a nonlinear task, with no LQ problem: the expected closed-loop cost has no
            closed form there. Estimate it by Monte Carlo (``evaluate_policy``); :meth:`plan_cost` is the
            nominal plan's cost.
        """
        p = self.problem if problem is None else problem
        if p is None:
            raise InvalidArgumentError(
                "problem", "this iLQR/DDP agent has no LQ problem (a nonlinear task), so its expected cost has no "
                "closed form: estimate it by Monte Carlo (evaluate_policy); plan_cost() is the nominal plan's cost"
            )
        return self.as_linear_feedback().expected_cost(p)

    @property
    def plan(self) -> Plan:
        """The nominal plan from ``x0_mean``."""
        return self.nominal

    def as_linear_feedback(self) -> LinearFeedbackAgent:
        """The nominal plan's closed loop as a plain affine policy ``u_t = K_t x_t + (ū_t + k_t − K_t x̄_t)``.

        No clipping, no angle wrapping, no replanning: the form the LQ tools understand — e.g.
        ``agent.as_linear_feedback().expected_cost(problem)`` is the exact cost of this law on an LQ problem
        (the agent's own problem, if it has one, is carried along). On an LQ task this law is the agent's
        policy (and ``solve_lqr``'s); on a nonlinear one it is the plan's local linearisation of it.
        """
        p = self.nominal
        feedforward = p.U + p.k - np.einsum("tij,tj->ti", p.K, p.X[:-1])
        return LinearFeedbackAgent(p.K, feedforward, problem=self.problem, observe_time=self.observe_time,
                                   action_dtype=self.action_dtype, extra_features=self.extra_features)

    # ------------------------------------------------------------------ save / load
    def _state_arrays(self) -> dict[str, NDArray[Any]]:
        arrays: dict[str, NDArray[Any]] = {
            "X": np.array(self.nominal.X), "U": np.array(self.nominal.U), "K": np.array(self.nominal.K),
            "k": np.array(self.nominal.k), "x0_mean": np.array(self.x0_mean),
        }
        if self.upper is not None:
            arrays["action_bound"] = np.array(self.upper)
        arrays.update(_cost_arrays(self.cost))
        if self.problem is not None:
            arrays.update(io.problem_to_arrays(self.problem)[0])
        return arrays

    def _state_metadata(self) -> dict[str, Any]:
        # an LQ task's model and cost are rebuilt from its problem; otherwise both are recorded or save refuses
        model = None if self.problem is not None else _model_to_json(self.model)
        if model is not None and not _cost_arrays(self.cost):
            raise ModelSerializationError(
                "cost", f"{type(self.cost).__name__} cannot be saved (only QuadraticCost is): without it the "
                "loaded agent could not replan"
            )
        opts = {f.name: getattr(self.options, f.name) for f in fields(ILQROptions)}
        opts["alphas"] = list(self.options.alphas)
        opts["c2"] = None if not np.isfinite(opts["c2"]) else opts["c2"]
        return {
            "horizon": self.horizon, "cost": float(self.nominal.cost), "mpc": self.mpc,
            "replan_every": self.replan_every, "mpc_max_iter": self.mpc_max_iter,
            "replan_at_start": self.replan_at_start, "angle_indices": list(self.angle_indices),
            "model": model, "cost_wrap": list(getattr(self.cost, "wrap", ())),
            "options": opts, "observation": self.observation_map.to_json(),
            "has_problem": self.problem is not None,
            **({} if self.problem is None else {"problem_horizon": self.problem.horizon,
                                                "problem_time_invariant": self.problem.time_invariant}),
        }

    @classmethod
    def _from_state(
        cls, arrays: dict[str, NDArray[Any]], metadata: dict[str, Any], **common: Any
    ) -> ILQRAgent:
        horizon = _meta(metadata, "horizon", int)
        # files written before the linear tasks were supported have no has_problem: they hold none
        problem = LinearFeedbackAgent._load_problem(arrays, {"has_problem": False, **metadata})
        model = _model_from_json(metadata.get("model"))
        cost: Cost | None = None
        cost_keys = {"cost.Q", "cost.R", "cost.Qf", "cost.x_goal"}
        if cost_keys <= set(arrays):
            cost = QuadraticCost(arrays["cost.Q"], arrays["cost.R"], arrays["cost.Qf"], arrays["cost.x_goal"],
                                 wrap=tuple(_meta(metadata, "cost_wrap", list)))
        if model is None or cost is None:
            model, cost = None, None
        if problem is not None:  # an LQ task: the model and cost are the problem's (lq_model_and_cost)
            model, cost = None, None
        allowed = {"X", "U", "K", "k", "x0_mean", "action_bound"} | cost_keys
        if problem is not None:
            allowed |= {"problem." + f for f in io.PROBLEM_FIELDS}
        extra = sorted(set(arrays) - allowed)
        missing = sorted({"X", "U", "K", "k", "x0_mean"} - set(arrays))
        if extra or missing:
            raise InvalidArgumentError("arrays", f"missing arrays {missing}, unexpected arrays {extra}")
        opts_meta = dict(_meta(metadata, "options", dict))
        if opts_meta.get("c2") is None:
            opts_meta["c2"] = float("inf")
        opts_meta["alphas"] = tuple(opts_meta.get("alphas", ()))
        options = ILQROptions(**opts_meta)
        X, U, K, k = arrays["X"], arrays["U"], arrays["K"], arrays["k"]
        plan = ILQRResult(X=X, U=U, K=K, k=k, cost=float(_meta(metadata, "cost", (int, float))), converged=True,
                          reason="loaded", iterations=0, log=(), initial_cost=float("nan"), solve_time=0.0)
        if K.shape != (U.shape[0], U.shape[1], X.shape[1]) or k.shape != U.shape:
            raise InvalidArgumentError("K", f"shapes do not match the plan: K {K.shape}, k {k.shape}")
        mpc = _meta(metadata, "mpc", bool) and (model is not None or problem is not None)
        # files written before observations encoded angles as (cos, sin) have no map: they observe the state
        obs = metadata.get("observation")
        obs_map = None if obs is None else AngleObservation.from_json(obs)
        return cls(
            model, cost, horizon, x0_mean=arrays["x0_mean"],
            action_bound=arrays.get("action_bound"), angle_indices=tuple(_meta(metadata, "angle_indices", list)),
            mpc=mpc, replan_every=_meta(metadata, "replan_every", int),
            mpc_max_iter=_meta(metadata, "mpc_max_iter", int),
            replan_at_start=_meta(metadata, "replan_at_start", bool), plan=plan, options=options,
            observation_map=obs_map, problem=problem, **common,
        )

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_plans"] = {}  # per-env plans are episode state, not part of the agent
        return state

    def __repr__(self) -> str:
        mode = f", mpc every {self.replan_every}" if self.mpc else ""
        task = ", LQ problem" if self.problem is not None else ""
        return (f"{type(self).__name__}(n={self.observation_map.n}, m={self.action_dim}, T={self.horizon}, "
                f"plan cost={self.nominal.cost:.6g}{task}{mode})")


class DDPAgent(ILQRAgent):
    """:class:`ILQRAgent` whose solves use DDP (notes §2.5): the dynamics' second-order terms in the backward pass."""

    second_order: ClassVar[bool] = True
