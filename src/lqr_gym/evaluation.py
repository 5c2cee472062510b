"""Evaluation of any policy: batched (one native vector env) or through SB3's ``evaluate_policy``; the gaps.

The evaluation protocol of the package (``DESIGN.md``): ``J(policy)`` is the mean *undiscounted episode
cost* (``cost = −return``) over ``N`` episodes from the env's initial distribution, reported with a 95%
Student-t confidence interval. Episode ``i`` is always reset with seed ``seed + i`` (common random numbers:
every agent sees the same initial states and, on stochastic tasks, the same noise draws, so gaps between
agents are paired). ``J*`` is the analytic optimum of the same protocol.

Two gaps are reported:

* the **exact gap** :meth:`EvaluationResult.excess_gap` — on exact (linear-quadratic) tasks the env reports,
  per step, ``info["excess_cost"]``: the optimal advantage ``A*_t(x_t, u_t)`` of the applied action. By the
  performance-difference lemma its episode sum is an unbiased estimate of ``J^π − J*`` for *any* policy, with
  each term ``>= 0`` and zero for the optimal policy, so its interval is far narrower than the one of a
  difference of Monte Carlo costs. Gap = mean episode excess cost ``/ |J*|``;
* the **Monte Carlo gap** :meth:`EvaluationResult.gap` ``= (J − J*)/|J*|`` — the cross-check.

Two evaluators give the same per-episode costs on the same seeds:

* :func:`evaluate_batched` (the default of :func:`evaluate`): all ``N`` episodes in one native vector env
  (``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``, or Gymnasium's
  ``SyncVectorEnv`` for tasks without one), one ``predict`` call on the whole batch per step. It needs
  nothing but Gymnasium;
* ``evaluate(..., evaluator="sb3")``: stable-baselines3's ``evaluate_policy`` on ``Monitor``-wrapped envs, the
  reference path. stable-baselines3 is an optional dependency (``pip install lqr_gym[rl]``), imported only
  there.

Both accept anything with SB3's ``predict(observation, state, episode_start, deterministic)``: lqr_gym
agents, SB3 models (``PPO``, ``SAC``, ...) and policies, :class:`lqr_gym.rl.training.NormalizedPolicy`.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import gymnasium as gym
import numpy as np
import scipy.stats
from numpy.typing import ArrayLike, NDArray

from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.validation import as_finite_array, as_int

if TYPE_CHECKING:
    from stable_baselines3.common.vec_env import VecEnv

__all__ = ["EVALUATORS", "EvaluationResult", "Gap", "StepRecord", "evaluate", "evaluate_batched", "make_eval_env"]

FloatArray = NDArray[np.float64]
EnvSpec = str | Callable[..., gym.Env[Any, Any]]
Evaluator = Literal["batched", "sb3"]
EVALUATORS: tuple[str, ...] = ("batched", "sb3")
"""Names of the evaluators :func:`evaluate` can use (``"batched"`` is the default)."""

MAX_BATCH = 16_384
"""Largest number of episodes :func:`evaluate_batched` runs in one vector env (more run in chunks)."""


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class Gap:
    """Relative gap ``(J − J*) / |J*|`` with the confidence interval inherited from ``J``'s.

    ``J*`` is exact (analytic), so the interval is ``((ci_low − J*)/|J*|, (ci_high − J*)/|J*|)``.
    """

    value: float
    ci_low: float
    ci_high: float
    j_star: float

    def to_dict(self) -> dict[str, float]:
        """Plain-float dict (JSON-friendly)."""
        return {"gap": self.value, "ci_low": self.ci_low, "ci_high": self.ci_high, "j_star": self.j_star}


def _t_interval(values: FloatArray, confidence: float) -> tuple[float, float, float, float]:
    """``(mean, std, low, high)``: sample mean, ``ddof=1`` std and the Student-t interval ``mean ± t s/√N``."""
    n = values.size
    mean = float(np.mean(values))
    std = float(np.std(values, ddof=1))
    half = float(scipy.stats.t.ppf(0.5 + confidence / 2.0, df=n - 1)) * std / math.sqrt(n)
    return mean, std, mean - half, mean + half


def _relative_scale(j_star: float) -> float:
    js = float(j_star)
    if not math.isfinite(js) or js == 0.0:
        raise InvalidArgumentError("j_star", f"must be finite and non-zero for a relative gap, got {j_star!r}")
    return abs(js)


@dataclass(frozen=True, eq=False)
class EvaluationResult:
    """Per-episode costs (and, on exact tasks, excess costs) and their summary.

    Attributes
    ----------
    costs
        ``(N,)`` episode costs (``−`` the episode returns); ``costs[i]`` is the episode reset with seed
        ``seed + i``.
    lengths
        ``(N,)`` episode lengths.
    mean_cost, std
        Sample mean and sample standard deviation (``ddof=1``) of ``costs``.
    ci_low, ci_high
        Student-t confidence interval of the mean at level ``confidence``.
    confidence
        The interval's level (0.95 by default).
    seed
        Seed of episode 0 (``None``: unseeded).
    elapsed
        Wall-clock seconds the evaluation took (informational).
    excess_costs
        ``(N,)`` episode sums of ``info["excess_cost"]`` (the optimal advantage of each applied action), an
        unbiased estimate of ``J^π − J*`` per episode; ``None`` when the task does not report it (no exact
        optimum) on every step.
    n_clipped
        ``(N,)`` clipped actions per episode (``info["n_clipped"]`` at the episode's end), ``None`` if not
        reported.
    terminated
        ``(N,)`` episodes that ended with ``terminated=True`` (divergence exit), ``None`` if unknown.
    evaluator
        ``"batched"`` or ``"sb3"`` (:data:`EVALUATORS`), or ``""`` for a result built from costs.
    """

    costs: FloatArray
    lengths: NDArray[np.int64]
    mean_cost: float
    std: float
    ci_low: float
    ci_high: float
    confidence: float = 0.95
    seed: int | None = None
    elapsed: float = field(default=0.0)
    excess_costs: FloatArray | None = None
    n_clipped: NDArray[np.int64] | None = None
    terminated: NDArray[np.bool_] | None = None
    evaluator: str = ""

    @classmethod
    def from_costs(
        cls,
        costs: ArrayLike,
        lengths: ArrayLike | None = None,
        *,
        confidence: float = 0.95,
        seed: int | None = None,
        elapsed: float = 0.0,
        excess_costs: ArrayLike | None = None,
        n_clipped: ArrayLike | None = None,
        terminated: ArrayLike | None = None,
        evaluator: str = "",
    ) -> EvaluationResult:
        """Summarise episode costs: mean, ``ddof=1`` std and a Student-t interval ``mean ± t_{N−1} s/√N``.

        Raises
        ------
        InvalidArgumentError
            Fewer than 2 costs (no interval), NaN/inf costs or excess costs, per-episode arrays of another
            length, or ``confidence`` outside (0, 1).
        """
        c = as_finite_array("costs", costs, ndim=1)
        if c.size < 2:
            raise InvalidArgumentError(
                "costs", f"need at least 2 episodes for a confidence interval, got {c.size}"
            )
        conf = float(confidence)
        if not 0.0 < conf < 1.0:
            raise InvalidArgumentError("confidence", f"must be in (0, 1), got {confidence!r}")
        n = c.size
        mean, std, lo, hi = _t_interval(c, conf)
        lens = np.full(n, -1, dtype=np.int64) if lengths is None else np.asarray(lengths, dtype=np.int64)
        if lens.shape != (n,):
            raise InvalidArgumentError("lengths", f"expected shape ({n},), got {lens.shape}")
        ex = None if excess_costs is None else as_finite_array("excess_costs", excess_costs, ndim=1)
        if ex is not None and ex.shape != (n,):
            raise InvalidArgumentError("excess_costs", f"expected shape ({n},), got {ex.shape}")
        clips = None if n_clipped is None else np.asarray(n_clipped, dtype=np.int64)
        if clips is not None and clips.shape != (n,):
            raise InvalidArgumentError("n_clipped", f"expected shape ({n},), got {clips.shape}")
        term = None if terminated is None else np.asarray(terminated, dtype=np.bool_)
        if term is not None and term.shape != (n,):
            raise InvalidArgumentError("terminated", f"expected shape ({n},), got {term.shape}")
        for arr in (c, lens, ex, clips, term):
            if arr is not None:
                arr.setflags(write=False)
        return cls(costs=c, lengths=lens, mean_cost=mean, std=std, ci_low=lo, ci_high=hi,
                   confidence=conf, seed=seed, elapsed=float(elapsed), excess_costs=ex, n_clipped=clips,
                   terminated=term, evaluator=evaluator)

    @property
    def n_episodes(self) -> int:
        """Number of episodes ``N``."""
        return int(self.costs.size)

    @property
    def half_width(self) -> float:
        """Half width of the confidence interval."""
        return 0.5 * (self.ci_high - self.ci_low)

    @property
    def sem(self) -> float:
        """Standard error of the mean, ``std / √N``."""
        return self.std / math.sqrt(self.n_episodes)

    @property
    def has_excess(self) -> bool:
        """True when the task reported ``info["excess_cost"]`` on every step (an exact gap is available)."""
        return self.excess_costs is not None

    def contains(self, value: float, *, rtol: float = 1e-6, atol: float = 1e-6) -> bool:
        """True when ``value`` lies in the interval, widened by ``atol + rtol·|value|``.

        The small slack absorbs float32 observations and the Monitor's 6-decimal rounding of returns, so a
        deterministic task with a zero-width interval still agrees with its analytic cost.
        """
        slack = atol + rtol * abs(float(value))
        return self.ci_low - slack <= float(value) <= self.ci_high + slack

    def gap(self, j_star: float) -> Gap:
        """Monte Carlo gap ``(J − J*) / |J*|`` with its interval (``J*`` is exact: only ``J`` is uncertain).

        Raises
        ------
        InvalidArgumentError
            If ``j_star`` is zero or not finite (the relative gap is undefined).
        """
        js = float(j_star)
        scale = _relative_scale(js)
        return Gap(value=(self.mean_cost - js) / scale, ci_low=(self.ci_low - js) / scale,
                   ci_high=(self.ci_high - js) / scale, j_star=js)

    def excess_gap(self, j_star: float) -> Gap | None:
        """Exact gap: mean episode excess cost ``/ |J*|``, with the Student-t interval over episodes.

        By the performance-difference lemma ``E Σ_t A*_t(x_t, u_t) = J^π − J*`` for any policy (DESIGN.md,
        "The exact gap of any policy"), so this estimates the same quantity as :meth:`gap` with a far smaller
        variance for a near-optimal policy (exactly 0 for the optimal one). ``None`` when the task reports no
        excess cost.

        Raises
        ------
        InvalidArgumentError
            If ``j_star`` is zero or not finite.
        """
        js = float(j_star)
        scale = _relative_scale(js)
        if self.excess_costs is None:
            return None
        mean, _, lo, hi = _t_interval(self.excess_costs, self.confidence)
        return Gap(value=mean / scale, ci_low=lo / scale, ci_high=hi / scale, j_star=js)

    def excess_summary(self) -> dict[str, float] | None:
        """``{"mean", "std", "ci_low", "ci_high"}`` of the episode excess costs (absolute), or ``None``."""
        if self.excess_costs is None:
            return None
        mean, std, lo, hi = _t_interval(self.excess_costs, self.confidence)
        return {"mean": mean, "std": std, "ci_low": lo, "ci_high": hi}

    def to_dict(self, *, include_costs: bool = False) -> dict[str, Any]:
        """JSON-friendly summary (optionally with the per-episode arrays)."""
        out: dict[str, Any] = {
            "mean_cost": self.mean_cost,
            "ci_low": self.ci_low,
            "ci_high": self.ci_high,
            "confidence": self.confidence,
            "std": self.std,
            "n_episodes": self.n_episodes,
            "seed": self.seed,
            "evaluator": self.evaluator,
            "excess_cost": self.excess_summary(),
            "n_terminated": None if self.terminated is None else int(np.count_nonzero(self.terminated)),
        }
        if include_costs:
            out["costs"] = self.costs.tolist()
            out["lengths"] = self.lengths.tolist()
            out["excess_costs"] = None if self.excess_costs is None else self.excess_costs.tolist()
        return out


# --------------------------------------------------------------------------- envs
def _make_registered_env(env_id: str, **kwargs: Any) -> gym.Env[Any, Any]:
    """Module-level (so picklable for ``SubprocVecEnv``) factory that registers lqr_gym's tasks first."""
    import lqr_gym  # noqa: F401  # registers the lqr_gym/ namespace in a fresh worker process

    return gym.make(env_id, **kwargs)


def _factory(env_id_or_factory: EnvSpec) -> Callable[..., gym.Env[Any, Any]]:
    if isinstance(env_id_or_factory, str):
        return functools.partial(_make_registered_env, env_id_or_factory)
    if callable(env_id_or_factory):
        return env_id_or_factory
    raise ArgumentTypeError("env_id_or_factory", f"expected an env id or a callable, got {env_id_or_factory!r}")


def _check_env_kwargs(env_kwargs: Any) -> dict[str, Any]:
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise ArgumentTypeError("env_kwargs", f"expected a dict, got {type(env_kwargs).__name__}")
    return dict(env_kwargs or {})


def make_eval_env(
    env_id_or_factory: EnvSpec,
    *,
    env_kwargs: dict[str, Any] | None = None,
    seed: int | None = 0,
    n_envs: int = 1,
    vec_env_cls: type[Any] | None = None,
    vec_env_kwargs: dict[str, Any] | None = None,
) -> VecEnv:
    """An SB3 ``VecEnv``: ``n_envs`` Monitor-wrapped copies, copy ``i`` seeded ``seed+i`` at its first reset.

    Uses :func:`stable_baselines3.common.env_util.make_vec_env` (later resets continue each copy's own
    ``np_random`` stream). :func:`evaluate` does not use it: its SB3 path reseeds every episode (episode
    ``i`` with ``seed + i``), so that both evaluators see the same episodes.

    Parameters
    ----------
    env_id_or_factory
        A registered id (``"lqr_gym/LinearPendulum-v0"``) or a callable ``(**env_kwargs) -> gym.Env``
        (picklable for ``SubprocVecEnv``).
    env_kwargs
        Keyword arguments for ``gym.make`` / the factory (e.g. ``{"horizon": 500}``).
    vec_env_cls
        ``DummyVecEnv`` (default) or ``SubprocVecEnv``.
    """
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    factory = _factory(env_id_or_factory)
    kwargs = _check_env_kwargs(env_kwargs)
    n = as_int("n_envs", n_envs, minimum=1)
    s = None if seed is None else as_int("seed", seed, minimum=0)
    return make_vec_env(factory, n_envs=n, seed=s, env_kwargs=kwargs, vec_env_cls=vec_env_cls or DummyVecEnv,
                        vec_env_kwargs=vec_env_kwargs)


def _check_agent_fits(agent: Any, obs_shape: tuple[int, ...] | None, problem: Any) -> None:
    """Early, readable errors when an lqr_gym agent does not fit the env (shape or horizon)."""
    from lqr_gym.agents.base import BaseAgent

    if not isinstance(agent, BaseAgent):
        return
    if obs_shape is not None and tuple(obs_shape) != (agent.observation_width,):
        raise InvalidArgumentError(
            "agent",
            f"expects observations of shape ({agent.observation_width},) but the env's are {tuple(obs_shape)}",
        )
    if agent.horizon is None:
        return
    try:
        env_T = int(problem.horizon)
    except (AttributeError, TypeError, ValueError):
        return
    if env_T != agent.horizon:
        raise InvalidArgumentError(
            "agent",
            f"is time-varying with horizon T={agent.horizon} but the env's episodes have T={env_T} "
            "steps; build the agent from this env (LQRAgent.from_env)",
        )


def _check_agent(agent: Any) -> None:
    if agent is None or not callable(getattr(agent, "predict", None)):
        raise ArgumentTypeError(
            "agent", "expected an object with a predict(observation, state, episode_start, deterministic) "
            f"method, got {type(agent).__name__}"
        )


def _progress_bar(progress: bool, env_id_or_factory: Any, total: int) -> Any:
    if not progress:
        return None
    from tqdm.auto import tqdm

    name = env_id_or_factory if isinstance(env_id_or_factory, str) else "env"
    return tqdm(total=total, desc=f"evaluating on {name}", unit="ep", leave=False, dynamic_ncols=True)


# --------------------------------------------------------------------------- the batched evaluator
def make_batched_env(env_id_or_factory: EnvSpec, num_envs: int, env_kwargs: dict[str, Any] | None = None,
                     ) -> gym.vector.VectorEnv[Any, Any, Any]:
    """``num_envs`` copies of a task in one vector env: the task's native vector env when it has one.

    A registered id with a ``vector_entry_point`` gives ``gym.make_vec(id, num_envs,
    vectorization_mode="vector_entry_point", **env_kwargs)`` (one NumPy step for all copies); any other id
    ``gym.make_vec(..., vectorization_mode="sync")``; a factory ``SyncVectorEnv([factory] * num_envs)``.
    """
    kwargs = _check_env_kwargs(env_kwargs)
    N = as_int("num_envs", num_envs, minimum=1)
    if isinstance(env_id_or_factory, str):
        spec = gym.spec(env_id_or_factory)
        mode = "vector_entry_point" if spec.vector_entry_point is not None else "sync"
        return gym.make_vec(env_id_or_factory, num_envs=N, vectorization_mode=mode, **kwargs)
    factory = _factory(env_id_or_factory)
    return gym.vector.SyncVectorEnv([functools.partial(factory, **kwargs)] * N)


def _vector_problem(venv: Any) -> Any:
    from lqr_gym.agents.base import env_attribute

    problem = getattr(venv.unwrapped, "problem", None)
    return problem if problem is not None else env_attribute(venv, "problem")


def _masked(infos: dict[str, Any], key: str, n: int) -> tuple[NDArray[Any] | None, NDArray[np.bool_]]:
    """A vector info entry and its ``_key`` mask (``None`` and an all-false mask when absent)."""
    value = infos.get(key)
    if value is None:
        return None, np.zeros(n, dtype=np.bool_)
    mask = infos.get("_" + key)
    return np.asarray(value), (np.ones(n, dtype=np.bool_) if mask is None else np.asarray(mask, dtype=np.bool_))


@dataclass(frozen=True)
class StepRecord:
    """One vector step of :func:`evaluate_batched`, as shown to its ``step_callback``.

    Attributes
    ----------
    t
        Step index within the episodes (0 for the first action).
    episodes
        ``(k,)`` indices ``i`` (episode seeded ``seed + i``) of the sub-envs still in their first episode,
        i.e. those whose step this was.
    infos
        The vector env's ``infos`` of the step (all sub-envs; select with ``mask``).
    mask
        ``(B,)`` which sub-envs of the batch ``episodes`` are (``infos[key][mask]`` lines up with ``episodes``).
    """

    t: int
    episodes: NDArray[np.int64]
    infos: dict[str, Any]
    mask: NDArray[np.bool_]


StepCallback = Callable[[StepRecord], None]


@dataclass
class _Batch:
    """Per-episode accumulators of one batch of sub-envs (each runs exactly one episode)."""

    cost: FloatArray
    length: NDArray[np.int64]
    excess: FloatArray
    excess_ok: NDArray[np.bool_]
    n_clipped: NDArray[np.int64]
    terminated: NDArray[np.bool_]

    @classmethod
    def zeros(cls, n: int) -> _Batch:
        return cls(np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros(n), np.ones(n, dtype=np.bool_),
                   np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.bool_))


def _run_batch(agent: Any, venv: Any, seeds: list[int] | None, on_done: Callable[[int], None] | None,
               on_step: StepCallback | None = None, first: int = 0, count: int | None = None) -> _Batch:
    """One episode in every sub-env of ``venv``, ``predict`` on the whole batch per step.

    Sub-env ``j`` is reset with ``seeds[j]``. A sub-env that finishes keeps being stepped (the vector env
    autoresets it) until every one has finished, but nothing after its first episode is recorded (nor shown
    to ``on_step``, which gets the episode indices ``first + j`` of the sub-envs still in their first episode,
    for the ``count`` first sub-envs: the last chunk's spare sub-envs are run but not counted).
    """
    B = int(venv.num_envs)
    acc = _Batch.zeros(B)
    obs, _ = venv.reset(seed=seeds)
    active = np.ones(B, dtype=np.bool_)
    all_active = True
    episode_start = np.ones(B, dtype=np.bool_)
    state: Any = None
    t = 0
    counted = np.arange(B) < (B if count is None else count)
    while True:
        actions, state = agent.predict(obs, state=state, episode_start=episode_start, deterministic=True)
        obs, rewards, terminated, truncated, infos = venv.step(actions)
        r = np.asarray(rewards, dtype=np.float64)
        if on_step is not None:
            mask = active & counted
            on_step(StepRecord(t, first + np.flatnonzero(mask), infos, mask))
        t += 1
        ex, ex_mask = _masked(infos, "excess_cost", B)
        clips, clip_mask = _masked(infos, "n_clipped", B)
        if all_active:
            acc.cost -= r
            acc.length += 1
            if ex is not None and ex_mask.all():
                acc.excess += ex
            else:
                if ex is not None:
                    acc.excess[ex_mask] += ex[ex_mask]
                acc.excess_ok &= ex_mask
            if clips is not None:
                np.copyto(acc.n_clipped, clips, where=clip_mask)
        else:
            acc.cost[active] -= r[active]
            acc.length[active] += 1
            if ex is not None:
                live = active & ex_mask
                acc.excess[live] += ex[live]
            acc.excess_ok &= ex_mask | ~active
            if clips is not None:
                np.copyto(acc.n_clipped, clips, where=clip_mask & active)
        term = np.asarray(terminated, dtype=np.bool_)
        done = (term | np.asarray(truncated, dtype=np.bool_)) & active
        if done.any():
            acc.terminated |= done & term
            active &= ~done
            all_active = False
            if on_done is not None:
                on_done(int(np.count_nonzero(done)))
            if not active.any():
                return acc
        episode_start = done


def evaluate_batched(
    agent: Any,
    env_id_or_factory: EnvSpec,
    *,
    env_kwargs: dict[str, Any] | None = None,
    n_episodes: int = 100,
    seed: int | None = 0,
    batch_size: int | None = None,
    progress: bool = False,
    confidence: float = 0.95,
    episode_callback: Callable[[int, int], None] | None = None,
    step_callback: StepCallback | None = None,
) -> EvaluationResult:
    """Mean episode cost (and exact gap data) of ``agent``: ``N`` episodes in one vector env, batched predict.

    Each step calls ``agent.predict(obs_batch, state, episode_start, deterministic=True)`` once for all
    sub-envs, threading the recurrent ``state`` (time-varying lqr_gym agents reset their clocks where
    ``episode_start`` is true, exactly as under ``evaluate_policy``). Sub-env ``j`` of batch ``b`` runs
    episode ``i = b·B + j`` reset with seed ``seed + i`` and only its first episode is recorded (the
    autoreset episodes that follow are discarded), so ``costs[i]`` is the same episode as under
    ``evaluate(..., evaluator="sb3")`` (up to ~1e-16 relative: the native vector env sums in another order,
    and SB3's ``Monitor`` rounds returns to 6 decimals).

    Parameters
    ----------
    agent
        Any ``PolicyPredictor``: an lqr_gym agent, an SB3 model or policy, a ``NormalizedPolicy``.
    env_id_or_factory, env_kwargs
        The task (see :func:`make_batched_env`).
    n_episodes
        ``N >= 2``.
    seed
        Seed of episode 0 (``None``: unseeded, no common random numbers).
    batch_size
        Sub-envs per vector env (default ``min(N, MAX_BATCH)``); more episodes run in successive batches.
    progress
        Show a tqdm progress bar over episodes (on stderr).
    confidence
        Level of the Student-t intervals.
    episode_callback
        Called as ``episode_callback(done, N)`` whenever episodes finish.
    step_callback
        Called after every vector step with a :class:`StepRecord` (the step index, the episode indices still
        running and the step's vector ``infos``), e.g. to profile ``info["excess_cost"]`` over time.

    Raises
    ------
    InvalidArgumentError
        Bad ``n_episodes``/``batch_size``/``seed``, or an lqr_gym agent whose observation width or horizon
        does not match the env.
    """
    _check_agent(agent)
    N = as_int("n_episodes", n_episodes, minimum=2)
    s0 = None if seed is None else as_int("seed", seed, minimum=0)
    B = min(N, MAX_BATCH) if batch_size is None else as_int("batch_size", batch_size, minimum=1)
    B = min(B, N)
    for name, fn in (("episode_callback", episode_callback), ("step_callback", step_callback)):
        if fn is not None and not callable(fn):
            raise ArgumentTypeError(name, f"must be callable or None, got {type(fn).__name__}")
    _factory(env_id_or_factory)  # type check before building anything
    venv = make_batched_env(env_id_or_factory, B, env_kwargs)
    bar = _progress_bar(progress, env_id_or_factory, N)
    done_total = 0

    def on_done(k: int) -> None:
        nonlocal done_total
        k = min(k, N - done_total)
        done_total += k
        if bar is not None:
            bar.update(k)
        if episode_callback is not None and k:
            episode_callback(done_total, N)

    try:
        _check_agent_fits(agent, venv.single_observation_space.shape, _vector_problem(venv))
        start = time.perf_counter()
        parts: list[_Batch] = []
        for first in range(0, N, B):
            seeds = None if s0 is None else [s0 + first + j for j in range(B)]
            parts.append(_run_batch(agent, venv, seeds, on_done, step_callback, first, min(B, N - first)))
        elapsed = time.perf_counter() - start
    finally:
        if bar is not None:
            bar.close()
        venv.close()

    def cat(name: str) -> NDArray[Any]:
        return np.concatenate([getattr(p, name) for p in parts])[:N]

    excess_ok = bool(cat("excess_ok").all())
    return EvaluationResult.from_costs(
        cat("cost"), cat("length"), confidence=confidence, seed=s0, elapsed=elapsed,
        excess_costs=cat("excess") if excess_ok else None, n_clipped=cat("n_clipped"),
        terminated=cat("terminated"), evaluator="batched",
    )


# --------------------------------------------------------------------------- the SB3 reference path
_EPISODE_KEY = "lqr_gym_episode"


class _SeededEpisodes(gym.Wrapper[Any, Any, Any, Any]):
    """Reset ``k`` of this sub-env starts episode ``first_index + k``, seeded ``seed + first_index + k``.

    At the episode's last step ``info["lqr_gym_episode"]`` holds its index and its summed
    ``info["excess_cost"]`` (``None`` if a step did not report one), which the SB3 path reads back.
    """

    def __init__(self, env: gym.Env[Any, Any], first_index: int, seed: int | None) -> None:
        super().__init__(env)
        self._next = first_index
        self._index = first_index
        self._seed = seed
        self._excess: float | None = 0.0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        self._index = self._next
        self._next += 1
        self._excess = 0.0
        s = None if self._seed is None else self._seed + self._index
        return self.env.reset(seed=s, options=options)

    def step(self, action: Any) -> Any:
        obs, reward, terminated, truncated, info = self.env.step(action)
        ex = info.get("excess_cost")
        self._excess = None if ex is None or self._excess is None else self._excess + float(ex)
        if terminated or truncated:
            info = {**info, _EPISODE_KEY: {"index": self._index, "excess_cost": self._excess}}
        return obs, reward, terminated, truncated, info


def _sb3_episode_env(factory: Callable[..., gym.Env[Any, Any]], env_kwargs: dict[str, Any], first_index: int,
                     seed: int | None) -> gym.Env[Any, Any]:
    """Module-level (picklable) thunk: the task, ``Monitor``-wrapped, then :class:`_SeededEpisodes`."""
    from stable_baselines3.common.monitor import Monitor

    return _SeededEpisodes(Monitor(factory(**env_kwargs)), first_index, seed)


def _evaluate_sb3(
    agent: Any, env_id_or_factory: EnvSpec, *, env_kwargs: dict[str, Any] | None, N: int, seed: int | None,
    n_envs: int, vec_env_cls: type[Any] | None, vec_env_kwargs: dict[str, Any] | None,
    wrapper: Callable[[VecEnv], VecEnv] | None, progress: bool, confidence: float,
    callback: Callable[[dict[str, Any], dict[str, Any]], None] | None,
    episode_callback: Callable[[int, int], None] | None,
) -> EvaluationResult:
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import DummyVecEnv

    factory = _factory(env_id_or_factory)
    kwargs = _check_env_kwargs(env_kwargs)
    n = as_int("n_envs", n_envs, minimum=1)
    # evaluate_policy gives sub-env j the first (N + j) // n of its episodes: number them contiguously.
    targets = [(N + j) // n for j in range(n)]
    firsts = np.concatenate([[0], np.cumsum(targets)[:-1]]).astype(int).tolist()
    thunks: list[Callable[[], gym.Env[Any, Any]]] = [
        functools.partial(_sb3_episode_env, factory, kwargs, firsts[j], seed) for j in range(n)
    ]
    venv = (vec_env_cls or DummyVecEnv)(thunks, **(vec_env_kwargs or {}))
    records: list[dict[str, Any]] = []
    try:
        if wrapper is not None:
            venv = wrapper(venv)
        from lqr_gym.agents.base import env_attribute

        _check_agent_fits(agent, getattr(venv.observation_space, "shape", None), env_attribute(venv, "problem"))
        bar = _progress_bar(progress, env_id_or_factory, N)

        def step_callback(local_vars: dict[str, Any], global_vars: dict[str, Any]) -> None:
            if callback is not None:
                callback(local_vars, global_vars)
            info = local_vars.get("info", {})
            if local_vars.get("done") and "episode" in info:  # exactly when evaluate_policy records one
                rec = dict(info.get(_EPISODE_KEY, {}))
                rec["n_clipped"] = info.get("n_clipped")
                rec["terminated"] = not info.get("TimeLimit.truncated", False)
                records.append(rec)
                if bar is not None:
                    bar.update(1)
                if episode_callback is not None:
                    episode_callback(len(records), N)

        start = time.perf_counter()
        try:
            rewards, lengths = evaluate_policy(
                agent, venv, n_eval_episodes=N, deterministic=True, return_episode_rewards=True,
                callback=step_callback, warn=False,
            )
        finally:
            if bar is not None:
                bar.close()
        elapsed = time.perf_counter() - start
    finally:
        venv.close()
    costs = -np.asarray(rewards, dtype=np.float64)
    lens = np.asarray(lengths, dtype=np.int64)
    index = [r.get("index") for r in records]
    order = np.arange(N)
    if len(records) == N and sorted(i for i in index if i is not None) == list(range(N)):
        order = np.argsort(np.asarray(index))  # episode i (seed + i) first: the batched evaluator's order
    else:  # pragma: no cover - only when a user wrapper hides the infos
        records = [{} for _ in range(N)]
    recs = [records[i] for i in order]
    excess = [r.get("excess_cost") for r in recs]
    clips = [r.get("n_clipped") for r in recs]
    return EvaluationResult.from_costs(
        costs[order], lens[order], confidence=confidence, seed=seed, elapsed=elapsed,
        excess_costs=None if any(e is None for e in excess) else np.asarray(excess, dtype=np.float64),
        n_clipped=None if any(c is None for c in clips) else np.asarray(clips, dtype=np.int64),
        terminated=np.asarray([bool(r.get("terminated", False)) for r in recs]), evaluator="sb3",
    )


# --------------------------------------------------------------------------- the entry point
def evaluate(
    agent: Any,
    env_id_or_factory: EnvSpec,
    *,
    env_kwargs: dict[str, Any] | None = None,
    n_episodes: int = 100,
    seed: int | None = 0,
    evaluator: str = "batched",
    batch_size: int | None = None,
    n_envs: int = 1,
    vec_env_cls: type[Any] | None = None,
    vec_env_kwargs: dict[str, Any] | None = None,
    wrapper: Callable[[VecEnv], VecEnv] | None = None,
    progress: bool = False,
    confidence: float = 0.95,
    callback: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
    episode_callback: Callable[[int, int], None] | None = None,
) -> EvaluationResult:
    """Mean episode cost of ``agent`` with a confidence interval (and the exact-gap data on exact tasks).

    Episode ``i`` is reset with seed ``seed + i`` by both evaluators, so every agent, and both evaluators,
    see the same episodes.

    * ``evaluator="batched"`` (default): :func:`evaluate_batched`.
    * ``evaluator="sb3"``: SB3's ``evaluate_policy(agent, env, n_eval_episodes=N, deterministic=True,
      return_episode_rewards=True)`` on ``n_envs`` ``Monitor``-wrapped copies (``DummyVecEnv`` or
      ``vec_env_cls``), each episode reseeded; the episodes are put back in seed order. The reference path.

    Parameters
    ----------
    agent
        Any ``PolicyPredictor``: an lqr_gym agent, an SB3 model or policy.
    env_id_or_factory, env_kwargs
        A registered id or a callable ``(**env_kwargs) -> gym.Env`` (picklable for ``SubprocVecEnv``).
    n_episodes
        ``N >= 2``.
    seed
        Seed of episode 0 (``None``: unseeded).
    evaluator
        ``"batched"`` or ``"sb3"`` (:data:`EVALUATORS`).
    batch_size
        Batched evaluator only: sub-envs per vector env.
    n_envs, vec_env_cls, vec_env_kwargs, wrapper, callback
        SB3 path only. ``wrapper`` is a ``VecEnv -> VecEnv`` applied on top (the Monitor sits below it, so
        costs stay in the task's units); ``callback`` is passed on to ``evaluate_policy`` (called with
        ``(locals(), globals())`` after every sub-env step).
    progress
        Show a tqdm progress bar over episodes (on stderr).
    confidence
        Level of the Student-t intervals.
    episode_callback
        Called as ``episode_callback(done, N)`` as episodes finish.

    Raises
    ------
    InvalidArgumentError
        Bad ``n_episodes``/``n_envs``/``seed``/``evaluator``, an SB3-only argument with the batched
        evaluator, or an lqr_gym agent whose observation width or horizon does not match the env.
    """
    _check_agent(agent)
    if evaluator not in EVALUATORS:
        raise InvalidArgumentError("evaluator", f"must be one of {', '.join(EVALUATORS)}, got {evaluator!r}")
    N = as_int("n_episodes", n_episodes, minimum=2)
    s = None if seed is None else as_int("seed", seed, minimum=0)
    _factory(env_id_or_factory)
    if evaluator == "batched":
        sb3_only = {"n_envs": n_envs != 1, "vec_env_cls": vec_env_cls is not None,
                    "vec_env_kwargs": vec_env_kwargs is not None, "wrapper": wrapper is not None,
                    "callback": callback is not None}
        for name, given in sb3_only.items():
            if given:
                raise InvalidArgumentError(name, "is an argument of the SB3 path: pass evaluator='sb3'")
        return evaluate_batched(agent, env_id_or_factory, env_kwargs=env_kwargs, n_episodes=N, seed=s,
                                batch_size=batch_size, progress=progress, confidence=confidence,
                                episode_callback=episode_callback)
    if batch_size is not None:
        raise InvalidArgumentError("batch_size", "is an argument of the batched evaluator, not of evaluator='sb3'")
    return _evaluate_sb3(agent, env_id_or_factory, env_kwargs=env_kwargs, N=N, seed=s, n_envs=n_envs,
                         vec_env_cls=vec_env_cls, vec_env_kwargs=vec_env_kwargs, wrapper=wrapper,
                         progress=progress, confidence=confidence, callback=callback,
                         episode_callback=episode_callback)
