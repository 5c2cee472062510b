"""Bias-free TD3/SAC/PPO/A2C actors (lqr_gym.rl.policies): π(0) = 0, homogeneity, refusals, save/load, zoo use."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from torch import nn

import lqr_gym  # noqa: F401
from conftest import load_script, table_env_kwargs, zoo_entries_naming
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl.policies import ALIAS, BiasFreeActorCriticPolicy, BiasFreeSACPolicy, BiasFreeTD3Policy, Shift
from lqr_gym.rl.training import make_training_env
from lqr_gym.rl.zoo import algorithm_class, load_zoo_entry, parse_zoo_value

TASK = "lqr_gym/RandomLQR-v0"  # 4 observations, 2 actions


def _model(algo: str, policy: str = ALIAS, steps: int = 300, **policy_kwargs: Any) -> Any:
    env = make_training_env(TASK, env_kwargs={}, n_envs=1, seed=0, normalize_kwargs=None)
    budget = ({"n_steps": 64, "batch_size": 32} if algo == "ppo" else {"n_steps": 16} if algo == "a2c"
              else {"learning_starts": 50, "batch_size": 32, "buffer_size": 1000})
    model = algorithm_class(algo)(policy, env, seed=0, **budget,
                                  policy_kwargs={"net_arch": [16, 16], **policy_kwargs})
    if steps:
        model.learn(steps)
    return model


def _pre_squash(algo: str, model: Any, obs: torch.Tensor) -> torch.Tensor:
    """The actor's mean before tanh."""
    actor = model.actor
    if algo == "td3":
        return actor.mu[:-1](obs)  # the last module is the Tanh squash
    return actor.mu(actor.latent_pi(obs))


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_the_origin_maps_to_zero_and_the_mean_is_homogeneous(algo: str) -> None:
    model = _model(algo)
    expected = {"td3": BiasFreeTD3Policy, "sac": BiasFreeSACPolicy}[algo]
    assert type(model.policy) is expected
    zero = np.zeros(4, dtype=np.float32)
    assert np.all(model.predict(zero, deterministic=True)[0] == 0.0)
    rng = np.random.default_rng(1)
    obs = torch.as_tensor(rng.normal(size=(64, 4)), dtype=torch.float32)
    with torch.no_grad():
        for alpha in (0.1, 3.0):
            torch.testing.assert_close(_pre_squash(algo, model, alpha * obs), alpha * _pre_squash(algo, model, obs),
                                       rtol=1e-5, atol=1e-6)
        assert _pre_squash(algo, model, obs).abs().max() > 0  # not the trivial zero network
    if algo == "td3":  # the target actor is bias-free too
        assert not any(isinstance(m, nn.Linear) and m.bias is not None for m in model.actor_target.modules())


@pytest.mark.parametrize("algo", ["ppo", "a2c"])
def test_the_on_policy_mean_is_zero_at_the_origin(algo: str) -> None:
    """PPO/A2C: π(0) = 0 with their default tanh activation; the value path keeps its biases."""
    model = _model(algo)
    assert type(model.policy) is BiasFreeActorCriticPolicy
    assert np.all(model.predict(np.zeros(4, dtype=np.float32), deterministic=True)[0] == 0.0)
    biased = {name for name, _ in model.policy.named_parameters() if name.endswith("bias")}
    assert biased and all("value_net" in name for name in biased)
    relu = _model(algo, activation_fn=nn.ReLU)
    with torch.no_grad():  # ReLU: homogeneous before the (unsquashed) Gaussian mean
        obs = torch.as_tensor(np.random.default_rng(3).normal(size=(32, 4)), dtype=torch.float32)
        mean = relu.policy.action_net(relu.policy.mlp_extractor.policy_net(obs))
        torch.testing.assert_close(relu.policy.action_net(relu.policy.mlp_extractor.policy_net(2.5 * obs)),
                                   2.5 * mean, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("algo", ["td3", "sac", "ppo", "a2c"])
def test_sb3s_mlp_actor_is_not_origin_preserving(algo: str) -> None:
    """The control: the same training with SB3's MlpPolicy leaves π(0) free."""
    model = _model(algo, policy="MlpPolicy")
    assert np.abs(model.predict(np.zeros(4, dtype=np.float32), deterministic=True)[0]).max() > 1e-6


@pytest.mark.parametrize(("algo", "kwargs", "argument"), [
    ("td3", {"activation_fn": nn.Sigmoid}, "activation_fn"),  # sigmoid(0) = 0.5
    ("sac", {"activation_fn": nn.Softplus}, "activation_fn"),
    ("ppo", {"activation_fn": nn.Sigmoid}, "activation_fn"),
])
def test_settings_that_move_the_origin_are_refused(algo: str, kwargs: dict[str, Any], argument: str) -> None:
    with pytest.raises(InvalidArgumentError, match="f\\(0\\) = 0") as info:
        _model(algo, steps=0, **kwargs)
    assert info.value.argument == argument


def test_state_dependent_exploration_is_refused() -> None:
    env = make_training_env(TASK, env_kwargs={}, n_envs=1, seed=0, normalize_kwargs=None)
    with pytest.raises(InvalidArgumentError) as info:
        algorithm_class("sac")(ALIAS, env, use_sde=True)
    assert info.value.argument == "use_sde"


@pytest.mark.parametrize("algo", ["td3", "sac", "ppo", "a2c"])
def test_save_and_load_keep_the_policy(algo: str, tmp_path: Path) -> None:
    """SB3's own load and lqr_gym's pickle-free reader both rebuild the bias-free policy, with equal actions."""
    from lqr_gym.rl.sb3_io import load_sb3_model

    model = _model(algo)
    path = tmp_path / "model.zip"
    model.save(path)
    obs = np.random.default_rng(2).normal(size=(10, 4)).astype(np.float32)
    want = model.predict(obs, deterministic=True)[0]
    sb3 = algorithm_class(algo).load(path, device="cpu")
    safe = load_sb3_model(path, algo=algo, env=model.get_env())
    assert type(sb3.policy) is type(model.policy) and type(safe.policy) is type(model.policy)
    np.testing.assert_allclose(sb3.predict(obs, deterministic=True)[0], want, rtol=0, atol=1e-6)
    np.testing.assert_allclose(safe.predict(obs, deterministic=True)[0], want, rtol=0, atol=1e-6)


def _check_origin_task(task: str, env_kwargs: dict[str, Any]) -> None:
    """Assert the bias-free policy fits ``task``: the observation carries no time or reference, and the optimum
    is 0 at a zero observation at every step of the horizon."""
    from lqr_gym.agents import LQRAgent

    env = gym.make(task, **env_kwargs)
    base = env.unwrapped
    assert not getattr(base, "observe_time", False), f"{task} observes the time"
    assert not getattr(base, "observe_reference", False), f"{task} observes the reference"
    agent = LQRAgent.from_env(env)
    zero = np.zeros(env.observation_space.shape, dtype=np.float32)
    action, state = agent.predict(zero, state=None, episode_start=np.array([True]), deterministic=True)
    for t in range(base.horizon):
        assert np.all(action == 0.0), f"{task}: pi*(0) = {action} at t = {t}"
        if t + 1 < base.horizon:
            action, state = agent.predict(zero, state=state, episode_start=np.array([False]), deterministic=True)
    env.close()


@pytest.mark.parametrize(("task", "env_kwargs"), [
    ("lqr_gym/AffinePendulum-v0", {}),  # the optimum has a feedforward
    ("lqr_gym/TimeVaryingPendulum-v0", {"observe_time": True}),
    ("lqr_gym/LinearTracking-v0", {"observe_reference": True}),
])
def test_the_task_check_refuses_tasks_the_class_does_not_fit(task: str, env_kwargs: dict[str, Any]) -> None:
    with pytest.raises(AssertionError):
        _check_origin_task(task, env_kwargs)


def _check_rest_task(task: str, env_kwargs: dict[str, Any], rest: list[float]) -> None:
    """Assert the optimum of a nonlinear ``task`` is 0 at the observation ``rest`` at every step: the state
    observed as ``rest`` is an equilibrium under zero action whose stage and terminal costs are 0, and the cost
    is quadratic with ``Q, Q_f ⪰ 0`` and ``R ≻ 0`` (non-negative), so staying costs 0 and any other action
    costs ``uᵀRu > 0`` at once."""
    from lqr_gym.costs import QuadraticCost

    env = gym.make(task, **env_kwargs)
    base = env.unwrapped
    assert not getattr(base, "observe_time", False), f"{task} observes the time"
    assert isinstance(base.cost, QuadraticCost), f"{task}: not a quadratic cost"
    obs = np.asarray(rest, dtype=np.float64)
    assert obs.shape == env.observation_space.shape, f"{task}: rest_observation has the wrong size"
    x = base.state_from_observation(obs)
    np.testing.assert_allclose(base.observation_from_state(x), obs, rtol=0, atol=1e-12,
                               err_msg=f"{task}: {rest} is not the observation of a state")
    zero = np.zeros(base.model.m)
    np.testing.assert_allclose(base.model.step(x, zero), x, rtol=0, atol=1e-12,
                               err_msg=f"{task}: the state observed as {rest} is not at rest under zero action")
    assert float(base.cost.stage(x, zero)) == 0.0 and float(base.cost.terminal(x)) == 0.0, \
        f"{task}: staying at {rest} costs something"
    env.close()


@pytest.mark.parametrize("rest", [[-1.0, 0.0, 0.0],  # hanging: at rest, but it costs pi^2 per step
                                  [float(np.cos(0.3)), float(np.sin(0.3)), 0.0],  # tilted: not at rest
                                  [1.0, 0.0]])
def test_the_rest_task_check_refuses_observations_where_the_optimum_acts(rest: list[float]) -> None:
    with pytest.raises(AssertionError):
        _check_rest_task("lqr_gym/PendulumBalance-v0", {}, rest)


def test_bias_free_entries_are_on_tasks_whose_optimum_vanishes_at_the_origin() -> None:
    """Every zoo entry naming the bias-free policy passes :func:`_check_origin_task` (or, with a
    ``rest_observation``, :func:`_check_rest_task`) and does not normalise observations (which would move the
    origin), with the task as the entry trains it and as the gap table trains it
    (``reproduce_gap_table.TASK_ENV_KWARGS``: e.g. TimeVarying observes the time there)."""
    entries = zoo_entries_naming(ALIAS)
    assert entries
    shifted = 0
    for algo, task in entries:
        entry = load_zoo_entry(algo, task)
        assert not entry.hyperparams.get("normalize"), (algo, task)
        rest = parse_zoo_value("policy_kwargs", entry.hyperparams.get("policy_kwargs", "dict()")).get(
            "rest_observation")
        for env_kwargs in (entry.train_env_kwargs, table_env_kwargs(task, entry.train_env_kwargs)):
            if rest is None:
                _check_origin_task(task, env_kwargs)
            else:
                _check_rest_task(task, env_kwargs, rest)
        shifted += rest is not None
    assert shifted  # the rest-shifted entries are checked too


@pytest.mark.parametrize("algo", ["td3", "sac", "ppo", "a2c"])
def test_a_rest_observation_maps_to_zero_and_survives_a_reload(algo: str, tmp_path: Path) -> None:
    """With ``rest_observation = o*`` the actor is the bias-free network of ``o − o*``: ``π(o*) = 0``, the
    action elsewhere is not 0, and SB3's load and the pickle-free reader rebuild it with equal actions."""
    from lqr_gym.rl.sb3_io import load_sb3_model

    task = "lqr_gym/PendulumBalance-v0"
    rest = [1.0, 0.0, 0.0]
    env = make_training_env(task, env_kwargs={}, n_envs=1, seed=0, normalize_kwargs=None)
    budget = ({"n_steps": 64, "batch_size": 32} if algo == "ppo" else {"n_steps": 16} if algo == "a2c"
              else {"learning_starts": 50, "batch_size": 32, "buffer_size": 1000})
    model = algorithm_class(algo)(ALIAS, env, seed=0, **budget,
                                  policy_kwargs={"net_arch": [16, 16], "rest_observation": rest})
    model.learn(200)
    assert model.policy.rest_observation == (1.0, 0.0, 0.0)
    assert np.all(model.predict(np.array(rest), deterministic=True)[0] == 0.0)
    obs = np.array([[np.cos(a), np.sin(a), w] for a, w in [(0.2, 0.0), (-0.1, 0.5), (0.0, -1.0)]])
    want = model.predict(obs, deterministic=True)[0]
    assert np.all(np.abs(want) > 0)
    shifted = {"td3": lambda: model.actor.mu, "sac": lambda: model.actor.latent_pi}.get(
        algo, lambda: model.policy.mlp_extractor.policy_net)()  # the shift sits in front of the net
    assert isinstance(shifted[0], Shift) and shifted[0].rest.tolist() == rest
    path = tmp_path / "model.zip"
    model.save(path)
    for loaded in (algorithm_class(algo).load(path, device="cpu"), load_sb3_model(path, algo=algo, env=env)):
        assert type(loaded.policy) is type(model.policy)
        np.testing.assert_allclose(loaded.predict(obs, deterministic=True)[0], want, rtol=0, atol=1e-6)
        assert np.all(loaded.predict(np.array(rest), deterministic=True)[0] == 0.0)


@pytest.mark.parametrize(("rest", "match"), [([1.0, 0.0], "expected 3 number"), ([1.0, 0.0, np.nan], "finite"),
                                             (["up", 0, 0], "vector of numbers"), ([[1.0, 0.0, 0.0]], "shape")])
def test_a_bad_rest_observation_is_refused(rest: Any, match: str) -> None:
    env = make_training_env("lqr_gym/PendulumBalance-v0", env_kwargs={}, n_envs=1, seed=0, normalize_kwargs=None)
    for algo in ("td3", "sac", "ppo", "a2c"):
        with pytest.raises(InvalidArgumentError, match=match) as info:
            algorithm_class(algo)(ALIAS, env, seed=0, policy_kwargs={"rest_observation": rest})
        assert info.value.argument == "rest_observation"


@pytest.mark.slow
def test_rl_zoo3_trains_a_bias_free_entry(tmp_path: Path) -> None:
    """``rl_zoo3.train --gym-packages lqr_gym lqr_gym.rl.policies`` resolves the alias and saves a bias-free
    TD3, which lqr_gym's pickle-free reader loads with π(0) = 0."""
    import os
    import subprocess
    import sys

    from lqr_gym.rl.sb3_io import load_sb3_model

    conf = tmp_path / "td3.yml"
    conf.write_text(f"{TASK}:\n  n_timesteps: 300\n  policy: '{ALIAS}'\n  learning_starts: 100\n  batch_size: 32\n"
                    "  buffer_size: 1000\n  policy_kwargs: 'dict(net_arch=[16, 16])'\n")
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "td3", "--env", TASK, "--gym-packages", "lqr_gym",
           "lqr_gym.rl.policies", "--conf-file", str(conf), "-f", str(tmp_path / "logs"), "--eval-freq", "-1",
           "--seed", "0", "--verbose", "0", "--device", "cpu"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240, cwd=tmp_path,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    zips = sorted((tmp_path / "logs").rglob("*.zip"))
    assert zips, "rl-zoo3 saved no model"
    model = load_sb3_model(zips[0], algo="td3")
    assert type(model.policy) is BiasFreeTD3Policy
    assert np.all(model.predict(np.zeros(4, dtype=np.float32), deterministic=True)[0] == 0.0)


def test_bias_free_summary_pairs_the_arms(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """scripts/bias_free_check.py: arms by the entry's policy; SAC's missing MlpPolicy arm is the 2e4 checkpoint
    of a 4e4-step budget run, and a run of the check itself takes precedence over it."""
    import json


    script = load_script("bias_free_check")
    monkeypatch.setattr(script, "TUNE", tmp_path)

    def line(seed: int, policy: str, gap: float, steps: int = 20000, points: list[float] | None = None) -> str:
        return json.dumps({"env": "lqr_gym/A-v0", "seed": seed, "hp": {"policy": policy, "n_timesteps": steps},
                           "final_gap": gap, "gaps_at_checkpoints": points or [1.0, 1.0, 1.0]})

    (tmp_path / "check_sac_biasfree.jsonl").write_text("\n".join([
        line(1, ALIAS, 0.01), line(2, ALIAS, 0.02), line(2, "MlpPolicy", 0.04)]) + "\n")
    budget = [9.0, 9.0, 9.0, 0.08, 9.0, 9.0, 9.0]
    (tmp_path / "check_sac_budget_4e4.jsonl").write_text("\n".join([
        line(1, "MlpPolicy", 0.5, 40000, budget), line(2, "MlpPolicy", 0.5, 40000, budget)]) + "\n")
    pairs = script.sac_pairs()
    assert pairs["A-v0"][1] == {True: 0.01, False: 0.08}  # seed 1's MlpPolicy arm: the 2e4 checkpoint
    assert pairs["A-v0"][2] == {True: 0.02, False: 0.04}  # seed 2 ran both arms itself
    summary = script.summarise(pairs)
    assert summary["n_pairs"] == 2 and summary["rule_met"]
    assert summary["mean_log_ratio"] == pytest.approx((np.log(0.01 / 0.08) + np.log(0.5)) / 2)
    # the offset check: its MlpPolicy arm and its own arm are in two files; a third policy's line is skipped
    (tmp_path / "check_td3_affine_default_fresh_seeds.jsonl").write_text(line(3, "MlpPolicy", 0.2) + "\n")
    (tmp_path / "check_td3_affine_offset.jsonl").write_text("\n".join([
        line(3, "OffsetMlpPolicy", 0.1), line(3, ALIAS, 9.0)]) + "\n")
    assert script.offset_pairs()["A-v0"][3] == {True: 0.1, False: 0.2}


def test_budget_and_decay_checks_pick_their_arms_by_steps_rate_and_keepbest(tmp_path: Path,
                                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """scripts/bias_free_check.py: a budget check pairs KeepBest runs by their step count; a decay check pairs a
    decaying-rate 8e4-step run with the entry's constant-rate one; other lines (no KeepBest, the wrong budget or
    rate, another task) are skipped."""
    import json

    script = load_script("bias_free_check")
    monkeypatch.setattr(script, "TUNE", tmp_path)
    keep = [{"lqr_gym.rl.training.KeepBest": {"eval_freq": 8000}}]

    def line(seed: int, steps: int, rate: float | str, gap: float, kept: bool = True, env: str = "A-v0") -> str:
        hp = {"n_timesteps": steps, "learning_rate": rate, **({"callback": keep} if kept else {})}
        return json.dumps({"env": f"lqr_gym/{env}", "seed": seed, "hp": hp, "final_gap": gap,
                           "gaps_at_checkpoints": [1.0]})

    budget, decay = script.budget(20000, 80000), script.decay(20000)
    rows = [json.loads(line(1, 80000, 1e-3, 0.1)), json.loads(line(1, 20000, 1e-3, 0.2)),
            json.loads(line(1, 80000, "lin_1e-3", 0.3)), json.loads(line(1, 20000, 1e-3, 0.2, kept=False))]
    assert [budget(r) for r in rows] == [True, False, None, None]
    assert [decay(r) for r in rows] == [None, False, True, None]
    assert script.decay(80000)(rows[0]) is False  # the entry already at 8e4: its constant-rate run is the baseline
    (tmp_path / "short.jsonl").write_text("\n".join([line(1, 20000, 1e-3, 0.2), line(2, 20000, 1e-3, 0.4),
                                                     line(2, 20000, 1e-3, 9.0, env="B-v0")]) + "\n")
    (tmp_path / "check_td3_a_decay_8e4.jsonl").write_text("\n".join([line(1, 80000, "lin_1e-3", 0.1),
                                                                     line(2, 80000, "lin_1e-3", 0.8)]) + "\n")
    _, change, _, stem, pairs = script.decay_8e4("A-v0", "a", 20000, "short.jsonl")
    assert stem == "decay_td3_a" and "8·10⁴" in change
    assert pairs() == {"A-v0": {1: {False: 0.2, True: 0.1}, 2: {False: 0.4, True: 0.8}}}
    summary = script.summarise(pairs(), min_pairs_better=2)
    assert not summary["rule_met"] and summary["mean_log_ratio"] == pytest.approx((np.log(0.5) + np.log(2.0)) / 2)
    # a budget check's long arm, its stem and its note follow its long budget (8e4 by default)
    (tmp_path / "check_td3_a_budget_2e5.jsonl").write_text(line(2, 200000, 1e-3, 0.3) + "\n")
    _, change, _, stem, pairs = script.budget_check("td3", "A-v0", "a", 20000, ("short.jsonl",), long=200000)
    assert (stem, change) == ("budget_td3_a_2e5", "2·10⁵ steps")
    assert pairs() == {"A-v0": {1: {False: 0.2}, 2: {False: 0.4, True: 0.3}}}
    assert script.budget_check("td3", "A-v0", "a", 20000)[3] == "budget_td3_a"
    note = script.budget_note("td3", "A-v0", "an entry", 80000, long=200000)
    assert "as it is (8·10⁴ steps, KeepBest every 8·10³;" in note and "with 2·10⁵ steps (KeepBest every 2·10⁴;" in note
    with pytest.raises(ValueError, match="one digit"):
        script.steps_e(25000)
    # every budget, decay and rate check is read with "lower on at least 5 of the 6 seeds" besides the mean
    assert "constant rate 1.533·10⁻⁴;" in script.decay_note("sac", "A-v0", "a", "an entry", "1.5328679059088937e-4",
                                                            "`f.jsonl`")
    for name in ("td3-smooth-budget", "td3-affine-decay", "td3-smooth-rate", "td3-laplacian-2e5-budget",
                 "sac-smooth-decay"):
        assert script.RULE[name] == {"min_pairs_better": 5}, name


def test_the_offset_actor_is_a_homogeneous_network_plus_a_constant(tmp_path: Path) -> None:
    """OffsetMlpPolicy (TD3): atanh μ(αo) − b = α (atanh μ(o) − b) for α ≥ 0, μ(0) = tanh(b), b starts at 0;
    SB3 and the pickle-free reader reload it."""
    from lqr_gym.rl.policies import OFFSET_ALIAS, OffsetTD3Policy
    from lqr_gym.rl.sb3_io import load_sb3_model

    assert np.all(_model("td3", policy=OFFSET_ALIAS, steps=0).predict(np.zeros(4, np.float32), deterministic=True)[0]
                  == 0.0)  # b = 0 at the start
    model = _model("td3", policy=OFFSET_ALIAS)
    assert type(model.policy) is OffsetTD3Policy
    biased = [m for m in model.actor.mu if isinstance(m, nn.Linear) and m.bias is not None]
    assert len(biased) == 1 and biased[0] is [m for m in model.actor.mu if isinstance(m, nn.Linear)][-1]
    b = biased[0].bias.detach()
    assert b.abs().max() > 0  # learned
    obs = torch.as_tensor(np.random.default_rng(1).normal(size=(64, 4)), dtype=torch.float32)
    with torch.no_grad():
        f = lambda o: model.actor.mu[:-1](o) - b  # noqa: E731
        for alpha in (0.1, 3.0):
            torch.testing.assert_close(f(alpha * obs), alpha * f(obs), rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(model.actor(torch.zeros(1, 4))[0], torch.tanh(b))
    path = tmp_path / "offset.zip"
    model.save(path)
    want = model.predict(obs.numpy(), deterministic=True)[0]
    safe = load_sb3_model(path, algo="td3", env=model.get_env())
    assert type(safe.policy) is OffsetTD3Policy
    np.testing.assert_allclose(safe.predict(obs.numpy(), deterministic=True)[0], want, rtol=0, atol=1e-6)


def test_the_offset_actor_refuses_an_activation_that_moves_the_origin() -> None:
    from lqr_gym.rl.policies import OFFSET_ALIAS

    with pytest.raises(InvalidArgumentError) as info:
        _model("td3", policy=OFFSET_ALIAS, steps=0, activation_fn=nn.Sigmoid)
    assert info.value.argument == "activation_fn"


def _check_affine_task(task: str, env_kwargs: dict[str, Any]) -> None:
    """Assert the offset class fits ``task``: no observed time or reference, and the optimum is affine in the
    state at every step, π*(x + y) − π*(0) = (π*(x) − π*(0)) + (π*(y) − π*(0))."""
    from lqr_gym.agents import LQRAgent

    env = gym.make(task, **env_kwargs)
    base = env.unwrapped
    assert not getattr(base, "observe_time", False), f"{task} observes the time"
    assert not getattr(base, "observe_reference", False), f"{task} observes the reference"
    agent = LQRAgent.from_env(env)
    rng = np.random.default_rng(0)
    x, y = (rng.normal(scale=0.1, size=env.observation_space.shape).astype(np.float32) for _ in range(2))
    states: dict[str, Any] = {}
    for t in range(base.horizon):
        acts = {}
        for name, obs in (("0", 0 * x), ("x", x), ("y", y), ("x+y", x + y)):
            acts[name], states[name] = agent.predict(obs, state=states.get(name), episode_start=np.array([t == 0]),
                                                     deterministic=True)
        np.testing.assert_allclose(acts["x+y"] - acts["0"], acts["x"] + acts["y"] - 2 * acts["0"], atol=1e-5,
                                   err_msg=f"{task}: the optimum is not affine in the state at t = {t}")
    env.close()


@pytest.mark.parametrize(("task", "env_kwargs"), [
    ("lqr_gym/AffinePendulum-v0", {"observe_time": True}),
    ("lqr_gym/LinearTracking-v0", {"observe_reference": True}),
])
def test_the_affine_task_check_refuses_tasks_the_offset_class_does_not_fit(task: str,
                                                                            env_kwargs: dict[str, Any]) -> None:
    with pytest.raises(AssertionError):
        _check_affine_task(task, env_kwargs)


def test_offset_entries_fit_their_task_as_the_gap_table_trains_it() -> None:
    """Every TD3 entry naming OffsetMlpPolicy passes :func:`_check_affine_task` (AffinePendulum-v0 does, the
    refusals above fail it) and does not normalise observations."""
    from lqr_gym.rl.policies import OFFSET_ALIAS

    _check_affine_task("lqr_gym/AffinePendulum-v0", {})
    for algo, task in zoo_entries_naming(OFFSET_ALIAS, ("td3",)):
        entry = load_zoo_entry(algo, task)
        assert not entry.hyperparams.get("normalize"), task
        _check_affine_task(task, table_env_kwargs(task, entry.train_env_kwargs))


@pytest.mark.parametrize("algo", ["ppo", "a2c"])
def test_the_linear_skip_mean_is_the_network_plus_a_linear_map_of_the_observation(algo: str, tmp_path: Path) -> None:
    """LinearSkipMlpPolicy (PPO, A2C): the Gaussian mean is W_h f(o) + c W_o o + b, so with the network's head at
    0 it is the linear policy c W_o o + b exactly (also far from rest, where a tanh MLP flattens); SB3 and the
    pickle-free reader reload it with its scale c."""
    from lqr_gym.rl.policies import LINEAR_SKIP_ALIAS, LinearSkip, LinearSkipActorCriticPolicy
    from lqr_gym.rl.sb3_io import load_sb3_model

    c = 2.5
    model = _model(algo, policy=LINEAR_SKIP_ALIAS, skip_scale=c)
    policy = model.policy
    assert type(policy) is LinearSkipActorCriticPolicy
    assert isinstance(policy.mlp_extractor.policy_net, LinearSkip)
    head = policy.action_net
    assert head.in_features == 16 + 4 and head.out_features == 2  # f's 16 latents and the 4 observations
    obs = torch.as_tensor(np.random.default_rng(3).normal(size=(64, 4)), dtype=torch.float32)
    with torch.no_grad():
        f = policy.mlp_extractor.policy_net.mlp(obs)
        want = f @ head.weight[:, :16].T + c * obs @ head.weight[:, 16:].T + head.bias
        torch.testing.assert_close(policy.get_distribution(obs).distribution.mean, want, rtol=1e-5, atol=1e-6)
        path = tmp_path / "skip.zip"
        model.save(path)
        gain = torch.as_tensor(np.random.default_rng(4).normal(size=(2, 4)), dtype=torch.float32)
        head.weight[:, :16] = 0.0
        head.weight[:, 16:] = gain
        head.bias[:] = torch.tensor([0.5, -0.25])
        for alpha in (0.01, 1.0, 100.0):
            torch.testing.assert_close(policy.get_distribution(alpha * obs).distribution.mean,
                                       c * alpha * obs @ gain.T + head.bias, rtol=1e-5, atol=1e-5)
    reloaded = model.policy.__class__  # the saved weights are the trained ones, before the edit above
    safe = load_sb3_model(path, algo=algo, env=model.get_env())
    sb3 = algorithm_class(algo).load(path, device="cpu")
    assert type(safe.policy) is reloaded and type(sb3.policy) is reloaded
    assert safe.policy.skip_scale == c and sb3.policy.skip_scale == c
    with torch.no_grad():
        torch.testing.assert_close(safe.policy.get_distribution(obs).distribution.mean, want, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(sb3.policy.get_distribution(obs).distribution.mean, want, rtol=1e-5, atol=1e-6)


def test_the_linear_skip_actor_refuses_a_learned_extractor() -> None:
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    from lqr_gym.rl.policies import LINEAR_SKIP_ALIAS

    class Learned(BaseFeaturesExtractor):  # any extractor other than FlattenExtractor
        def __init__(self, observation_space: gym.spaces.Box) -> None:
            super().__init__(observation_space, features_dim=3)
            self.linear = nn.Linear(4, 3)

        def forward(self, obs: torch.Tensor) -> torch.Tensor:
            return self.linear(obs)

    env = make_training_env(TASK, env_kwargs={}, n_envs=1, seed=0, normalize_kwargs=None)
    with pytest.raises(InvalidArgumentError) as info:
        algorithm_class("ppo")(LINEAR_SKIP_ALIAS, env, policy_kwargs={"features_extractor_class": Learned})
    assert info.value.argument == "features_extractor_class"


@pytest.mark.parametrize(("scale", "match"), [(0.0, "> 0"), (-1.0, "> 0"), (float("inf"), "finite"),
                                               ("big", "a number")])
def test_a_bad_skip_scale_is_refused(scale: Any, match: str) -> None:
    from lqr_gym.rl.policies import LINEAR_SKIP_ALIAS

    with pytest.raises(InvalidArgumentError, match=match) as info:
        _model("ppo", policy=LINEAR_SKIP_ALIAS, steps=0, skip_scale=scale)
    assert info.value.argument == "skip_scale"
