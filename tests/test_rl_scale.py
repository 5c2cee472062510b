"""The linear tasks at RL scale: units, divergence region, and the exact per-step gap ``info["excess_cost"]``.

References are independent of the env code where possible: the Gaussian state distribution and the union
bound are re-propagated here with scipy's normal tails, exact per-episode gaps come from
``evaluate_linear_policy`` (gains fixed, not the optimal recursion), nonlinear policies are checked against
the Monte Carlo cost difference with a paired confidence interval, and random systems come from hypothesis.
"""

from __future__ import annotations

import inspect
import math
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import stats

import lqr_gym  # noqa: F401 - registers the ids
from lqr_gym import solvers
from lqr_gym.agents import LQRAgent
from lqr_gym.envs.registration import TASKS
from lqr_gym.envs.scaling import MIN_REGION, Scales, nice_ceil
from lqr_gym.errors import InvalidArgumentError

EXACT_IDS = [t.id for t in TASKS if t.exact_optimum]
RL = {"lqr_gym/LinearQuadratic-v0": {"units": "rl"}}  # the user-system env is physical by default
F32 = float(np.finfo(np.float32).max)


def make(env_id: str, units: str = "rl", **kwargs: object) -> gym.Env:
    kw = dict(kwargs)
    if units == "rl":
        kw.update(RL.get(env_id, {}))
    else:
        kw["units"] = "physical"
    return gym.make(env_id, **kw)


def moments(problem, K, k):
    """Exact mean and covariance of x_t under u = K_t x + k_t, written out here (2.5.3)."""
    T = problem.horizon
    mu, S = np.array(problem.x0_mean), np.array(problem.x0_cov)
    means, covs = [mu], [S]
    for t in range(T):
        Acl = problem.A[t] + problem.B[t] @ K[t]
        mu = Acl @ mu + problem.B[t] @ k[t] + problem.c[t]
        S = Acl @ S @ Acl.T + problem.noise_cov[t]
        means.append(mu)
        covs.append(S)
    return np.array(means), np.array(covs)


def union_bound(problem, region) -> float:
    sol = solvers.solve_lqr(problem)
    M, C = moments(problem, sol.K, sol.k)
    total = 0.0
    for mu, S in zip(M, C, strict=True):
        sd = np.sqrt(np.maximum(np.diag(S), 0.0))
        for mj, s, b in zip(mu, sd, region, strict=True):
            if s == 0.0:
                total += float(abs(mj) > b)
            else:
                total += stats.norm.sf((b - mj) / s) + stats.norm.cdf((-b - mj) / s)
    return total


def clip_bound(problem, bound, K=None, k=None) -> float:
    """Σ_t Σ_j P(|u_t,j| ≥ bound_j) under u = K_t x + k_t (default: the optimum), from scipy's tails."""
    if K is None:
        sol = solvers.solve_lqr(problem)
        K, k = sol.K, sol.k
    K = np.broadcast_to(K, (problem.horizon, problem.m, problem.n))
    k = np.broadcast_to(k, (problem.horizon, problem.m))
    M, C = moments(problem, K, k)
    total = 0.0
    for t in range(problem.horizon):
        mu, sd = K[t] @ M[t] + k[t], np.sqrt(np.maximum(np.diag(K[t] @ C[t] @ K[t].T), 0.0))
        for mj, s, b in zip(mu, sd, np.broadcast_to(bound, mu.shape), strict=True):
            total += float(abs(mj) >= b) if s == 0.0 else stats.norm.sf((b - mj) / s) + stats.norm.cdf((-b - mj) / s)
    return total


def run_vec(env_id: str, policy, n_episodes: int, seed: int, **kwargs):
    """Run ``n_episodes`` in one vector env for one episode each; return (costs, excess sums, terminated)."""
    venv = make_vec(env_id, n_episodes, **kwargs)
    un = venv.unwrapped
    obs, _ = venv.reset(seed=seed)
    N = n_episodes
    cost, excess = np.zeros(N), np.zeros(N)
    alive = np.ones(N, dtype=bool)
    term_any = np.zeros(N, dtype=bool)
    for t in range(un.horizon):
        a = policy(obs, t, un)
        obs, r, term, trunc, info = venv.step(a)
        cost[alive] -= r[alive]
        excess[alive] += info["excess_cost"][alive]
        term_any |= term & alive
        alive &= ~(term | trunc)
        if not alive.any():
            break
    assert not alive.any()
    return cost, excess, term_any, un


def make_vec(env_id: str, num_envs: int, **kwargs: object):
    kw = dict(RL.get(env_id, {}))
    kw.update(kwargs)
    return gym.make_vec(env_id, num_envs=num_envs, **kw)


def lqr_policy(scale: float = 1.0):
    def policy(obs, t, un):
        sol = un.optimal_solution
        return obs[:, : un.problem.n] @ (scale * sol.K[t]).T + sol.k[t]
    return policy


# =========================================================================== units
@pytest.mark.parametrize("env_id", EXACT_IDS)
def test_rl_problem_is_the_rescaled_physical_problem(env_id: str) -> None:
    un = make(env_id).unwrapped
    sc = un.scales
    assert un.units == "rl" and not sc.is_identity
    ref = un.physical_problem.rescaled(sc.state, sc.action, sc.cost)
    for name in ("A", "B", "c", "Q", "P", "R", "gx", "gu", "const", "Qf", "gf", "noise_cov", "x0_mean", "x0_cov"):
        np.testing.assert_allclose(getattr(un.problem, name), getattr(ref, name), rtol=1e-14, atol=0, err_msg=name)
    # gains and J* map back to the physical optimum
    phys = solvers.solve_lqr(un.physical_problem)
    S, D = np.diag(sc.state), np.diag(1.0 / sc.action)
    K_env = un.optimal_solution.K
    np.testing.assert_allclose(K_env, D @ phys.K @ S, rtol=1e-8, atol=1e-10 * np.abs(K_env).max())
    np.testing.assert_allclose(un.optimal_solution.k, phys.k / sc.action, rtol=1e-8, atol=1e-12)
    J_phys = solvers.expected_cost(un.physical_problem, phys)
    np.testing.assert_allclose(un.optimal_cost * sc.cost, J_phys, rtol=1e-9)
    # the physical-units env is the same task with identity scales
    ph = make(env_id, "physical").unwrapped
    assert ph.scales.is_identity and ph.problem is ph.physical_problem
    np.testing.assert_allclose(ph.optimal_cost, J_phys, rtol=1e-12)
    np.testing.assert_allclose(ph.region, un.region * sc.state, rtol=1e-14)  # the same physical region


@pytest.mark.parametrize("env_id", EXACT_IDS)
def test_rl_scale_makes_the_task_order_one(env_id: str) -> None:
    env = make(env_id)
    un = env.unwrapped
    assert 1.0 <= un.optimal_cost <= 100.0 + 1e-9
    assert env.action_space.low.tolist() == [-1.0] * un.problem.m
    assert env.action_space.high.tolist() == [1.0] * un.problem.m
    p, sol = un.problem, un.optimal_solution
    _M, C = moments(p, sol.K, sol.k)
    u_sd = np.array([np.sqrt(np.maximum(np.diag(sol.K[t] @ C[t] @ sol.K[t].T), 0.0)) for t in range(p.horizon)])
    live = u_sd.max(axis=0) > 0  # the broken motor's command is identically 0 under the optimum
    assert live.any()
    # the optimal action's 1σ is ~0.15 of the Box (at t = 0, or where the noise builds it up)
    sd = u_sd.max(axis=0) if env_id == "lqr_gym/Laplacian-v0" else u_sd[0]
    assert np.all((sd[live] >= 0.05) & (sd[live] <= 0.3)), sd
    rng = np.random.default_rng(0)
    for policy in ("optimal", "random"):
        obs, _ = env.reset(seed=1)
        big = [np.abs(obs).max()]
        for t in range(5):
            a = (sol.K[t] @ obs[: p.n] + sol.k[t]) if policy == "optimal" else rng.uniform(-1, 1, p.m)
            obs, r, term, trunc, info = env.step(a.astype(np.float32))
            big.append(np.abs(obs).max())
            # per-step rewards O(1) for the optimum, bounded for a random policy (an exit adds J*_τ(x_τ))
            assert abs(r + info["exit_cost"]) < (10.0 if policy == "optimal" else 1000.0)
            if term or trunc:
                break
        assert max(big) < 10.0, (policy, big)
    assert 0.05 < np.abs(env.reset(seed=2)[0]).max() or env_id == "lqr_gym/LinearTracking-v0"


@pytest.mark.parametrize("units", ["rl", "physical"])
@pytest.mark.parametrize("env_id", EXACT_IDS)
def test_no_overflow_whatever_the_policy(env_id: str, units: str) -> None:
    env = make(env_id, units)
    space = env.observation_space
    rng = np.random.default_rng(3)
    T = env.unwrapped.horizon
    for policy in ("plus_one", "random"):
        obs, _ = env.reset(seed=0)
        for t in range(T):  # noqa: B007 - t is checked after the loop
            hi = env.action_space.high
            a = hi.copy() if policy == "plus_one" else rng.uniform(-1, 1, hi.shape).astype(np.float32) * hi
            obs, r, term, trunc, info = env.step(a)
            assert np.all(np.abs(obs) <= F32) and abs(float(r)) < 1e30 and math.isfinite(info["excess_cost"])
            assert space.contains(obs)
            if term or trunc:
                break
        assert term or trunc
        assert t < T


def test_units_and_scales_arguments() -> None:
    with pytest.raises(InvalidArgumentError) as err:
        gym.make("lqr_gym/LinearPendulum-v0", units="si")
    assert err.value.argument == "units"
    custom = Scales(np.array([0.01, 0.02]), np.array([0.5]), 2.0)
    un = gym.make("lqr_gym/LinearPendulum-v0", scales=custom).unwrapped
    assert un.scales is custom
    np.testing.assert_allclose(un.problem.B, un.physical_problem.rescaled([0.01, 0.02], [0.5], 2.0).B)
    with pytest.raises(InvalidArgumentError) as err:
        gym.make("lqr_gym/LinearPendulum-v0", scales=Scales(np.ones(3), np.ones(1), 1.0))
    assert err.value.argument == "scales"
    with pytest.raises(InvalidArgumentError):
        Scales(np.array([1.0, -1.0]), np.ones(1), 1.0)
    np.testing.assert_allclose(custom.state_to_physical(custom.state_from_physical([3.0, 4.0])), [3.0, 4.0])
    # kwargs change the problem, not the units: a start 5x wider than the default keeps the task's units
    a = gym.make("lqr_gym/LinearPendulum-v0").unwrapped
    with pytest.warns(UserWarning, match="default configuration"):
        b = gym.make("lqr_gym/LinearPendulum-v0", x0_cov=np.diag([1e-4, 1e-4])).unwrapped
    np.testing.assert_array_equal(b.scales.state, a.scales.state)
    assert b.exit_probability_bound > 0.1
    # region= widens the region (b in RL coordinates), and the bound follows it
    c = gym.make("lqr_gym/LinearPendulum-v0", region=13.0).unwrapped
    np.testing.assert_array_equal(c.region, [13.0, 13.0])
    assert c.region_exit_bound < a.region_exit_bound
    with pytest.raises(InvalidArgumentError) as err:
        gym.make("lqr_gym/LinearPendulum-v0", region=-1.0)
    assert err.value.argument == "region"
    with pytest.raises(InvalidArgumentError) as err:
        un.physical_problem.rescaled([1.0, 0.0], [1.0], 1.0)
    assert err.value.argument == "state_scale"


def test_rescaled_keeps_every_policy_cost_up_to_the_cost_scale() -> None:
    """Independent of the envs: any linear policy's value in new units = old value / c at mapped states."""
    p = gym.make("lqr_gym/SmoothPendulum-v0", units="physical").unwrapped.problem
    s, d, c = np.array([0.3, 2.0, 0.7]), np.array([1.7]), 5.0
    q = p.rescaled(s, d, c)
    K = solvers.solve_lqr(p).K * 0.9
    v_old = solvers.evaluate_linear_policy(p, K)
    v_new = solvers.evaluate_linear_policy(q, np.diag(1 / d) @ K @ np.diag(s))
    x_env = np.array([0.4, -1.0, 0.2])
    np.testing.assert_allclose(v_new.value(0, x_env) * c, v_old.value(0, s * x_env), rtol=1e-10)


# =========================================================================== the divergence region
@pytest.mark.parametrize("env_id", EXACT_IDS)
def test_exit_probability_bound_is_recomputed_independently(env_id: str) -> None:
    un = make(env_id).unwrapped
    bound = union_bound(un.problem, un.region)
    assert bound <= 0.5e-9
    np.testing.assert_allclose(un.region_exit_bound, bound, rtol=1e-6, atol=1e-300)
    clip = clip_bound(un.problem, un.action_bound)
    assert clip <= 0.5e-9
    np.testing.assert_allclose(un.clip_probability_bound, clip, rtol=1e-6, atol=1e-300)
    np.testing.assert_allclose(un.exit_probability_bound, bound + clip, rtol=1e-6, atol=1e-300)
    b = un.region_halfwidth
    assert b == nice_ceil(b)
    if b > MIN_REGION:  # minimal up to the rounding: the next smaller nice value is not enough
        e = math.floor(math.log10(b))
        smaller = b - 0.5 * 10.0**e
        assert union_bound(un.problem, un.region * smaller / b) > 0.5e-9
    ob = un.observation_space
    np.testing.assert_array_equal(ob.high[: un.problem.n], un.region)
    assert ob.dtype == np.float64 and np.all(np.isfinite(ob.low))


@pytest.mark.parametrize("env_id", ["lqr_gym/LinearPendulum-v0", "lqr_gym/StochasticPendulum-v0",
                                    "lqr_gym/Laplacian-v0", "lqr_gym/DelayedPendulum-v0"])
def test_the_optimal_closed_loop_never_exits(env_id: str) -> None:
    _cost, excess, term, un = run_vec(env_id, lqr_policy(), 2000, seed=17)
    assert not term.any()
    assert np.all(np.abs(excess) <= 1e-12 * un.optimal_cost * un.horizon)


def test_exit_terminates_with_the_optimal_cost_to_go_and_clipped_observation() -> None:
    env = gym.make("lqr_gym/LinearPendulum-v0")
    un = env.unwrapped
    env.reset(seed=0)
    for t in range(200):  # noqa: B007 - t is checked after the loop
        x = un.state
        obs, r, term, trunc, info = env.step(np.ones(1, dtype=np.float32))
        if term:
            break
    assert term and not trunc and t < 199
    x_exit = un.state
    assert np.any(np.abs(x_exit) > un.region)
    assert env.observation_space.contains(obs)
    np.testing.assert_array_equal(obs, np.clip(x_exit, -un.region, un.region))
    J_tau = float(un.optimal_solution.value(t + 1, x_exit))
    np.testing.assert_allclose(info["exit_cost"], J_tau, rtol=1e-12)
    stage = float(un.problem.stage_cost(t, x, np.ones(1)))
    np.testing.assert_allclose(-r, stage + J_tau, rtol=1e-12)
    with pytest.raises(gym.error.ResetNeeded):
        un.step(np.zeros(1, dtype=np.float32))


# =========================================================================== excess_cost
@pytest.mark.parametrize("env_id", EXACT_IDS)
def test_excess_cost_is_zero_for_the_lqr_agent(env_id: str, assert_zero_excess: Any) -> None:
    env = make(env_id)
    agent = LQRAgent.from_env(env)
    J = env.unwrapped.optimal_cost
    assert_zero_excess(env, agent, 3, J)


DETERMINISTIC = [i for i in EXACT_IDS if i not in ("lqr_gym/StochasticPendulum-v0", "lqr_gym/Laplacian-v0")]


@pytest.mark.parametrize("env_id", DETERMINISTIC)
def test_excess_cost_is_the_exact_gap_of_a_linear_policy(env_id: str) -> None:
    """Deterministic tasks: each episode's sum is J^π(x0) − J*(x0) of the perturbed gain, exactly."""
    venv = make_vec(env_id, 8)
    un = venv.unwrapped
    p, sol = un.problem, un.optimal_solution
    Kp = 1.05 * sol.K
    pol = solvers.evaluate_linear_policy(p, Kp, sol.k)
    obs, _ = venv.reset(seed=5)
    X0 = un.state
    excess = np.zeros(8)
    for t in range(p.horizon):
        obs, _, term, _, info = venv.step(obs[:, : p.n] @ Kp[t].T + sol.k[t])
        assert not term.any() and not info["clipped"].any()
        excess += info["excess_cost"]
    gap = pol.value(0, X0) - sol.value(0, X0)
    assert np.all(gap > 0)
    np.testing.assert_allclose(excess, gap, rtol=1e-9, atol=1e-12 * un.optimal_cost)


@pytest.mark.parametrize("env_id", ["lqr_gym/StochasticPendulum-v0", "lqr_gym/Laplacian-v0"])
def test_excess_cost_is_unbiased_for_a_linear_policy_under_noise(env_id: str) -> None:
    cost, excess, term, un = run_vec(env_id, lqr_policy(1.05), 3000, seed=3)
    assert not term.any()
    p, sol = un.problem, un.optimal_solution
    gap = solvers.expected_cost(p, solvers.evaluate_linear_policy(p, 1.05 * sol.K, sol.k)) - un.optimal_cost
    hw = 1.96 * excess.std(ddof=1) / np.sqrt(len(excess))
    assert abs(excess.mean() - gap) <= hw, (excess.mean(), gap, hw)
    # the estimator's spread is far below the Monte Carlo cost's
    assert excess.std() < 0.2 * cost.std()


@pytest.mark.parametrize("env_id", ["lqr_gym/LinearPendulum-v0", "lqr_gym/StochasticPendulum-v0",
                                    "lqr_gym/AffinePendulum-v0"])
def test_excess_cost_agrees_with_the_monte_carlo_gap_of_a_nonlinear_policy(env_id: str) -> None:
    def policy(obs, t, un):
        u = lqr_policy(1.2)(obs, t, un)
        return np.clip(u + 0.05 * np.tanh(5 * u), -0.3, 0.3)  # saturating and nonlinear

    cost, excess, _, un = run_vec(env_id, policy, 2000, seed=9)
    # paired: cost_i − excess_i has mean J* (performance-difference lemma)
    d = cost - excess
    hw = 1.96 * d.std(ddof=1) / np.sqrt(len(d))
    assert abs(d.mean() - un.optimal_cost) <= hw, (d.mean(), un.optimal_cost, hw)
    assert excess.mean() > 0.01 * un.optimal_cost  # the policy is measurably suboptimal


def test_terminated_episodes_still_give_the_exact_gap() -> None:
    """A policy that exits: on a deterministic task Σ excess = episode cost − J*_0(x0), exactly."""
    env = gym.make("lqr_gym/RandomLQR-v0")
    un = env.unwrapped
    for seed in range(3):
        env.reset(seed=seed)
        x0 = un.state
        total, exc = 0.0, 0.0
        while True:
            _obs, r, term, trunc, info = env.step(np.ones(un.problem.m, dtype=np.float32))
            total -= float(r)
            exc += info["excess_cost"]
            if term or trunc:
                break
        assert term
        np.testing.assert_allclose(exc, total - float(un.optimal_solution.value(0, x0)), rtol=1e-9)


@st.composite
def stabilisable_systems(draw):
    n = draw(st.integers(1, 3))
    m = draw(st.integers(1, 2))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A *= draw(st.floats(0.5, 1.3)) / max(np.abs(np.linalg.eigvals(A)).max(), 1e-3)
    B = rng.standard_normal((n, m))
    M = rng.standard_normal((n, n))
    return A, B, M @ M.T + 0.1 * np.eye(n), np.eye(m) * draw(st.floats(0.1, 10.0)), seed


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stabilisable_systems(), st.floats(0.5, 1.5))
def test_excess_cost_on_random_systems(system, gain_scale) -> None:
    A, B, Q, R, seed = system
    env = gym.make("lqr_gym/LinearQuadratic-v0", A=A, B=B, Q=Q, R=R, horizon=30, units="rl")
    un = env.unwrapped
    p, sol = un.problem, un.optimal_solution
    _, _ = env.reset(seed=seed)
    x0 = un.state
    Kp = gain_scale * sol.K
    total, exc, exited, clipped = 0.0, 0.0, False, False
    for t in range(p.horizon):
        u = Kp[t] @ un.state + sol.k[t]
        _obs, r, term, _trunc, info = env.step(u)
        total -= float(r)
        exc += info["excess_cost"]
        clipped |= info["clipped"]
        if term:
            exited = True
            break
    J0 = float(sol.value(0, x0))
    scale = max(abs(J0), abs(total), 1e-3)
    np.testing.assert_allclose(exc, total - J0, rtol=1e-8, atol=1e-10 * scale)  # telescoping, any policy
    if not exited and not clipped:
        gap = float(solvers.evaluate_linear_policy(p, Kp, sol.k).value(0, x0)) - J0
        np.testing.assert_allclose(exc, gap, rtol=1e-8, atol=1e-10 * scale)


# =========================================================================== the task's units
TASK_IDS = [i for i in EXACT_IDS if i != "lqr_gym/LinearQuadratic-v0"]  # the user-system env has no defaults


def _configs(env_id: str) -> list[dict[str, object]]:
    """horizon 20 / 200 / 500 and, where the task takes one, a 4x narrower initial covariance."""
    cfgs: list[dict[str, object]] = [{"horizon": 20}, {"horizon": 200}, {"horizon": 500}]
    if "x0_cov" in inspect.signature(type(gym.make(env_id).unwrapped).__init__).parameters:
        cfgs.append({"x0_cov": 0.25 * gym.make(env_id, units="physical").unwrapped.physical_problem.x0_cov})
    return cfgs


@pytest.mark.filterwarnings("ignore:.*default configuration")  # horizon 500 may exceed the 1e-9 bound (it warns)
@pytest.mark.parametrize("env_id", TASK_IDS)
def test_a_task_has_the_same_units_and_boxes_whatever_its_kwargs(env_id: str) -> None:
    ref = gym.make(env_id)
    un = ref.unwrapped
    for kw in _configs(env_id):
        env = gym.make(env_id, **kw)
        other = env.unwrapped
        for name in ("low", "high"):
            np.testing.assert_array_equal(getattr(env.observation_space, name), getattr(ref.observation_space, name))
            np.testing.assert_array_equal(getattr(env.action_space, name), getattr(ref.action_space, name))
        assert env.observation_space == ref.observation_space and env.action_space == ref.action_space
        np.testing.assert_array_equal(other.scales.state, un.scales.state)
        np.testing.assert_array_equal(other.scales.action, un.scales.action)
        assert other.scales.cost == un.scales.cost and other.region_halfwidth == un.region_halfwidth
        # ... and the bound is the one of the env's own configuration, recomputed here
        np.testing.assert_allclose(
            other.exit_probability_bound,
            union_bound(other.problem, other.region) + clip_bound(other.problem, other.action_bound),
            rtol=1e-6, atol=1e-300,
        )
    # the region is the nice number itself in RL units (no physical round trip)
    np.testing.assert_array_equal(un.region, np.full(un.problem.n, un.region_halfwidth))
    assert un.region_halfwidth == nice_ceil(un.region_halfwidth)
    # the vector env has the same spaces
    venv = gym.make_vec(env_id, num_envs=2, horizon=20)
    assert venv.single_observation_space == ref.observation_space
    np.testing.assert_array_equal(venv.unwrapped.scales.state, un.scales.state)


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_the_default_configuration_meets_the_bound_and_does_not_warn(env_id: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        un = gym.make(env_id).unwrapped
    assert un.exit_probability_bound <= 1e-9


@pytest.mark.parametrize(("env_id", "kwargs"), [
    ("lqr_gym/Laplacian-v0", {"horizon": 5000}),
    ("lqr_gym/StochasticPendulum-v0", {"x0_cov": np.diag([4e-4, 4e-4])}),
])
def test_a_configuration_that_breaks_the_bound_warns(env_id: str, kwargs: dict[str, object]) -> None:
    with pytest.warns(UserWarning, match=r"scales=Scales\(\.\.\.\) or region=b, or use units='physical'"):
        env = gym.make(env_id, **kwargs)
    un = env.unwrapped
    independent = union_bound(un.problem, un.region) + clip_bound(un.problem, un.action_bound)
    assert independent > 1e-9
    np.testing.assert_allclose(un.exit_probability_bound, independent, rtol=1e-6)
    # physical units: the same region and exit bound; the action Box is the task's own there, so only an
    # exit bound above 1e-9 warns
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ph = gym.make(env_id, units="physical", **kwargs).unwrapped
    np.testing.assert_allclose(ph.region, un.region * un.scales.state, rtol=1e-15)
    np.testing.assert_allclose(ph.region_exit_bound, un.region_exit_bound, rtol=1e-12)
    warned = any("default configuration" in str(w.message) for w in caught)
    assert warned == (ph.region_exit_bound > 1e-9)


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_the_stationary_lqr_policy_fits_the_units_too(env_id: str) -> None:
    """The DARE policy is the classic baseline: it must not clip or exit routinely at the default config."""
    un = gym.make(env_id).unwrapped
    p = un.problem
    if not p.time_invariant or "BrokenMotor" in env_id:
        return  # no stationary policy (time-varying, or not stabilisable)
    st = solvers.stationary_lqr(p)
    K = np.broadcast_to(st.K, (p.horizon, p.m, p.n))
    k = np.broadcast_to(st.k, (p.horizon, p.m))
    assert clip_bound(p, un.action_bound, K, k) <= 0.5e-9
    M, C = moments(p, K, k)
    total = 0.0
    for mu, S in zip(M, C, strict=True):
        sd = np.sqrt(np.maximum(np.diag(S), 0.0))
        with np.errstate(divide="ignore"):  # sd = 0 (the stored command at t = 0): ±inf, tails 0 or 1 exactly
            total += float(np.sum(stats.norm.sf((un.region - mu) / sd) + stats.norm.cdf((-un.region - mu) / sd)))
    assert total <= 0.5e-9


def test_a_model_trained_on_short_episodes_loads_for_the_task(tmp_path) -> None:
    """rl-zoo3's curriculum: train on horizon=20, evaluate on the 200-step task (same spaces)."""
    from stable_baselines3 import PPO

    from lqr_gym.rl.sb3_io import load_sb3_model

    task = "lqr_gym/LinearPendulum-v0"
    model = PPO("MlpPolicy", gym.make(task, horizon=20), n_steps=16, batch_size=16, device="cpu", seed=0)
    path = tmp_path / "ppo.zip"
    model.save(path)  # trained 0 steps
    env = gym.make(task)
    safe = load_sb3_model(path, env=env)  # our safe loader compares the saved spaces with the env's
    sb3 = PPO.load(path, env=env, device="cpu")  # SB3's own check of the spaces
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(safe.predict(obs, deterministic=True)[0], sb3.predict(obs, deterministic=True)[0])
