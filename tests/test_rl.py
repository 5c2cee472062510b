"""The agent zoo, training, saving/loading SB3 models, rl-zoo3 compatibility, ``lqr-gym train``/``evaluate``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import lqr_gym  # noqa: F401
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl.training import (
    EvalProtocol,
    NormalizedPolicy,
    load_policy,
    save_model,
    single_threaded_torch,
    train_model,
)
from lqr_gym.rl.zoo import (
    ALGORITHMS,
    algorithm_class,
    default_zoo_dir,
    load_zoo_entry,
    model_kwargs,
    parse_hyperparam_overrides,
)

TASK = "lqr_gym/LinearPendulum-v0"
ZOO = default_zoo_dir()
REPO = ZOO.parent


def _zoo_entries() -> list[tuple[str, str]]:
    out = []
    for algo in ALGORITHMS:
        data = yaml.safe_load((ZOO / f"{algo}.yml").read_text())
        out.extend((algo, key) for key in data)
    return out


# --------------------------------------------------------------------------- the zoo
def test_zoo_has_a_file_per_algorithm_with_a_default() -> None:
    for algo in ALGORITHMS:
        data = yaml.safe_load((ZOO / f"{algo}.yml").read_text())
        assert "default" in data, algo
        assert TASK in data or algo in ("sac", "td3", "a2c"), f"{algo} has no entry for {TASK}"


@pytest.mark.parametrize(("algo", "key"), _zoo_entries())
def test_every_zoo_entry_builds_its_model(algo: str, key: str) -> None:
    """Each entry's hyperparameters are accepted by the SB3 constructor (on a task of the family)."""
    # an id without its own entry (the model-based "ce" needs an LQ task: env.unwrapped.problem)
    task = key if key != "default" else ("lqr_gym/StochasticPendulum-v0" if algo == "ce" else "Pendulum-v1")
    entry = load_zoo_entry(algo, task)
    assert entry.source.endswith(f":{key}")
    assert entry.n_timesteps > 0
    env = gym.make(task)
    kwargs = model_kwargs(entry, int(np.prod(env.action_space.shape)))
    if "buffer_size" in kwargs:
        kwargs["buffer_size"] = 1000
    model = algorithm_class(algo)(entry.policy, env, **kwargs)
    assert model.policy is not None if algo != "ce" else model.get_env() is env
    env.close()


def test_rl_zoo3_reads_every_entry(tmp_path: Path) -> None:
    """rl-zoo3's own ExperimentManager reads and pre-processes every entry of every zoo file."""
    import argparse

    from rl_zoo3.exp_manager import ExperimentManager

    for algo, key in _zoo_entries():
        env_id = key if key != "default" else "Pendulum-v1"
        em = ExperimentManager(argparse.Namespace(), algo, env_id, str(tmp_path),
                               config=str(ZOO / f"{algo}.yml"), verbose=0)
        hyperparams, _ = em.read_hyperparameters()
        hp, _, _, vec_env_wrapper = em._preprocess_hyperparams(dict(hyperparams))
        entry = load_zoo_entry(algo, env_id)
        ours = entry.hyperparams
        assert (vec_env_wrapper is None) == (entry.vec_env_wrapper() is None)
        assert em.n_timesteps == ours["n_timesteps"]
        assert em.n_envs == ours.get("n_envs", 1)
        assert hp["policy"] == ours["policy"]
        assert em.normalize == (ours.get("normalize", False) is not False)
        assert em.env_kwargs == ours.get("env_kwargs", {})


@pytest.mark.slow
def test_rl_zoo3_trains_with_the_zoo(tmp_path: Path) -> None:
    """``python -m rl_zoo3.train --gym-packages lqr_gym --conf-file agents/ars.yml`` runs and saves a model."""
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ars", "--env", TASK, "--gym-packages", "lqr_gym",
           "--conf-file", str(ZOO / "ars.yml"), "-n", "800", "-f", str(tmp_path), "--eval-freq", "-1",
           "--seed", "0", "--verbose", "0", "--device", "cpu"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240, cwd=tmp_path,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    zips = list(tmp_path.rglob("*.zip"))
    assert zips, "rl-zoo3 saved no model"
    policy = load_policy(zips[0], algo="ars")
    assert policy.normalization is None  # rl-zoo3 keeps VecNormalize in its own vecnormalize.pkl


def test_zoo_errors(tmp_path: Path) -> None:
    with pytest.raises(InvalidArgumentError, match="unknown algorithm 'dqn'"):
        load_zoo_entry("dqn", TASK)
    (tmp_path / "ppo.yml").write_text("Pendulum-v1:\n  n_timesteps: 100\n  policy: MlpPolicy\n")
    with pytest.raises(InvalidArgumentError, match="no ppo hyperparameters"):
        load_zoo_entry("ppo", TASK, zoo_dir=tmp_path)
    with pytest.raises(InvalidArgumentError, match="positive integer"):
        load_zoo_entry("ppo", "Pendulum-v1", zoo_dir=tmp_path, overrides={"n_timesteps": 0})
    with pytest.raises(InvalidArgumentError, match="frame_stack"):
        load_zoo_entry("ppo", "Pendulum-v1", zoo_dir=tmp_path, overrides={"frame_stack": 4})
    entry = load_zoo_entry("ppo", "Pendulum-v1", zoo_dir=tmp_path, overrides={"env_kwargs": {"g": 9.0}})
    assert entry.train_env_kwargs == {"g": 9.0} and "env_kwargs" not in model_kwargs(entry, 1)
    entry = load_zoo_entry("ppo", "Pendulum-v1", zoo_dir=tmp_path, overrides={"not_a_ppo_arg": 1})
    with pytest.raises(InvalidArgumentError, match="not_a_ppo_arg"):
        model_kwargs(entry, 1)
    with pytest.raises(InvalidArgumentError, match="no hyperparameter file"):
        load_zoo_entry("sac", TASK, zoo_dir=tmp_path)


def test_model_kwargs_follow_rl_zoo3() -> None:
    entry = load_zoo_entry("td3", TASK, overrides={"learning_rate": "lin_0.5", "train_freq": [1, "episode"],
                                                   "policy_kwargs": "dict(net_arch=[8], activation_fn=nn.Tanh)"})
    kw = model_kwargs(entry, 1)
    assert kw["learning_rate"](0.5) == pytest.approx(0.25)
    assert kw["train_freq"] == (1, "episode")
    assert kw["policy_kwargs"]["net_arch"] == [8]
    assert kw["action_noise"] is not None and "noise_type" not in kw
    assert parse_hyperparam_overrides(["gamma=0.999", "lr=3e-4", "use_sde=true", "x=[1, 2]"]) == {
        "gamma": 0.999, "lr": 3e-4, "use_sde": True, "x": [1, 2]}
    with pytest.raises(InvalidArgumentError, match="KEY=VALUE"):
        parse_hyperparam_overrides(["gamma"])


# --------------------------------------------------------------------------- training, save, load
def test_normalized_policy_matches_vecnormalize() -> None:
    """The frozen normalisation equals VecNormalize's own normalize_obs (independent reference)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    vn = VecNormalize(make_vec_env("Pendulum-v1", n_envs=2, seed=0), norm_reward=False, clip_obs=3.0)
    vn.reset()
    for _ in range(50):
        vn.step(np.random.default_rng(0).uniform(-2, 2, size=(2, 1)))

    class Model:
        def get_vec_normalize_env(self) -> VecNormalize:
            return vn

    pol = NormalizedPolicy.from_model(Model())
    obs = np.random.default_rng(1).normal(size=(5, 3)) * 4
    np.testing.assert_allclose(pol.normalize(obs), vn.normalize_obs(obs), rtol=1e-6, atol=1e-6)
    vn.close()


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[object, Path]:
    # VecNormalize explicitly: the round trip of the normalisation statistics is under test (the tuned zoo
    # recipe for this task trains without it, and keeps its best checkpoint, which VecNormalize excludes)
    entry = load_zoo_entry("ppo", TASK, overrides={"n_timesteps": 512, "n_envs": 2, "n_steps": 128,
                                                   "batch_size": 64, "n_epochs": 1, "callback": None,
                                                   "normalize": "dict(norm_obs=True, norm_reward=True)"})
    protocol = EvalProtocol(TASK, {}, 4)
    tm = train_model(entry, seed=3, protocol=protocol, curve_points=2, curve_episodes=4)
    path = tmp_path_factory.mktemp("model") / "ppo.zip"
    save_model(tm.model, path)
    return tm, path


def test_learning_curve_and_wall_time(trained: tuple[object, Path]) -> None:
    tm = trained[0]
    curve = tm.curve  # type: ignore[attr-defined]
    assert curve[0].timesteps == 0
    assert curve[-1].timesteps == tm.timesteps  # type: ignore[attr-defined]
    assert [p.timesteps for p in curve] == sorted(p.timesteps for p in curve)
    assert all(p.ci_low <= p.mean_cost <= p.ci_high for p in curve)
    # the last point is the trained policy on the protocol's first 4 episodes (single-threaded torch as in
    # training: the untrained pendulum diverges, so even last-bit differences would grow to visible ones)
    with single_threaded_torch():
        res = EvalProtocol(TASK, {}, 4).evaluate(tm.policy)  # type: ignore[attr-defined]
    assert res.mean_cost == pytest.approx(curve[-1].mean_cost, rel=1e-12)
    assert 0 < tm.train_wall_time  # type: ignore[attr-defined]


def test_saved_zip_round_trip(trained: tuple[object, Path]) -> None:
    tm, path = trained
    with zipfile.ZipFile(path) as zf:
        data = json.loads(zf.read("data"))
    assert data["lqr_gym_algo"] == "ppo"
    loaded = load_policy(path)
    assert loaded.normalization == tm.policy.normalization  # type: ignore[attr-defined]
    assert loaded.normalization is not None
    obs = np.random.default_rng(0).normal(scale=0.003, size=(16, 2))
    a1, _ = tm.policy.predict(obs)  # type: ignore[attr-defined]
    a2, _ = loaded.predict(obs)
    np.testing.assert_array_equal(a1, a2)


def test_load_policy_refuses_bad_files(tmp_path: Path) -> None:
    with pytest.raises(InvalidArgumentError, match="no such file"):
        load_policy(tmp_path / "missing.zip")
    (tmp_path / "text.zip").write_text("not a zip")
    with pytest.raises(InvalidArgumentError, match="not an SB3 model zip"):
        load_policy(tmp_path / "text.zip")
    with zipfile.ZipFile(tmp_path / "foreign.zip", "w") as zf:
        zf.writestr("hello.txt", "hi")
    with pytest.raises(InvalidArgumentError, match="cannot tell which algorithm"):
        load_policy(tmp_path / "foreign.zip")


# --------------------------------------------------------------------------- CLI
def test_cli_train_then_evaluate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from lqr_gym.agents import LQRAgent
    from lqr_gym.cli import main

    out = tmp_path / "m.zip"
    code = main(["train", "LinearPendulum-v0", "--algo", "ars", "--timesteps", "400", "--out", str(out),
                 "--episodes", "4", "--no-progress", "--hyperparams", "n_delta=2", "n_top=1"])
    assert code == 0, capsys.readouterr().err
    assert out.is_file()
    capsys.readouterr()
    code = main(["evaluate", "LinearPendulum-v0", "--agent", str(out), "--episodes", "6", "--json"])
    assert code == 0
    payload = json.loads(capsys.readouterr().out)
    j_star = LQRAgent.from_env(gym.make(TASK)).expected_cost()
    assert payload["j_star"] == pytest.approx(j_star, rel=1e-12)
    from lqr_gym.evaluation import evaluate

    ref = evaluate(load_policy(out), TASK, n_episodes=6, seed=0)
    assert payload["mean_cost"] == pytest.approx(ref.mean_cost, rel=1e-12)


@pytest.mark.parametrize(("argv", "flag"), [
    (["train", "NoSuchTask-v9", "--algo", "ppo"], "unknown"),
    (["train", "LinearPendulum-v0", "--algo", "dqn"], "unknown algorithm"),
    (["train", "LinearPendulum-v0", "--algo", "ppo", "--timesteps", "0"], "--timesteps"),
    (["train", "LinearPendulum-v0", "--algo", "ppo", "--timesteps", "-3"], "--timesteps"),
])
def test_cli_train_errors(argv: list[str], flag: str, capsys: pytest.CaptureFixture[str]) -> None:
    from lqr_gym.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and flag in err, err
