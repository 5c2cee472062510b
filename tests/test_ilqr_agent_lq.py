"""iLQR and DDP agents on the linear tasks (issue #10 item 5): they reproduce LQR, and their costs mean what they say.

References are independent of the iLQR code: the gains and ``J*`` of :class:`~lqr_gym.agents.LQRAgent`
(``solve_lqr``, the Riccati recursion), ``scipy``-free closed forms are not needed beyond that, and Monte Carlo
through stable-baselines3's ``evaluate_policy``.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import lqr_gym  # noqa: F401  (registers the envs)
from lqr_gym.agents import BaseAgent, DDPAgent, ILQRAgent, LQRAgent
from lqr_gym.envs import TASKS
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.problems import LQProblem

NAMED = ["LinearPendulum-v0", "Laplacian-v0", "StochasticPendulum-v0", "AffinePendulum-v0", "SmoothPendulum-v0"]


def _time_invariant_dynamics(p: LQProblem) -> bool:
    return bool(np.all(p.A == p.A[0]) and np.all(p.B == p.B[0]) and np.all(p.c == p.c[0]))


def _exact_tasks() -> tuple[list[str], list[str]]:
    """(exact tasks with time-invariant dynamics, exact tasks with time-varying ones), from the catalogue."""
    invariant, varying = [], []
    for info in TASKS:
        if not info.exact_optimum:
            continue
        env = gym.make(info.id)
        problem = env.unwrapped.problem
        env.close()
        (invariant if _time_invariant_dynamics(problem) else varying).append(info.name)
    return invariant, varying


INVARIANT, VARYING = _exact_tasks()


def test_the_catalogue_has_the_tasks_this_file_is_about() -> None:
    assert set(NAMED) <= set(INVARIANT)
    assert "TimeVaryingPendulum-v0" in VARYING


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / max(1.0, float(np.abs(b).max())))


@pytest.mark.parametrize("agent_cls", [ILQRAgent, DDPAgent], ids=["ilqr", "ddp"])
@pytest.mark.parametrize("task", INVARIANT)
def test_ilqr_and_ddp_agents_reproduce_lqr_on_every_time_invariant_exact_task(task: str, agent_cls: type) -> None:
    env = gym.make(f"lqr_gym/{task}")
    agent = agent_cls.from_env(env)
    lqr = LQRAgent.from_env(env)
    assert agent.problem is env.unwrapped.problem and agent.options.second_order == (agent_cls is DDPAgent)
    law = agent.as_linear_feedback()
    assert law.K.shape == lqr.K.shape and law.k.shape == lqr.k.shape
    assert _rel(law.K, lqr.K) <= 1e-9
    assert _rel(law.k, lqr.k) <= 1e-9
    J_star = lqr.expected_cost()
    assert agent.expected_cost() == pytest.approx(J_star, rel=1e-9, abs=1e-12)
    optimal = getattr(env.unwrapped, "optimal_cost", None)
    if optimal is not None:
        assert agent.expected_cost() == pytest.approx(float(optimal), rel=1e-9, abs=1e-12)
    # the agent's actions are LQR's, through predict (the env's observations as they are, float32 actions)
    obs = np.stack([env.observation_space.sample() for _ in range(5)])
    obs = np.clip(obs, -3.0, 3.0).astype(env.observation_space.dtype)
    starts = np.ones(5, dtype=bool)
    a_ilqr, _ = agent.predict(obs, None, episode_start=starts)
    a_lqr, _ = lqr.predict(obs, None, episode_start=starts)
    assert a_ilqr.dtype == a_lqr.dtype
    np.testing.assert_allclose(a_ilqr, a_lqr, rtol=1e-6, atol=1e-6 * max(1.0, float(np.abs(a_lqr).max())))
    env.close()


@pytest.mark.parametrize("agent_cls", [ILQRAgent, DDPAgent], ids=["ilqr", "ddp"])
@pytest.mark.parametrize("task", VARYING)
def test_time_varying_dynamics_are_refused_naming_the_task(task: str, agent_cls: type) -> None:
    with pytest.raises(InvalidArgumentError, match=f"{task} has time-varying dynamics.*LQRAgent") as info:
        agent_cls.from_env(gym.make(f"lqr_gym/{task}"))
    assert info.value.argument == "env"


@pytest.mark.parametrize("task", ["StochasticPendulum-v0", "AffinePendulum-v0", "Laplacian-v0"])
def test_monte_carlo_through_evaluate_policy_agrees_with_the_expected_cost(task: str) -> None:
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import DummyVecEnv

    n_envs, episodes = 8, 160
    vec = DummyVecEnv([lambda: gym.make(f"lqr_gym/{task}") for _ in range(n_envs)])
    vec.seed(123)
    agent = ILQRAgent.from_env(vec)
    returns, _ = evaluate_policy(agent, vec, n_eval_episodes=episodes, return_episode_rewards=True, warn=False)
    vec.close()
    costs = -np.asarray(returns, dtype=float)
    half_width = 4.0 * costs.std(ddof=1) / np.sqrt(len(costs))  # ≈ 99.99% two-sided
    assert abs(costs.mean() - agent.expected_cost()) <= half_width, (costs.mean(), agent.expected_cost())


def test_observe_time_and_mpc_on_a_linear_task() -> None:
    env = gym.make("lqr_gym/LinearPendulum-v0", observe_time=True, horizon=40)
    agent = ILQRAgent.from_env(env)
    lqr = LQRAgent.from_env(env)
    mpc = ILQRAgent.from_env(env, mpc=True, replan_every=7)
    assert agent.observe_time and agent.expected_cost() == pytest.approx(lqr.expected_cost(), rel=1e-9)
    obs, _ = env.reset(seed=4)
    state_a = state_b = state_c = None
    for t in range(40):
        start = np.array([t == 0])
        a, state_a = agent.predict(obs, state_a, episode_start=start)
        b, state_b = lqr.predict(obs, state_b, episode_start=start)
        c, state_c = mpc.predict(obs, state_c, episode_start=start)  # replanning the LQ problem changes nothing
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(c, b, rtol=1e-5, atol=1e-6)
        obs, _, _, _, _ = env.step(b)


@pytest.mark.parametrize("agent_cls", [ILQRAgent, DDPAgent], ids=["ilqr", "ddp"])
def test_save_load_round_trip_on_a_linear_task(agent_cls: type, tmp_path: Path) -> None:
    env = gym.make("lqr_gym/AffinePendulum-v0")
    agent = agent_cls.from_env(env, mpc=True, replan_every=5)
    path = agent.save(tmp_path / "affine")
    loaded = BaseAgent.load(path)
    assert type(loaded) is agent_cls and loaded.can_plan and loaded.mpc
    assert isinstance(loaded.problem, LQProblem)
    assert loaded.expected_cost() == pytest.approx(agent.expected_cost(), rel=1e-12)
    assert loaded.expected_cost() == pytest.approx(LQRAgent.from_env(env).expected_cost(), rel=1e-9)
    assert loaded.plan_cost() == agent.plan_cost()
    obs = np.stack([env.observation_space.sample() for _ in range(3)]).clip(-2, 2)
    a, _ = agent.predict(obs, None, episode_start=np.ones(3, dtype=bool))
    b, _ = loaded.predict(obs, None, episode_start=np.ones(3, dtype=bool))
    np.testing.assert_allclose(a, b, atol=1e-9)


@pytest.mark.parametrize("task", ["PendulumBalance-v0", "CartPoleBalance-v0"])
def test_on_a_balance_task_the_plan_cost_is_not_an_expected_cost(task: str) -> None:
    """The plan from the upright ``x0_mean`` costs 0; the protocol (random starts) costs more: no closed form."""
    from stable_baselines3.common.evaluation import evaluate_policy

    env = gym.make(f"lqr_gym/{task}")
    agent = ILQRAgent.from_env(env)
    assert agent.problem is None
    assert agent.plan_cost() == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(InvalidArgumentError, match="Monte Carlo") as info:
        agent.expected_cost()
    assert info.value.argument == "problem"
    env.reset(seed=0)
    returns, _ = evaluate_policy(agent, env, n_eval_episodes=6, return_episode_rewards=True, warn=False)
    assert -np.mean(returns) > 1e-3  # what expected_cost() used to claim was 0
    # an LQ problem given explicitly: the exact cost of the plan's affine law on it (here: its linearisation)
    lin = LQRAgent.from_env(env)
    if agent.observation_map.is_identity:  # pragma: no cover - the balance tasks observe (cos θ, sin θ)
        pytest.fail("expected an angle observation")
    from lqr_gym.optimizers import linearized_problem

    base = env.unwrapped
    p = linearized_problem(base.model, base.cost, base.horizon, x0_mean=base.x0_mean, x0_cov=base.x0_cov)
    assert agent.expected_cost(p) == pytest.approx(lin.expected_cost(), rel=1e-3)


def test_problem_argument_is_validated() -> None:
    env = gym.make("lqr_gym/LinearPendulum-v0")
    p = env.unwrapped.problem
    with pytest.raises(ArgumentTypeError, match="problem"):
        ILQRAgent(None, None, p.horizon, x0_mean=p.x0_mean, problem="not a problem")  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError, match="horizon"):
        ILQRAgent(None, None, p.horizon + 1, x0_mean=p.x0_mean, problem=p)
    from lqr_gym.dynamics.pendulum import PendulumModel

    with pytest.raises(InvalidArgumentError, match="problem"):
        ILQRAgent(PendulumModel(), None, p.horizon, x0_mean=p.x0_mean, problem=p)
    with pytest.raises(InvalidArgumentError, match="neither a dynamics model"):
        ILQRAgent.from_env(object())


def test_compare_units_record_no_plan_cost_as_an_expected_cost() -> None:
    """``compare``'s analytic unit: on a nonlinear task the iLQR unit has no ``expected_cost`` (its plan's cost is
    not the protocol's), on a linear one it is ``J*``; the gap table's reference never comes from a plan cost."""
    from lqr_gym.rl.units import UnitSpec, execute_unit

    balance = execute_unit(UnitSpec("lqr_gym/PendulumBalance-v0", "ilqr", None, episodes=4, curve_episodes=2))
    assert balance.result["status"] == "ok" and balance.result["expected_cost"] is None
    assert balance.result["mean_cost"] > 1e-3
    linear = execute_unit(UnitSpec("lqr_gym/LinearPendulum-v0", "ilqr", None, episodes=4, curve_episodes=2))
    j_star = LQRAgent.from_env(gym.make("lqr_gym/LinearPendulum-v0")).expected_cost()
    assert linear.result["expected_cost"] == pytest.approx(j_star, rel=1e-9)
