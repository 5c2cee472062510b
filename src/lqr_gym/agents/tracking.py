r"""Trajectory tracking (notes §2.3, "Tracking Trajectories with LQR", Figure 2.3.1): tracking LQR and replay.

* :class:`TrackingLQRAgent` — the time-varying LQR that follows a reference ``(x*_t, u*_t)``, built as the
  notes build it: the tracking cost (2.3.8) or (2.3.9) on the homogeneous state ``x̃ = [x; 1]`` of (2.3.6)
  with ``Q̃_t = [[Q, −q_t], [−q_tᵀ, d_t]]`` (``q_t = Qx*_t``, ``d_t = x*_tᵀQx*_t``), and for (2.3.8) the
  control deviation ``ũ_t = u_t − u*_t`` with the modified dynamics (2.3.10)::

      x̃_{t+1} = [[A_t, c_t + B_t u*_t], [0, 1]] x̃_t + [[B_t], [0]] ũ_t,     c_t(x̃, ũ) = x̃ᵀQ̃_t x̃ + ũᵀRũ   (2.3.11)

  (for (2.3.9) the control is not shifted: ``ũ = u``, no ``B_t u*_t`` term). That problem is an ordinary
  :class:`~lqr_gym.problems.LQProblem` — ``Q̃_t`` becomes its linear and constant cost terms, the extra
  dynamics column its offset — solved by the one backward pass (:func:`lqr_gym.solvers.solve_lqr`), and
  ``u_t = ũ_t + u*_t = K_t x_t + (k̃_t + u*_t)``.

  On a **linear** task (``LinearTracking-v0``) ``A_t, B_t, c_t`` are the plant's and the agent is the exact
  optimum of the env's cost (the same gains as :class:`~lqr_gym.agents.LQRAgent` on
  ``env.unwrapped.problem``, which writes the same cost directly in ``u`` — a test checks the two agree).
  On a **nonlinear** task (``PendulumTracking-v0``) the *nominal* model ``f`` is linearised along the
  reference (notes §2.4, step 2)::

      A_t = ∂f/∂x (x*_t, u*_t),  B_t = ∂f/∂u (x*_t, u*_t),  c_t = f(x*_t, u*_t) − A_t x*_t − B_t u*_t

  so the affine model passes through ``f(x*_t, u*_t)``; if the reference is not exactly consistent with
  ``f`` (``f(x*_t, u*_t) ≠ x*_{t+1}``, e.g. where a demonstration is followed by a hold) the residual is in
  ``c_t`` and the LQR steers back onto the reference. The controller never sees the true model.

  Angle coordinates (the reference's ``wrap``) are compared modulo 2π: before the affine law the
  observed angle is moved to the branch nearest ``θ*_t`` (``x ← x*_t + wrap(x − x*_t)``), so a wrapped
  angle ``θ ∈ (−π, π]`` and the continuous reference (which crosses ``π``) agree. The state is read off the
  observation with the task's :class:`~lqr_gym.observations.AngleObservation`
  (``env.unwrapped.observation_map``; ``PendulumTracking-v0`` observes ``[cos θ, sin θ, θ̇]`` and
  ``θ = atan2(sin θ, cos θ)``), which the agent saves with its gains.
* :class:`ReplayAgent` — open-loop replay of the demonstration's controls, ``u_t = u*_t`` (``K = 0``): the
  baseline the notes say fails under model error and noise.

Both are :class:`~lqr_gym.agents.base.LinearFeedbackAgent` subclasses, so they share ``predict`` (one or a
batch of observations, the time index kept in ``state``, reset by ``episode_start``), ``save``/``load``,
and on linear tasks the exact analytic :meth:`~lqr_gym.agents.base.LinearFeedbackAgent.expected_cost`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from lqr_gym.agents import io
from lqr_gym.agents.base import IntArray, LinearFeedbackAgent, _meta, env_attribute, read_env
from lqr_gym.dynamics.base import DynamicsModel, wrap_angle
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.observations import AngleObservation
from lqr_gym.problems import LQProblem
from lqr_gym.reference import Reference, TrackingCostForm, normalise_cost_form, tracking_cost_terms
from lqr_gym.solvers import LQSolution, solve_lqr
from lqr_gym.validation import as_finite_array, as_int

__all__ = ["ReplayAgent", "TrackingLQRAgent", "linearize_along", "tracking_problem"]

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------- the math, as functions
def linearize_along(model: DynamicsModel, reference: Reference) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Affine model of ``model`` along ``reference``: ``A_t, B_t`` (Jacobians) and offsets ``c_t``.

    ``x_{t+1} ≈ A_t x + B_t u + c_t`` with ``c_t = f(x*_t, u*_t) − A_t x*_t − B_t u*_t`` (notes §2.4 step 2,
    (2.3.5)); exact at ``(x*_t, u*_t)``.

    Returns
    -------
    A, B, c
        ``(T, n, n)``, ``(T, n, m)``, ``(T, n)``.
    """
    if not isinstance(model, DynamicsModel):
        raise ArgumentTypeError("model", f"expected a DynamicsModel, got {type(model).__name__}")
    if (model.n, model.m) != (reference.n, reference.m):
        raise InvalidArgumentError(
            "model", f"has (n, m) = ({model.n}, {model.m}) but the reference has ({reference.n}, {reference.m})"
        )
    X, U = reference.x[:-1], reference.u
    A, B = model.jacobians(X, U)
    f = model.step(X, U)
    c = f - np.einsum("tij,tj->ti", A, X) - np.einsum("tij,tj->ti", B, U)
    return np.asarray(A), np.asarray(B), np.asarray(c)


def tracking_problem(
    A: ArrayLike,
    B: ArrayLike,
    c: ArrayLike | None,
    reference: Reference,
    Q: ArrayLike,
    R: ArrayLike,
    Qf: ArrayLike | None = None,
    *,
    cost: str = "2.3.8",
    noise_cov: ArrayLike | None = None,
    x0_mean: ArrayLike | None = None,
    x0_cov: ArrayLike | None = None,
) -> tuple[LQProblem, FloatArray]:
    r"""The tracking problem (2.3.10)–(2.3.11) in ``(x̃, ũ)``, as an :class:`LQProblem`; and the control shift.

    Dynamics ``x_{t+1} = A_t x_t + B_t ũ_t + (c_t + B_t s_t)`` with the shift ``s_t = u*_t`` for (2.3.8)
    (so ``ũ = u − u*``, (2.3.10)) and ``s_t = 0`` for (2.3.9) (``ũ = u``); stage cost
    ``x̃ᵀQ̃_t x̃ + ũᵀRũ`` (2.3.11) with the homogeneous ``Q̃_t`` of the notes written as linear and constant
    terms (:func:`~lqr_gym.reference.tracking_cost_terms` with a zero control reference); terminal
    ``(x_T − x*_T)ᵀQ_f(x_T − x*_T)``.

    Parameters
    ----------
    A, B, c
        The (affine) model along the horizon: ``(n, n)``/``(T, n, n)``, ``(n, m)``/``(T, n, m)``,
        ``(n,)``/``(T, n)`` or ``None``.
    reference
        ``(x*, u*)`` with horizon ``T``.
    Q, R, Qf
        Tracking weights (standard form, as in (2.3.8)).
    cost
        ``"2.3.8"``/``"deviation"`` or ``"2.3.9"``/``"control"``.
    noise_cov, x0_mean, x0_cov
        Passed to :meth:`LQProblem.create` (the policy does not depend on them).

    Returns
    -------
    problem, shift
        The LQ problem in ``(x, ũ)`` and ``s (T, m)``; the policy on ``u`` is ``u = K x + k + s``.
    """
    form = normalise_cost_form(cost)
    T = reference.horizon
    A_in = as_finite_array("A", A, ndim=(2, 3))  # one matrix stays one matrix in the problem (O(n²) memory)
    B_in = as_finite_array("B", B, ndim=(2, 3))
    A_arr = A_in if A_in.ndim == 3 else np.broadcast_to(A_in, (T, *A_in.shape))
    B_arr = B_in if B_in.ndim == 3 else np.broadcast_to(B_in, (T, *B_in.shape))
    if A_arr.shape[0] != T or B_arr.shape[0] != T:
        raise InvalidArgumentError("A", f"expected stacks of T={T} (the reference's horizon) matrices")
    n, m = reference.n, reference.m
    if A_arr.shape[1:] != (n, n) or B_arr.shape[1:] != (n, m):
        raise InvalidArgumentError("B", f"A, B must be ({n}, {n}) and ({n}, {m}) to match the reference")
    c_arr = np.zeros((T, n)) if c is None else np.broadcast_to(as_finite_array("c", c, ndim=(1, 2)), (T, n))
    shift = np.array(reference.u) if form == "2.3.8" else np.zeros((T, m))
    terms = tracking_cost_terms(Q, R, reference.x, np.zeros((T, m)), Qf=Qf, cost="2.3.8")
    offset = c_arr + np.einsum("tij,tj->ti", B_arr, shift)
    problem = LQProblem.create(
        A_in, B_in, Q, np.asarray(R, dtype=np.float64).reshape(m, m), horizon=T, gx=terms["gx"],
        const=terms["const"], offset=offset, Qf=Qf, gf=terms["gf"], constf=float(terms["constf"]),
        noise_cov=noise_cov, x0_mean=x0_mean, x0_cov=x0_cov,
    )
    return problem, shift


def _env_reference(env: Any, base: Any) -> Reference:
    ref = env_attribute(env, "reference", base)
    if not isinstance(ref, Reference):
        raise InvalidArgumentError(
            "env", "has no tracking reference (env.unwrapped.reference); use a tracking task such as "
            "lqr_gym/LinearTracking-v0 or lqr_gym/PendulumTracking-v0"
        )
    return ref


def _env_observation_map(env: Any, base: Any, n: int) -> AngleObservation | None:
    """``env.unwrapped.observation_map`` (``None`` if the env observes its state as it is)."""
    obs_map = env_attribute(env, "observation_map", base)
    if obs_map is None:
        return None
    if not isinstance(obs_map, AngleObservation) or obs_map.n != n:
        raise InvalidArgumentError("env", f"has an observation_map {obs_map!r} that is not for its n={n} states")
    return obs_map


def _checked_map(obs_map: AngleObservation | None, n: int) -> AngleObservation:
    if obs_map is None:
        return AngleObservation.identity(n)
    if not isinstance(obs_map, AngleObservation):
        raise ArgumentTypeError("observation_map", f"expected an AngleObservation, got {type(obs_map).__name__}")
    if obs_map.n != n:
        raise InvalidArgumentError("observation_map", f"is for n={obs_map.n} states, the gains are for n={n}")
    return obs_map


def _map_from_metadata(metadata: dict[str, Any]) -> AngleObservation | None:
    # files written before observations encoded angles as (cos, sin) have no map: they observe the state
    spec = metadata.get("observation")
    return None if spec is None else AngleObservation.from_json(spec)


def _wrap_tuple(wrap: Sequence[int], n: int) -> tuple[int, ...]:
    if isinstance(wrap, (str, bytes)):
        raise ArgumentTypeError("wrap", f"expected a sequence of state indices, got {wrap!r}")
    idx = tuple(as_int("wrap", i, minimum=0) for i in wrap)
    if any(i >= n for i in idx) or len(set(idx)) != len(idx):
        raise InvalidArgumentError("wrap", f"expected distinct indices in [0, {n}), got {idx}")
    return idx


# --------------------------------------------------------------------------- tracking LQR
class TrackingLQRAgent(LinearFeedbackAgent):
    r"""Time-varying LQR tracking a reference (notes (2.3.6)–(2.3.11)); see the module docstring.

    The policy is ``u_t = K_t x̂_t + k_t`` with ``x̂_t = x*_t + wrap(x_t − x*_t)`` on the angle coordinates
    (``x̂ = x`` elsewhere, and everywhere on linear tasks, where it is exactly the affine policy of
    :class:`~lqr_gym.agents.base.LinearFeedbackAgent`).

    Build it with :meth:`from_env` (or :meth:`from_linear` / :meth:`from_model`); the constructor takes
    finished gains.

    Parameters
    ----------
    K, k
        ``(T, m, n)`` feedback and ``(T, m)`` feedforward on ``u`` (``k_t = k̃_t + s_t``).
    x_ref
        ``(T+1, n)`` reference states (used for the angle branch; ``(T, n)`` is accepted too).
    wrap
        Angle coordinates.
    cost
        The tracking cost form the gains optimise (``"2.3.8"`` or ``"2.3.9"``), informational.
    problem
        The env's LQ problem on a linear task (enables the analytic :meth:`expected_cost`), else ``None``.
    observation_map
        How observations encode the state (``env.unwrapped.observation_map``); default: they are the state.
    observe_time, action_dtype, extra_features
        See :class:`~lqr_gym.agents.base.BaseAgent`.

    Attributes
    ----------
    tracking_lq
        The (2.3.10)–(2.3.11) problem in ``(x, ũ)`` that was solved (``None`` after :meth:`load`).
    solution
        Its :class:`~lqr_gym.solvers.LQSolution` (``None`` after :meth:`load`).
    """

    def __init__(
        self,
        K: ArrayLike,
        k: ArrayLike,
        x_ref: ArrayLike,
        *,
        wrap: Sequence[int] = (),
        cost: str = "2.3.8",
        problem: LQProblem | None = None,
        observation_map: AngleObservation | None = None,
        observe_time: bool = False,
        action_dtype: DTypeLike = np.float64,
        extra_features: int | None = None,
    ) -> None:
        K_arr = as_finite_array("K", K, ndim=3)
        super().__init__(K_arr, k, problem=problem, observe_time=observe_time, action_dtype=action_dtype,
                         extra_features=extra_features)
        T = self.horizon
        assert T is not None
        n = self.observation_dim  # the state dimension of the gains
        self.observation_map = _checked_map(observation_map, n)
        self.observation_dim = self.observation_map.obs_dim  # what predict() reads
        xr = as_finite_array("x_ref", x_ref, ndim=2)
        if xr.shape not in ((T + 1, n), (T, n)):
            raise InvalidArgumentError("x_ref", f"expected shape ({T + 1}, {n}) to match the gains, got {xr.shape}")
        xr = np.array(xr)
        xr.setflags(write=False)
        self.x_ref: FloatArray = xr
        self.wrap: tuple[int, ...] = _wrap_tuple(wrap, n)
        self.cost_form: TrackingCostForm = normalise_cost_form(cost)
        self.tracking_lq: LQProblem | None = None
        self.solution: LQSolution | None = None

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_linear(
        cls,
        A: ArrayLike,
        B: ArrayLike,
        c: ArrayLike | None,
        reference: Reference,
        Q: ArrayLike,
        R: ArrayLike,
        Qf: ArrayLike | None = None,
        *,
        cost: str = "2.3.8",
        problem: LQProblem | None = None,
        observation_map: AngleObservation | None = None,
        observe_time: bool = False,
        action_dtype: DTypeLike = np.float64,
        extra_features: int | None = None,
    ) -> TrackingLQRAgent:
        """Tracking LQR for the affine system ``x' = A_t x + B_t u + c_t`` (exact for a linear plant).

        Solves :func:`tracking_problem` with :func:`lqr_gym.solvers.solve_lqr`; ``u = K x + k̃ + s``.
        """
        if not isinstance(reference, Reference):
            raise ArgumentTypeError("reference", f"expected a Reference, got {type(reference).__name__}")
        lq, shift = tracking_problem(A, B, c, reference, Q, R, Qf, cost=cost)
        sol = solve_lqr(lq)
        agent = cls(sol.K, sol.k + shift, reference.x, wrap=reference.wrap, cost=cost, problem=problem,
                    observation_map=observation_map, observe_time=observe_time, action_dtype=action_dtype,
                    extra_features=extra_features)
        agent.tracking_lq = lq
        agent.solution = sol
        return agent

    @classmethod
    def from_model(
        cls,
        model: DynamicsModel,
        reference: Reference,
        Q: ArrayLike,
        R: ArrayLike,
        Qf: ArrayLike | None = None,
        *,
        cost: str = "2.3.8",
        observation_map: AngleObservation | None = None,
        observe_time: bool = False,
        action_dtype: DTypeLike = np.float64,
        extra_features: int | None = None,
    ) -> TrackingLQRAgent:
        """Tracking LQR for a nonlinear model, linearised along the reference (:func:`linearize_along`)."""
        if not isinstance(reference, Reference):
            raise ArgumentTypeError("reference", f"expected a Reference, got {type(reference).__name__}")
        A, B, c = linearize_along(model, reference)
        return cls.from_linear(A, B, c, reference, Q, R, Qf, cost=cost, observation_map=observation_map,
                               observe_time=observe_time, action_dtype=action_dtype,
                               extra_features=extra_features)

    @classmethod
    def from_env(
        cls,
        env: Any,
        *,
        cost: str | None = None,
        Q: ArrayLike | None = None,
        R: ArrayLike | None = None,
        Qf: ArrayLike | None = None,
    ) -> TrackingLQRAgent:
        """Build from a tracking env (``env.unwrapped.reference``), wrapped or vector.

        * Linear tasks (the env has an LQ ``problem``): the plant's ``A_t, B_t, c_t`` — the exact optimum of
          the env's cost when ``cost``/``Q``/``R``/``Qf`` are left at the env's own.
        * Nonlinear tasks: the env's *nominal* model (``env.unwrapped.nominal_model``) linearised along the
          reference; the true model and noise are unknown to the agent.

        Parameters
        ----------
        env
            A tracking env.
        cost, Q, R, Qf
            Override the env's tracking cost form and weights (``env.unwrapped.tracking_cost_form``,
            ``tracking_Q``, ``tracking_R``, ``tracking_Qf``). When the env pays the swing-up cost
            (``PendulumTracking-v0(cost="swingup")``) the default form is (2.3.8).

        Raises
        ------
        InvalidArgumentError
            If the env has no reference.
        """
        info = read_env(env)
        base = info.unwrapped
        ref = _env_reference(env, base)
        form = cost if cost is not None else (env_attribute(env, "tracking_cost_form", base) or "2.3.8")
        if form not in ("2.3.8", "deviation", "2.3.9", "control"):
            form = "2.3.8"
        Qw = env_attribute(env, "tracking_Q", base) if Q is None else Q
        Rw = env_attribute(env, "tracking_R", base) if R is None else R
        Qfw = env_attribute(env, "tracking_Qf", base) if Qf is None else Qf
        if Qw is None or Rw is None:
            raise InvalidArgumentError("env", "has no tracking weights (tracking_Q, tracking_R); pass Q and R")
        problem = info.problem
        obs_map = _env_observation_map(env, base, ref.n)
        if isinstance(problem, LQProblem):
            # one stage of what is constant in t: the tracking problem then stores it once, too
            A, B, c = (getattr(problem, f)[0] if problem.constant_in_time(f) else getattr(problem, f)
                       for f in ("A", "B", "c"))
            return cls.from_linear(A, B, c, ref, Qw, Rw, Qfw, cost=form, problem=problem,
                                   observation_map=obs_map, **info.agent_kwargs)
        model = env_attribute(env, "nominal_model", base)
        if not isinstance(model, DynamicsModel):
            raise InvalidArgumentError("env", "has neither an LQ problem nor a nominal_model to linearise")
        return cls.from_model(model, ref, Qw, Rw, Qfw, cost=form, observation_map=obs_map, **info.agent_kwargs)

    # ------------------------------------------------------------------ the policy
    def _act(self, x: FloatArray, t: IntArray | None) -> FloatArray:
        if not self.observation_map.is_identity:
            x = self.observation_map.state_from_observation(x)
        if self.wrap and t is not None:
            idx = list(self.wrap)
            xr = self.x_ref[t][:, idx]
            x = np.array(x)
            x[:, idx] = xr + wrap_angle(x[:, idx] - xr)
        return super()._act(x, t)

    # ------------------------------------------------------------------ save / load
    def _state_arrays(self) -> dict[str, NDArray[Any]]:
        arrays = super()._state_arrays()
        arrays["x_ref"] = np.array(self.x_ref)
        return arrays

    def _state_metadata(self) -> dict[str, Any]:
        meta = super()._state_metadata()
        meta.update(wrap=list(self.wrap), cost=self.cost_form, observation=self.observation_map.to_json())
        return meta

    @classmethod
    def _from_state(
        cls, arrays: dict[str, NDArray[Any]], metadata: dict[str, Any], **common: Any
    ) -> TrackingLQRAgent:
        problem = cls._load_problem(arrays, metadata)
        cls._check_keys(arrays, ("K", "k", "x_ref"), problem is not None)
        wrap = _meta(metadata, "wrap", list)
        cost = _meta(metadata, "cost", str)
        return cls(arrays["K"], arrays["k"], arrays["x_ref"], wrap=wrap, cost=cost, problem=problem,
                   observation_map=_map_from_metadata(metadata), **common)

    def __repr__(self) -> str:
        return (f"TrackingLQRAgent(n={self.observation_map.n}, m={self.action_dim}, T={self.horizon}, "
                f"cost={self.cost_form}, wrap={self.wrap})")


# --------------------------------------------------------------------------- open-loop replay
class ReplayAgent(LinearFeedbackAgent):
    """Open-loop replay ``u_t = u*_t`` of a demonstration (``K = 0``): the notes' failing baseline.

    Parameters
    ----------
    u_ref
        ``(T, m)`` controls to replay.
    observation_dim
        Width of an observation without its extra features such as ``t/T`` (they are read, for shape checks,
        and ignored): ``n`` on a
        linear task, ``observation_map.obs_dim`` on a nonlinear one (``3`` on ``PendulumTracking-v0``).
    problem
        The env's LQ problem on a linear task (then :meth:`expected_cost` is exact), else ``None``.
    observe_time, action_dtype, extra_features
        See :class:`~lqr_gym.agents.base.BaseAgent`.
    """

    def __init__(
        self,
        u_ref: ArrayLike,
        *,
        observation_dim: int,
        problem: LQProblem | None = None,
        observe_time: bool = False,
        action_dtype: DTypeLike = np.float64,
        extra_features: int | None = None,
    ) -> None:
        U = as_finite_array("u_ref", u_ref, ndim=2)
        n = as_int("observation_dim", observation_dim, minimum=1)
        if U.shape[0] < 1 or U.shape[1] < 1:
            raise InvalidArgumentError("u_ref", f"expected shape (T, m) with T, m >= 1, got {U.shape}")
        super().__init__(np.zeros((U.shape[0], U.shape[1], n)), U, problem=problem, observe_time=observe_time,
                         action_dtype=action_dtype, extra_features=extra_features)

    @property
    def u_ref(self) -> FloatArray:
        """The replayed controls ``(T, m)``."""
        return self.k

    @classmethod
    def from_reference(cls, reference: Reference, **kwargs: Any) -> ReplayAgent:
        """Replay ``reference.u`` (``kwargs``: ``problem``, ``observe_time``, ``extra_features``, ``action_dtype``)."""
        if not isinstance(reference, Reference):
            raise ArgumentTypeError("reference", f"expected a Reference, got {type(reference).__name__}")
        return cls(reference.u, observation_dim=reference.n, **kwargs)

    @classmethod
    def from_env(cls, env: Any) -> ReplayAgent:
        """Replay the controls of ``env.unwrapped.reference`` (wrapped or vector env).

        The observation width is the env's (``env.unwrapped.observation_map.obs_dim`` when it has a map).
        """
        info = read_env(env)
        ref = _env_reference(env, info.unwrapped)
        problem = info.problem if isinstance(info.problem, LQProblem) else None
        obs_map = _env_observation_map(env, info.unwrapped, ref.n)
        width = ref.n if obs_map is None else obs_map.obs_dim
        return cls(ref.u, observation_dim=width, problem=problem, **info.agent_kwargs)

    _time_axis_arrays = {"u_ref": 2}  # noqa: RUF012  (a read-only class table, as in the base)

    def _act(self, x: FloatArray, t: IntArray | None) -> FloatArray:
        assert t is not None
        return np.asarray(self.k[t])

    def _state_arrays(self) -> dict[str, NDArray[Any]]:
        arrays = super()._state_arrays()
        del arrays["K"]
        arrays["u_ref"] = arrays.pop("k")
        return arrays

    def _state_metadata(self) -> dict[str, Any]:
        meta = super()._state_metadata()
        meta["observation_dim"] = self.observation_dim
        return meta

    @classmethod
    def _from_state(
        cls, arrays: dict[str, NDArray[Any]], metadata: dict[str, Any], **common: Any
    ) -> ReplayAgent:
        problem = cls._load_problem(arrays, metadata)
        cls._check_keys(arrays, ("u_ref",), problem is not None)
        n = _meta(metadata, "observation_dim", int)
        io.check_declared_size("observation_dim", n, arrays["u_ref"].size)  # the zero gains (T, m, n)
        return cls(arrays["u_ref"], observation_dim=n, problem=problem, **common)

    def __repr__(self) -> str:
        return f"ReplayAgent(n={self.observation_dim}, m={self.action_dim}, T={self.horizon})"
