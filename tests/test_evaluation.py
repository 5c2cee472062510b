"""Evaluation: Monte Carlo through SB3's evaluate_policy agrees with the analytic costs — the parity tests.

For every task with an exact optimum whose module exists, the analytic ``expected_cost()`` of ``LQRAgent``
lies in the 95% Student-t interval of the mean episode cost that
``stable_baselines3.common.evaluation.evaluate_policy`` measures (and likewise for the stationary DARE agent
where one exists). Moreover, on deterministic tasks each episode's cost must equal ``J_0(x_0)`` for that
episode's ``x_0`` exactly, and on stochastic tasks ``cost − J_0(x_0)`` must have mean 0 within its own
(much tighter) interval. A test that must fail checks the interval rejects a wrong ``J*``.
"""

from __future__ import annotations

import json
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import scipy.stats
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import lqr_gym  # noqa: F401  # registers the tasks
from lqr_gym.agents import LQRAgent
from lqr_gym.envs.registration import TASKS
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError, NotStabilisableError
from lqr_gym.evaluation import EvaluationResult, evaluate

N_EPISODES = 60
HORIZON = 30
SEED = 12345

LQ_KWARGS: dict[str, Any] = {  # LinearQuadratic-v0 with every affine/stochastic ingredient
    "A": [[1.0, 0.1, 0.0], [0.0, 1.0, 0.1], [0.0, 0.0, 0.95]],
    "B": [[0.0, 0.0], [0.1, 0.0], [0.0, 0.1]],
    "Q": np.eye(3).tolist(),
    "R": (0.1 * np.eye(2)).tolist(),
    "offset": [0.01, 0.0, -0.02],
    "noise_cov": (0.01 * np.eye(3)).tolist(),
    "Qf": (2 * np.eye(3)).tolist(),
    "x0_mean": [0.5, 0.0, 0.0],
    "x0_cov": (0.1 * np.eye(3)).tolist(),
    "horizon": HORIZON,
    "action_bound": 50.0,
}
EXTRA_CASES: list[tuple[str, dict[str, Any]]] = [
    ("lqr_gym/LinearQuadratic-v0", LQ_KWARGS),
    ("lqr_gym/LinearPendulum-v0", {"horizon": HORIZON, "observe_time": True}),
]


def _kwargs_for(env_id: str) -> dict[str, Any]:
    """Short-horizon kwargs the task accepts (its defaults if it has no ``horizon`` argument)."""
    for kw in ({"horizon": HORIZON}, {}):
        try:
            gym.make(env_id, **kw).close()
            return kw
        except TypeError:
            continue
    return {}


def _cases() -> list[Any]:
    cases = []
    for task in TASKS:
        if not task.exact_optimum:
            continue
        if task.id not in gym.registry:
            cases.append(pytest.param(task.id, None, marks=pytest.mark.skip(reason="module not written yet"),
                                      id=task.name))
            continue
        kwargs = LQ_KWARGS if task.name == "LinearQuadratic-v0" else None
        cases.append(pytest.param(task.id, kwargs, id=task.name))
    cases += [pytest.param(env_id, kw, id=f"{env_id.split('/')[1]}-extra{i}")
              for i, (env_id, kw) in enumerate(EXTRA_CASES) if env_id in gym.registry]
    return cases


class Recorder:
    """A transparent PolicyPredictor wrapper recording each episode's first observation and any clipping."""

    def __init__(self, agent: Any) -> None:
        self.agent = agent
        self.starts: list[np.ndarray] = []
        self.n_clipped = 0

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> Any:
        for i, flag in enumerate(episode_start):
            if flag:
                self.starts.append(np.array(observation[i]))
        return self.agent.predict(observation, state, episode_start, deterministic)

    def callback(self, local_vars: dict[str, Any], global_vars: dict[str, Any]) -> None:
        self.n_clipped += bool(local_vars["info"].get("clipped", False))


def _run(agent: Any, env_id: str, kwargs: dict[str, Any], **kw: Any) -> tuple[EvaluationResult, Recorder]:
    rec = Recorder(agent)
    result = evaluate(rec, env_id, env_kwargs=kwargs, n_episodes=N_EPISODES, seed=SEED, callback=rec.callback,
                      evaluator="sb3", **kw)
    return result, rec


def _check_parity(agent: LQRAgent, env_id: str, kwargs: dict[str, Any]) -> None:
    J = agent.expected_cost()
    result, rec = _run(agent, env_id, kwargs)
    problem = agent.problem
    assert rec.n_clipped == 0, "the optimal policy must not saturate (parity would be meaningless)"
    assert np.all(result.lengths == problem.horizon)
    assert result.contains(J), (
        f"{env_id}: Monte Carlo {result.mean_cost:.6g} [{result.ci_low:.6g}, {result.ci_high:.6g}] "
        f"does not contain the analytic cost {J:.6g}"
    )
    assert len(rec.starts) == N_EPISODES
    x0 = np.array(rec.starts)[:, : problem.n]
    value = agent.policy_solution.value(0, x0)  # E[episode cost | x0] = J_0(x0), noise trace terms included
    if not problem.is_stochastic:
        # deterministic dynamics: every episode's cost is exactly the policy's value at its x0
        np.testing.assert_allclose(result.costs, value, rtol=1e-9, atol=2e-6)
    else:
        # control variate: cost − J_0(x0) has mean 0 and only the process noise's spread, so this interval
        # is far tighter than the plain one (it rejects, e.g., a J* missing the trace term of (2.5.8))
        residual = EvaluationResult.from_costs(result.costs - value)
        assert residual.contains(0.0), (
            f"{env_id}: cost − J_0(x0) has mean {residual.mean_cost:.4g} [{residual.ci_low:.4g}, "
            f"{residual.ci_high:.4g}], expected 0"
        )


@pytest.mark.parametrize(("env_id", "kwargs"), _cases())
def test_monte_carlo_parity_finite_horizon(env_id: str, kwargs: dict[str, Any] | None) -> None:
    kw = _kwargs_for(env_id) if kwargs is None else kwargs
    agent = LQRAgent.from_env(gym.make(env_id, **kw))
    _check_parity(agent, env_id, kw)


@pytest.mark.parametrize(("env_id", "kwargs"), _cases())
def test_monte_carlo_parity_stationary(env_id: str, kwargs: dict[str, Any] | None) -> None:
    kw = _kwargs_for(env_id) if kwargs is None else kwargs
    env = gym.make(env_id, **kw)
    problem = env.unwrapped.problem  # type: ignore[attr-defined]
    if not problem.time_invariant:
        # a time-varying task has no stationary policy: asking for one is refused, which is the check here
        with pytest.raises(InvalidArgumentError):
            LQRAgent.from_env(env, infinite_horizon=True)
        return
    if "BrokenMotor" in env_id:
        with pytest.raises(NotStabilisableError):
            LQRAgent.from_env(env, infinite_horizon=True)
        return
    agent = LQRAgent.from_env(env, infinite_horizon=True)
    assert agent.horizon is None and agent.spectral_radius < 1
    _check_parity(agent, env_id, kw)


def test_parity_check_rejects_a_wrong_optimum() -> None:
    """The interval is tight enough to tell the optimum from a clearly worse policy's cost — both ways."""
    kw = {"A": [[1.0]], "B": [[1.0]], "Q": [[0.01]], "R": [[1.0]], "Qf": [[100.0]], "horizon": 5,
          "x0_cov": [[1.0]], "action_bound": 100.0}
    env = gym.make("lqr_gym/LinearQuadratic-v0", **kw)
    finite = LQRAgent.from_env(env)
    stationary = LQRAgent.from_env(env, infinite_horizon=True)
    J_finite, J_stationary = finite.expected_cost(), stationary.expected_cost()
    assert J_stationary > 2 * J_finite
    mc_finite = evaluate(finite, "lqr_gym/LinearQuadratic-v0", env_kwargs=kw, n_episodes=N_EPISODES, seed=SEED)
    mc_stationary = evaluate(stationary, "lqr_gym/LinearQuadratic-v0", env_kwargs=kw, n_episodes=N_EPISODES,
                             seed=SEED)
    assert mc_finite.contains(J_finite) and not mc_finite.contains(J_stationary)
    assert mc_stationary.contains(J_stationary) and not mc_stationary.contains(J_finite)
    # common random numbers: same seeds, same x0 — the optimum wins every single episode
    assert np.all(mc_finite.costs <= mc_stationary.costs + 1e-9)


def test_deterministic_task_with_fixed_x0_has_a_zero_width_interval() -> None:
    kw = {"horizon": 5, "x0_mean": [0.01, 0.0], "x0_cov": [[0.0, 0.0], [0.0, 0.0]]}
    env = gym.make("lqr_gym/LinearPendulum-v0", **kw)
    finite, stationary = LQRAgent.from_env(env), LQRAgent.from_env(env, infinite_horizon=True)
    result = evaluate(finite, "lqr_gym/LinearPendulum-v0", env_kwargs=kw, n_episodes=3, seed=0)
    assert result.std == pytest.approx(0.0, abs=1e-9)
    assert result.contains(finite.expected_cost())
    assert not result.contains(stationary.expected_cost())  # 0.1%-level difference, still rejected


# --------------------------------------------------------------------------- SB3 plumbing
def test_dummy_and_subproc_vec_envs_give_the_same_episodes() -> None:
    kw = {"horizon": HORIZON}
    agent = LQRAgent.from_env(gym.make("lqr_gym/LinearPendulum-v0", **kw))
    sb3 = {"evaluator": "sb3"}
    single = evaluate(agent, "lqr_gym/LinearPendulum-v0", env_kwargs=kw, n_episodes=5, seed=3, n_envs=1, **sb3)
    dummy = evaluate(agent, "lqr_gym/LinearPendulum-v0", env_kwargs=kw, n_episodes=5, seed=3, n_envs=2, **sb3)
    subproc = evaluate(agent, "lqr_gym/LinearPendulum-v0", env_kwargs=kw, n_episodes=5, seed=3, n_envs=2,
                       vec_env_cls=SubprocVecEnv, vec_env_kwargs={"start_method": "fork"}, **sb3)
    # an odd episode count over 2 envs: one sub-env runs an extra, discarded episode without overrunning T
    np.testing.assert_array_equal(np.sort(dummy.costs), np.sort(subproc.costs))
    assert np.all(dummy.lengths == HORIZON)
    # every episode is reseeded (episode i: seed 3 + i) and put back in seed order, whatever n_envs
    np.testing.assert_array_equal(single.costs, dummy.costs)
    np.testing.assert_array_equal(dummy.costs, subproc.costs)
    assert dummy.contains(agent.expected_cost())


def test_same_seed_same_episodes_for_every_agent() -> None:
    kw = {"horizon": 20}
    env = gym.make("lqr_gym/LinearPendulum-v0", **kw)
    a, b = Recorder(LQRAgent.from_env(env)), Recorder(LQRAgent.from_env(env, infinite_horizon=True))
    r1 = evaluate(a, "lqr_gym/LinearPendulum-v0", env_kwargs=kw, n_episodes=6, seed=7)
    r2 = evaluate(b, "lqr_gym/LinearPendulum-v0", env_kwargs=kw, n_episodes=6, seed=7)
    np.testing.assert_array_equal(np.array(a.starts), np.array(b.starts))
    again = evaluate(a.agent, "lqr_gym/LinearPendulum-v0", env_kwargs=kw, n_episodes=6, seed=7)
    np.testing.assert_array_equal(again.costs, r1.costs)
    other = evaluate(a.agent, "lqr_gym/LinearPendulum-v0", env_kwargs=kw, n_episodes=6, seed=8)
    assert not np.array_equal(other.costs, r1.costs)
    assert np.all(r1.costs <= r2.costs + 1e-9)


def test_sb3_model_is_scored_and_never_beats_the_optimum_per_episode() -> None:
    """Any policy's cost from a given x0 is >= J_0(x0) on a deterministic task: same seeds, same x0."""
    from stable_baselines3 import PPO

    kw = {"horizon": 20}
    env = gym.make("lqr_gym/LinearPendulum-v0", **kw)
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=32, seed=0, device="cpu")
    lqr = LQRAgent.from_env(env)
    r_model = evaluate(model, "lqr_gym/LinearPendulum-v0", env_kwargs=kw, n_episodes=8, seed=1)
    r_lqr = evaluate(lqr, "lqr_gym/LinearPendulum-v0", env_kwargs=kw, n_episodes=8, seed=1)
    assert np.all(np.isfinite(r_model.costs))
    assert np.all(r_model.costs >= r_lqr.costs - 1e-6)
    assert r_model.gap(lqr.expected_cost()).value > 0


def test_agents_work_with_evaluate_policy_on_a_plain_env() -> None:
    """DESIGN usage 2: evaluate_policy(LQRAgent.from_env(env), env), unchanged, on a non-vector env."""
    env = gym.make("lqr_gym/LinearPendulum-v0", horizon=HORIZON)
    rewards, lengths = evaluate_policy(LQRAgent.from_env(env), env, n_eval_episodes=3, return_episode_rewards=True,
                                       warn=False)
    assert list(lengths) == [HORIZON] * 3 and np.all(np.asarray(rewards) < 0)


def test_progress_bar_and_factory(capfd: pytest.CaptureFixture[str]) -> None:
    def factory(**kw: Any) -> gym.Env[Any, Any]:
        return gym.make("lqr_gym/LinearPendulum-v0", **kw)

    agent = LQRAgent.from_env(factory(horizon=10))
    by_factory = evaluate(agent, factory, env_kwargs={"horizon": 10}, n_episodes=4, seed=2, vec_env_cls=DummyVecEnv,
                          progress=True, evaluator="sb3")
    err = capfd.readouterr().err
    assert "evaluating on env" in err and "/4 [" in err  # tqdm throttles redraws, so not always "4/4"
    by_id = evaluate(agent, "lqr_gym/LinearPendulum-v0", env_kwargs={"horizon": 10}, n_episodes=4, seed=2,
                     evaluator="sb3")
    np.testing.assert_array_equal(by_factory.costs, by_id.costs)
    batched = evaluate(agent, factory, env_kwargs={"horizon": 10}, n_episodes=4, seed=2, progress=True)
    assert "evaluating on env" in capfd.readouterr().err
    assert [round(c, 6) for c in batched.costs] == by_id.costs.tolist()


def test_evaluate_refuses_bad_arguments() -> None:
    agent = LQRAgent.from_env(gym.make("lqr_gym/LinearPendulum-v0", horizon=HORIZON))
    with pytest.raises(InvalidArgumentError, match="agent: is time-varying with horizon T=30 but the env's"):
        evaluate(agent, "lqr_gym/LinearPendulum-v0", n_episodes=2)  # env default horizon 200
    with pytest.raises(InvalidArgumentError, match=r"agent: expects observations of shape \(2,\)"):
        evaluate(agent, "lqr_gym/LinearPendulum-v0", env_kwargs={"horizon": HORIZON, "observe_time": True},
                 n_episodes=2)
    with pytest.raises(InvalidArgumentError, match="n_episodes"):
        evaluate(agent, "lqr_gym/LinearPendulum-v0", env_kwargs={"horizon": HORIZON}, n_episodes=1)
    with pytest.raises(ArgumentTypeError, match="agent"):
        evaluate(object(), "lqr_gym/LinearPendulum-v0", n_episodes=2)
    with pytest.raises(ArgumentTypeError, match="env_id_or_factory"):
        evaluate(agent, 42, n_episodes=2)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- the result type
def test_interval_matches_scipy_student_t() -> None:
    costs = np.random.default_rng(0).gamma(2.0, 3.0, size=25)
    r = EvaluationResult.from_costs(costs)
    lo, hi = scipy.stats.t.interval(0.95, df=24, loc=costs.mean(), scale=scipy.stats.sem(costs))
    assert (r.ci_low, r.ci_high) == (pytest.approx(lo, rel=1e-12), pytest.approx(hi, rel=1e-12))
    assert r.std == pytest.approx(np.std(costs, ddof=1)) and r.n_episodes == 25
    r90 = EvaluationResult.from_costs(costs, confidence=0.9)
    assert r90.half_width < r.half_width
    json.dumps(r.to_dict(include_costs=True))


def test_gap_and_contains() -> None:
    r = EvaluationResult.from_costs([9.0, 11.0, 10.0, 10.0])
    g = r.gap(8.0)
    assert g.value == pytest.approx(0.25)
    assert g.ci_low == pytest.approx((r.ci_low - 8.0) / 8.0) and g.ci_high == pytest.approx((r.ci_high - 8.0) / 8.0)
    assert r.contains(10.0) and not r.contains(8.0)
    assert r.gap(-10.0).value == pytest.approx(2.0)  # relative to |J*|
    for bad in (0.0, float("nan")):
        with pytest.raises(InvalidArgumentError, match="j_star"):
            r.gap(bad)
    flat = EvaluationResult.from_costs([3.0, 3.0])
    assert flat.contains(3.0 + 1e-7) and not flat.contains(3.001)
    with pytest.raises(InvalidArgumentError, match="costs"):
        EvaluationResult.from_costs([1.0])
    with pytest.raises(InvalidArgumentError, match="costs"):
        EvaluationResult.from_costs([1.0, np.nan])
    with pytest.raises(InvalidArgumentError, match="confidence"):
        EvaluationResult.from_costs([1.0, 2.0], confidence=1.0)
