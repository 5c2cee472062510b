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


def test_reference_agent_cost_is_paired_with_the_trials_episodes(tune) -> None:  # type: ignore[no-untyped-def]
    import gymnasium as gym

    from lqr_gym.agents.registry import get_agent

    # on an LQ task the finite-horizon LQR's mean cost over the tuning episodes estimates the analytic J*
    n = 200
    probe = gym.make(ENV)
    j_star = tune.optimal_cost(probe)
    lqr = get_agent("lqr").build(probe)
    cost, excess = tune.episode_costs(lqr, ENV, {}, n)
    assert excess is not None and np.allclose(excess, 0.0, atol=1e-9)  # the optimum takes no excess cost
    assert abs(cost.mean() - j_star) < 4 * cost.std(ddof=1) / np.sqrt(n)
    # the reference is measured on the same episodes as a trial: the same policy scores exactly zero against it
    j_ref = tune.reference_cost("lqr", "lqr_gym/PendulumBalance-v0", 20)
    balance = gym.make("lqr_gym/PendulumBalance-v0")
    gap, kind = tune.gap_estimate(get_agent("lqr").build(balance), "lqr_gym/PendulumBalance-v0", {}, 20, j_ref)
    assert kind == "monte_carlo" and gap == pytest.approx(0.0, abs=1e-12)
    # ... and a reference measured on other episodes differs (start-state noise is what pairing removes)
    assert tune.reference_cost("lqr", "lqr_gym/PendulumBalance-v0", 21) != pytest.approx(j_ref, rel=1e-6)


def test_reference_options_are_exclusive_and_checked() -> None:
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "scripts" / "tune.py"
    for extra, message in ((["--reference-cost", "1", "--reference-agent", "ilqr"], "not both"),
                           (["--reference-cost", "-1"], "--reference-cost must be a finite positive cost")):
        run = subprocess.run([sys.executable, str(script), "--algo", "ars", "--env", "PendulumBalance-v0", *extra],
                             capture_output=True, text=True, timeout=120)
        assert run.returncode == 2 and message in run.stderr


def test_env_kwargs_reach_training_and_scoring(tune, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from lqr_gym.commands.compare import parse_env_kwargs
    from lqr_gym.rl.zoo import ZooEntry, load_zoo_entry

    # one parser for tune.py, check_recipe.py and `lqr-gym compare` / `train`
    assert tune.parse_env_kwargs is parse_env_kwargs
    assert tune.parse_env_kwargs(["observe_time=True", "x0_std=0.5"]) == {"observe_time": True, "x0_std": 0.5}
    for bad, message in ((["observe_time"], "expected key=value"), (["=1"], "not a valid keyword name"),
                         (["a=1", "a=2"], "given twice")):
        with pytest.raises(ValueError, match=message):
            tune.parse_env_kwargs(bad)
    # observe_time=True widens the observation by t/T: the training env and every scored episode get it
    seen: dict[str, list[tuple[int, ...]]] = {"train": [], "score": []}
    make_training_env, episode_costs = tune.make_training_env, tune.episode_costs

    def training_env(*args, **kwargs):  # type: ignore[no-untyped-def]
        venv = make_training_env(*args, **kwargs)
        seen["train"].append(venv.observation_space.shape)
        return venv

    def costs(policy, env_id, env_kwargs, n):  # type: ignore[no-untyped-def]
        seen["score"].append((3,) if env_kwargs.get("observe_time") else (2,))
        return episode_costs(policy, env_id, env_kwargs, n)

    monkeypatch.setattr(tune, "make_training_env", training_env)
    monkeypatch.setattr(tune, "episode_costs", costs)
    env = "lqr_gym/TimeVaryingPendulum-v0"
    base = load_zoo_entry("ars", "default")
    base = ZooEntry("ars", env, dict(base.hyperparams), base.source)
    objective = tune.make_objective("ars", env, base, 400, 1, 2, (0,), env_kwargs={"observe_time": True})
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    study.enqueue_trial({"n_delta": 4, "delta_std": 0.05, "learning_rate": 0.01, "schedule": "constant",
                         "top_frac": 0.5, "n_eval_episodes": 1, "normalize": False})
    study.optimize(objective, n_trials=1)
    trial = study.trials[0]
    assert trial.state == optuna.trial.TrialState.COMPLETE, trial.user_attrs.get("error")
    assert np.isfinite(trial.value)
    assert seen["train"] == [(3,)] and seen["score"] and set(seen["score"]) == {(3,)}


def test_tuning_episodes_are_the_seeded_episodes_a_hand_rollout_sees(tune) -> None:  # type: ignore[no-untyped-def]
    import gymnasium as gym

    from lqr_gym.agents.registry import get_agent

    env = gym.make(ENV)
    near = get_agent("lqr").build(env)

    class Detuned:  # 1.1 x the optimal law: a policy with a real excess cost on every episode
        def predict(self, obs, state=None, episode_start=None, deterministic=True):  # type: ignore[no-untyped-def]
            action, state = near.predict(obs, state=state, episode_start=episode_start)
            return 1.1 * action, state

    cost, excess = tune.episode_costs(Detuned(), ENV, {}, 3)
    assert excess is not None
    for i in range(3):  # episode i is reset with EVAL_SEED + i, the optimal law's time index restarting at 0
        obs, _ = env.reset(seed=tune.EVAL_SEED + i)
        c = e = 0.0
        state, done, start = None, False, True
        while not done:
            action, state = Detuned().predict(obs, state=state, episode_start=np.array(start))
            obs, reward, terminated, truncated, info = env.step(action)
            c, e, start, done = c - float(reward), e + info["excess_cost"], False, terminated or truncated
        assert cost[i] == pytest.approx(c, rel=1e-12) and excess[i] == pytest.approx(e, rel=1e-9)
        assert e > 0


def test_check_recipe_takes_the_task_kwargs_as_tune_does() -> None:
    """``check_recipe.py --env-kwargs observe_time=True`` trains and scores on the widened observation."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "scripts" / "check_recipe.py"
    base = [sys.executable, str(script), "--algo", "a2c", "--env", "TimeVaryingPendulum-v0"]
    bad = subprocess.run([*base, "--hp", "{}", "--env-kwargs", "observe_time"], capture_output=True, text=True,
                         timeout=120)
    assert bad.returncode == 2 and "expected key=value" in bad.stderr
    hp = {"n_timesteps": 64, "n_steps": 8, "policy_kwargs": "dict(net_arch=[8])"}
    run = subprocess.run([*base, "--hp", json.dumps(hp), "--env-kwargs", "observe_time=True", "--points", "2",
                          "--eval-episodes", "2"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    line = json.loads(run.stdout.strip().splitlines()[-1])
    assert line["env"] == "lqr_gym/TimeVaryingPendulum-v0" and np.isfinite(line["final_gap"])
    assert line["env_kwargs"] == {"observe_time": True} and line["observation_shape"] == [3]  # x and t/T
    plain = subprocess.run([*base, "--hp", json.dumps(hp), "--points", "2", "--eval-episodes", "2"],
                           capture_output=True, text=True, timeout=300)
    assert plain.returncode == 0, plain.stderr
    assert json.loads(plain.stdout.strip().splitlines()[-1])["observation_shape"] == [2]


def test_local_ars_space_stays_around_its_centre_and_starts_from_it(tune, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``--space local``: noise and step within x/3..3x of the base entry's, schedule kept; trial #0 = the base."""
    import subprocess
    import sys
    from pathlib import Path

    from lqr_gym.rl.zoo import load_zoo_entry

    base = load_zoo_entry("ars", "lqr_gym/AffinePendulum-v0")  # its own noise and step (both decaying), a bias
    noise0 = tune.schedule_start(base.hyperparams["delta_std"])
    lr0 = tune.schedule_start(base.hyperparams["learning_rate"])
    assert noise0[1] and lr0[1]  # both decay linearly
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=3))
    for _ in range(40):
        trial = study.ask()
        hp = tune.sample_ars_local(trial, 1, center=base)
        noise, decays = tune.schedule_start(hp["delta_std"])
        lr, _ = tune.schedule_start(hp["learning_rate"])
        assert decays and noise0[0] / 3 * 0.999 <= noise <= noise0[0] * 3 * 1.001
        assert lr0[0] / 3 * 0.999 <= lr <= lr0[0] * 3 * 1.001
        assert hp["n_top"] == hp["n_delta"] // 2 and hp["n_eval_episodes"] in (2, 4, 8)
        study.tell(trial, 0.0)
    assert tune.schedule_start(0.05) == (0.05, False)

    script = Path(__file__).resolve().parents[1] / "scripts" / "tune.py"
    cmd = [sys.executable, str(script), "--algo", "ars", "--env", "AffinePendulum-v0", "--base", "task",
           "--space", "local", "--n-trials", "0", "--seeds", "100", "101", "--out-dir", str(tmp_path),
           "--no-progress"]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    storage = f"sqlite:///{(tmp_path / 'studies.db').as_posix()}"
    (summary,) = optuna.get_all_study_summaries(storage)
    assert summary.study_name.endswith("_2seeds_local")
    assert sorted(p.name for p in tmp_path.glob("*.json")) == ["ars_AffinePendulum-v0_local.json"]  # not the wide one's
    (first,) = optuna.load_study(study_name=summary.study_name, storage=storage).trials
    assert first.state == optuna.trial.TrialState.WAITING
    centre = {"delta_std": noise0[0], "learning_rate": lr0[0], "n_delta": int(base.hyperparams["n_delta"]),
              "n_eval_episodes": int(base.hyperparams["n_eval_episodes"])}
    assert first.system_attrs["fixed_params"] == centre
    bad = subprocess.run([*cmd[:3], "ppo", *cmd[4:]], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "ARS only" in bad.stderr


def test_a_study_never_overwrites_another_studys_record(tune, tmp_path) -> None:  # type: ignore[no-untyped-def]
    import json

    preferred = tmp_path / "td3_LinearPendulum-v0.yml"
    assert tune.record_path(preferred, "td3_LinearPendulum-v0_20000_3seeds_100eps") == preferred  # free: taken
    preferred.with_suffix(".json").write_text(json.dumps({"study": "td3_LinearPendulum-v0_20000_2seeds_100eps"}))
    assert tune.record_path(preferred, "td3_LinearPendulum-v0_20000_2seeds_100eps") == preferred  # its own
    other = tune.record_path(preferred, "td3_LinearPendulum-v0_20000_3seeds_100eps")
    assert other == tmp_path / "td3_LinearPendulum-v0_20000_3seeds_100eps.yml"


def test_a_resumed_study_does_not_replay_its_startup_draws(tune) -> None:  # type: ignore[no-untyped-def]
    def draw(study: optuna.Study) -> float:
        trial = study.ask()
        x = trial.suggest_float("x", 0.0, 1.0)
        study.tell(trial, x)
        return x

    first = optuna.create_study(sampler=tune.study_sampler(1, 0, 5))
    xs = [draw(first) for _ in range(3)]
    replayed = optuna.create_study(sampler=tune.study_sampler(1, 0, 5))  # the old way: the same seed again
    assert draw(replayed) == xs[0]
    first.sampler = tune.study_sampler(1, len(first.trials), 5)  # what main() does on resuming
    assert all(draw(first) not in xs for _ in range(2))


def test_tune_zoo_lists_every_study_it_runs() -> None:
    """``scripts/tune_zoo.sh``'s STUDIES (printed for an unknown name) names exactly the studies its case runs."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "scripts" / "tune_zoo.sh").read_text(encoding="utf-8")
    listed = re.search(r'^STUDIES="([^"]*)"$', text, flags=re.M)
    assert listed is not None
    cases = re.findall(r"^\s+([a-z0-9-]+)\) tune ", text, flags=re.M)
    assert len(cases) > 10
    assert sorted(listed.group(1).split()) == sorted(cases)


@pytest.mark.parametrize("task", ["default", "lqr_gym/Laplacian-v0", "lqr_gym/PendulumBalance-v0"])
def test_td3_entry_enqueued_as_a_point_samples_back_to_the_entry(tune, task: str) -> None:  # type: ignore[no-untyped-def]
    """The zoo's TD3 entry as a point of the wide space: sampling that point gives the entry's hyperparameters."""
    from lqr_gym.rl.zoo import load_zoo_entry

    hp = dict(load_zoo_entry("td3", task).hyperparams)
    point = tune.td3_point(hp)
    assert point is not None
    sampled = tune.sample_td3(optuna.trial.FixedTrial(point), 1)
    for key, value in tune.trial_hyperparams(hp, sampled).items():
        if key == "policy_kwargs":
            assert tune.parse_zoo_value(key, value) == tune.parse_zoo_value(key, hp[key])
        elif isinstance(value, float):
            assert value == pytest.approx(float(hp[key]), rel=1e-3), key
        else:
            assert value == hp[key], key


def test_td3_point_refuses_an_entry_outside_the_space(tune) -> None:  # type: ignore[no-untyped-def]
    from lqr_gym.rl.zoo import load_zoo_entry

    hp = dict(load_zoo_entry("td3", "default").hyperparams)
    assert tune.td3_point({**hp, "noise_type": "ornstein-uhlenbeck"}) is None
    assert tune.td3_point({**hp, "train_freq": 2}) is None
    assert tune.td3_point({**hp, "policy_kwargs": "dict(net_arch=[256, 256])"}) is None
    assert tune.td3_point({k: v for k, v in hp.items() if k != "tau"}) is None


def test_a_trial_keeps_the_base_entrys_unsampled_policy_kwargs(tune) -> None:  # type: ignore[no-untyped-def]
    """The sampled net replaces the base's, and the base's other policy_kwargs (a rest observation) stay."""
    base = {"policy": "BiasFreeMlpPolicy", "gamma": 0.99,
            "policy_kwargs": "dict(net_arch=[64, 64], rest_observation=[1.0, 0.0, 0.0])"}
    hp = tune.trial_hyperparams(base, {"gamma": 0.9, "policy_kwargs": "dict(net_arch=[400, 300])"})
    assert hp["gamma"] == 0.9 and hp["policy"] == "BiasFreeMlpPolicy"
    assert tune.parse_zoo_value("policy_kwargs", hp["policy_kwargs"]) == {
        "net_arch": [400, 300], "rest_observation": [1.0, 0.0, 0.0]}
    plain = tune.trial_hyperparams({"policy_kwargs": "dict(net_arch=[64])"}, {"policy_kwargs": "dict(net_arch=[8])"})
    assert plain["policy_kwargs"] == "dict(net_arch=[8])"
    with pytest.raises(tune.InvalidArgumentError, match="policy_kwargs"):
        tune.trial_hyperparams({"policy_kwargs": "dict(net_arch=[64], activation_fn=nn.Tanh)"},
                               {"policy_kwargs": "dict(net_arch=[8])"})
