"""The batched evaluator against SB3's ``evaluate_policy``, and the exact gap (episode sums of the excess cost).

References used here, all independent of :func:`lqr_gym.evaluation.evaluate_batched`:

* plain SB3: ``make_vec_env(id, n_envs=N, seed=s)`` + ``evaluate_policy(..., n_eval_episodes=N)`` — sub-env
  ``i`` runs one episode from seed ``s + i``; its returns are what the batched evaluator must reproduce,
  episode by episode, after the ``Monitor``'s 6-decimal rounding;
* the exact value of a linear policy (:func:`lqr_gym.solvers.evaluate_linear_policy`) and ``J*``
  (:func:`lqr_gym.solvers.solve_lqr`), for the exact gap;
* the optimal advantage ``A*_t(x, u) = Q*_t(x, u) − Q*_t(x, u*)`` computed in :class:`ExcessCost` below from the
  problem's stage cost and the optimal value ``J_{t+1}`` (the process-noise terms cancel in the difference).
  It stands in for the envs' own ``info["excess_cost"]`` in these tests; once every exact task reports the key
  the same tests run on the registered envs unchanged.
"""

from __future__ import annotations

import json
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import lqr_gym  # noqa: F401
from lqr_gym.agents import LQRAgent
from lqr_gym.agents.base import LinearFeedbackAgent
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.evaluation import EvaluationResult, evaluate, evaluate_batched, make_batched_env
from lqr_gym.solvers import evaluate_linear_policy, expected_cost, solve_lqr

PEND = "lqr_gym/LinearPendulum-v0"
STOCH = "lqr_gym/StochasticPendulum-v0"
TV = "lqr_gym/TimeVaryingPendulum-v0"


# --------------------------------------------------------------------------- test-only excess cost
class ExcessCost(gym.Wrapper[Any, Any, Any, Any]):
    """Adds ``info["excess_cost"] = A*_t(x_t, u_t)`` (the clipped action's optimal advantage) to each step."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        base = env.unwrapped
        self.problem = base.problem  # type: ignore[attr-defined]
        self.sol = solve_lqr(self.problem)
        self.bound = np.asarray(base.action_bound, dtype=np.float64)  # type: ignore[attr-defined]

    def _q(self, t: int, x: np.ndarray, u: np.ndarray) -> float:
        p = self.problem
        x_next = p.A[t] @ x + p.B[t] @ u + p.c[t]
        return float(p.stage_cost(t, x, u)) + float(self.sol.value(t + 1, x_next))

    def step(self, action: Any) -> Any:
        base = self.env.unwrapped
        t, x = int(base.t), base.state  # type: ignore[attr-defined]
        u = np.clip(np.asarray(action, dtype=np.float64).reshape(-1), -self.bound, self.bound)
        obs, reward, terminated, truncated, info = self.env.step(action)
        u_star = self.sol.K[t] @ x + self.sol.k[t]
        return obs, reward, terminated, truncated, {**info, "excess_cost": self._q(t, x, u) - self._q(t, x, u_star)}


def excess_env(env_id: str, **kwargs: Any) -> gym.Env[Any, Any]:
    """Module-level factory (picklable): the registered task with :class:`ExcessCost`."""
    return ExcessCost(gym.make(env_id, **kwargs))


def _factory(env_id: str) -> Any:
    import functools

    return functools.partial(excess_env, env_id)


def _ppo(env_id: str, kw: dict[str, Any]) -> Any:
    from stable_baselines3 import PPO

    return PPO("MlpPolicy", gym.make(env_id, **kw), n_steps=32, batch_size=32, seed=0, device="cpu")


def _plain_sb3_costs(agent: Any, env_id: str, kw: dict[str, Any], n: int, seed: int) -> np.ndarray:
    """SB3 alone: one Monitor-wrapped sub-env per episode, sub-env i seeded seed + i."""
    venv = make_vec_env(env_id, n_envs=n, seed=seed, env_kwargs=kw)
    finished: list[int] = []  # sub-env of each recorded episode, in SB3's completion order

    def record(local_vars: dict[str, Any], _: dict[str, Any]) -> None:
        if local_vars["done"] and "episode" in local_vars["info"]:
            finished.append(int(local_vars["i"]))

    rewards, _lengths = evaluate_policy(agent, venv, n_eval_episodes=n, deterministic=True,
                                        return_episode_rewards=True, warn=False, callback=record)
    venv.close()
    assert sorted(finished) == list(range(n))  # each sub-env ran exactly one recorded episode
    costs = np.empty(n)
    costs[finished] = -np.asarray(rewards, dtype=np.float64)
    return costs


def _monitor_rounded(costs: np.ndarray) -> list[float]:
    return [round(float(c), 6) for c in costs]  # what SB3's Monitor reports of an episode return


# --------------------------------------------------------------------------- equality with evaluate_policy
CASES = [
    pytest.param(PEND, {"horizon": 40}, id="pendulum"),
    pytest.param(PEND, {"horizon": 25, "observe_time": True}, id="pendulum-observe-time"),
    pytest.param(STOCH, {"horizon": 30}, id="stochastic"),
    pytest.param(TV, {}, id="time-varying"),
]


def _combinations() -> list[Any]:
    """Every (task, agent) pair, except the stationary policy on the time-varying task (it has none: refused)."""
    return [
        pytest.param(case.values[0], case.values[1], which, id=f"{case.id}-{which}")
        for case in CASES
        for which in ("lqr", "lqr_stationary", "ppo")
        if not (case.id == "time-varying" and which == "lqr_stationary")
    ]


@pytest.mark.parametrize(("env_id", "kw", "which"), _combinations())
def test_batched_gives_evaluate_policys_costs_episode_by_episode(env_id: str, kw: dict[str, Any], which: str) -> None:
    env = gym.make(env_id, **kw)
    if which == "ppo":
        agent = _ppo(env_id, kw)
    elif which == "lqr_stationary":
        agent = LQRAgent.from_env(env, infinite_horizon=True)
    else:
        agent = LQRAgent.from_env(env)
    n, seed = 7, 11
    batched = evaluate_batched(agent, env_id, env_kwargs=kw, n_episodes=n, seed=seed)
    reference = _plain_sb3_costs(agent, env_id, kw, n, seed)
    # exact, per episode, at the Monitor's 6 decimals; the native vector env sums in another order (~1e-16
    # relative), which only shows at 6 decimals for the astronomic costs of a diverging untrained network
    if np.max(np.abs(reference)) < 1e8:
        assert _monitor_rounded(batched.costs) == reference.tolist()
    np.testing.assert_allclose(batched.costs, reference, rtol=1e-13, atol=5.1e-7)
    # the package's own SB3 path: same per-episode seeds, whatever n_envs. A torch MLP's output depends on
    # the batch size in the last bits (different kernels), which an unstable task amplifies: exact equality
    # for the network holds at equal batch size only.
    for n_envs in (n, 1, 3):
        sb3 = evaluate(agent, env_id, env_kwargs=kw, n_episodes=n, seed=seed, evaluator="sb3", n_envs=n_envs)
        if which == "ppo" and n_envs != n:
            np.testing.assert_allclose(sb3.costs, reference, rtol=1e-6)
        else:
            assert sb3.costs.tolist() == reference.tolist()
        assert sb3.lengths.tolist() == batched.lengths.tolist()
        assert sb3.evaluator == "sb3"
    assert batched.evaluator == "batched" and batched.seed == seed
    if batched.excess_costs is not None and which == "lqr":  # tasks reporting info["excess_cost"]
        np.testing.assert_allclose(batched.excess_costs, 0.0, atol=1e-9)


def test_batches_and_chunks_do_not_change_the_episodes() -> None:
    kw = {"horizon": 20}
    agent = LQRAgent.from_env(gym.make(STOCH, **kw))
    whole = evaluate_batched(agent, STOCH, env_kwargs=kw, n_episodes=10, seed=3)
    chunked = evaluate_batched(agent, STOCH, env_kwargs=kw, n_episodes=10, seed=3, batch_size=4)  # 4+4+2(of 4)
    np.testing.assert_allclose(chunked.costs, whole.costs, rtol=1e-12)
    # episode i is seed + i: the first 5 of 10 are the 5 episodes of an evaluation of 5
    first = evaluate_batched(agent, STOCH, env_kwargs=kw, n_episodes=5, seed=3)
    np.testing.assert_array_equal(first.costs, whole.costs[:5])
    shifted = evaluate_batched(agent, STOCH, env_kwargs=kw, n_episodes=5, seed=4)
    np.testing.assert_array_equal(shifted.costs[:4], whole.costs[1:5])


def test_only_the_first_episode_of_each_sub_env_counts() -> None:
    """Episodes of unequal length (terminations): finished sub-envs autoreset but nothing after is recorded."""

    class EndsEarly(gym.Wrapper[Any, Any, Any, Any]):
        """Terminates episode after ``1 + (seed mod 3)`` steps (so sub-envs finish at different steps)."""

        def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
            self.limit = 1 + (0 if seed is None else seed % 3)
            self.steps = 0
            return self.env.reset(seed=seed, options=options)

        def step(self, action: Any) -> Any:
            obs, r, term, trunc, info = self.env.step(action)
            self.steps += 1
            return obs, r, term or self.steps >= self.limit, trunc, info

    def factory(**kw: Any) -> gym.Env[Any, Any]:
        return EndsEarly(gym.make(PEND, **kw))

    kw = {"horizon": 10}
    agent = LQRAgent.from_env(gym.make(PEND, **kw))
    res = evaluate_batched(agent, factory, env_kwargs=kw, n_episodes=6, seed=0)
    assert res.lengths.tolist() == [1 + i % 3 for i in range(6)]
    assert res.terminated is not None and res.terminated.all()
    sb3 = evaluate(agent, factory, env_kwargs=kw, n_episodes=6, seed=0, evaluator="sb3", n_envs=2)
    assert sb3.lengths.tolist() == res.lengths.tolist()  # put back in seed order, though they finish unordered
    assert sb3.costs.tolist() == _monitor_rounded(res.costs)
    assert sb3.terminated is not None and sb3.terminated.all()


def test_step_callback_sees_each_first_episode_step_once() -> None:
    """Per-step records add up to the per-episode sums, across chunks and unequal (terminated) lengths."""

    class EndsEarly(gym.Wrapper[Any, Any, Any, Any]):
        """Terminates after ``3 + (seed mod 4)`` steps."""

        def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
            self.limit, self.steps = 3 + (0 if seed is None else seed % 4), 0
            return self.env.reset(seed=seed, options=options)

        def step(self, action: Any) -> Any:
            obs, r, term, trunc, info = self.env.step(action)
            self.steps += 1
            return obs, r, term or self.steps >= self.limit, trunc, info

    kw = {"horizon": 12}
    problem = gym.make(STOCH, **kw).unwrapped.problem  # type: ignore[attr-defined]
    sol = solve_lqr(problem)
    agent = LinearFeedbackAgent(1.2 * sol.K, sol.k, problem=problem)  # not optimal: non-zero excess
    for factory, lengths in ((_factory(STOCH), [12] * 10),
                             (lambda **k: EndsEarly(gym.make(STOCH, **k)), [3 + (2 + i) % 4 for i in range(10)])):
        excess, steps, seen = np.zeros(10), np.zeros(10, dtype=int), []

        def on_step(rec: Any, excess: np.ndarray = excess, steps: np.ndarray = steps, seen: list[int] = seen
                    ) -> None:
            excess[rec.episodes] += np.asarray(rec.infos["excess_cost"])[rec.mask]
            steps[rec.episodes] += 1
            seen.append(rec.t)

        res = evaluate_batched(agent, factory, env_kwargs=kw, n_episodes=10, seed=2, batch_size=4,
                               step_callback=on_step)
        assert res.lengths.tolist() == lengths and steps.tolist() == lengths
        assert res.excess_costs is not None and np.all(res.excess_costs > 0)
        np.testing.assert_allclose(excess, res.excess_costs, rtol=1e-12)
        assert seen[0] == 0 and max(seen) == max(lengths) - 1  # t counts steps within the episodes


def test_recurrent_state_and_episode_start_are_threaded() -> None:
    """A time-varying agent's clock lives in ``state``: episode_start is all-true once, then false."""
    kw = {"horizon": 6}
    inner = LQRAgent.from_env(gym.make(PEND, **kw))
    seen: list[tuple[Any, np.ndarray]] = []

    class Spy:
        def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
            seen.append((None if state is None else np.array(state), np.array(episode_start)))
            assert deterministic is True and obs.shape == (5, 2)
            return inner.predict(obs, state, episode_start, deterministic)

    evaluate_batched(Spy(), PEND, env_kwargs=kw, n_episodes=5, seed=0)
    assert len(seen) == 6
    assert seen[0][0] is None and seen[0][1].all()
    assert all(not s[1].any() for s in seen[1:])
    np.testing.assert_array_equal(np.ravel(seen[-1][0]), np.full(5, 5))  # t = 5 at the last step of every sub-env


def test_normalized_policy_and_sb3_model_give_the_same_episodes() -> None:
    from lqr_gym.rl.training import NormalizedPolicy

    kw = {"horizon": 15}
    model = _ppo(PEND, kw)
    a = evaluate_batched(model, PEND, env_kwargs=kw, n_episodes=4, seed=2)
    b = evaluate_batched(NormalizedPolicy(model), PEND, env_kwargs=kw, n_episodes=4, seed=2)
    np.testing.assert_array_equal(a.costs, b.costs)
    assert np.all(np.isfinite(a.costs))


# --------------------------------------------------------------------------- the exact gap
def test_excess_cost_is_exactly_zero_for_the_lqr_agent_on_both_paths() -> None:
    kw = {"horizon": 30}
    for env_id in (PEND, STOCH):
        agent = LQRAgent.from_env(gym.make(env_id, **kw))
        J_star = agent.expected_cost()
        for evaluator in ("batched", "sb3"):
            res = evaluate(agent, _factory(env_id), env_kwargs=kw, n_episodes=6, seed=0, evaluator=evaluator)
            assert res.excess_costs is not None
            np.testing.assert_allclose(res.excess_costs, 0.0, atol=1e-12 * J_star)
            g = res.excess_gap(J_star)
            assert g is not None and abs(g.value) < 1e-12 and g.ci_high - g.ci_low < 1e-12


@pytest.mark.parametrize("env_id", [PEND, STOCH])
def test_exact_gap_of_a_linear_policy_agrees_with_its_analytic_cost(env_id: str) -> None:
    kw = {"horizon": 40}
    env = gym.make(env_id, **kw)
    problem = env.unwrapped.problem  # type: ignore[attr-defined]
    sol = solve_lqr(problem)
    J_star = expected_cost(problem, sol)
    K = 1.05 * sol.K  # the optimal gain perturbed by 5%
    J_K = expected_cost(problem, evaluate_linear_policy(problem, K, sol.k))
    agent = LinearFeedbackAgent(K, sol.k, problem=problem)
    res = evaluate_batched(agent, _factory(env_id), env_kwargs=kw, n_episodes=400, seed=5)
    g, mc = res.excess_gap(J_star), res.gap(J_star)
    assert g is not None
    truth = (J_K - J_star) / J_star
    assert truth > 0 and g.ci_low <= truth <= g.ci_high, (g, truth)
    assert mc.ci_low <= truth <= mc.ci_high
    assert g.ci_high - g.ci_low < 0.2 * (mc.ci_high - mc.ci_low)  # far narrower than the Monte Carlo interval
    assert np.all(res.excess_costs >= -1e-12)  # type: ignore[operator]
    if not problem.is_stochastic:
        # deterministic dynamics: per episode, Σ A* = J^K_0(x0) − J*_0(x0) exactly (the lemma, pathwise)
        x0 = np.array([gym.make(env_id, **kw).reset(seed=5 + i)[0] for i in range(400)])
        pol = evaluate_linear_policy(problem, K, sol.k)
        np.testing.assert_allclose(res.excess_costs, pol.value(0, x0) - sol.value(0, x0), rtol=1e-7, atol=1e-12)


def test_exact_gap_of_a_nonlinear_policy_agrees_with_the_monte_carlo_difference() -> None:
    """A saturating (tanh) policy: no analytic cost, but both estimators must estimate the same J − J*."""
    kw = {"horizon": 40}
    env = gym.make(STOCH, **kw)
    problem = env.unwrapped.problem  # type: ignore[attr-defined]
    sol = solve_lqr(problem)
    J_star = expected_cost(problem, sol)
    lqr = LQRAgent.from_env(env)

    class TanhPolicy:
        def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
            u, state = lqr.predict(obs, state, episode_start, deterministic)
            scale = 0.5 * float(np.max(np.abs(u))) + 1e-12  # squash the largest actions of the batch
            return scale * np.tanh(u / scale), state

    policy = TanhPolicy()
    res = evaluate_batched(policy, _factory(STOCH), env_kwargs=kw, n_episodes=300, seed=1)
    ref = evaluate_batched(lqr, _factory(STOCH), env_kwargs=kw, n_episodes=300, seed=1)
    g = res.excess_gap(J_star)
    assert g is not None and g.value > 0
    # paired Monte Carlo difference (same seeds): its interval must overlap the exact gap's
    diff = EvaluationResult.from_costs((res.costs - ref.costs) / J_star)
    assert diff.ci_low <= g.ci_high and g.ci_low <= diff.ci_high, (g, diff.mean_cost, diff.ci_low, diff.ci_high)


# --------------------------------------------------------------------------- plumbing and refusals
def test_native_vector_env_is_used_and_nonlinear_tasks_fall_back_to_sync() -> None:
    from lqr_gym.envs.linear_quadratic import LinearQuadraticVectorEnv

    venv = make_batched_env(PEND, 3, {"horizon": 5})
    assert isinstance(venv.unwrapped, LinearQuadraticVectorEnv) and venv.num_envs == 3
    venv.close()
    venv = make_batched_env("lqr_gym/PendulumBalance-v0", 2)
    assert isinstance(venv, gym.vector.SyncVectorEnv)
    venv.close()


def test_nonlinear_task_has_no_exact_gap() -> None:
    env = gym.make("lqr_gym/PendulumBalance-v0")
    agent = LQRAgent.from_env(env)
    res = evaluate_batched(agent, "lqr_gym/PendulumBalance-v0", n_episodes=3, seed=0)
    assert res.excess_costs is None and res.excess_gap(10.0) is None
    assert res.to_dict()["excess_cost"] is None
    json.dumps(res.to_dict(include_costs=True))


def test_refusals() -> None:
    kw = {"horizon": 5}
    agent = LQRAgent.from_env(gym.make(PEND, **kw))
    with pytest.raises(InvalidArgumentError, match="evaluator"):
        evaluate(agent, PEND, env_kwargs=kw, n_episodes=2, evaluator="fast")
    for bad in ({"n_envs": 2}, {"callback": print}, {"wrapper": lambda v: v}):
        with pytest.raises(InvalidArgumentError, match="evaluator='sb3'"):
            evaluate(agent, PEND, env_kwargs=kw, n_episodes=2, **bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError, match="batch_size"):
        evaluate(agent, PEND, env_kwargs=kw, n_episodes=2, evaluator="sb3", batch_size=2)
    with pytest.raises(InvalidArgumentError, match="batch_size"):
        evaluate_batched(agent, PEND, env_kwargs=kw, n_episodes=2, batch_size=0)
    with pytest.raises(InvalidArgumentError, match="n_episodes"):
        evaluate_batched(agent, PEND, env_kwargs=kw, n_episodes=1)
    with pytest.raises(InvalidArgumentError, match="agent: is time-varying with horizon T=5"):
        evaluate_batched(agent, PEND, n_episodes=2)
    with pytest.raises(ArgumentTypeError, match="agent"):
        evaluate_batched(object(), PEND, n_episodes=2)
    with pytest.raises(ArgumentTypeError, match="env_id_or_factory"):
        evaluate_batched(agent, 3, n_episodes=2)  # type: ignore[arg-type]
    for name in ("step_callback", "episode_callback"):
        with pytest.raises(ArgumentTypeError, match=name):
            evaluate_batched(agent, PEND, n_episodes=2, **{name: 3})
    with pytest.raises(InvalidArgumentError, match="excess_costs"):
        EvaluationResult.from_costs([1.0, 2.0], excess_costs=[0.0])
    with pytest.raises(InvalidArgumentError, match="j_star"):
        EvaluationResult.from_costs([1.0, 2.0], excess_costs=[0.0, 1.0]).excess_gap(0.0)


def test_excess_gap_interval_is_student_t_over_episodes() -> None:
    import scipy.stats

    ex = np.random.default_rng(1).gamma(1.5, 0.2, size=30)
    res = EvaluationResult.from_costs(ex + 10.0, excess_costs=ex)
    g = res.excess_gap(4.0)
    assert g is not None
    lo, hi = scipy.stats.t.interval(0.95, df=29, loc=ex.mean(), scale=scipy.stats.sem(ex))
    assert g.value == pytest.approx(ex.mean() / 4.0, rel=1e-12)
    assert (g.ci_low, g.ci_high) == (pytest.approx(lo / 4.0, rel=1e-12), pytest.approx(hi / 4.0, rel=1e-12))
