"""Tune an RL baseline's zoo entry with Optuna on the low-variance exact-gap objective (issue #9 §1).

One study per (algorithm, task), stored in SQLite under ``--out-dir`` so it resumes across sessions (rerun the
same command: finished trials are kept and only the missing ones run) and so several processes — or machines
sharing the file system — can work on the same study at once (Optuna's shared-storage parallelism; run the
command once per process). Each trial:

1. takes the task's current zoo entry (``agents/<algo>.yml``) and replaces the sampled hyperparameters (search
   spaces below, in the spirit of rl-zoo3's ``hyperparams_opt.py``: log-uniform rates, ``1 − γ`` on a log
   scale, powers of two for batch sizes; tailored to these tasks: small networks, an initial log-std for
   PPO/A2C because the optimum is deterministic, a linear policy for ARS);
2. trains, once per ``--seeds`` entry (the objective is the seeds' mean gap; seed ``i``'s reports go to
   pruning steps ``i * n_evaluations + k``), with the same env/model construction as ``lqr-gym compare``
   (:mod:`lqr_gym.rl.training`: ``make_training_env``, ``model_kwargs``, single-threaded torch, seeded);
3. every ``budget / n_evaluations`` steps scores the policy on ``--eval-episodes`` fixed-seed episodes and
   reports the **exact-gap estimate** — the mean episode sum of ``info["excess_cost"]`` (the optimal advantage
   of every action taken, ≥ 0, added by the RL-ready tasks) divided by ``J*`` (``env.unwrapped.optimal_cost``)
   — to Optuna; a :class:`optuna.pruners.MedianPruner` stops trials that are worse than the median of earlier
   trials at the same step. Tasks without ``excess_cost`` fall back to the Monte Carlo gap
   ``(mean episode cost − J*)/J*`` (recorded as ``objective: monte_carlo``).

The best trial is written as a zoo entry in rl-zoo3's YAML format (``<out-dir>/<algo>_<task>.yml``), with its
provenance — budget, number of trials (complete/pruned), the best trial's gap, study and storage — in YAML
comments (rl-zoo3 passes unknown keys to the model constructor, so provenance cannot be a key), plus the same
record as JSON. Copy the entry into ``agents/<algo>.yml`` by hand after review.

Usage (smoke test; the long runs are scheduled by the lead)::

    PYTHONPATH=src .venv/bin/python scripts/tune.py --algo ppo --env LinearPendulum-v0 --n-trials 2 \\
        --timesteps 500 --n-evaluations 2 --eval-episodes 2
"""

from __future__ import annotations

import argparse
import ast
import datetime
import functools
import json
import math
import subprocess
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, cast

import numpy as np
import optuna
import yaml
from stable_baselines3.common.callbacks import BaseCallback

import lqr_gym  # noqa: F401  (registers the tasks)
from lqr_gym.commands.compare import parse_env_kwargs
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.evaluation import evaluate
from lqr_gym.rl.provenance import environment_info
from lqr_gym.rl.training import NormalizedPolicy, make_training_env, single_threaded_torch
from lqr_gym.rl.zoo import (
    ZooEntry,
    algorithm_class,
    load_zoo_entry,
    model_kwargs,
    parse_zoo_value,
    with_candidate_count,
)

ALGOS = ("ppo", "sac", "td3", "a2c", "ars")
EVAL_SEED = 2_000_003  # distinct from the comparison's evaluation seed: tuning must not fit the test episodes


# --------------------------------------------------------------------------- search spaces
def _lr(trial: optuna.Trial, low: float, high: float) -> float | str:
    """Learning rate, constant or decayed linearly to 0 (rl-zoo3's ``lin_<x>``): late collapses of the
    policy at a constant rate were the commonest failure in the first trials (gap 1.3 at 80% of the budget,
    37 at the end)."""
    lr = trial.suggest_float("learning_rate", low, high, log=True)
    return f"lin_{lr:.4g}" if trial.suggest_categorical("lr_schedule", ["constant", "linear"]) == "linear" else lr


def _gamma(trial: optuna.Trial) -> float:
    return 1.0 - trial.suggest_float("one_minus_gamma", 1e-4, 3e-2, log=True)


NETS: dict[str, list[int]] = {"tiny": [32], "small": [64, 64], "medium": [128, 128]}


def _net(trial: optuna.Trial, choices: tuple[str, ...] = ("tiny", "small", "medium")) -> list[int]:
    return NETS[trial.suggest_categorical("net_arch", choices)]


_NORMALIZE: dict[str, str | bool] = {
    "none": False,
    "reward": "dict(norm_obs=False, norm_reward=True)",
    "obs_reward": "dict(norm_obs=True, norm_reward=True)",
}


def _normalize(trial: optuna.Trial) -> str | bool:
    """VecNormalize or not: observations are O(1) in RL units, returns are not (J* ≈ 2–100)."""
    return _NORMALIZE[trial.suggest_categorical("normalize", list(_NORMALIZE))]


def _actor_critic_net(trial: optuna.Trial, choices: tuple[str, ...] = ("small", "medium")) -> str:
    """An MLP actor and critic of the same size, or (``"linear"``) a linear actor with an MLP critic.

    The optimum is linear (``u = Kx``), but PPO with a linear actor stalls far from it: on LinearPendulum-v0
    four PPO variants with a linear actor (rates 1e-4 to 1e-3, rollouts of 256–1024 steps) ended at 17–26× J*
    after 10⁵ steps (``results/tune/check_ppo_actor.jsonl``; session 2's linear-actor recipe stays at 16–19×
    with 2·10⁵ steps, ``check_ppo_2e5_lin.jsonl``), while a [64, 64] actor reached 0.36× J* after 6·10⁴ steps
    (seed 0) and +10.8% on one of the 100-episode study's two seeds; so the default space leaves the linear
    actor out.

    The initial log-std (sampled beside it, in [−6, −2]) matters most: in RL units the optimal actions are
    ~0.02 (gains ≈ 0.1 on O(0.1–1) observations), so SB3's σ = 1 buries them in noise.
    """
    choice = trial.suggest_categorical("actor", list(choices))
    return {"linear": "dict(pi=[], vf=[64, 64])", "small": "[64, 64]", "medium": "[128, 128]"}[choice]


def sample_ppo(trial: optuna.Trial, n_envs: int) -> dict[str, Any]:
    """PPO: rollout/batch sizes as powers of two (batch ≤ rollout), rates log-uniform, initial log-std."""
    n_steps = 2 ** trial.suggest_int("n_steps_pow", 6, 10)
    batch = min(2 ** trial.suggest_int("batch_size_pow", 5, 9), n_steps * n_envs)
    return {
        "normalize": _normalize(trial),
        "n_steps": n_steps, "batch_size": batch, "gamma": _gamma(trial),
        "gae_lambda": 1.0 - trial.suggest_float("one_minus_gae_lambda", 1e-3, 0.1, log=True),
        "learning_rate": _lr(trial, 1e-4, 1e-2),
        "ent_coef": trial.suggest_float("ent_coef", 1e-8, 1e-2, log=True),
        "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3]),
        "n_epochs": trial.suggest_categorical("n_epochs", [5, 10, 20]),
        "max_grad_norm": trial.suggest_float("max_grad_norm", 0.3, 2.0),
        "policy_kwargs": f"dict(net_arch={_actor_critic_net(trial)}, "
                         f"log_std_init={trial.suggest_float('log_std', -6.0, -2.0)})",
    }


def sample_a2c(trial: optuna.Trial, n_envs: int) -> dict[str, Any]:
    """A2C: short rollouts, rates log-uniform, initial log-std."""
    del n_envs
    return {
        "normalize": _normalize(trial),
        "n_steps": trial.suggest_categorical("n_steps", [8, 16, 32, 64, 128, 256]),
        "gamma": _gamma(trial),
        "gae_lambda": 1.0 - trial.suggest_float("one_minus_gae_lambda", 1e-3, 0.1, log=True),
        "learning_rate": _lr(trial, 1e-4, 1e-2),
        "ent_coef": trial.suggest_float("ent_coef", 1e-8, 1e-2, log=True),
        "max_grad_norm": trial.suggest_float("max_grad_norm", 0.3, 2.0),
        "normalize_advantage": trial.suggest_categorical("normalize_advantage", [False, True]),
        "policy_kwargs": f"dict(net_arch={_actor_critic_net(trial)}, "
                         f"log_std_init={trial.suggest_float('log_std', -6.0, -2.0)})",
    }


def _off_policy_common(trial: optuna.Trial) -> dict[str, Any]:
    # Affordable on 2 cores (scripts/bench_offpolicy.py): small networks; train_freq 4 or 8 with as many
    # gradient steps (one update per env step) or a half or a quarter as many (UTD 0.25 is ~2.5x faster).
    # learning_starts stays well below the ~5k-step trial budgets; the buffer holds every transition.
    train_freq = trial.suggest_categorical("train_freq", [4, 8])
    utd = trial.suggest_categorical("updates_per_step", [0.25, 0.5, 1.0])
    return {
        "gamma": _gamma(trial),
        "learning_rate": _lr(trial, 1e-4, 3e-3),
        "batch_size": 2 ** trial.suggest_int("batch_size_pow", 6, 8),
        "buffer_size": 100_000,
        "learning_starts": trial.suggest_categorical("learning_starts", [100, 300, 1000]),
        "train_freq": train_freq,
        "gradient_steps": max(int(train_freq * utd), 1),
        "tau": trial.suggest_float("tau", 5e-3, 0.08, log=True),
    }


def sample_sac(trial: optuna.Trial, n_envs: int) -> dict[str, Any]:
    """SAC: the off-policy common space, automatic entropy with a tuned initial value."""
    del n_envs
    hp = _off_policy_common(trial)
    hp["ent_coef"] = f"auto_{trial.suggest_float('ent_coef_init', 1e-3, 1.0, log=True):.4g}"
    # SB3's default target entropy −dim(A) keeps the exploration std near 0.2, ~10x the optimal actions
    # (|u| ≈ 0.02 in RL units): a lower target lets the policy's noise shrink to their scale.
    hp["target_entropy"] = round(trial.suggest_float("target_entropy", -6.0, -1.0), 2)
    hp["policy_kwargs"] = f"dict(net_arch={_net(trial, ('tiny', 'small'))})"
    return hp


def sample_td3(trial: optuna.Trial, n_envs: int) -> dict[str, Any]:
    """TD3: the off-policy common space, Gaussian exploration noise."""
    del n_envs
    hp = _off_policy_common(trial)
    hp["noise_type"] = "normal"
    hp["noise_std"] = trial.suggest_float("exploration_std", 0.003, 0.3, log=True)
    # SB3's target-policy smoothing noise (0.2, clipped at 0.5) is ~10x the optimal actions in RL units, so
    # the critic's targets average Q over actions far from the policy's; sampled here with the clip at 2.5x
    target_noise = trial.suggest_float("target_policy_noise", 0.005, 0.2, log=True)
    hp["target_policy_noise"] = round(target_noise, 5)
    hp["target_noise_clip"] = round(2.5 * target_noise, 5)
    hp["policy_kwargs"] = f"dict(net_arch={_net(trial, ('tiny', 'small'))})"
    return hp


def trial_hyperparams(base: Mapping[str, Any], sampled: Mapping[str, Any]) -> dict[str, Any]:
    """A trial's entry: ``base`` with the sampled keys over it. ``policy_kwargs`` are merged key by key, so the
    base entry's settings the space does not sample (e.g. a bias-free actor's ``rest_observation``) are kept
    beside the sampled ``net_arch``.

    Raises
    ------
    InvalidArgumentError
        Naming ``policy_kwargs``, for a kept value that is not a plain literal (a class, say), which the
        zoo's ``"dict(...)"`` string cannot carry through.
    """
    hp = {**dict(base), **dict(sampled)}
    if "policy_kwargs" not in base or "policy_kwargs" not in sampled:
        return hp
    kept = {key: value for key, value in parse_zoo_value("policy_kwargs", base["policy_kwargs"]).items()
            if key not in parse_zoo_value("policy_kwargs", sampled["policy_kwargs"])}
    for key, value in kept.items():
        if not _is_literal(value):
            raise InvalidArgumentError("policy_kwargs", f"the base entry's {key}={value!r} is not a plain literal "
                                       "and cannot be kept beside the sampled policy_kwargs")
    if kept:
        items = ", ".join(f"{key}={value!r}" for key, value in kept.items())
        hp["policy_kwargs"] = f"{str(sampled['policy_kwargs'])[:-1]}, {items})"
    return hp


def _is_literal(value: Any) -> bool:
    """Whether ``repr(value)`` reads back as ``value`` (numbers, strings, lists, ...; not a class)."""
    try:
        return bool(ast.literal_eval(repr(value)) == value)
    except (ValueError, SyntaxError):
        return False


def td3_point(hp: Mapping[str, Any]) -> dict[str, Any] | None:
    """A TD3 entry as a point of :func:`sample_td3`'s space (to enqueue it as a study's first trial), or
    ``None`` when it is not one: a value outside its distribution, or settings the space cannot express
    (another noise type, a target-noise clip other than 2.5x, ...). The space is read from ``sample_td3``
    itself, and the point must sample back to the entry's values."""
    try:
        train_freq = int(hp["train_freq"])
        lr, decays = schedule_start(hp["learning_rate"])
        net_arch = parse_zoo_value("policy_kwargs", hp["policy_kwargs"]).get("net_arch")
        point = {"train_freq": train_freq, "updates_per_step": int(hp["gradient_steps"]) / train_freq,
                 "one_minus_gamma": 1.0 - float(hp["gamma"]), "learning_rate": lr,
                 "lr_schedule": "linear" if decays else "constant",
                 "batch_size_pow": int(hp["batch_size"]).bit_length() - 1,
                 "learning_starts": int(hp["learning_starts"]), "tau": float(hp["tau"]),
                 "exploration_std": float(hp["noise_std"]),
                 "target_policy_noise": float(hp["target_policy_noise"]),
                 "net_arch": next(name for name, arch in NETS.items() if arch == net_arch)}
    except (KeyError, TypeError, ValueError, AttributeError, StopIteration):
        return None
    verbosity = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)  # no "new study created in memory" line
    try:
        probe = optuna.create_study().ask()
    finally:
        optuna.logging.set_verbosity(verbosity)
    sample_td3(probe, 1)
    for name, dist in probe.distributions.items():
        value = point.get(name)
        if isinstance(dist, optuna.distributions.CategoricalDistribution):
            if value not in dist.choices:
                return None
        elif not (isinstance(value, (int, float)) and dist.low <= value <= dist.high):  # type: ignore[attr-defined]
            return None
    sampled = trial_hyperparams(hp, sample_td3(cast(optuna.Trial, optuna.trial.FixedTrial(point)), 1))
    for key, value in sampled.items():
        want = hp.get(key)
        same = (math.isclose(float(value), float(want), rel_tol=1e-3) if isinstance(value, float)
                and isinstance(want, (int, float)) else value == want
                or (key == "policy_kwargs" and parse_zoo_value(key, value) == parse_zoo_value(key, str(want))))
        if not same:
            return None
    return point


def sample_ars(trial: optuna.Trial, n_envs: int, action_scale: float = 1.0) -> dict[str, Any]:
    """ARS with a linear policy (the optimum is linear near the target): directions, top fraction, step and noise.

    The parameter noise and step size are ranges in units of ``action_scale`` (the action bound: 1 on the
    RL-unit tasks, 10 N·m / 10 N on the balance tasks, whose LQR gains are ~20), each constant or decayed
    linearly to 0 (session 4: with a constant step the last iterate wanders).
    """
    del n_envs
    n_delta = trial.suggest_categorical("n_delta", [4, 8, 16, 32])
    delta_std = action_scale * trial.suggest_float("delta_std", 1e-2, 3.0, log=True)
    lr = action_scale * trial.suggest_float("learning_rate", 1e-3, 3.0, log=True)
    decay = trial.suggest_categorical("schedule", ["constant", "linear"]) == "linear"
    return {
        "n_delta": n_delta,
        "n_top": max(1, round(n_delta * trial.suggest_float("top_frac", 0.1, 1.0))),
        "delta_std": f"lin_{delta_std:.4g}" if decay else delta_std,
        "learning_rate": f"lin_{lr:.4g}" if decay else lr,
        "n_eval_episodes": trial.suggest_categorical("n_eval_episodes", [1, 2, 4]),
        "zero_policy": True,
        "normalize": trial.suggest_categorical("normalize", [False, "dict(norm_obs=True, norm_reward=False)"]),
    }


LOCAL_FACTOR = 3.0
"""``--space local``: the noise and step range over ``[x / 3, 3 x]`` around the base entry's values."""
LOCAL_DIRECTIONS = (4, 8, 16)
LOCAL_EPISODES = (2, 4, 8)


def schedule_start(value: Any) -> tuple[float, bool]:
    """``"lin_0.05"`` → ``(0.05, True)``, ``0.05`` → ``(0.05, False)``: a zoo value's start and whether it decays."""
    if isinstance(value, str) and value.startswith("lin_"):
        return float(value.removeprefix("lin_")), True
    return float(value), False


def local_ars_center(base: ZooEntry) -> dict[str, Any]:
    """The base entry as a point of the local space (enqueued as a study's first trial)."""
    hp = base.hyperparams
    return {"delta_std": schedule_start(hp["delta_std"])[0], "learning_rate": schedule_start(hp["learning_rate"])[0],
            "n_delta": int(hp.get("n_delta", 8)), "n_eval_episodes": int(hp.get("n_eval_episodes", 1))}


def sample_ars_local(trial: optuna.Trial, n_envs: int, center: ZooEntry) -> dict[str, Any]:
    """ARS around a known recipe (``--space local``): noise and step within ×/÷3 of ``center``'s, log-uniform,
    with its schedule (constant or ``lin_``); 4, 8 or 16 directions keeping the top half; 2, 4 or 8 episodes
    per candidate. The wide space (:func:`sample_ars`) spends its start-up trials at 9–200× J* on the RL-unit
    tasks (session 7); every improvement found there was the default with one setting changed."""
    del n_envs
    hp = center.hyperparams
    noise0, decay = schedule_start(hp["delta_std"])
    lr0, lr_decay = schedule_start(hp["learning_rate"])
    noise = trial.suggest_float("delta_std", noise0 / LOCAL_FACTOR, noise0 * LOCAL_FACTOR, log=True)
    lr = trial.suggest_float("learning_rate", lr0 / LOCAL_FACTOR, lr0 * LOCAL_FACTOR, log=True)
    n_delta = trial.suggest_categorical("n_delta", LOCAL_DIRECTIONS)
    return {
        "n_delta": n_delta,
        "n_top": max(1, n_delta // 2),
        "delta_std": f"lin_{noise:.4g}" if decay else noise,
        "learning_rate": f"lin_{lr:.4g}" if lr_decay else lr,
        "n_eval_episodes": trial.suggest_categorical("n_eval_episodes", LOCAL_EPISODES),
    }


SAMPLERS: dict[str, Callable[[optuna.Trial, int], dict[str, Any]]] = {
    "ppo": sample_ppo, "a2c": sample_a2c, "sac": sample_sac, "td3": sample_td3, "ars": sample_ars,
}


# --------------------------------------------------------------------------- objective
def optimal_cost(env: Any) -> float:
    """``J*`` of the task: ``env.unwrapped.optimal_cost`` (RL-ready tasks), else the one solver's optimum."""
    base = env.unwrapped
    value = getattr(base, "optimal_cost", None)
    if value is not None:
        return float(value() if callable(value) else value)
    from lqr_gym.solvers import expected_cost, solve_lqr

    return float(expected_cost(base.problem, solve_lqr(base.problem)))


def episode_costs(policy: Any, env_id: str, env_kwargs: dict[str, Any], n_episodes: int
                  ) -> tuple[np.ndarray, np.ndarray | None]:
    """Each tuning episode's cost and, if the task reports it, its ``Σ info["excess_cost"]`` (else ``None``).

    :func:`lqr_gym.evaluation.evaluate` (the gap table's batched evaluator) on ``n_episodes >= 2`` episodes,
    episode ``i`` seeded ``EVAL_SEED + i``: the same episodes for every trial and for a reference agent
    (``--reference-agent``), so their costs are paired. (Until session 7 this was a loop of its own over a
    ``DummyVecEnv`` with the same seeds: the same excess costs to ~1e-15, episode costs to ~5e-8, since SB3's
    vector env rounds rewards to float32.)
    """
    result = evaluate(policy, env_id, env_kwargs=env_kwargs, n_episodes=n_episodes, seed=EVAL_SEED)
    return np.asarray(result.costs), (None if result.excess_costs is None else np.asarray(result.excess_costs))


def gap_estimate(policy: Any, env_id: str, env_kwargs: dict[str, Any], n_episodes: int,
                 j_star: float) -> tuple[float, str]:
    """``(gap, kind)``: mean episode ``Σ info["excess_cost"]`` / J* (``"exact"``), else the Monte Carlo gap.

    Over the :func:`episode_costs` episodes. A diverging policy gives ``inf`` (Optuna records it; the median
    pruner treats it as worst).
    """
    cost, excess = episode_costs(policy, env_id, env_kwargs, n_episodes)
    with np.errstate(all="ignore"):
        gap = float(excess.mean() / j_star) if excess is not None else float((cost.mean() - j_star) / j_star)
    return (gap if math.isfinite(gap) else math.inf), ("exact" if excess is not None else "monte_carlo")


def reference_cost(agent_name: str, env_id: str, n_episodes: int, env_kwargs: dict[str, Any] | None = None) -> float:
    """Mean cost of the named analytic agent (e.g. ``ilqr``) on the tuning episodes: a paired ``J_ref``.

    On a task without an exact optimum the Monte Carlo gap of a trial against this mean has no start-state
    noise in ``J_ref`` (both see the same ``n_episodes`` starts), unlike a reference measured elsewhere.
    """
    import gymnasium as gym

    from lqr_gym.agents.registry import get_agent

    env_kwargs = dict(env_kwargs or {})
    probe = gym.make(env_id, **env_kwargs)
    agent = get_agent(agent_name).build(probe)
    cost, _ = episode_costs(agent, env_id, env_kwargs, n_episodes)
    probe.close()
    return float(cost.mean())


class TrialReporter(BaseCallback):
    """Score the policy every ``eval_freq`` steps, report the gap to the trial, stop if it should be pruned."""

    def __init__(self, trial: optuna.Trial, score: Callable[[Any], tuple[float, str]], eval_freq: int,
                 budget: int, first_step: int = 0) -> None:
        super().__init__(verbose=0)
        self.budget = budget
        self.trial, self.score, self.eval_freq = trial, score, max(int(eval_freq), 1)
        self.next, self.step, self.last_gap = self.eval_freq, first_step, math.inf
        self.kind, self.pruned = "exact", False

    def _on_step(self) -> bool:
        # intermediate reports only: the last one would be the final score, and a pruner must not stop a
        # trial that has already spent its whole budget (the first ARS study lost its best trial that way)
        if self.num_timesteps < self.next or self.next >= self.budget:
            return True
        self.next += self.eval_freq
        self.last_gap, self.kind = self.score(self.model)
        self.trial.report(self.last_gap, self.step)
        self.step += 1
        if self.trial.should_prune():
            self.pruned = True
            return False
        return True


def make_objective(algo: str, env_id: str, base: ZooEntry, budget: int, n_evaluations: int, eval_episodes: int,
                   seeds: tuple[int, ...], j_ref: float | None = None,
                   env_kwargs: dict[str, Any] | None = None, space: str = "wide") -> Callable[[optuna.Trial], float]:
    """The Optuna objective: the mean over ``seeds`` of the final exact-gap estimate after ``budget`` steps.

    The seeds train one after the other; seed ``i``'s ``k``-th intermediate gap is reported at step
    ``i * n_evaluations + k``, so the median pruner compares every trial's same seed at the same point of its
    budget, and a recipe that works for one seed only can be stopped on the next. ``j_ref`` replaces
    ``J*`` on a task without an exact optimum (e.g. its iLQR cost): the score is then the Monte Carlo gap
    ``(mean episode cost − J_ref) / J_ref``. ``env_kwargs`` are the task's own keyword arguments (e.g. the gap
    table's ``observe_time=True``), used for training and scoring alike. ``space="local"`` (ARS only) samples
    around ``base`` (:func:`sample_ars_local`).
    """
    import gymnasium as gym

    env_kwargs = dict(env_kwargs or {})
    probe = gym.make(env_id, **env_kwargs)
    j_star = optimal_cost(probe) if j_ref is None else float(j_ref)
    action_space = probe.action_space
    probe.close()
    sample = SAMPLERS[algo]
    if algo == "ars" and space == "local":
        sample = functools.partial(sample_ars_local, center=base)
    elif algo == "ars" and isinstance(action_space, gym.spaces.Box):
        sample = functools.partial(sample_ars, action_scale=float(np.max(np.abs(action_space.high))))

    def objective(trial: optuna.Trial) -> float:
        hp = with_candidate_count({**trial_hyperparams(base.hyperparams, sample(trial, base.n_envs)),
                                   "n_timesteps": budget})
        if not hp.get("normalize", True):
            del hp["normalize"]
        # A trial scores its recipe's last iterate: a base entry's KeepBest (``callback``) is not part of it.
        hp.pop("callback", None)
        entry = ZooEntry(algo, env_id, hp, f"{base.source} + trial {trial.number}")
        trial.set_user_attr("hyperparams", hp)

        def score(model: Any) -> tuple[float, str]:
            return gap_estimate(NormalizedPolicy.from_model(model), env_id, env_kwargs, eval_episodes, j_star)

        gaps: list[float] = []
        rates: list[float] = []
        kind = "exact"
        for index, seed in enumerate(seeds):
            with single_threaded_torch():
                from stable_baselines3.common.utils import set_random_seed

                set_random_seed(seed)
                env = make_training_env(env_id, env_kwargs={**env_kwargs, **entry.train_env_kwargs},
                                        n_envs=entry.n_envs, seed=seed,
                                        normalize_kwargs=entry.normalize_kwargs(), wrapper=entry.vec_env_wrapper())
                cls = algorithm_class(algo)
                model = cls(entry.policy, env, seed=seed, verbose=0,
                            **model_kwargs(entry, int(np.prod(env.action_space.shape))))
                reporter = TrialReporter(trial, score, budget // max(n_evaluations, 1), budget,
                                         first_step=index * n_evaluations)
                start = time.perf_counter()
                try:
                    model.learn(total_timesteps=budget, callback=reporter)
                except (AssertionError, ValueError) as exc:  # NaN losses etc.: a bad region of the space
                    trial.set_user_attr("error", f"{type(exc).__name__}: {exc}")
                    return math.inf
                finally:
                    env.close()
                rates.append(model.num_timesteps / max(time.perf_counter() - start, 1e-9))
                if reporter.pruned:
                    trial.set_user_attr("seed_gaps", gaps)
                    raise optuna.TrialPruned()
                gap, kind = score(model)
                gaps.append(gap)
        trial.set_user_attr("steps_per_s", float(np.mean(rates)))
        trial.set_user_attr("seed_gaps", gaps)
        trial.set_user_attr("seeds", list(seeds))
        trial.set_user_attr("objective", kind)
        trial.set_user_attr("j_ref", j_star)
        trial.set_user_attr("timesteps", int(model.num_timesteps))
        return float(np.mean(gaps))

    return objective


# --------------------------------------------------------------------------- output
def _git_commit() -> str | None:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).resolve().parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def write_best(study: optuna.Study, algo: str, env_id: str, budget: int, storage: str, out: Path,
               env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """The best trial as an rl-zoo3 YAML entry (provenance in comments) and a JSON record beside it.

    ``env_kwargs`` (the task's keyword arguments the study trained and scored with) go into the record and the
    header: rl-zoo3 takes them on its command line (``--env-kwargs``), not in the entry.
    """
    states = [t.state for t in study.trials]
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE and t.value is not None]
    record: dict[str, Any] = {
        "algo": algo, "env_id": env_id, "study": study.study_name, "storage": storage,
        "env_kwargs": dict(env_kwargs or {}), "budget_timesteps_per_trial": budget, "n_trials": len(study.trials),
        "n_complete": states.count(optuna.trial.TrialState.COMPLETE),
        "n_pruned": states.count(optuna.trial.TrialState.PRUNED),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "environment": environment_info(),  # of the process writing the record
        "git_commit": _git_commit(),
    }
    if not complete:
        record["best"] = None
        out.with_suffix(".json").write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
        return record
    best = min(complete, key=lambda t: t.value if t.value is not None else math.inf)
    hp = dict(best.user_attrs["hyperparams"])
    record["best"] = {"number": best.number, "gap": best.value, "objective": best.user_attrs.get("objective"),
                      "params": best.params, "hyperparams": hp,
                      "steps_per_s": best.user_attrs.get("steps_per_s"),
                      "seeds": best.user_attrs.get("seeds"), "seed_gaps": best.user_attrs.get("seed_gaps")}
    header = [
        f"# {algo} on {env_id}, tuned by scripts/tune.py ({record['date']}, commit {record['git_commit']})",
        f"# study {study.study_name!r} in {storage}: {record['n_trials']} trials ({record['n_complete']} complete, "
        f"{record['n_pruned']} pruned), {budget} steps per trial, MedianPruner"
        + (f"; task kwargs {record['env_kwargs']} (rl-zoo3: --env-kwargs "
           + " ".join(f"{k}:{v!r}" for k, v in record["env_kwargs"].items()) + ")" if record["env_kwargs"] else ""),
        f"# best trial #{best.number}: {best.user_attrs.get('objective')} gap {best.value:.4g}"
        + (f" (mean over training seeds {best.user_attrs['seeds']}: "
              f"{[round(g, 4) for g in best.user_attrs.get('seed_gaps') or ()]})"
           if len(best.user_attrs.get("seeds") or ()) > 1 else "") + " ("
        + ("mean episode sum of excess_cost / J*" if best.user_attrs.get("objective") == "exact"
           else f"(mean episode cost - J_ref) / J_ref, J_ref = {best.user_attrs.get('j_ref', float('nan')):.4g}: "
                "the task reports no excess_cost")
        + " over the tuning episodes)",
    ]
    body = yaml.safe_dump({env_id: hp}, sort_keys=False, default_flow_style=False)
    out.write_text("\n".join(header) + "\n" + body, encoding="utf-8")
    out.with_suffix(".json").write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    return record


def record_path(preferred: Path, study_name: str) -> Path:
    """Where a study's best record goes: ``preferred`` (``<algo>_<task>.yml``, the name the zoo's comments cite)
    unless that file already records another study (e.g. the same task with another budget or seed count),
    then ``<study name>.yml`` — a new study never overwrites another's record."""
    existing = preferred.with_suffix(".json")
    if existing.exists():
        try:
            owner = json.loads(existing.read_text(encoding="utf-8")).get("study")
        except (OSError, ValueError):
            owner = None
        if owner != study_name:
            return preferred.with_name(f"{study_name}.yml")
    return preferred


def study_sampler(seed: int, n_existing: int, n_startup_trials: int) -> optuna.samplers.TPESampler:
    """TPE seeded with ``seed + n_existing``: a resumed study (``n_existing`` trials already stored) must not
    reuse the seed, or its random startup draws replay those of the first run (td3-3seeds' trials #4 and #5
    repeated #2 and #3 before this)."""
    return optuna.samplers.TPESampler(seed=seed + n_existing, n_startup_trials=n_startup_trials)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--algo", required=True, choices=ALGOS)
    ap.add_argument("--env", required=True, help="task id, e.g. LinearPendulum-v0")
    ap.add_argument("--n-trials", type=int, default=50, help="total trials of the study (finished ones count)")
    ap.add_argument("--timesteps", type=int, default=None, help="budget per trial (default: the zoo's)")
    ap.add_argument("--n-evaluations", type=int, default=5, help="intermediate reports per trial (pruning)")
    ap.add_argument("--eval-episodes", type=int, default=10, help="episodes per gap estimate")
    ap.add_argument("--n-startup-trials", type=int, default=5, help="trials before the pruner/TPE kick in")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0],
                    help="training seeds per trial (objective: their mean gap; the study's name records how many)")
    ap.add_argument("--sampler-seed", type=int, default=None,
                    help="TPE's seed (default: the first training seed); give each process of a shared study its own")
    ap.add_argument("--base", choices=("default", "task"), default="default",
                    help="entry whose unsampled keys a trial keeps: the file's 'default' (RL units; no horizon "
                         "curricula of the old physical-unit entries) or the task's own entry")
    ap.add_argument("--reference-cost", type=float, default=None,
                    help="J_ref of a task without an exact optimum (its iLQR cost in the gap table): trials are "
                         "scored by the Monte Carlo gap (mean episode cost - J_ref) / J_ref")
    ap.add_argument("--reference-agent", default=None,
                    help="named analytic agent (e.g. ilqr) whose mean cost on the tuning episodes is J_ref (paired; "
                         "for tasks without an exact optimum; excludes --reference-cost)")
    ap.add_argument("--env-kwargs", nargs="+", default=[], metavar="KEY=VALUE",
                    help="the task's keyword arguments, as the gap table passes them (e.g. observe_time=True); "
                         "values are Python literals, or one JSON object, read by the parser `lqr-gym compare` uses; "
                         "the study's name records them")
    ap.add_argument("--space", choices=("wide", "local"), default="wide",
                    help="ARS only: 'local' samples noise and step within x/3..3x of the base entry's (its schedule "
                         "kept), 4/8/16 directions, 2/4/8 episodes, and enqueues the base entry as the first "
                         "trial of a new study; the study's name ends in _local")
    ap.add_argument("--out-dir", default="results/tune")
    ap.add_argument("--storage", default=None, help="Optuna storage URL (default: SQLite in --out-dir)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args()
    if args.reference_cost is not None and not (math.isfinite(args.reference_cost) and args.reference_cost > 0):
        ap.error(f"--reference-cost must be a finite positive cost, got {args.reference_cost!r}")
    if args.eval_episodes < 2:
        ap.error(f"--eval-episodes must be at least 2 (a gap estimate needs a spread), got {args.eval_episodes}")
    if args.reference_cost is not None and args.reference_agent is not None:
        ap.error("give --reference-cost or --reference-agent, not both")
    if args.space == "local" and args.algo != "ars":
        ap.error(f"--space local is defined for ARS only, not {args.algo}")

    env_id = args.env if "/" in args.env else f"lqr_gym/{args.env}"
    try:
        env_kwargs = parse_env_kwargs(args.env_kwargs)
    except ValueError as exc:
        ap.error(str(exc))
    base = load_zoo_entry(args.algo, env_id if args.base == "task" else "default")
    base = ZooEntry(args.algo, env_id, dict(base.hyperparams), base.source)
    budget = int(args.timesteps or base.n_timesteps)
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    slug = f"{args.algo}_{env_id.split('/')[-1]}"
    kwargs_tag = "".join(f"_{k}" if v is True else f"_{k}={v}" for k, v in env_kwargs.items())
    space_tag = "_local" if args.space == "local" else ""  # in the study's and the record's names
    storage = args.storage or f"sqlite:///{(out_dir / 'studies.db').as_posix()}"
    name = (f"{slug}_{budget}" + (f"_{len(args.seeds)}seeds" if len(args.seeds) > 1 else "")
            + (f"_{args.eval_episodes}eps" if args.eval_episodes != 10 else "")
            + kwargs_tag + space_tag)
    sampler_seed = args.seeds[0] if args.sampler_seed is None else args.sampler_seed
    study = optuna.create_study(
        study_name=name, storage=storage, load_if_exists=True, direction="minimize",
        sampler=study_sampler(sampler_seed, 0, args.n_startup_trials),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=args.n_startup_trials,
                                           n_warmup_steps=max(args.n_evaluations // 3, 0)),
    )
    if study.trials:  # resumed: see study_sampler
        study.sampler = study_sampler(sampler_seed, len(study.trials), args.n_startup_trials)
    j_ref = args.reference_cost
    if args.reference_agent is not None:
        j_ref = reference_cost(args.reference_agent, env_id, args.eval_episodes, env_kwargs)
        print(f"J_ref = {j_ref:.6g}: mean cost of {args.reference_agent} on the {args.eval_episodes} tuning episodes")
    if args.space == "local" and not study.trials:
        center = local_ars_center(base)
        if center["n_delta"] in LOCAL_DIRECTIONS and center["n_eval_episodes"] in LOCAL_EPISODES:
            study.enqueue_trial(center, user_attrs={"enqueued": "the base entry (the local space's centre)"})
    if args.algo == "td3" and not study.trials and (point := td3_point(base.hyperparams)) is not None:
        study.enqueue_trial(point, user_attrs={"enqueued": f"the base entry ({base.source})"})
    done = sum(t.state.is_finished() for t in study.trials)
    remaining = max(args.n_trials - done, 0)
    print(f"study {study.study_name} ({storage}): {done} finished trials, running {remaining} more")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    if remaining:
        study.optimize(
            make_objective(args.algo, env_id, base, budget, args.n_evaluations, args.eval_episodes,
                           tuple(args.seeds), j_ref, env_kwargs, args.space),
            n_trials=remaining, show_progress_bar=not args.no_progress, catch=(RuntimeError,),
            # the total over every process sharing the study, not per process
            callbacks=[optuna.study.MaxTrialsCallback(args.n_trials, states=None)],
        )
    out = record_path(out_dir / f"{slug}{kwargs_tag}{space_tag}.yml", study.study_name)
    record = write_best(study, args.algo, env_id, budget, storage, out, env_kwargs)
    best = record.get("best")
    if best is None:
        print("no complete trial yet")
    else:
        print(f"best trial #{best['number']}: {best['objective']} gap {best['gap']:.4g} -> {out}")


if __name__ == "__main__":
    main()
