"""The gain-scheduled TD3 actor (lqr_gym.rl.policies): μ(x, τ) = tanh(G(τ) x), zero at x = 0 at every time."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

import lqr_gym  # noqa: F401
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl.policies import GAIN_SCHEDULED_ALIAS, GainSchedule, GainScheduledTD3Policy
from lqr_gym.rl.training import make_training_env
from lqr_gym.rl.zoo import algorithm_class

TASK = "lqr_gym/TimeVaryingPendulum-v0"
KWARGS = {"observe_time": True}  # observation (θ, θ̇, t/T)


def _model(steps: int = 300, **policy_kwargs: Any) -> Any:
    env = make_training_env(TASK, env_kwargs=KWARGS, n_envs=1, seed=0, normalize_kwargs=None)
    model = algorithm_class("td3")(GAIN_SCHEDULED_ALIAS, env, seed=0, learning_starts=50, batch_size=32,
                                   buffer_size=1000, policy_kwargs={"net_arch": [16, 16], **policy_kwargs})
    if steps:
        model.learn(steps)
    return model


def _pre_squash(model: Any, obs: torch.Tensor) -> torch.Tensor:
    return torch.atanh(model.actor(obs).clamp(-1 + 1e-7, 1 - 1e-7))


def test_the_action_is_linear_in_the_state_at_every_time_and_zero_at_rest() -> None:
    model = _model()
    assert type(model.policy) is GainScheduledTD3Policy
    rng = np.random.default_rng(0)
    tau = torch.as_tensor(rng.uniform(0, 1, size=(64, 1)), dtype=torch.float32)
    x = torch.as_tensor(rng.normal(scale=0.1, size=(64, 2)), dtype=torch.float32)
    y = torch.as_tensor(rng.normal(scale=0.1, size=(64, 2)), dtype=torch.float32)
    with torch.no_grad():
        zero = model.actor(torch.cat([torch.zeros(64, 2), tau], dim=1))
        assert torch.all(zero == 0.0)
        f = lambda s: _pre_squash(model, torch.cat([s, tau], dim=1))  # noqa: E731
        torch.testing.assert_close(f(0.7 * x - 1.3 * y), 0.7 * f(x) - 1.3 * f(y), rtol=1e-4, atol=1e-5)
        assert f(x).abs().max() > 0  # not the trivial zero network
        # the gain depends on the time: the same state at two times gets two actions
        early = model.actor(torch.cat([x, torch.zeros(64, 1)], dim=1))
        late = model.actor(torch.cat([x, torch.ones(64, 1)], dim=1))
        assert (early - late).abs().max() > 1e-6
    assert all(np.all(model.predict(np.array([0.0, 0.0, t], dtype=np.float32), deterministic=True)[0] == 0.0)
               for t in (0.0, 0.5, 1.0))


def test_the_schedule_can_represent_a_given_time_varying_gain() -> None:
    """Fit G(τ) to K(τ) = [[1 + τ, −2τ]] by least squares on the pre-squash output: the class contains it."""
    torch.manual_seed(0)
    net = GainSchedule(3, 1, [32, 32], torch.nn.Tanh)
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    tau = torch.linspace(0, 1, 50).unsqueeze(1)
    target = torch.cat([1 + tau, -2 * tau], dim=1).unsqueeze(1)  # (50, 1, 2)
    for _ in range(500):
        opt.zero_grad()
        loss = ((net.gain(tau).view(50, 1, 2) - target) ** 2).mean()
        loss.backward()
        opt.step()
    assert loss.item() < 1e-3
    x = torch.tensor([[0.1, -0.2]]).repeat(50, 1)
    want = torch.tanh((target @ x.unsqueeze(-1)).squeeze(-1))
    torch.testing.assert_close(net(torch.cat([x, tau], dim=1)), want, rtol=0, atol=5e-3)


def test_an_observation_without_a_state_is_refused() -> None:
    with pytest.raises(InvalidArgumentError) as info:
        GainSchedule(1, 1, [8], torch.nn.ReLU)
    assert info.value.argument == "observation_space"


def test_a_learned_features_extractor_is_refused() -> None:
    class Learned(BaseFeaturesExtractor):
        def __init__(self, observation_space: Any) -> None:
            super().__init__(observation_space, features_dim=3)
            self.layer = torch.nn.Linear(3, 3)

        def forward(self, obs: torch.Tensor) -> torch.Tensor:
            return self.layer(obs)

    env = make_training_env(TASK, env_kwargs=KWARGS, n_envs=1, seed=0, normalize_kwargs=None)
    with pytest.raises(InvalidArgumentError) as info:
        algorithm_class("td3")(GAIN_SCHEDULED_ALIAS, env, policy_kwargs={"features_extractor_class": Learned,
                                                                          "net_arch": [8]})
    assert info.value.argument == "features_extractor_class"


def test_save_and_load_keep_the_policy(tmp_path: Path) -> None:
    from lqr_gym.rl.sb3_io import load_sb3_model

    model = _model()
    path = tmp_path / "model.zip"
    model.save(path)
    obs = np.random.default_rng(2).normal(scale=0.3, size=(10, 3)).astype(np.float32)
    obs[:, 2] = np.linspace(0, 1, 10)
    want = model.predict(obs, deterministic=True)[0]
    sb3 = algorithm_class("td3").load(path, device="cpu")
    safe = load_sb3_model(path, algo="td3", env=model.get_env())
    assert type(sb3.policy) is GainScheduledTD3Policy and type(safe.policy) is GainScheduledTD3Policy
    np.testing.assert_allclose(sb3.predict(obs, deterministic=True)[0], want, rtol=0, atol=1e-6)
    np.testing.assert_allclose(safe.predict(obs, deterministic=True)[0], want, rtol=0, atol=1e-6)


def _check_time_task(task: str, env_kwargs: dict[str, Any]) -> None:
    """Assert the gain-scheduled class fits ``task``: the time is the observation's last coordinate, no
    reference is observed, and the optimum is 0 at the zero state at every step."""
    import gymnasium as gym

    from lqr_gym.agents import LQRAgent

    env = gym.make(task, **env_kwargs)
    base = env.unwrapped
    assert getattr(base, "observe_time", False), f"{task} does not observe the time"
    assert not getattr(base, "observe_reference", False), f"{task} observes the reference"
    agent = LQRAgent.from_env(env)
    state = None
    for t in range(base.horizon):
        at_rest = np.zeros(env.observation_space.shape, dtype=np.float32)
        at_rest[-1] = t / base.horizon  # the zero state at step t (the observed time is t/T)
        action, state = agent.predict(at_rest, state=state, episode_start=np.array([t == 0]), deterministic=True)
        assert np.all(action == 0.0), f"{task}: pi*(0, t) = {action} at t = {t}"
    env.close()


@pytest.mark.parametrize(("task", "env_kwargs"), [
    ("lqr_gym/LinearPendulum-v0", {}),  # no time in the observation
    ("lqr_gym/AffinePendulum-v0", {"observe_time": True}),  # the optimum has a feedforward
    ("lqr_gym/LinearTracking-v0", {"observe_reference": True}),
])
def test_the_task_check_refuses_tasks_the_class_does_not_fit(task: str, env_kwargs: dict[str, Any]) -> None:
    with pytest.raises(AssertionError):
        _check_time_task(task, env_kwargs)


def test_the_task_check_accepts_the_time_varying_pendulum_observing_its_time() -> None:
    _check_time_task(TASK, KWARGS)


def test_gain_scheduled_entries_fit_their_task_as_the_gap_table_trains_it() -> None:
    from conftest import table_env_kwargs, zoo_entries_naming
    from lqr_gym.rl.zoo import load_zoo_entry

    entries = zoo_entries_naming(GAIN_SCHEDULED_ALIAS, ("td3",))
    assert entries
    for algo, task in entries:
        entry = load_zoo_entry(algo, task)
        assert not entry.hyperparams.get("normalize"), (algo, task)
        _check_time_task(task, table_env_kwargs(task, entry.train_env_kwargs))
