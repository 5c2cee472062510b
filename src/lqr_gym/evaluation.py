"""Monte Carlo evaluation of any policy through stable-baselines3's ``evaluate_policy``; the gap to ``J*``.

The evaluation protocol of the package (``DESIGN.md``): ``J(policy)`` is the mean *undiscounted episode
cost* (``cost = −return``) over ``N`` episodes from the env's initial distribution, reported with a 95%
Student-t confidence interval; every agent is scored on the same seeded ``Monitor``-wrapped vector env, so
they all see the same initial states (and, on stochastic tasks, the same noise draws). ``J*`` is the
analytic optimum of the same protocol (``LQRAgent.from_env(env).expected_cost()``), and
``gap = (J − J*) / J*``.

:func:`evaluate` accepts anything with SB3's ``predict(observation, state, episode_start, deterministic)``:
lqr_gym agents, SB3 models (``PPO``, ``SAC``, ...) and policies. It imports stable-baselines3, which is an
optional dependency (``pip install lqr_gym[rl]``).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import scipy.stats
from numpy.typing import ArrayLike, NDArray
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.validation import as_finite_array, as_int

__all__ = ["EvaluationResult", "Gap", "evaluate", "make_eval_env"]

FloatArray = NDArray[np.float64]
EnvSpec = str | Callable[..., gym.Env[Any, Any]]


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


@dataclass(frozen=True, eq=False)
class EvaluationResult:
    """Per-episode costs and their summary.

    Attributes
    ----------
    costs
        ``(N,)`` episode costs (``−`` the Monitor's episode returns), in the order SB3 collected them.
    lengths
        ``(N,)`` episode lengths.
    mean_cost, std
        Sample mean and sample standard deviation (``ddof=1``) of ``costs``.
    ci_low, ci_high
        Student-t confidence interval of the mean at level ``confidence``.
    confidence
        The interval's level (0.95 by default).
    seed
        Seed of the evaluation env (``None``: unseeded).
    elapsed
        Wall-clock seconds the evaluation took (informational).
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

    @classmethod
    def from_costs(
        cls,
        costs: ArrayLike,
        lengths: ArrayLike | None = None,
        *,
        confidence: float = 0.95,
        seed: int | None = None,
        elapsed: float = 0.0,
    ) -> EvaluationResult:
        """Summarise episode costs: mean, ``ddof=1`` std and a Student-t interval ``mean ± t_{N−1} s/√N``.

        Raises
        ------
        InvalidArgumentError
            Fewer than 2 costs (no interval), NaN/inf costs, or ``confidence`` outside (0, 1).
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
        mean = float(np.mean(c))
        std = float(np.std(c, ddof=1))
        half = float(scipy.stats.t.ppf(0.5 + conf / 2.0, df=n - 1)) * std / math.sqrt(n)
        lens = np.full(n, -1, dtype=np.int64) if lengths is None else np.asarray(lengths, dtype=np.int64)
        if lens.shape != (n,):
            raise InvalidArgumentError("lengths", f"expected shape ({n},), got {lens.shape}")
        c.setflags(write=False)
        lens.setflags(write=False)
        return cls(costs=c, lengths=lens, mean_cost=mean, std=std, ci_low=mean - half, ci_high=mean + half,
                   confidence=conf, seed=seed, elapsed=float(elapsed))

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

    def contains(self, value: float, *, rtol: float = 1e-6, atol: float = 1e-6) -> bool:
        """True when ``value`` lies in the interval, widened by ``atol + rtol·|value|``.

        The small slack absorbs float32 observations and the Monitor's 6-decimal rounding of returns, so a
        deterministic task with a zero-width interval still agrees with its analytic cost.
        """
        slack = atol + rtol * abs(float(value))
        return self.ci_low - slack <= float(value) <= self.ci_high + slack

    def gap(self, j_star: float) -> Gap:
        """``(J − J*) / |J*|`` with its interval (``J*`` is exact, so only ``J`` carries uncertainty).

        Raises
        ------
        InvalidArgumentError
            If ``j_star`` is zero or not finite (the relative gap is undefined).
        """
        js = float(j_star)
        if not math.isfinite(js) or js == 0.0:
            raise InvalidArgumentError(
                "j_star", f"must be finite and non-zero for a relative gap, got {j_star!r}"
            )
        scale = abs(js)
        return Gap(value=(self.mean_cost - js) / scale, ci_low=(self.ci_low - js) / scale,
                   ci_high=(self.ci_high - js) / scale, j_star=js)

    def to_dict(self, *, include_costs: bool = False) -> dict[str, Any]:
        """JSON-friendly summary (optionally with the per-episode costs)."""
        out: dict[str, Any] = {
            "mean_cost": self.mean_cost,
            "ci_low": self.ci_low,
            "ci_high": self.ci_high,
            "confidence": self.confidence,
            "std": self.std,
            "n_episodes": self.n_episodes,
            "seed": self.seed,
        }
        if include_costs:
            out["costs"] = self.costs.tolist()
            out["lengths"] = self.lengths.tolist()
        return out


# --------------------------------------------------------------------------- envs
def _make_registered_env(env_id: str, **kwargs: Any) -> gym.Env[Any, Any]:
    """Module-level (so picklable for ``SubprocVecEnv``) factory that registers lqr_gym's tasks first."""
    import lqr_gym  # noqa: F401  # registers the lqr_gym/ namespace in a fresh worker process

    return gym.make(env_id, **kwargs)


def make_eval_env(
    env_id_or_factory: EnvSpec,
    *,
    env_kwargs: dict[str, Any] | None = None,
    seed: int | None = 0,
    n_envs: int = 1,
    vec_env_cls: type[DummyVecEnv] | type[SubprocVecEnv] = DummyVecEnv,
    vec_env_kwargs: dict[str, Any] | None = None,
) -> VecEnv:
    """The evaluation env: ``n_envs`` Monitor-wrapped copies in one vector env, copy ``i`` seeded ``seed+i``.

    Uses :func:`stable_baselines3.common.env_util.make_vec_env`, so the seeds reach each env at its first
    ``reset`` and later resets continue its own ``np_random`` stream: two evaluations with the same
    arguments see identical initial states (and noise), whatever the policy.

    Parameters
    ----------
    env_id_or_factory
        A registered id (``"lqr_gym/LinearPendulum-v0"``) or a callable ``(**env_kwargs) -> gym.Env``
        (picklable for ``SubprocVecEnv``).
    env_kwargs
        Keyword arguments for ``gym.make`` / the factory (e.g. ``{"horizon": 500}``).
    """
    if isinstance(env_id_or_factory, str):
        factory: Callable[..., gym.Env[Any, Any]] = functools.partial(_make_registered_env, env_id_or_factory)
    elif callable(env_id_or_factory):
        factory = env_id_or_factory
    else:
        raise ArgumentTypeError(
            "env_id_or_factory", f"expected an env id or a callable, got {env_id_or_factory!r}"
        )
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise ArgumentTypeError("env_kwargs", f"expected a dict, got {type(env_kwargs).__name__}")
    n = as_int("n_envs", n_envs, minimum=1)
    s = None if seed is None else as_int("seed", seed, minimum=0)
    return make_vec_env(factory, n_envs=n, seed=s, env_kwargs=env_kwargs or {}, vec_env_cls=vec_env_cls,
                        vec_env_kwargs=vec_env_kwargs)


def _check_agent_fits(agent: Any, venv: VecEnv) -> None:
    """Early, readable errors when an lqr_gym agent does not fit the env (shape or horizon)."""
    from lqr_gym.agents.base import BaseAgent

    if not isinstance(agent, BaseAgent):
        return
    shape = getattr(venv.observation_space, "shape", None)
    if shape is not None and tuple(shape) != (agent.observation_width,):
        raise InvalidArgumentError(
            "agent",
            f"expects observations of shape ({agent.observation_width},) but the env's are {tuple(shape)}",
        )
    if agent.horizon is None:
        return
    try:
        problem = venv.get_attr("problem", indices=[0])[0]
        env_T = int(problem.horizon)
    except (AttributeError, TypeError, ValueError):
        return
    if env_T != agent.horizon:
        raise InvalidArgumentError(
            "agent",
            f"is time-varying with horizon T={agent.horizon} but the env's episodes have T={env_T} "
            "steps; build the agent from this env (LQRAgent.from_env)",
        )


def evaluate(
    agent: Any,
    env_id_or_factory: EnvSpec,
    *,
    env_kwargs: dict[str, Any] | None = None,
    n_episodes: int = 100,
    seed: int | None = 0,
    n_envs: int = 1,
    vec_env_cls: type[DummyVecEnv] | type[SubprocVecEnv] = DummyVecEnv,
    vec_env_kwargs: dict[str, Any] | None = None,
    wrapper: Callable[[VecEnv], VecEnv] | None = None,
    progress: bool = False,
    confidence: float = 0.95,
    callback: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
) -> EvaluationResult:
    """Mean episode cost of ``agent`` with a confidence interval, measured by SB3's ``evaluate_policy``.

    Runs ``evaluate_policy(agent, env, n_eval_episodes=n_episodes, deterministic=True,
    return_episode_rewards=True)`` on :func:`make_eval_env`'s seeded, Monitor-wrapped vector env and
    returns ``cost = −return`` per episode. Time-varying lqr_gym agents get their time index reset by
    ``evaluate_policy``'s ``episode_start`` plumbing.

    Parameters
    ----------
    agent
        Any ``PolicyPredictor``: an lqr_gym agent, an SB3 model or policy.
    env_id_or_factory, env_kwargs, seed, n_envs, vec_env_cls, vec_env_kwargs
        See :func:`make_eval_env`. With the same ``seed`` and ``n_envs`` every agent sees the same episodes.
    n_episodes
        ``N >= 2`` (divided among the ``n_envs`` sub-envs as ``evaluate_policy`` does).
    wrapper
        Optional ``VecEnv -> VecEnv`` applied on top (e.g. a loaded ``VecNormalize`` for a model trained with
        one); the Monitor sits below it, so costs stay in the task's own units.
    progress
        Show a tqdm progress bar over episodes (on stderr).
    confidence
        Level of the Student-t interval.
    callback
        Passed on to ``evaluate_policy``: called with ``(locals(), globals())`` after every sub-env step
        (``locals()["info"]`` is that step's info, ``locals()["done"]`` its done flag).

    Raises
    ------
    InvalidArgumentError
        Bad ``n_episodes``/``n_envs``/``seed``, or an lqr_gym agent whose observation width or horizon does
        not match the env.
    """
    if agent is None or not callable(getattr(agent, "predict", None)):
        raise ArgumentTypeError(
            "agent", "expected an object with a predict(observation, state, episode_start, deterministic) "
            f"method, got {type(agent).__name__}"
        )
    N = as_int("n_episodes", n_episodes, minimum=2)
    venv = make_eval_env(env_id_or_factory, env_kwargs=env_kwargs, seed=seed, n_envs=n_envs,
                         vec_env_cls=vec_env_cls, vec_env_kwargs=vec_env_kwargs)
    try:
        if wrapper is not None:
            venv = wrapper(venv)
        _check_agent_fits(agent, venv)
        step_callback = callback
        bar = None
        if progress:
            from tqdm.auto import tqdm

            name = env_id_or_factory if isinstance(env_id_or_factory, str) else "env"
            bar = tqdm(total=N, desc=f"evaluating on {name}", unit="ep", leave=False, dynamic_ncols=True)
            user_callback = callback

            def step_callback(local_vars: dict[str, Any], global_vars: dict[str, Any]) -> None:
                if user_callback is not None:
                    user_callback(local_vars, global_vars)
                if local_vars.get("done"):
                    assert bar is not None
                    bar.update(1)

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
    return EvaluationResult.from_costs(costs, np.asarray(lengths, dtype=np.int64), confidence=confidence,
                                       seed=None if seed is None else int(seed), elapsed=elapsed)
