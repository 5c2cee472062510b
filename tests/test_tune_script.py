"""``scripts/tune.py``: a multi-seed trial scores the mean of its seeds, reported at per-seed pruning steps."""

from __future__ import annotations

import numpy as np
import optuna
import pytest

import lqr_gym  # noqa: F401
from conftest import load_script

ENV = "lqr_gym/LinearPendulum-v0"


@pytest.fixture(scope="module")
def tune():  # type: ignore[no-untyped-def]
    return load_script("tune")


def _one_trial(tune, seeds: tuple[int, ...]) -> optuna.trial.FrozenTrial:  # type: ignore[no-untyped-def]
    from lqr_gym.rl.zoo import ZooEntry, load_zoo_entry

    base = load_zoo_entry("ppo", "default")
    base = ZooEntry("ppo", ENV, dict(base.hyperparams), base.source)
    # one rollout of 8 envs x 256 steps is 2,048 steps: a report after the first, none at the budget's end
    objective = tune.make_objective("ppo", ENV, base, 4096, 2, 2, seeds)
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    study.enqueue_trial({"n_steps_pow": 8, "batch_size_pow": 6, "normalize": "none", "one_minus_gamma": 0.01,
                         "one_minus_gae_lambda": 0.05, "learning_rate": 1e-3, "lr_schedule": "constant",
                         "ent_coef": 1e-8, "clip_range": 0.2, "n_epochs": 5, "max_grad_norm": 0.5,
                         "actor": "small", "log_std": -3.0})
    study.optimize(objective, n_trials=1)
    return study.trials[0]


def test_multi_seed_trial_is_the_mean_of_its_seeds_and_each_seed_is_its_own_run(tune) -> None:  # type: ignore[no-untyped-def]
    trial = _one_trial(tune, (0, 1))
    assert trial.state == optuna.trial.TrialState.COMPLETE
    gaps = trial.user_attrs["seed_gaps"]
    assert len(gaps) == 2 and gaps[0] != gaps[1]
    assert trial.value == pytest.approx(float(np.mean(gaps)))
    assert trial.user_attrs["seeds"] == [0, 1]
    # seed i's k-th report is at step i * n_evaluations + k: the pruner compares the same seed across trials
    assert sorted(trial.intermediate_values) == [0, 2]
    # a one-seed trial with seed 1 trains the same model as the second seed above
    alone = _one_trial(tune, (1,))
    assert alone.value == pytest.approx(gaps[1])
    assert sorted(alone.intermediate_values) == [0]
