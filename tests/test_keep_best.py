"""KeepBest: the learner's best checkpoint on held-out selection episodes is what training leaves in the model."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
import torch

import lqr_gym  # noqa: F401
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl.training import SELECTION_SEED, EvalProtocol, KeepBest, NormalizedPolicy, train_model
from lqr_gym.rl.zoo import load_zoo_entry

TASK = "lqr_gym/PendulumBalance-v0"
_NAME = "lqr_gym.rl.training.KeepBest"


def _ppo() -> Any:
    import gymnasium as gym
    from stable_baselines3 import PPO

    return PPO("MlpPolicy", gym.make(TASK), n_steps=64, batch_size=64, seed=0)


def _weights(model: Any) -> list[torch.Tensor]:
    return [p.detach().clone() for p in model.policy.parameters()]


def test_the_checkpoint_with_the_lowest_selection_cost_is_put_back_at_the_end() -> None:
    """Scripted scores 3, 1, 2 on three different sets of weights: the second set is restored, not the last."""
    model = _ppo()
    kb = KeepBest(eval_freq=10, n_eval_episodes=4)
    kb.init_callback(model)
    costs = iter([3.0, 1.0, 2.0])
    kb._protocol = SimpleNamespace(  # type: ignore[assignment]
        evaluate=lambda policy: SimpleNamespace(mean_cost=next(costs), lengths=np.full(4, 50)))
    snapshots = []
    for step in (10, 20):
        with torch.no_grad():
            for p in model.policy.parameters():
                p.add_(torch.randn_like(p))
        snapshots.append(_weights(model))
        model.num_timesteps = step
        kb.on_step()
    with torch.no_grad():
        for p in model.policy.parameters():
            p.add_(torch.randn_like(p))
    last = _weights(model)
    model.num_timesteps = 25
    kb.on_training_end()
    restored = _weights(model)
    assert all(torch.equal(a, b) for a, b in zip(restored, snapshots[1], strict=True))
    assert not all(torch.equal(a, b) for a, b in zip(restored, last, strict=True))
    assert kb.best_cost == 1.0 and kb.best_timesteps == 20
    assert kb.selection_steps == 3 * 4 * 50


def test_a_last_iterate_that_scores_best_is_kept() -> None:
    model = _ppo()
    kb = KeepBest(eval_freq=10, n_eval_episodes=2)
    kb.init_callback(model)
    costs = iter([3.0, 0.5])
    kb._protocol = SimpleNamespace(  # type: ignore[assignment]
        evaluate=lambda policy: SimpleNamespace(mean_cost=next(costs), lengths=np.full(2, 200)))
    model.num_timesteps = 10
    kb.on_step()
    with torch.no_grad():
        for p in model.policy.parameters():
            p.add_(1.0)
    last = _weights(model)
    model.num_timesteps = 12
    kb.on_training_end()
    assert all(torch.equal(a, b) for a, b in zip(_weights(model), last, strict=True))
    assert kb.best_timesteps == 12


def test_on_an_exact_task_checkpoints_are_ranked_by_their_excess_cost() -> None:
    """Where the episodes carry ``info["excess_cost"]``, its mean is the score (not the noisier episode cost)."""
    model = _ppo()
    kb = KeepBest(eval_freq=10, n_eval_episodes=2)
    kb.init_callback(model)
    # mean cost and excess costs of each score: the costs rank the first best, the excess the second
    results = iter([SimpleNamespace(mean_cost=1.0, excess_costs=[0.5, 0.7], lengths=np.full(2, 20)),
                    SimpleNamespace(mean_cost=2.0, excess_costs=[0.1, 0.1], lengths=np.full(2, 20))])
    kb._protocol = SimpleNamespace(evaluate=lambda policy: next(results))  # type: ignore[assignment]
    model.num_timesteps = 10
    kb.on_step()
    model.num_timesteps = 20
    kb.on_training_end()
    assert kb.best_timesteps == 20 and kb.best_cost == pytest.approx(0.1)


def _zoo(tmp_path: Path, callback: str, extra: str = "") -> Path:
    (tmp_path / "ppo.yml").write_text(f"""
{TASK}:
  n_envs: 2
  n_timesteps: 512
  policy: MlpPolicy
  n_steps: 128
  batch_size: 64
  n_epochs: 1
{extra}  callback: {callback}
""")
    return tmp_path


def test_train_model_selects_on_held_out_episodes_of_the_scored_task(tmp_path: Path) -> None:
    """Through the zoo's ``callback`` key: the model left after training scores, on the selection episodes,
    exactly the kept cost, which is the lowest of all the scores taken."""
    zoo = _zoo(tmp_path, f"[{{{_NAME}: {{eval_freq: 128, n_eval_episodes: 3}}}}]",
               extra="  env_kwargs: {x0_std: 0.5}\n")  # training-only: selection is on the task's own starts
    entry = load_zoo_entry("ppo", TASK, zoo_dir=zoo)
    assert entry.keep_best_kwargs() == {"eval_freq": 128, "n_eval_episodes": 3}
    scores: list[float] = []
    original = KeepBest._score

    def recording(self: KeepBest) -> None:
        original(self)
        assert self._protocol is not None
        scores.append(float(self._protocol.evaluate(NormalizedPolicy.from_model(self.model)).mean_cost))

    KeepBest._score = recording  # type: ignore[method-assign]
    try:
        trained = train_model(entry, seed=1, protocol=EvalProtocol(TASK, n_episodes=2), curve_points=1,
                              curve_episodes=2)
    finally:
        KeepBest._score = original  # type: ignore[method-assign]
    sel = trained.selection
    assert sel is not None and len(scores) == 5  # at 128, 256, 384, 512 steps and at the end
    assert sel["selection_cost"] == min(scores)
    assert sel["selection_env_steps"] == 5 * 3 * 200  # PendulumBalance-v0 episodes are 200 steps
    again = EvalProtocol(TASK, n_episodes=3, seed=SELECTION_SEED).evaluate(trained.policy)
    assert float(again.mean_cost) == pytest.approx(sel["selection_cost"], rel=1e-12)
    # selection episodes start from the task's own distribution, not the training env's x0_std = 0.5
    assert float(again.mean_cost) != float(EvalProtocol(TASK, {"x0_std": 0.5}, n_episodes=3,
                                                        seed=SELECTION_SEED).evaluate(trained.policy).mean_cost)


@pytest.mark.parametrize(("callback", "extra", "message"), [
    ("foo.Bar", "", "not supported here"),
    (f"{{{_NAME}: {{eval_freq: 100, episodes: 3}}}}", "", "not episodes"),
    (f"{{{_NAME}: {{n_eval_episodes: 3}}}}", "", "needs eval_freq"),
    (f"{{{_NAME}: {{eval_freq: 100}}}}", "  normalize: true\n", "cannot be combined with normalize"),
    (f"[{_NAME}, {_NAME}]", "", "named 2 times"),
    (f"{{{_NAME}: 5}}", "", "must be a mapping"),
    (f"{{{_NAME}: {{eval_freq: 0}}}}", "", "eval_freq: must be a positive integer, got 0"),
    (f"{{{_NAME}: {{eval_freq: !!float 3e4}}}}", "", "eval_freq: must be a positive integer, got 30000.0"),
    (f"{{{_NAME}: {{eval_freq: 100, n_eval_episodes: true}}}}", "", "n_eval_episodes: must be a positive"),
    (f"{{{_NAME}: {{eval_freq: 100, seed: -1}}}}", "", "seed: must be an integer >= 0, got -1"),
])
def test_bad_callbacks_are_refused_on_reading(tmp_path: Path, callback: str, extra: str, message: str) -> None:
    with pytest.raises(InvalidArgumentError, match=message) as info:
        load_zoo_entry("ppo", TASK, zoo_dir=_zoo(tmp_path, callback, extra))
    assert info.value.argument == "callback"


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"eval_freq": 0}, "eval_freq"), ({"eval_freq": 1.5}, "eval_freq"), ({"eval_freq": True}, "eval_freq"),
    ({"eval_freq": 10, "n_eval_episodes": 0}, "n_eval_episodes"), ({"eval_freq": 10, "seed": -1}, "seed"),
    ({"eval_freq": 10, "seed": 1.0}, "seed"),
])
def test_bad_arguments_are_refused(kwargs: dict[str, Any], name: str) -> None:
    with pytest.raises(InvalidArgumentError) as info:
        KeepBest(**kwargs)
    assert info.value.argument == name


@pytest.mark.slow
def test_rl_zoo3_trains_an_entry_with_keep_best(tmp_path: Path) -> None:
    """rl-zoo3 builds KeepBest from the ``callback`` key with only its keyword arguments (selecting on the training
    env's task, read from its spec) and trains and saves the model."""
    import os
    import subprocess
    import sys

    zoo = tmp_path / "ppo.yml"
    zoo.write_text(f"""
{TASK}:
  n_envs: 2
  n_timesteps: 1024
  policy: MlpPolicy
  n_steps: 256
  callback:
    - {_NAME}:
        eval_freq: 512
        n_eval_episodes: 2
""")
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", TASK, "--gym-packages", "lqr_gym",
           "--conf-file", str(zoo), "-f", str(tmp_path / "logs"), "--eval-freq", "-1", "--seed", "0",
           "--verbose", "0", "--device", "cpu"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240, cwd=tmp_path,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert list((tmp_path / "logs").rglob("*.zip")), "rl-zoo3 saved no model"


def test_ars_keeps_its_best_iterate_and_steps_on_from_it() -> None:
    """sb3-contrib's ARS scores the mean policy between its candidates' episodes; the kept checkpoint is put
    back into the policy and so into ARS's flat iterate ``weights`` (the policy's parameters are views of it),
    the vector a further ``learn`` would step from.

    The scores are the real selection episodes' plus a rising penalty, so the first checkpoint is the best."""
    import gymnasium as gym
    from sb3_contrib import ARS

    model = ARS("LinearPolicy", gym.make("lqr_gym/LinearPendulum-v0"), n_delta=2, n_top=1, n_eval_episodes=1,
                seed=0)
    scored: list[tuple[int, torch.Tensor]] = []

    class FirstIsBest(KeepBest):
        def _init_callback(self) -> None:
            super()._init_callback()
            assert self._protocol is not None
            evaluate = self._protocol.evaluate

            def penalised(policy: Any) -> Any:
                res = evaluate(policy)
                scored.append((int(self.model.num_timesteps),
                               torch.nn.utils.parameters_to_vector(self.model.policy.parameters()).detach()))
                return SimpleNamespace(excess_costs=np.asarray(res.excess_costs) + 1e9 * len(scored),
                                       mean_cost=res.mean_cost, lengths=res.lengths)

            self._protocol = SimpleNamespace(evaluate=penalised)  # type: ignore[assignment]

    kb = FirstIsBest(eval_freq=800, n_eval_episodes=2)
    model.learn(4000, callback=kb)
    # ARS counts its candidates' episode steps (episodes may leave the region early): one score each time the
    # count passes a multiple of 800, and one at the end
    steps = [t for t, _ in scored]
    assert len(steps) >= 4 and steps[-1] == model.num_timesteps >= 4000
    assert kb.best_timesteps == steps[0] and 0 < kb.selection_steps <= len(steps) * 2 * 200
    flat = torch.nn.utils.parameters_to_vector(model.policy.parameters()).detach()
    assert torch.equal(flat, scored[0][1]) and not torch.equal(flat, scored[-1][1])
    assert torch.equal(model.weights, flat)


def test_lqr_gym_train_prints_the_kept_checkpoint(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from lqr_gym.cli import main

    zoo = _zoo(tmp_path, f"[{{{_NAME}: {{eval_freq: 256, n_eval_episodes: 2}}}}]")
    code = main(["train", "PendulumBalance-v0", "--algo", "ppo", "--zoo", str(zoo), "--out",
                 str(tmp_path / "m.zip"), "--episodes", "2", "--no-progress"])
    assert code == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    # scores at 256 and 512 steps and at the end: 3 x 2 selection episodes of 200 steps
    line = next(text for text in out.splitlines() if text.startswith("kept the checkpoint at "))
    assert line.endswith("2 held-out selection episodes; 1,200 selection env steps besides the budget)")
    assert line.split()[4] in {"256", "512"}
