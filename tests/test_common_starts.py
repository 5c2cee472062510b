"""CommonStarts: every ARS candidate of an iteration is scored on the same start states, new ones each iteration."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import lqr_gym  # noqa: F401
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.rl.common_starts import CommonStarts
from lqr_gym.rl.training import make_training_env

sb3_contrib = pytest.importorskip("sb3_contrib")

N_DELTA, N_EVAL = 3, 2


def _starts_per_candidate(common: bool, n_iterations: int = 3) -> np.ndarray:
    """Train ARS for ``n_iterations`` and return the start state of every episode, shape (candidates, N_EVAL, n)."""
    env: Any = make_training_env("lqr_gym/LinearPendulum-v0", env_kwargs={"horizon": 20}, n_envs=1, seed=5,
                                 normalize_kwargs=None)
    if common:
        env = CommonStarts(env, 2 * N_DELTA, seed=5)
    starts: list[np.ndarray] = []
    inner = env.venv if common else env
    step_wait, reset = inner.step_wait, inner.reset

    def recording_reset() -> Any:
        obs = reset()
        starts.append(obs[0].copy())
        return obs

    def recording_step_wait() -> Any:
        obs, rew, done, info = step_wait()
        if done[0]:
            starts.append(obs[0].copy())  # the auto-reset's first observation
        return obs, rew, done, info

    inner.reset, inner.step_wait = recording_reset, recording_step_wait
    model = sb3_contrib.ARS("LinearPolicy", env, n_delta=N_DELTA, n_top=N_DELTA, n_eval_episodes=N_EVAL,
                            zero_policy=True, seed=5)
    model.learn(total_timesteps=n_iterations * 2 * N_DELTA * N_EVAL * 20)
    # starts[0] is learn()'s set-up reset; each candidate then has 1 explicit reset + N_EVAL auto-resets, the
    # last of which (after its final episode) is never used.
    per = np.array(starts[1:], dtype=float)
    n_cand = n_iterations * 2 * N_DELTA
    return per[: n_cand * (N_EVAL + 1)].reshape(n_cand, N_EVAL + 1, -1)[:, :N_EVAL]


def test_candidates_of_an_iteration_share_their_starts() -> None:
    starts = _starts_per_candidate(common=True)
    for it in range(3):
        block = starts[it * 2 * N_DELTA:(it + 1) * 2 * N_DELTA]
        np.testing.assert_array_equal(block, np.broadcast_to(block[0], block.shape))
    # ... and the starts change from one iteration to the next, and within a candidate's episodes
    assert not np.allclose(starts[0], starts[2 * N_DELTA])
    assert not np.allclose(starts[0, 0], starts[0, 1])


def test_without_the_wrapper_candidates_see_different_starts() -> None:
    starts = _starts_per_candidate(common=False)
    block = starts[: 2 * N_DELTA, 0]
    assert len({tuple(np.round(s, 12)) for s in block}) == len(block)


@pytest.mark.parametrize(("kwargs", "name", "error"), [
    ({"candidates_per_iteration": 0}, "candidates_per_iteration", InvalidArgumentError),
    ({"candidates_per_iteration": 2.5}, "candidates_per_iteration", ArgumentTypeError),
    ({"candidates_per_iteration": True}, "candidates_per_iteration", ArgumentTypeError),
    ({"candidates_per_iteration": 4, "seed": -1}, "seed", InvalidArgumentError),
    ({"candidates_per_iteration": 4, "seed": "3"}, "seed", ArgumentTypeError),
])
def test_bad_arguments_are_refused(kwargs: dict[str, Any], name: str, error: type[Exception]) -> None:
    """The project's integer convention (``lqr_gym.validation.as_int``): wrong types and bad values are refused,
    naming the argument."""
    env = make_training_env("lqr_gym/LinearPendulum-v0", env_kwargs={}, n_envs=1, seed=0, normalize_kwargs=None)
    with pytest.raises(error, match=name) as info:
        CommonStarts(env, **kwargs)
    assert info.value.argument == name


def test_integral_floats_are_read_as_ints() -> None:
    env = make_training_env("lqr_gym/LinearPendulum-v0", env_kwargs={}, n_envs=1, seed=0, normalize_kwargs=None)
    wrapped = CommonStarts(env, candidates_per_iteration=4.0, seed=7.0)
    assert wrapped.candidates_per_iteration == 4 and isinstance(wrapped.candidates_per_iteration, int)
    assert wrapped.base_seed == 7 and isinstance(wrapped.base_seed, int)


# --------------------------------------------------------------------------- the zoo's vec_env_wrapper key
_NAME = "lqr_gym.rl.common_starts.CommonStarts"


def _zoo(tmp_path: Any, entry: str) -> Any:
    (tmp_path / "ars.yml").write_text(entry)
    return tmp_path


def test_zoo_entry_wraps_the_training_env(tmp_path: Any) -> None:
    """An entry's ``vec_env_wrapper`` (rl-zoo3's key and format) puts CommonStarts under ARS in training."""
    from lqr_gym.rl.training import EvalProtocol, train_model
    from lqr_gym.rl.zoo import load_zoo_entry

    zoo = _zoo(tmp_path, f"""
lqr_gym/LinearPendulum-v0:
  n_timesteps: 480
  policy: LinearPolicy
  n_delta: 3
  n_top: 2
  n_eval_episodes: 1
  zero_policy: True
  env_kwargs: {{horizon: 20}}
  vec_env_wrapper:
    - {_NAME}:
        candidates_per_iteration: 6
""")
    entry = load_zoo_entry("ars", "lqr_gym/LinearPendulum-v0", zoo_dir=zoo)
    trained = train_model(entry, seed=3, protocol=EvalProtocol("lqr_gym/LinearPendulum-v0", n_episodes=2),
                          curve_points=1, curve_episodes=2)
    env = trained.model.get_env()
    assert isinstance(env, CommonStarts) and env.candidates_per_iteration == 6
    assert env.n_resets > 6  # learn()'s reset + one per candidate


@pytest.mark.parametrize(("wrapper", "extra", "message"), [
    ("foo.Bar", "", "not supported here"),
    (f"{{{_NAME}: {{candidates_per_iteration: 8}}}}", "", "= 16, got 8"),  # n_delta defaults to 8
    (f"{{{_NAME}: {{candidates_per_iteration: 8}}}}", "  n_delta: 3\n", "= 6, got 8"),
    (f"{{{_NAME}: 5}}", "", "must be a mapping"),
    ("3", "", "a class name"),
    # rl-zoo3 scores ARS in AsyncEval workers when n_envs > 1, out of the wrapper's reach
    (f"{{{_NAME}: {{candidates_per_iteration: 16}}}}", "  n_envs: 2\n", "needs n_envs: 1, got n_envs: 2"),
])
def test_bad_wrapper_entries_fail_on_reading(tmp_path: Any, wrapper: str, extra: str, message: str) -> None:
    from lqr_gym.rl.zoo import load_zoo_entry

    zoo = _zoo(tmp_path, f"default:\n  n_timesteps: 100\n{extra}  vec_env_wrapper: {wrapper}\n")
    with pytest.raises(InvalidArgumentError, match=message) as info:
        load_zoo_entry("ars", "lqr_gym/LinearPendulum-v0", zoo_dir=zoo)
    assert info.value.argument == "vec_env_wrapper"


def test_common_starts_is_refused_for_other_algorithms(tmp_path: Any) -> None:
    from lqr_gym.rl.zoo import load_zoo_entry

    (tmp_path / "ppo.yml").write_text(f"default:\n  n_timesteps: 100\n  vec_env_wrapper: {_NAME}\n")
    with pytest.raises(InvalidArgumentError, match="ARS only"):
        load_zoo_entry("ppo", "lqr_gym/LinearPendulum-v0", zoo_dir=tmp_path)


def test_pair_summary_applies_the_rule(tmp_path: Any) -> None:
    """scripts/ars_common_starts.py: paired by (task, seed), unpaired lines ignored, the rule's sign."""
    import json

    from conftest import load_script

    script = load_script("ars_common_starts")
    lines = [
        {"env": "lqr_gym/A-v0", "seed": 1, "common_starts": True, "final_gap": 0.01},
        {"env": "lqr_gym/A-v0", "seed": 1, "final_gap": 0.04},
        {"env": "lqr_gym/A-v0", "seed": 2, "common_starts": True, "final_gap": 0.03},  # no partner: ignored
        {"env": "lqr_gym/B-v0", "seed": 1, "common_starts": True, "final_gap": 0.02},
        {"env": "lqr_gym/B-v0", "seed": 1, "final_gap": 0.01},
    ]
    path = tmp_path / "pairs.jsonl"
    path.write_text("\n".join(json.dumps(d) for d in lines) + "\n")
    summary = script.summarise(script.read_pairs(path))
    assert summary["n_pairs"] == 2
    assert summary["mean_log_ratio"] == pytest.approx((np.log(0.25) + np.log(2.0)) / 2)
    assert summary["rule_met"]  # ×0.25 and ×2: the geometric mean is ×0.71
    lines[-1]["final_gap"] = 0.001  # B now ×20: the mean log ratio turns positive
    path.write_text("\n".join(json.dumps(d) for d in lines) + "\n")
    assert not script.summarise(script.read_pairs(path))["rule_met"]


def test_a_tuner_sampling_n_delta_keeps_the_count_in_step() -> None:
    from lqr_gym.rl.zoo import ZooEntry, _vec_env_wrapper_specs, with_candidate_count

    for value in (_NAME, {_NAME: {"candidates_per_iteration": 16}}, [{_NAME: {"candidates_per_iteration": 16}}]):
        hp = with_candidate_count({"n_timesteps": 10, "n_delta": 32, "vec_env_wrapper": value})
        specs = _vec_env_wrapper_specs(ZooEntry("ars", "t", hp, "tuner"))
        assert specs == [(_NAME, {"candidates_per_iteration": 64})]
        assert isinstance(hp["vec_env_wrapper"], list) == isinstance(value, list)
    assert with_candidate_count({"n_delta": 4}) == {"n_delta": 4}


def test_an_n_delta_override_keeps_the_count_in_step(tmp_path: Any) -> None:
    """``--hyperparams n_delta=K`` on an entry with CommonStarts: the count follows, unless the wrapper is given."""
    from lqr_gym.rl.zoo import load_zoo_entry

    zoo = _zoo(tmp_path, f"default:\n  n_timesteps: 100\n  n_delta: 8\n  vec_env_wrapper:\n"
                         f"    - {_NAME}:\n        candidates_per_iteration: 16\n")
    entry = load_zoo_entry("ars", "lqr_gym/LinearPendulum-v0", zoo_dir=zoo, overrides={"n_delta": 4})
    assert entry.hyperparams["vec_env_wrapper"] == [{_NAME: {"candidates_per_iteration": 8}}]
    with pytest.raises(InvalidArgumentError, match="= 8, got 16"):
        load_zoo_entry("ars", "lqr_gym/LinearPendulum-v0", zoo_dir=zoo,
                       overrides={"n_delta": 4, "vec_env_wrapper": [{_NAME: {"candidates_per_iteration": 16}}]})
