"""SB3 / rl-zoo3 model files load without unpickling and act exactly as ``Algo.load`` (issues 8 §4, 11 §1).

References: SB3's own ``Algo.load`` and ``VecNormalize.load`` (which unpickle; used here on files this test
wrote itself), and rl-zoo3's own ``train`` script.
"""

from __future__ import annotations

import base64
import json
import os
import pickle
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.wrappers import RescaleAction
from sb3_contrib import ARS
from stable_baselines3 import A2C, PPO, SAC, TD3
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import lqr_gym  # noqa: F401
from lqr_gym.commands import evaluate as evaluate_cmd
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl import zoo
from lqr_gym.rl.sb3_io import (
    UnsafeModelError,
    UnsafePickleWarning,
    infer_algo,
    load_sb3_model,
    read_sb3_data,
    read_vecnormalize,
)
from lqr_gym.rl.training import EvalProtocol, load_policy, train_model

TASK = "lqr_gym/LinearPendulum-v0"
ROOT = Path(__file__).resolve().parents[1]
CLASSES: dict[str, Any] = {"ppo": PPO, "a2c": A2C, "sac": SAC, "td3": TD3, "ars": ARS}
KWARGS: dict[str, dict[str, Any]] = {
    "ppo": {"policy_kwargs": {"net_arch": {"pi": [16], "vf": [8]}, "activation_fn": torch.nn.Tanh}},
    "a2c": {"policy_kwargs": {"net_arch": [12, 12]}},  # A2C adds RMSprop: its policy_kwargs are pickled
    "sac": {"buffer_size": 10, "policy_kwargs": {"net_arch": [16], "activation_fn": torch.nn.ELU}},
    "td3": {"buffer_size": 10, "policy_kwargs": {"net_arch": [16, 16]}},
    "ars": {},
}


class _Payload:
    """Unpickling this creates ``path`` (what a crafted SB3 ``data`` entry does)."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self) -> tuple[Any, ...]:
        return (open, (self.path, "w"))


def _payload_b64(marker: Path) -> str:
    return base64.b64encode(pickle.dumps(_Payload(marker))).decode()


def _randomise(model: Any, seed: int) -> None:
    """Random weights (an untrained ARS policy is all zeros: a useless comparison)."""
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.policy.parameters():
            p.copy_(torch.randn(p.shape, generator=gen) * 0.5)


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Models saved by plain SB3 ``model.save()`` (no lqr_gym involved) for every algorithm."""
    out = {}
    d = tmp_path_factory.mktemp("sb3")
    for i, (algo, cls) in enumerate(CLASSES.items()):
        env = gym.make(TASK)
        model = cls("LinearPolicy" if algo == "ars" else "MlpPolicy", env, seed=i, device="cpu", **KWARGS[algo])
        _randomise(model, i)
        out[algo] = d / f"{algo}.zip"
        model.save(out[algo])
        env.close()
    return out


def _obs(n: int = 64) -> np.ndarray:
    return np.random.default_rng(7).normal(scale=2.0, size=(n, 2))


@pytest.mark.parametrize("algo", list(CLASSES))
def test_plain_sb3_models_load_safely_and_act_as_algo_load(saved: dict[str, Path], algo: str) -> None:
    path = saved[algo]
    ref = CLASSES[algo].load(path, device="cpu")
    env = gym.make(TASK)
    assert infer_algo(read_sb3_data(path)) == algo
    obs = _obs()
    want, _ = ref.predict(obs, deterministic=True)
    for policy in (load_policy(path, env=env), load_policy(path)):  # spaces from the env / from the JSON
        assert policy.model.algo == algo and policy.normalization is None
        got, _ = policy.predict(obs)
        np.testing.assert_array_equal(got, want)
        single, _ = policy.predict(obs[0])
        np.testing.assert_array_equal(single, ref.predict(obs[0], deterministic=True)[0])
    if algo in ("ppo", "sac"):  # the stochastic policy too: same draws from the same torch seed
        safe = load_sb3_model(path, env=env)  # built first: construction draws initial weights
        torch.manual_seed(3)
        want_s, _ = ref.predict(obs, deterministic=False)
        torch.manual_seed(3)
        got_s, _ = safe.predict(obs, deterministic=False)
        np.testing.assert_array_equal(got_s, want_s)
    env.close()


def test_a2c_policy_kwargs_are_pickled_and_still_rebuilt(saved: dict[str, Path]) -> None:
    data = read_sb3_data(saved["a2c"])
    assert ":serialized:" in data["policy_kwargs"]  # what makes A2C the hard case
    model = load_sb3_model(saved["a2c"])
    assert isinstance(model.policy.optimizer, torch.optim.RMSprop)


def _rewrite(src: Path, dst: Path, edit: Any) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            raw = zin.read(item.filename)
            if item.filename == "data":
                data = json.loads(raw)
                edit(data)
                raw = json.dumps(data).encode()
            zout.writestr(item, raw)
    return dst


def test_crafted_zip_runs_nothing(saved: dict[str, Path], tmp_path: Path) -> None:
    """Every pickled entry replaced by a payload that creates a file: the safe loader never runs it."""
    marker = tmp_path / "pwned"

    def poison(data: dict[str, Any]) -> None:
        for value in data.values():
            if isinstance(value, dict) and ":serialized:" in value:
                value[":serialized:"] = _payload_b64(marker)

    crafted = _rewrite(saved["a2c"], tmp_path / "crafted.zip", poison)
    policy = load_policy(crafted, env=gym.make(TASK))  # safe load: the JSON fields are intact
    assert not marker.exists()
    want, _ = A2C.load(saved["a2c"], device="cpu").predict(_obs(), deterministic=True)
    np.testing.assert_array_equal(policy.predict(_obs())[0], want)
    # the control: SB3's own loader (what --trust-pickle uses) does run the payload
    with pytest.warns(UnsafePickleWarning, match="runs any"), warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        warnings.simplefilter("always", UnsafePickleWarning)
        try:
            load_policy(crafted, trust_pickle=True)
        except InvalidArgumentError:
            pass  # the payload returns a file object where SB3 expects a class
    assert marker.exists()


def test_crafted_zip_without_json_fields_is_refused(saved: dict[str, Path], tmp_path: Path) -> None:
    marker = tmp_path / "pwned"

    def strip(data: dict[str, Any]) -> None:
        data["policy_class"] = {":type:": "<class 'abc.ABCMeta'>", ":serialized:": _payload_b64(marker)}

    crafted = _rewrite(saved["ppo"], tmp_path / "crafted.zip", strip)
    with pytest.raises(UnsafeModelError, match="trust-pickle") as info:
        load_policy(crafted, env=gym.make(TASK), algo="ppo")
    assert info.value.argument == "agent"
    assert not marker.exists()
    with pytest.raises(UnsafeModelError, match="cannot tell which algorithm"):  # nor inferred
        load_policy(crafted)

    def foreign_class(data: dict[str, Any]) -> None:
        data["policy_class"]["__module__"] = "os"
        data["policy_class"]["__init__"] = "<function system.__init__ at 0x1>"

    crafted = _rewrite(saved["ppo"], tmp_path / "foreign.zip", foreign_class)
    with pytest.raises(UnsafeModelError, match="not one of ppo's policies"):
        load_policy(crafted, algo="ppo")


def test_unreadable_policy_kwargs_refused_or_taken_from_the_zoo(saved: dict[str, Path], tmp_path: Path) -> None:
    def odd(data: dict[str, Any]) -> None:
        data["policy_kwargs"]["activation_fn"] = "<function my_activation at 0x1>"

    crafted = _rewrite(saved["a2c"], tmp_path / "odd.zip", odd)
    with pytest.raises(UnsafeModelError, match="activation_fn"):
        load_policy(crafted)
    policy = load_policy(crafted, fallback_policy_kwargs=lambda algo: {"activation_fn": torch.nn.Tanh})
    want, _ = A2C.load(saved["a2c"], device="cpu").predict(_obs(), deterministic=True)
    np.testing.assert_array_equal(policy.predict(_obs())[0], want)  # A2C's default activation is Tanh


def test_space_mismatch_and_wrong_algo_refused(saved: dict[str, Path], tmp_path: Path) -> None:
    with pytest.raises(InvalidArgumentError, match="observation_space of shape"):
        load_policy(saved["ppo"], env=gym.make("Pendulum-v1"))
    with pytest.raises(InvalidArgumentError, match="action_space with low"):
        load_policy(saved["ppo"], env=RescaleAction(gym.make(TASK), -0.5, 0.5))
    with pytest.raises(UnsafeModelError, match="not one of sac's policies"):
        load_policy(saved["ppo"], algo="sac")
    with pytest.raises(InvalidArgumentError, match="unknown algorithm"):
        load_policy(saved["ppo"], algo="dqn")

    def truncate(data: dict[str, Any]) -> None:
        data["policy_kwargs"] = {"net_arch": [3]}

    with pytest.raises(UnsafeModelError, match="cannot rebuild"):
        load_policy(_rewrite(saved["td3"], tmp_path / "arch.zip", truncate))


# --------------------------------------------------------------------------- VecNormalize files
@pytest.fixture(scope="module")
def vecnormalize_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    venv = VecNormalize(DummyVecEnv([lambda: gym.make(TASK)]), clip_obs=5.0)
    venv.reset()
    rng = np.random.default_rng(0)
    for _ in range(30):
        venv.step(rng.uniform(-1, 1, size=(1, 1)).astype(np.float32))
    path = tmp_path_factory.mktemp("vn") / "vecnormalize.pkl"
    venv.save(path)
    venv.close()
    return path


def test_vecnormalize_read_safely_matches_sb3(vecnormalize_file: Path) -> None:
    stats = read_vecnormalize(vecnormalize_file)
    ref = VecNormalize.load(str(vecnormalize_file), DummyVecEnv([lambda: gym.make(TASK)]))
    assert stats is not None
    np.testing.assert_array_equal(stats.mean, ref.obs_rms.mean)
    np.testing.assert_array_equal(stats.var, ref.obs_rms.var)
    assert (stats.clip_obs, stats.epsilon) == (ref.clip_obs, ref.epsilon) == (5.0, 1e-8)


def test_malicious_vecnormalize_refused(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    bad = tmp_path / "vecnormalize.pkl"
    bad.write_bytes(pickle.dumps(_Payload(marker)))
    with pytest.raises(UnsafeModelError, match=r"global io\.open is not allowed") as info:
        read_vecnormalize(bad)
    assert info.value.argument == "vecnormalize" and not marker.exists()
    # hidden inside a genuine VecNormalize state (the VecNormalize global itself is allowed)
    fake = VecNormalize.__new__(VecNormalize)
    fake.__dict__.update({"venv": None, "class_attributes": None, "returns": None, "norm_obs": True,
                          "clip_obs": 10.0, "epsilon": 1e-8,
                          "obs_rms": {"mean": np.zeros(2), "var": np.array([_Payload(marker)], dtype=object)}})
    bad.write_bytes(pickle.dumps(fake))
    assert b"stable_baselines3.common.vec_env.vec_normalize" in bad.read_bytes()
    with pytest.raises(UnsafeModelError, match="not allowed"):
        read_vecnormalize(bad)
    assert not marker.exists()
    with pytest.raises(UnsafeModelError, match="no such file"):
        read_vecnormalize(tmp_path / "missing.pkl")


# --------------------------------------------------------------------------- rl-zoo3 and the CLI
@pytest.fixture(scope="module")
def zoo_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A model trained by rl-zoo3 itself (tiny budget) in rl-zoo3's layout, from a zoo entry in our format that
    uses both things the horizon trap is about: VecNormalize and a short training curriculum (env_kwargs)."""
    root = tmp_path_factory.mktemp("zoo")
    logs = root / "logs"
    conf = root / "ppo.yml"
    conf.write_text(
        f"{TASK}:\n  n_envs: 2\n  n_timesteps: 1600\n  policy: 'MlpPolicy'\n  n_steps: 100\n  batch_size: 50\n"
        "  normalize: \"dict(norm_obs=True, norm_reward=True)\"\n  env_kwargs: {horizon: 20}\n"
        "  policy_kwargs: \"dict(net_arch=[16])\"\n"
    )
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", TASK, "--gym-packages", "lqr_gym",
           "--conf-file", str(conf), "-n", "1600", "-f", str(logs), "--eval-freq", "-1",
           "--seed", "0", "--verbose", "0", "--device", "cpu"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240, cwd=logs.parent,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    zips = sorted(logs.glob("ppo/*_1/*.zip"))
    assert len(zips) == 1
    return zips[0]


def test_rl_zoo3_model_with_its_vecnormalize(zoo_run: Path) -> None:
    sidecar = zoo_run.parent / zoo_run.stem / "vecnormalize.pkl"
    assert sidecar.is_file()  # rl-zoo3's layout
    policy = load_policy(zoo_run, env=gym.make(TASK))
    assert policy.normalization_source == str(sidecar)
    # reference: SB3's own loaders, normalising with VecNormalize.normalize_obs
    model = PPO.load(zoo_run, device="cpu")
    vn = VecNormalize.load(str(sidecar), DummyVecEnv([lambda: gym.make(TASK)]))
    obs = _obs() * 0.01
    want, _ = model.predict(vn.normalize_obs(obs), deterministic=True)
    np.testing.assert_array_equal(policy.predict(obs)[0], want)
    assert load_policy(zoo_run, find_vecnormalize=False).normalization is None


def test_evaluate_cli_scores_the_registered_task(zoo_run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The zoo trains on 20-step episodes (env_kwargs); ``lqr-gym evaluate`` scores the 200-step task."""
    config = (zoo_run.parent / zoo_run.stem / "config.yml").read_text()
    assert "horizon" in config  # rl-zoo3 recorded the training env_kwargs (what rl_zoo3.enjoy would replay)
    from lqr_gym.cli import main

    assert main(["evaluate", "LinearPendulum-v0", "--agent", str(zoo_run), "-n", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["horizon"] == 200 and out["n_episodes"] == 3
    assert "vecnormalize.pkl" in out["agent_description"]
    from lqr_gym.evaluation import evaluate

    res = evaluate(load_policy(zoo_run, env=gym.make(TASK)), TASK, n_episodes=3, seed=0)
    # 1600 training steps do not stabilise the pendulum: an episode may leave the divergence region
    # (terminated, exit penalty); any other episode runs the task's 200 steps, not the training env's 20
    assert res.terminated is not None and np.all(res.lengths <= 200)
    assert np.all(res.lengths[~res.terminated] == 200)
    assert res.mean_cost == pytest.approx(out["mean_cost"], rel=1e-9)


def test_evaluate_cli_agent_resolution(saved: dict[str, Path], tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    from lqr_gym.cli import main

    env = gym.make(TASK)
    stem = saved["ppo"].with_suffix("")
    with pytest.raises(evaluate_cmd.CLIError, match=r"neither a named agent nor an existing file.*did you mean"):
        evaluate_cmd.resolve_agent(str(stem), env)  # no silent fallback to X.zip
    odd = tmp_path / "model.bin"
    odd.write_bytes(b"x")
    with pytest.raises(evaluate_cmd.CLIError, match="unknown agent file type"):
        evaluate_cmd.resolve_agent(str(odd), env)
    resolved = evaluate_cmd.resolve_agent(str(saved["sac"]), env)
    assert "SAC model" in resolved.description
    assert main(["evaluate", "LinearPendulum-v0", "--agent", str(saved["td3"]), "--algo", "td3", "-n", "2",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["horizon"] == 200


def test_zoo_policy_kwargs_fallback_through_the_cli(tmp_path: Path) -> None:
    """A pickled-only policy_kwargs entry is taken from the zoo entry of the task (parsed by the whitelist)."""
    env = gym.make(TASK)
    entry = zoo.load_zoo_entry("ppo", TASK)
    kwargs = zoo.model_kwargs(entry, 1)
    model = PPO("MlpPolicy", env, device="cpu", policy_kwargs=kwargs["policy_kwargs"], n_steps=8, batch_size=8)
    _randomise(model, 5)
    path = tmp_path / "ppo.zip"
    model.save(path)

    def hide(data: dict[str, Any]) -> None:
        pk = data["policy_kwargs"]
        data["policy_kwargs"] = {":type:": "<class 'dict'>", ":serialized:": "AAAA",
                                 **{k: "<unreadable>" for k in pk}}

    crafted = _rewrite(path, tmp_path / "hidden.zip", hide)
    with pytest.raises(evaluate_cmd.CLIError, match="cannot be rebuilt"):
        evaluate_cmd.resolve_agent(str(crafted), env)  # no zoo entry known
    resolved = evaluate_cmd.resolve_agent(str(crafted), env, evaluate_cmd.LoadOptions(env_id=TASK))
    np.testing.assert_array_equal(resolved.agent.predict(_obs())[0], model.predict(_obs(), deterministic=True)[0])


def test_training_scores_on_the_task_not_the_zoo_env_kwargs(monkeypatch: pytest.MonkeyPatch) -> None:
    """The zoo entry's env_kwargs (horizon 20) shape the training env only; every score is on the task."""
    import lqr_gym.evaluation as evaluation
    import lqr_gym.rl.training as training

    seen_eval: list[dict[str, Any]] = []
    seen_train: list[dict[str, Any]] = []
    real_eval, real_make = evaluation.evaluate, training.make_training_env

    def spy_eval(agent: Any, env_id: str, **kw: Any) -> Any:
        seen_eval.append(dict(kw["env_kwargs"]))
        return real_eval(agent, env_id, **kw)

    def spy_make(env_id: str, **kw: Any) -> Any:
        seen_train.append(dict(kw["env_kwargs"]))
        return real_make(env_id, **kw)

    monkeypatch.setattr(evaluation, "evaluate", spy_eval)
    monkeypatch.setattr(training, "make_training_env", spy_make)
    entry = zoo.load_zoo_entry("ars", TASK, overrides={"n_timesteps": 64, "env_kwargs": {"horizon": 20}})
    train_model(entry, seed=0, protocol=EvalProtocol(TASK, {}, 2), curve_points=1, curve_episodes=2)
    assert seen_train == [{"horizon": 20}]
    assert seen_eval and all(kw == {} for kw in seen_eval)
