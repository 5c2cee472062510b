"""``LinearTracking-v0(observe_reference=True)``: the observation shows the target ``(x*_t, u*_t)``.

Independent references: ``env.unwrapped.reference`` and ``env.unwrapped.state`` read at every step (the
observation must be exactly them), the single env for the native vector env, Gymnasium's and SB3's env
checkers, the exact optimum ``J*`` of the unchanged problem, and — for the claim that the optimum is then
(almost exactly) linear in the observation — a linear policy whose feedforward weights are fitted on the
exact quadratic cost (:func:`lqr_gym.solvers.expected_cost`), then measured by rolling out the env: the
episode sums of ``info["excess_cost"]`` and, separately, the paired difference of Monte Carlo costs against
the LQR agent on the same seeds (deterministic dynamics: the difference is the policy's own gap per
episode), through both the batched evaluator and SB3's ``evaluate_policy``.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from numpy.typing import NDArray

import lqr_gym  # noqa: F401  (registers the tasks)
from lqr_gym.agents import BaseAgent, LQRAgent
from lqr_gym.agents import io as agent_io
from lqr_gym.agents.ilqr import ILQRAgent
from lqr_gym.agents.tracking import ReplayAgent, TrackingLQRAgent
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.evaluation import evaluate
from lqr_gym.solvers import evaluate_linear_policy, expected_cost

LT = "lqr_gym/LinearTracking-v0"
VARIANTS: list[dict[str, Any]] = [
    {"observe_reference": True},
    {"observe_reference": True, "observe_time": True},
    {"observe_reference": True, "units": "physical"},
    {"observe_reference": True, "observe_time": True, "cost": "2.3.9", "horizon": 60},
]
IDS = ["ref", "ref+time", "ref-physical", "ref+time-2.3.9-T60"]


def expected_observation(un: Any, kw: dict[str, Any]) -> NDArray[np.float64]:
    """What the docstring promises: ``[x_t, x*_t, u*_t (u*_{T-1} at t = T), t/T]`` from the env's own state."""
    t, T = un.t, un.horizon
    x_ref, u_ref = un.reference.x, un.reference.u
    parts = [un.state, x_ref[t], u_ref[min(t, T - 1)]]
    if kw.get("observe_time"):
        parts.append(np.array([t / T]))
    return np.concatenate(parts)


# --------------------------------------------------------------------------- spaces and contents
@pytest.mark.parametrize("kw", VARIANTS, ids=IDS)
def test_observation_is_state_then_reference_then_time(kw: dict[str, Any]) -> None:
    env = gym.make(LT, **kw)
    un = env.unwrapped
    n, m = un.problem.n, un.problem.m
    width = n + n + m + int(kw.get("observe_time", False))
    space = env.observation_space
    assert space.shape == (width,) and space.dtype == np.float64
    assert un.extra_features == width - n
    # Bounds: the state's region, the region again for x*, b RL action units for u* (both widened only by a
    # reference outside them), [0, 1] for t/T.
    b = un.region_halfwidth
    u_high = b * un.rl_scales.action / un.scales.action
    ref_hi = np.concatenate([np.maximum(un.region, np.abs(un.reference.x).max(axis=0)),
                             np.maximum(u_high, np.abs(un.reference.u).max(axis=0))])
    np.testing.assert_array_equal(space.high[: 2 * n + m], np.concatenate([un.region, ref_hi]))
    np.testing.assert_array_equal(space.low[: 2 * n + m], -space.high[: 2 * n + m])
    if kw.get("observe_time"):
        assert (space.low[-1], space.high[-1]) == (0.0, 1.0)
    # the default references lie inside: the reference entries' bounds are b (in RL units) exactly
    np.testing.assert_array_equal(ref_hi, np.concatenate([un.region, u_high]))
    if kw.get("units") != "physical":
        np.testing.assert_array_equal(space.high[: 2 * n + m], np.full(2 * n + m, b))
    agent = LQRAgent.from_env(env)
    obs, _ = env.reset(seed=3)
    state, done = None, False
    while True:
        np.testing.assert_array_equal(obs, expected_observation(un, kw))
        assert space.contains(obs)
        if done:
            break
        u, state = agent.predict(obs, state)
        obs, _, term, trunc, _ = env.step(u)
        done = term or trunc
    assert un.t == un.horizon  # the final observation (t = T) was checked too


def test_plain_env_is_unchanged_and_observe_reference_is_opt_in() -> None:
    plain, ref = gym.make(LT), gym.make(LT, observe_reference=True)
    assert plain.observation_space.shape == (2,) and plain.unwrapped.extra_features == 0
    assert plain.unwrapped.observe_reference is False and ref.unwrapped.observe_reference is True
    # Same task: dynamics, cost, units and J* do not depend on what is observed.
    assert ref.unwrapped.optimal_cost == plain.unwrapped.optimal_cost
    np.testing.assert_array_equal(ref.unwrapped.problem.gu, plain.unwrapped.problem.gu)
    np.testing.assert_array_equal(ref.unwrapped.scales.state, plain.unwrapped.scales.state)
    o1, _ = plain.reset(seed=5)
    o2, _ = ref.reset(seed=5)
    np.testing.assert_array_equal(o1, o2[:2])
    u = np.array([0.3], dtype=np.float32)
    s1, s2 = plain.step(u), ref.step(u)
    np.testing.assert_array_equal(s1[0], s2[0][:2])
    assert s1[1:4] == s2[1:4] and s1[4] == s2[4]


@pytest.mark.parametrize("cost", ["2.3.8", "2.3.9"])
def test_boxes_do_not_depend_on_the_configuration(cost: str) -> None:
    """A model trained on short episodes loads for the full task: same Box for every horizon."""
    boxes = [gym.make(LT, observe_reference=True, cost=cost, horizon=T).observation_space for T in (5, 20, 200, 400)]
    assert all(box == boxes[0] for box in boxes)


@pytest.mark.parametrize("kw", VARIANTS[:2], ids=IDS[:2])
def test_vector_env_matches_single_envs(kw: dict[str, Any]) -> None:
    N, horizon = 3, 30
    venv = gym.make_vec(LT, num_envs=N, horizon=horizon, **kw)
    assert type(venv.unwrapped).__name__ == "LinearTrackingVectorEnv"
    assert venv.single_observation_space == gym.make(LT, horizon=horizon, **kw).observation_space
    assert venv.unwrapped.extra_features == gym.make(LT, horizon=horizon, **kw).unwrapped.extra_features
    singles = [gym.make(LT, horizon=horizon, **kw) for _ in range(N)]
    rng = np.random.default_rng(0)
    agent = LQRAgent.from_env(venv)
    obs, _ = venv.reset(seed=7)
    single_obs = [e.reset(seed=7 + i)[0] for i, e in enumerate(singles)]
    state = None
    for step in range(horizon):
        np.testing.assert_allclose(obs, np.array(single_obs), rtol=1e-14, atol=1e-15)
        n = 2
        np.testing.assert_array_equal(obs[:, n:], np.array(single_obs)[:, n:])  # the features: bit-identical
        a, state = agent.predict(obs, state)
        u = (a + rng.normal(0.0, 0.05, size=(N, 1))).astype(np.float32)
        obs, r, term, trunc, _ = venv.step(u)
        single_obs = []
        for i, e in enumerate(singles):
            o, ri, te, tr, _ = e.step(u[i])
            single_obs.append(o)
            assert r[i] == pytest.approx(ri, rel=1e-12) and (te, tr) == (term[i], trunc[i])
        if step == horizon - 1:
            assert trunc.all()
    np.testing.assert_array_equal(obs[:, 2:], np.array(single_obs)[:, 2:])  # the final (t = T) observation


def test_vector_env_features_follow_each_sub_env_clock() -> None:
    """Sub-envs at different times (a partial reset) each observe their own reference row."""
    venv = gym.make_vec(LT, num_envs=3, horizon=20, observe_reference=True, observe_time=True).unwrapped
    venv.reset(seed=0)
    for _ in range(5):
        venv.step(np.zeros((3, 1)))
    obs, _ = venv.reset(options={"reset_mask": np.array([False, True, False])})
    for _ in range(3):
        obs, *_ = venv.step(np.zeros((3, 1)))
    ts = venv.t
    assert ts.tolist() == [8, 3, 8]
    x_ref, u_ref = venv.reference.x, venv.reference.u
    want = np.column_stack([x_ref[ts], u_ref[ts], ts / venv.horizon])
    np.testing.assert_array_equal(obs[:, 2:], want)
    np.testing.assert_array_equal(obs[:, :2], venv.state)


@pytest.mark.parametrize("kw", VARIANTS[:2], ids=IDS[:2])
def test_env_checkers_pass(kw: dict[str, Any]) -> None:
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no checker warning either
        gym_check(gym.make(LT, **kw).unwrapped)
        sb3_check(gym.make(LT, **kw))


@pytest.mark.parametrize("value", ["yes", 1, None, np.array([True, False])])
def test_bad_values_are_refused_through_gym_make(value: Any) -> None:
    with pytest.raises(ArgumentTypeError, match="observe_reference"):
        gym.make(LT, observe_reference=value)
    with pytest.raises(ArgumentTypeError, match="observe_reference"):
        gym.make_vec(LT, num_envs=2, observe_reference=value)


def test_cli_env_kwargs_read_json_bools() -> None:
    from lqr_gym.commands import parse_env_kwargs
    from lqr_gym.commands.compare import parse_env_kwargs as compare_env_kwargs

    assert parse_env_kwargs(["observe_reference=true", "observe_time=false"]) == {
        "observe_reference": True, "observe_time": False}
    assert compare_env_kwargs(["observe_reference=true"]) == {"observe_reference": True}
    assert parse_env_kwargs(["observe_reference=yes"]) == {"observe_reference": "yes"}  # refused by the env


# --------------------------------------------------------------------------- the analytic agents
@pytest.mark.parametrize("kw", VARIANTS, ids=IDS)
@pytest.mark.parametrize("cls", [LQRAgent, TrackingLQRAgent, ILQRAgent])
def test_analytic_agents_reproduce_the_optimum_exactly(kw: dict[str, Any], cls: Any, assert_zero_excess: Any) -> None:
    env = gym.make(LT, **kw)
    agent = cls.from_env(env)
    J = env.unwrapped.optimal_cost
    assert agent.extra_features == env.unwrapped.extra_features
    assert agent.observation_width == env.observation_space.shape[0]
    assert agent.expected_cost() == pytest.approx(J, rel=1e-9)
    assert_zero_excess(env, agent, 2, J)


def test_agents_from_vector_envs_and_the_batched_evaluator() -> None:
    kw = {"observe_reference": True, "observe_time": True}
    venv = gym.make_vec(LT, num_envs=2, **kw)
    agent = LQRAgent.from_env(venv)
    assert agent.extra_features == 4
    res = evaluate(agent, LT, env_kwargs=kw, n_episodes=8, seed=0)
    J = gym.make(LT, **kw).unwrapped.optimal_cost
    assert res.excess_costs is not None and np.all(res.excess_costs <= 1e-10 * J)
    # an agent for the plain task does not fit: a readable error, not a silent misread
    with pytest.raises(InvalidArgumentError, match="agent"):
        evaluate(LQRAgent.from_env(gym.make(LT)), LT, env_kwargs=kw, n_episodes=2)
    with pytest.raises(InvalidArgumentError, match="observe_reference"):
        LQRAgent.from_env(gym.make(LT)).predict(np.zeros(6))


def test_replay_agent_ignores_the_reference_entries() -> None:
    plain, ref = gym.make(LT), gym.make(LT, observe_reference=True)
    a_plain, a_ref = ReplayAgent.from_env(plain), ReplayAgent.from_env(ref)
    assert a_ref.extra_features == 3
    np.testing.assert_array_equal(a_ref.predict(np.ones(5), (np.array([4]),))[0],
                                  a_plain.predict(np.ones(2), (np.array([4]),))[0])


# --------------------------------------------------------------------------- files
def test_agent_files_record_the_extra_features(tmp_path: Path) -> None:
    env = gym.make(LT, observe_reference=True, observe_time=True)
    obs = np.array([[0.01, -0.02, 0.1, 0.2, 0.3, 0.5], [0.3, 0.1, -0.1, 0.0, 0.9, 0.0]])
    state = (np.array([0, 17]),)
    for agent in (LQRAgent.from_env(env), TrackingLQRAgent.from_env(env), ReplayAgent.from_env(env)):
        loaded = BaseAgent.load(agent.save(tmp_path / type(agent).__name__))
        assert type(loaded) is type(agent)
        assert (loaded.extra_features, loaded.observe_time) == (4, True)
        assert loaded.observation_width == 6
        np.testing.assert_array_equal(loaded.predict(obs, state)[0], agent.predict(obs, state)[0])


def _rewrite_header(path: Path, out: Path, change: Any) -> Path:
    """Copy an agent file with its header's ``agent`` metadata changed by ``change(dict)``."""
    arrays, header, _ = agent_io.read_agent_file(path)
    meta = json.loads(json.dumps(header["metadata"]))
    change(meta["agent"])
    return agent_io.write_agent_file(out, arrays, cls_name=header["class"], metadata=meta,
                                     version=header.get("lqr_gym_version", "0"))


@pytest.mark.parametrize("observe_time", [False, True])
def test_files_without_extra_features_still_load(tmp_path: Path, observe_time: bool) -> None:
    """Files written before ``extra_features`` existed: ``t/T`` was the only possible extra entry."""
    env = gym.make(LT, observe_time=observe_time)
    path = LQRAgent.from_env(env).save(tmp_path / "new")
    old = _rewrite_header(path, tmp_path / "old", lambda a: a.pop("extra_features"))
    _, header, _ = agent_io.read_agent_file(old)
    assert "extra_features" not in header["metadata"]["agent"]
    loaded = LQRAgent.load(old)
    assert loaded.extra_features == int(observe_time) and loaded.observe_time is observe_time


@pytest.mark.parametrize("bad", ["3", True, -1, 1.0])
def test_bad_extra_features_in_a_file_are_refused(tmp_path: Path, bad: Any) -> None:
    path = LQRAgent.from_env(gym.make(LT, observe_time=True)).save(tmp_path / "a")
    corrupt = _rewrite_header(path, tmp_path / "b", lambda a: a.__setitem__("extra_features", bad))
    with pytest.raises(InvalidArgumentError, match="path"):
        BaseAgent.load(corrupt)


def test_agent_constructor_checks_extra_features() -> None:
    problem = gym.make(LT).unwrapped.problem
    assert LQRAgent(problem, extra_features=3).observation_width == 5
    with pytest.raises(InvalidArgumentError, match="extra_features"):
        LQRAgent(problem, extra_features=-1)
    with pytest.raises(InvalidArgumentError, match="extra_features"):
        LQRAgent(problem, observe_time=True, extra_features=0)  # t/T is one of the extra entries
    with pytest.raises((InvalidArgumentError, ArgumentTypeError), match="extra_features"):
        LQRAgent(problem, extra_features="3")  # type: ignore[arg-type]


# --------------------------------------------------------------------------- the optimum is linear in obs
def _fit_reference_weights(env: gym.Env[Any, Any]) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """The stationary gain ``K`` (the ``t = 0`` gain) and the weights ``w`` of ``u = K x + w·[x*_t, u*_t]``
    minimising the exact expected cost (a quadratic in ``w``: identified from 1 + 2f + f(f−1)/2 exact costs)."""
    un = env.unwrapped
    p = un.problem
    K = un.optimal_solution.K[0]
    F = np.hstack([un.reference.x[:-1], un.reference.u])  # (T, f) in env units

    def J(w: NDArray[np.float64]) -> float:
        return float(expected_cost(p, evaluate_linear_policy(p, K, F @ w[:, None])))

    f = F.shape[1]
    E = np.eye(f)
    J0 = J(np.zeros(f))
    g = np.array([(J(E[i]) - J(-E[i])) / 2 for i in range(f)])
    H = np.array([[J(E[i] + E[j]) - J(E[i]) - J(E[j]) + J0 for j in range(f)] for i in range(f)])
    w = np.linalg.solve((H + H.T) / 2, -g)
    return K, w, J(w)


class ObservationLinearPolicy:
    """``u = K x + w·f``, ``obs = [x, f]``: a stationary policy linear in the observation (PolicyPredictor)."""

    def __init__(self, K: NDArray[np.float64], w: NDArray[np.float64]) -> None:
        self.M = np.hstack([K, w[None, :]])  # (1, n + f)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], None]:
        obs = np.asarray(observation, dtype=np.float64)
        return (obs @ self.M.T).astype(np.float32), None


@pytest.mark.parametrize("evaluator", ["batched", "sb3"])
def test_a_policy_linear_in_the_observation_is_near_optimal(evaluator: str) -> None:
    kw = {"observe_reference": True}
    env = gym.make(LT, **kw)
    J_star = env.unwrapped.optimal_cost
    K, w, J_fit = _fit_reference_weights(env)
    assert J_star <= J_fit < J_star * (1 + 1e-3)  # the lead's claim, on the exact cost
    policy = ObservationLinearPolicy(K, w)
    N = 60
    lin = evaluate(policy, LT, env_kwargs=kw, n_episodes=N, seed=0, evaluator=evaluator)
    opt = evaluate(LQRAgent.from_env(env), LT, env_kwargs=kw, n_episodes=N, seed=0, evaluator=evaluator)
    assert lin.excess_costs is not None and lin.n_clipped is not None and lin.n_clipped.sum() == 0
    exact_gap = float(lin.excess_costs.mean()) / J_star
    paired_gap = float((lin.costs - opt.costs).mean()) / J_star  # same seeds, deterministic dynamics
    assert 0.0 < exact_gap < 1e-3 and 0.0 < paired_gap < 1e-3
    # the rollout measures the same gap as the exact cost (up to the x0 sampling of N episodes)
    assert exact_gap == pytest.approx(J_fit / J_star - 1, rel=0.05)
    # SB3's Monitor rounds each return to 6 decimals: the paired difference is then exact to ~1e-6
    assert paired_gap == pytest.approx(exact_gap, rel=1e-3, abs=(0 if evaluator == "batched" else 1e-6 / J_star))


def test_exact_cost_of_an_ars_linear_policy_on_the_observed_reference() -> None:
    """``exact_linear_policy_cost`` folds the observed features into a time-varying feedforward."""
    import torch
    from sb3_contrib import ARS

    from lqr_gym.rl.training import NormalizedPolicy, exact_linear_policy_cost

    kw = {"observe_reference": True, "observe_time": True}
    env = gym.make(LT, **kw)
    K, w, J_fit = _fit_reference_weights(env)
    model = ARS("LinearPolicy", env, seed=0, device="cpu")
    layer = model.policy.action_net[0]
    with torch.no_grad():
        layer.weight.copy_(torch.as_tensor(np.hstack([K, w[None, :], [[0.0]]])))  # no weight on t/T
        if layer.bias is not None:
            layer.bias.zero_()
    policy = NormalizedPolicy.from_model(model)
    assert exact_linear_policy_cost(policy, env) == pytest.approx(J_fit, rel=1e-6)  # float32 weights
    res = evaluate(policy, LT, env_kwargs=kw, n_episodes=20, seed=0)
    assert res.excess_costs is not None
    assert float(res.excess_costs.mean()) / env.unwrapped.optimal_cost < 1e-3
