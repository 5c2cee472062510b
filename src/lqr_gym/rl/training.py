"""Train, save and load one stable-baselines3 model on an lqr_gym task.

* :func:`train_model` builds the model from a :class:`~lqr_gym.rl.zoo.ZooEntry` (``VecNormalize`` when the
  entry asks for it, exactly as rl-zoo3 does), seeds everything (``set_random_seed``, the model's ``seed``,
  the training envs' seeds), runs single-threaded torch so that the same seed gives the same numbers in any
  process, and scores the policy periodically with :class:`LearningCurveCallback` on the *evaluation
  protocol* — the same :func:`lqr_gym.evaluation.evaluate` call, seeds and initial states that score the
  analytic agents — so the learning curve and ``J*`` are directly comparable.
* A policy trained on normalised observations is only meaningful with its normalisation:
  :class:`NormalizedPolicy` is the ``PolicyPredictor`` that applies the frozen statistics and then calls the
  model, so every learned agent is evaluated on the raw task like the analytic ones.
* :func:`save_model` writes one self-contained SB3 zip (the normalisation statistics and the algorithm name
  are stored as plain JSON attributes inside it); :func:`load_policy` reads it, or any SB3 / rl-zoo3 zip,
  back as a ``PolicyPredictor`` without unpickling (``lqr-gym evaluate ENV --agent PATH.zip``).
"""

from __future__ import annotations

import copy
import functools
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.callbacks import BaseCallback, CallbackList

from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl.sb3_io import ALGO_ATTR, NORM_ATTR
from lqr_gym.rl.zoo import ALGORITHMS, ZooEntry, algorithm_class, keep_best_count, model_kwargs

__all__ = [
    "SELECTION_SEED",
    "CurvePoint",
    "EvalProtocol",
    "KeepBest",
    "LearningCurveCallback",
    "NormalizedPolicy",
    "ProgressReporter",
    "TrainedModel",
    "exact_linear_policy_cost",
    "keep_best_callback",
    "linear_policy_gains",
    "load_policy",
    "make_training_env",
    "save_model",
    "single_threaded_torch",
    "train_model",
]

#: ``reporter(phase, done, total)`` — progress of one unit (``phase`` is ``"train"`` or ``"eval"``).
ProgressReporter = Callable[[str, int, int], None]

_NORM_ATTR = NORM_ATTR
_ALGO_ATTR = ALGO_ATTR


@dataclass(frozen=True)
class EvalProtocol:
    """The evaluation protocol every agent of a comparison is scored on (DESIGN.md, "Evaluation protocol").

    Attributes
    ----------
    env_id, env_kwargs
        The task.
    n_episodes
        Episodes of the final evaluation.
    seed
        Seed of the evaluation episodes: the same for every agent, so every agent sees the same initial
        states (and, on stochastic tasks, the same noise).
    """

    env_id: str
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    n_episodes: int = 100
    seed: int = 1_000_003
    evaluator: str = "batched"

    def evaluate(
        self, agent: Any, n_episodes: int | None = None, reporter: ProgressReporter | None = None
    ) -> Any:
        """Score ``agent`` with :func:`lqr_gym.evaluation.evaluate` (``evaluator``: batched or SB3's).

        Episode ``i`` is reset with seed ``seed + i`` by both evaluators, so the first ``j`` episodes of any
        evaluation are the same ``j`` initial states. ``reporter("eval", done, n)`` is called as episodes
        finish.
        """
        from lqr_gym.evaluation import evaluate

        n = self.n_episodes if n_episodes is None else n_episodes
        on_episodes = None if reporter is None else (lambda done, total: reporter("eval", done, total))
        if self.evaluator == "sb3":
            return evaluate(
                agent, self.env_id, env_kwargs=dict(self.env_kwargs), n_episodes=n, seed=self.seed, n_envs=n,
                evaluator="sb3", episode_callback=on_episodes,
            )
        return evaluate(agent, self.env_id, env_kwargs=dict(self.env_kwargs), n_episodes=n, seed=self.seed,
                        evaluator=self.evaluator, episode_callback=on_episodes)


class NormalizedPolicy:
    """A trained SB3 model behind SB3's ``PolicyPredictor`` protocol, with frozen observation normalisation.

    ``predict(obs)`` returns ``model.predict(clip((obs − mean)/sqrt(var + eps), −clip_obs, clip_obs))`` —
    what ``VecNormalize`` feeds the model during training — or ``model.predict(obs)`` without statistics.

    Parameters
    ----------
    model
        The SB3 model.
    obs_mean, obs_var, clip_obs, epsilon
        ``VecNormalize``'s ``obs_rms.mean``, ``obs_rms.var``, ``clip_obs`` and ``epsilon`` (``None``: no
        normalisation).
    """

    def __init__(
        self,
        model: Any,
        obs_mean: NDArray[np.float64] | None = None,
        obs_var: NDArray[np.float64] | None = None,
        clip_obs: float = 10.0,
        epsilon: float = 1e-8,
    ) -> None:
        self.model = model
        self.obs_mean = None if obs_mean is None else np.asarray(obs_mean, dtype=np.float64).copy()
        self.obs_var = None if obs_var is None else np.asarray(obs_var, dtype=np.float64).copy()
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.normalization_source: str | None = None
        """Where the statistics came from, when loaded by :func:`load_policy` (a file name)."""

    @classmethod
    def from_model(cls, model: Any) -> NormalizedPolicy:
        """Snapshot the model's current ``VecNormalize`` statistics (or the ones stored in its zip)."""
        vn = model.get_vec_normalize_env()
        if vn is not None and vn.norm_obs:
            return cls(model, vn.obs_rms.mean, vn.obs_rms.var, vn.clip_obs, vn.epsilon)
        stored = getattr(model, _NORM_ATTR, None)
        if stored:
            return cls(model, np.asarray(stored["mean"]), np.asarray(stored["var"]),
                       stored["clip_obs"], stored["epsilon"])
        return cls(model)

    @property
    def normalization(self) -> dict[str, Any] | None:
        """The statistics as plain JSON (``None`` without normalisation)."""
        if self.obs_mean is None or self.obs_var is None:
            return None
        return {"mean": self.obs_mean.tolist(), "var": self.obs_var.tolist(),
                "clip_obs": self.clip_obs, "epsilon": self.epsilon}

    def normalize(self, observation: NDArray[Any]) -> NDArray[Any]:
        """Apply the frozen statistics to an observation or a batch of observations."""
        if self.obs_mean is None or self.obs_var is None:
            return observation
        scale = np.sqrt(self.obs_var + self.epsilon)
        obs = (np.asarray(observation, dtype=np.float64) - self.obs_mean) / scale
        return np.clip(obs, -self.clip_obs, self.clip_obs).astype(np.float32)

    def predict(
        self,
        observation: NDArray[Any],
        state: tuple[NDArray[Any], ...] | None = None,
        episode_start: NDArray[Any] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[Any], tuple[NDArray[Any], ...] | None]:
        """SB3's ``predict`` on normalised observations (see the class docstring)."""
        action, new_state = self.model.predict(
            self.normalize(observation), state=state, episode_start=episode_start, deterministic=deterministic
        )
        return action, new_state


@dataclass(frozen=True)
class CurvePoint:
    """One point of a learning curve: the policy after ``timesteps`` steps, scored on the protocol.

    ``excess_*`` are the mean episode excess cost ``Σ_t info["excess_cost"]`` (the exact gap's numerator,
    an unbiased estimate of ``J^π − J*``) and its 95% Student-t interval over the point's episodes, on
    tasks that report it (``None`` elsewhere).
    """

    timesteps: int
    mean_cost: float
    ci_low: float
    ci_high: float
    excess_mean: float | None = None
    excess_ci_low: float | None = None
    excess_ci_high: float | None = None


def _result_stats(result: Any) -> tuple[float, float, float, float | None, float | None, float | None]:
    summary = result.excess_summary() if hasattr(result, "excess_summary") else None
    excess: tuple[float | None, float | None, float | None] = (None, None, None)
    if summary is not None:
        excess = (float(summary["mean"]), float(summary["ci_low"]), float(summary["ci_high"]))
    return (float(result.mean_cost), float(result.ci_low), float(result.ci_high), *excess)


class LearningCurveCallback(BaseCallback):
    """SB3 callback scoring the current policy every ``eval_freq`` steps on the evaluation protocol.

    Points are taken at ``t = 0`` (the untrained policy) and whenever ``num_timesteps`` crosses the next
    multiple of ``eval_freq``; the time spent evaluating is tracked so the training wall time can exclude it.

    Parameters
    ----------
    protocol
        The comparison's evaluation protocol (same seeds and initial states as every other agent).
    eval_freq
        Steps between points.
    n_episodes
        Episodes per point.
    total
        Training budget (for progress reports).
    reporter
        Progress hook ``reporter("train", done, total)``, called about 200 times per run.
    """

    def __init__(
        self,
        protocol: EvalProtocol,
        eval_freq: int,
        n_episodes: int,
        total: int,
        reporter: ProgressReporter | None = None,
    ) -> None:
        super().__init__(verbose=0)
        self.protocol = protocol
        self.eval_freq = max(int(eval_freq), 1)
        self.n_episodes = int(n_episodes)
        self.total = int(total)
        self.reporter = reporter
        self.points: list[CurvePoint] = []
        self.eval_time = 0.0
        self._next = 0
        self._last_report = 0

    def score(self) -> None:
        """Evaluate the current policy now and append a point."""
        start = time.perf_counter()
        res = self.protocol.evaluate(NormalizedPolicy.from_model(self.model), n_episodes=self.n_episodes)
        self.points.append(CurvePoint(int(self.num_timesteps), *_result_stats(res)))
        self.eval_time += time.perf_counter() - start
        self._next = (self.num_timesteps // self.eval_freq + 1) * self.eval_freq

    def _on_training_start(self) -> None:
        self.score()

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self.score()
        if self.reporter is not None and self.num_timesteps - self._last_report >= max(self.total // 200, 1):
            self._last_report = self.num_timesteps
            self.reporter("train", min(int(self.num_timesteps), self.total), self.total)
        return True


#: Seed of :class:`KeepBest`'s selection episodes (episode ``i`` is reset with ``seed + i``): distinct from the
#: comparison's evaluation seed (:attr:`EvalProtocol.seed`) and from ``scripts/tune.py``'s, so that choosing a
#: checkpoint never sees an episode it is then scored on.
SELECTION_SEED = 3_000_017


class KeepBest(BaseCallback):
    """Model selection on held-out episodes: the learner's best checkpoint, not its last iterate.

    Every ``eval_freq`` environment steps, and once more when training ends, the current (deterministic)
    policy is scored on ``n_eval_episodes`` *selection* episodes: the task (``env_id``, ``env_kwargs``) reset
    with seeds ``seed + i``, the same episodes at every score (common random numbers), none of them an
    evaluation episode of the comparison. The policy's parameters at the lowest mean episode cost are copied,
    and put back into the model when training ends: what is then saved and scored is that checkpoint. This
    is rl-zoo3's "best model" (``EvalCallback``), kept in the model rather than in a second file. On a task
    with an exact optimum the score is the mean episode sum of ``info["excess_cost"]`` (the exact-gap
    estimator's numerator: on common starts it ranks checkpoints as the cost does, without the process
    noise), elsewhere the mean episode cost.

    A zoo entry asks for it with rl-zoo3's ``callback`` key::

        callback:
          - lqr_gym.rl.training.KeepBest:
              eval_freq: 25000
              n_eval_episodes: 20

    :func:`train_model` selects on the comparison's task (the protocol's ``env_id`` and ``env_kwargs``, not
    the entry's training-only ``env_kwargs``); in rl-zoo3, where only the keyword arguments above are given,
    it selects on the training env's task (its ``spec``).

    Parameters
    ----------
    eval_freq
        Environment steps (summed over the training envs) between scores.
    n_eval_episodes
        Selection episodes per score.
    seed
        Seed of the selection episodes (default :data:`SELECTION_SEED`).
    env_id, env_kwargs
        The selection task (default: the training env's ``spec``).

    Attributes
    ----------
    best_cost, best_timesteps
        The selected checkpoint's score (mean excess or episode cost on the selection episodes) and step
        count (``None`` before training ends).
    selection_steps
        Environment steps of every selection episode: samples the learner spends besides its budget.

    Raises
    ------
    InvalidArgumentError
        Naming ``eval_freq`` or ``n_eval_episodes`` if it is not a positive integer.
    """

    def __init__(self, eval_freq: int, n_eval_episodes: int = 20, seed: int = SELECTION_SEED,
                 env_id: str | None = None, env_kwargs: Mapping[str, Any] | None = None) -> None:
        super().__init__(verbose=0)
        self.eval_freq = keep_best_count("eval_freq", eval_freq)
        self.n_eval_episodes = keep_best_count("n_eval_episodes", n_eval_episodes)
        self.seed = keep_best_count("seed", seed, minimum=0)
        self.env_id = env_id
        self.env_kwargs = dict(env_kwargs or {})
        self.best_cost: float | None = None
        self.best_timesteps: int | None = None
        self.selection_steps = 0
        self._best_state: dict[str, Any] | None = None
        self._next = eval_freq
        self._protocol: EvalProtocol | None = None

    def _init_callback(self) -> None:
        if self.env_id is None:
            spec = self.training_env.get_attr("spec", indices=[0])[0]
            self.env_id, self.env_kwargs = spec.id, dict(spec.kwargs)
        self._protocol = EvalProtocol(self.env_id, self.env_kwargs, n_episodes=self.n_eval_episodes,
                                      seed=self.seed)

    def _score(self) -> None:
        assert self._protocol is not None
        res = self._protocol.evaluate(NormalizedPolicy.from_model(self.model))
        lengths = np.asarray(res.lengths)
        assert (lengths >= 0).all(), "both evaluators report every episode's length"
        self.selection_steps += int(lengths.sum())
        # On a task with an exact optimum the episodes' summed optimal advantages (``info["excess_cost"]``):
        # on the same starts they rank policies as the costs do, without the task's own noise.
        excess = getattr(res, "excess_costs", None)
        cost = float(res.mean_cost) if excess is None else float(np.mean(excess))
        if self.best_cost is None or cost < self.best_cost:
            self.best_cost, self.best_timesteps = cost, int(self.model.num_timesteps)
            self._best_state = copy.deepcopy(self.model.policy.state_dict())

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._score()
            self._next = (self.num_timesteps // self.eval_freq + 1) * self.eval_freq
        return True

    def _on_training_end(self) -> None:
        self._score()  # the last iterate is a candidate too
        assert self._best_state is not None
        self.model.policy.load_state_dict(self._best_state)


def keep_best_callback(entry: ZooEntry, env_id: str, env_kwargs: Mapping[str, Any]) -> KeepBest | None:
    """The entry's :class:`KeepBest` (its ``callback`` key), selecting on the task ``env_id``/``env_kwargs``
    as it is scored (not on the entry's training-only ``env_kwargs``); ``None`` without one."""
    kwargs = entry.keep_best_kwargs()
    return None if kwargs is None else KeepBest(**kwargs, env_id=env_id, env_kwargs=env_kwargs)


class single_threaded_torch:
    """Context manager: ``torch.set_num_threads(1)`` inside, the previous value restored after.

    One thread makes CPU results independent of the process they run in (``--jobs N`` equals ``--jobs 1``)
    and stops N workers from oversubscribing the cores.
    """

    def __enter__(self) -> single_threaded_torch:
        import torch

        self._previous = torch.get_num_threads()
        torch.set_num_threads(1)
        return self

    def __exit__(self, *exc: object) -> None:
        import torch

        torch.set_num_threads(self._previous)


def _make_env(env_id: str, **kwargs: Any) -> Any:
    """Module-level (picklable) factory registering lqr_gym's tasks first (fresh worker processes)."""
    import gymnasium as gym

    import lqr_gym  # noqa: F401

    return gym.make(env_id, **kwargs)


def make_training_env(
    env_id: str,
    *,
    env_kwargs: Mapping[str, Any] | None,
    n_envs: int,
    seed: int,
    normalize_kwargs: Mapping[str, Any] | None,
    wrapper: Callable[[Any], Any] | None = None,
) -> Any:
    """The training ``VecEnv``: ``n_envs`` monitored copies (``DummyVecEnv``), seeded, then ``wrapper`` (the
    entry's ``vec_env_wrapper``, :meth:`~lqr_gym.rl.zoo.ZooEntry.vec_env_wrapper`), then ``VecNormalize``
    (rl-zoo3's order)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    # A factory, not the id: SB3 would add render_mode="rgb_array", which lqr_gym's envs refuse.
    factory = functools.partial(_make_env, env_id)
    env = make_vec_env(factory, n_envs=n_envs, seed=seed, env_kwargs=dict(env_kwargs or {}))
    if wrapper is not None:
        env = wrapper(env)
    if normalize_kwargs is not None:
        env = VecNormalize(env, **dict(normalize_kwargs))
    return env


@dataclass
class TrainedModel:
    """A trained model and what the comparison records about its training."""

    model: Any
    policy: NormalizedPolicy
    curve: list[CurvePoint]
    timesteps: int
    train_wall_time: float
    eval_wall_time: float
    #: With the entry's :class:`KeepBest`: the kept checkpoint's step count and selection cost, and the
    #: environment steps spent on selection (besides ``timesteps``); ``None`` without it.
    selection: dict[str, Any] | None = None


def train_model(
    entry: ZooEntry,
    *,
    seed: int,
    protocol: EvalProtocol,
    curve_points: int = 10,
    curve_episodes: int = 10,
    tensorboard_log: str | None = None,
    reporter: ProgressReporter | None = None,
    verbose: int = 0,
    train_env_kwargs: Mapping[str, Any] | None = None,
) -> TrainedModel:
    """Train ``entry.algo`` on ``protocol.env_id`` for ``entry.n_timesteps`` steps from ``seed``.

    Parameters
    ----------
    entry
        Zoo hyperparameters (with any overrides).
    seed
        Training seed: ``set_random_seed(seed)``, the model's ``seed`` and the training envs' seeds.
    protocol
        The evaluation protocol; the learning curve uses it with ``curve_episodes`` episodes.
    curve_points
        Number of learning-curve points after ``t = 0`` (``eval_freq = n_timesteps // curve_points``).
    tensorboard_log
        Directory for SB3's TensorBoard logs (``None``: none).
    reporter
        Progress hook ``reporter("train", done, total)``.
    train_env_kwargs
        Keyword arguments of the *training* env, merged over ``protocol.env_kwargs`` and the zoo entry's
        ``env_kwargs`` (e.g. a shorter ``horizon`` to train on); the learning curve and every score use the
        protocol's task unchanged.

    Returns
    -------
    TrainedModel
        ``train_wall_time`` excludes the time spent on learning-curve evaluations.
    """
    from stable_baselines3.common.utils import set_random_seed

    if curve_points < 1:
        raise InvalidArgumentError("curve_points", f"must be >= 1, got {curve_points}")
    total = entry.n_timesteps
    with single_threaded_torch():
        set_random_seed(seed)
        env = make_training_env(
            protocol.env_id,
            env_kwargs={**protocol.env_kwargs, **entry.train_env_kwargs, **(train_env_kwargs or {})},
            n_envs=entry.n_envs, seed=seed,
            normalize_kwargs=entry.normalize_kwargs(), wrapper=entry.vec_env_wrapper(),
        )
        cls = algorithm_class(entry.algo)
        n_actions = int(np.prod(env.action_space.shape))
        kwargs = model_kwargs(entry, n_actions)
        model = cls(entry.policy, env, seed=seed, verbose=verbose, tensorboard_log=tensorboard_log, **kwargs)
        callback = LearningCurveCallback(
            protocol, max(total // curve_points, 1), curve_episodes, total, reporter
        )
        keep_best = keep_best_callback(entry, protocol.env_id, protocol.env_kwargs)
        callbacks: list[BaseCallback] = [callback] if keep_best is None else [callback, keep_best]
        start = time.perf_counter()
        model.learn(total_timesteps=total, callback=CallbackList(callbacks), tb_log_name=f"{entry.algo}_seed{seed}")
        wall = time.perf_counter() - start
        # The final policy (with KeepBest: the kept checkpoint, put back when training ended): a point taken at
        # the same step count during the last rollout predates the last gradient update (PPO/A2C update after
        # collecting), so it is replaced.
        if callback.points and callback.points[-1].timesteps >= model.num_timesteps:
            callback.points.pop()
        callback.score()
        if reporter is not None:
            reporter("train", total, total)
        policy = NormalizedPolicy.from_model(model)
        setattr(model, _NORM_ATTR, policy.normalization)
        setattr(model, _ALGO_ATTR, entry.algo)
        env.close()
    return TrainedModel(
        model=model,
        policy=policy,
        curve=list(callback.points),
        timesteps=int(model.num_timesteps),
        train_wall_time=max(wall - callback.eval_time, 0.0),
        eval_wall_time=callback.eval_time,
        selection=None if keep_best is None else {
            "selected_timesteps": keep_best.best_timesteps, "selection_cost": keep_best.best_cost,
            "selection_episodes_per_score": keep_best.n_eval_episodes, "selection_env_steps": keep_best.selection_steps,
        },
    )


def linear_policy_gains(policy: NormalizedPolicy) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """``(K, k)`` with ``u = K obs + k`` if the model is an ARS ``LinearPolicy`` (else ``None``).

    The frozen normalisation folds in: ``u = W (obs − μ)/√(σ² + ε) + b`` ⇒ ``K = W/√(σ² + ε)``,
    ``k = b − Kμ``. Exact as long as neither the observation clip (±``clip_obs`` standard deviations) nor the
    action bound is reached.
    """
    import torch

    net = getattr(policy.model.policy, "action_net", None)
    if type(policy.model.policy).__name__ != "ARSLinearPolicy" or net is None:
        return None
    layers = [layer for layer in net if isinstance(layer, torch.nn.Linear)]
    if len(layers) != 1 or len(net) != 1:
        return None
    W = layers[0].weight.detach().cpu().numpy().astype(np.float64)
    b = (np.zeros(W.shape[0]) if layers[0].bias is None
         else layers[0].bias.detach().cpu().numpy().astype(np.float64))
    if policy.obs_mean is None or policy.obs_var is None:
        return W, b
    K = W / np.sqrt(policy.obs_var + policy.epsilon)
    return K, b - K @ policy.obs_mean


def exact_linear_policy_cost(policy: NormalizedPolicy, env: Any) -> float | None:
    """Analytic expected cost of an ARS linear policy on an LQ task (``None`` if either is not linear).

    :func:`lqr_gym.solvers.evaluate_linear_policy` gives the exact value of ``u = Kx + k`` (2.7.15)–(2.7.17)
    and :func:`lqr_gym.solvers.expected_cost` its expectation over the task's initial distribution (2.5.7) —
    no Monte Carlo noise. Observations with entries after the state (``env.unwrapped.observed_features``:
    ``t/T``, a tracking reference) make it the time-varying affine policy ``u = K_x x + (K_f f_t + k)``.
    Ignores action clipping (reported costs assume the bound is not reached).
    """
    from lqr_gym.agents.base import LinearFeedbackAgent
    from lqr_gym.problems import LQProblem
    from lqr_gym.solvers import evaluate_linear_policy, expected_cost

    problem = getattr(getattr(env, "unwrapped", env), "problem", None)
    if isinstance(policy.model, LinearFeedbackAgent) and isinstance(problem, LQProblem):  # e.g. "ce"
        value = policy.model.expected_cost(problem)
        return float(value) if np.isfinite(value) else None
    gains = linear_policy_gains(policy)
    if gains is None or not isinstance(problem, LQProblem):
        return None
    K, k = gains
    n = problem.n
    if K.shape == (problem.m, n):
        value = expected_cost(problem, evaluate_linear_policy(problem, K, k))
    else:
        # Entries after the state (t/T, a tracking reference) are known per step: u = K_x x + K_f f_t + k is
        # the time-varying affine policy with feedforward K_f f_t + k.
        features = getattr(getattr(env, "unwrapped", env), "observed_features", None)
        if not isinstance(features, np.ndarray) or K.shape != (problem.m, n + features.shape[1]):
            return None
        value = expected_cost(problem, evaluate_linear_policy(problem, K[:, :n], features[:-1] @ K[:, n:].T + k))
    return float(value) if np.isfinite(value) else None


def save_model(model: Any, path: str | os.PathLike[str] | Any) -> None:
    """Write ``model`` as one SB3 zip (``path`` a file name or a binary file object).

    The observation-normalisation statistics and the algorithm name travel inside the zip as plain JSON
    attributes, so :func:`load_policy` needs nothing else.
    """
    if getattr(model, _ALGO_ATTR, None) is None:
        for name in ALGORITHMS:
            if type(model) is algorithm_class(name):
                setattr(model, _ALGO_ATTR, name)
    if not hasattr(model, _NORM_ATTR):
        setattr(model, _NORM_ATTR, NormalizedPolicy.from_model(model).normalization)
    model.save(path, exclude=["env", "_vec_normalize_env"])


def load_policy(
    path: str | os.PathLike[str],
    *,
    algo: str | None = None,
    env: Any = None,
    vecnormalize: str | os.PathLike[str] | None = None,
    find_vecnormalize: bool = True,
    fallback_policy_kwargs: Callable[[str], Mapping[str, Any] | None] | Mapping[str, Any] | None = None,
    trust_pickle: bool = False,
) -> NormalizedPolicy:
    """Load any SB3 model zip as a ``PolicyPredictor`` — without unpickling it (:mod:`lqr_gym.rl.sb3_io`).

    Reads zips written by :func:`save_model`, by plain SB3 ``model.save()`` and by rl-zoo3
    (``logs/<algo>/<env>_<n>/<env>.zip``). The observation statistics, in this order: the ``vecnormalize``
    file given; the JSON statistics :func:`save_model` stores in the zip; rl-zoo3's
    ``<env>/vecnormalize.pkl`` beside the zip (when ``find_vecnormalize``). ``vecnormalize.pkl`` files are
    read by :func:`lqr_gym.rl.sb3_io.read_vecnormalize`'s whitelisting unpickler.

    Parameters
    ----------
    path
        The ``.zip`` file.
    algo
        The algorithm, if the zip does not tell it (see :func:`lqr_gym.rl.sb3_io.infer_algo`).
    env
        The env to act in (its spaces are used and checked against the saved ones); ``None``: rebuilt from
        the zip's JSON.
    vecnormalize
        A ``VecNormalize.save`` file with the observation statistics the model was trained with.
    find_vecnormalize
        Look for rl-zoo3's ``vecnormalize.pkl`` beside the zip when no statistics are given or stored.
    fallback_policy_kwargs
        ``policy_kwargs`` for what the zip stores only pickled (e.g. the zoo entry's), or ``algo -> them``.
    trust_pickle
        Unpickle the files with SB3's loaders instead (runs any code in them), after a warning.

    Raises
    ------
    InvalidArgumentError
        (:class:`~lqr_gym.rl.sb3_io.UnsafeModelError` when the file cannot be read without unpickling.) If
        the file does not exist, is not an SB3 zip, its algorithm cannot be told, its spaces differ from the
        env's, or the statistics do not fit the observations.
    """
    from lqr_gym.rl.sb3_io import (
        ObsNormalization,
        load_sb3_model,
        read_sb3_data,
        read_vecnormalize,
        rl_zoo3_vecnormalize_path,
    )

    p = Path(path)
    data = read_sb3_data(p)
    model = load_sb3_model(p, env=env, algo=algo, fallback_policy_kwargs=fallback_policy_kwargs,
                           trust_pickle=trust_pickle)
    stats: ObsNormalization | None = None
    source: str | None = None
    sidecar = rl_zoo3_vecnormalize_path(p) if find_vecnormalize else None
    if vecnormalize is not None:
        stats, source = read_vecnormalize(vecnormalize, trust_pickle=trust_pickle), str(vecnormalize)
    elif data.get(_NORM_ATTR) is not None:
        stats, source = ObsNormalization.from_json(data[_NORM_ATTR], str(p)), f"{p} (JSON)"
    elif sidecar is not None:
        stats, source = read_vecnormalize(sidecar, trust_pickle=trust_pickle), str(sidecar)
    if stats is None:
        policy = NormalizedPolicy(model)
    else:
        width = int(np.prod(model.policy.observation_space.shape))
        if stats.mean.shape != (width,):
            raise InvalidArgumentError(
                "vecnormalize", f"{source}: statistics for {stats.mean.shape[0]} observations, the model takes "
                f"{width}")
        policy = NormalizedPolicy(model, stats.mean, stats.var, stats.clip_obs, stats.epsilon)
    policy.normalization_source = source
    return policy
