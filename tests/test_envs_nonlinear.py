"""The four nonlinear envs: API conformance, seeding, reward = −cost, truncation, the benchmark defaults,
clipping, refusals, rendering and pickling."""

from __future__ import annotations

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import lqr_gym  # noqa: F401 - registers the envs
from lqr_gym.costs import Cost, QuadraticCost
from lqr_gym.dynamics import CartPoleModel, DynamicsModel, PendulumModel, wrap_angle
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.problems import LQProblem
from lqr_gym.solvers import solve_lqr

IDS = ["PendulumBalance-v0", "PendulumSwingUp-v0", "CartPoleBalance-v0", "CartPoleSwingUp-v0"]
#: the one warning both checkers give for any action space that is not [-1, 1]: the envs use physical
#: units on purpose (DESIGN.md), so this recommendation is expected and nothing else is allowed
NORMALISED_ACTION = ("symmetric and normalized",)


def make(name: str, **kwargs):
    return gym.make(f"lqr_gym/{name}", **kwargs)


def only_expected(record: list[warnings.WarningMessage]) -> list[str]:
    return [str(w.message) for w in record if not any(s in str(w.message) for s in NORMALISED_ACTION)]


# ---------------------------------------------------------------------- conformance
@pytest.mark.parametrize("name", IDS)
def test_gymnasium_env_checker(name):
    from gymnasium.utils.env_checker import check_env

    env = make(name)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=False)
    assert only_expected(record) == []
    env.close()


@pytest.mark.parametrize("name", IDS)
@pytest.mark.parametrize("observe_time", [False, True])
def test_sb3_env_checker(name, observe_time):
    from stable_baselines3.common.env_checker import check_env

    env = make(name, observe_time=observe_time)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        check_env(env.unwrapped, warn=True)
    assert only_expected(record) == []


@pytest.mark.parametrize("name", IDS)
def test_unwrapped_exposes_the_task(name):
    env = make(name)
    u = env.unwrapped
    obs, _ = env.reset(seed=1)
    assert isinstance(u.model, DynamicsModel) and isinstance(u.cost, Cost)
    assert u.state.dtype == np.float64 and u.state.shape == (u.model.n,)
    assert_array_equal(obs, u.state)
    assert u.t == 0 and isinstance(u.horizon, int)
    assert u.x0_mean.shape == (u.model.n,) and u.action_bound > 0
    assert env.action_space.dtype == np.float32
    assert_array_equal(env.action_space.high, [u.action_bound])
    assert_array_equal(env.action_space.low, [-u.action_bound])
    assert u.metadata["render_fps"] == round(1 / u.model.dt)
    # no registry TimeLimit: the env truncates itself
    assert env.spec.max_episode_steps is None
    w = env
    while isinstance(w, gym.Wrapper):
        assert not isinstance(w, gym.wrappers.TimeLimit)
        w = w.env


# ---------------------------------------------------------------------- reset
@pytest.mark.parametrize("name", IDS)
def test_seeding_is_reproducible_and_uses_np_random(name):
    env = make(name)
    a, _ = env.reset(seed=7)
    acts = [env.action_space.sample() for _ in range(5)]
    traj_a = [env.step(x)[0] for x in acts]
    b, _ = env.reset(seed=7)
    traj_b = [env.step(x)[0] for x in acts]
    assert_array_equal(a, b)
    assert_array_equal(np.array(traj_a), np.array(traj_b))
    c, _ = env.reset(seed=8)
    assert not np.array_equal(a, c)
    # the draw is x0_mean + a Gaussian of the documented size
    u = env.unwrapped
    draws = np.array([env.reset(seed=s)[0] for s in range(400)])
    dev = draws - u.x0_mean
    for i in range(u.model.n):
        if i in u.angle_indices:
            dev[:, i] = wrap_angle(dev[:, i])
    std = np.sqrt(np.diag(u.x0_cov))
    assert_allclose(dev.std(axis=0), std, rtol=0.15)
    assert np.all(np.abs(dev.mean(axis=0)) < 4 * std / math.sqrt(400))


@pytest.mark.parametrize("name", IDS)
def test_options_x0_sets_the_state_exactly(name):
    env = make(name)
    n = env.unwrapped.model.n
    x0 = np.linspace(0.1, 0.4, n)
    obs, _ = env.reset(seed=3, options={"x0": x0})
    assert_array_equal(obs, x0)
    assert_array_equal(env.unwrapped.state, x0)
    # angles are wrapped to (−π, π]
    big = x0.copy()
    idx = env.unwrapped.angle_indices[0]
    big[idx] = 2 * np.pi + 0.25
    obs, _ = env.reset(options={"x0": big})
    assert_allclose(obs[idx], 0.25, atol=1e-12)
    with pytest.raises(InvalidArgumentError, match=r"options\['x0'\]"):
        env.reset(options={"x0": np.zeros(n + 1)})
    with pytest.raises(InvalidArgumentError, match=r"options\['x0'\]"):
        env.reset(options={"x0": np.full(n, np.nan)})


# ---------------------------------------------------------------------- step: reward, truncation, clipping
def hand_cost(name: str, x: np.ndarray, u: float) -> float:
    """The documented stage costs, written out by hand (independent of QuadraticCost)."""
    if name.startswith("Pendulum"):
        th = (x[0] + np.pi) % (2 * np.pi) - np.pi
        return th**2 + 0.1 * x[1] ** 2 + 0.01 * u**2
    th = (x[2] + np.pi) % (2 * np.pi) - np.pi
    return 0.01 * x[1] ** 2 + th**2 + 0.1 * x[3] ** 2 + 0.01 * u**2


def hand_terminal(name: str, x: np.ndarray) -> float:
    if name.startswith("Pendulum"):
        th = (x[0] + np.pi) % (2 * np.pi) - np.pi
        return 100 * th**2 + 10 * x[1] ** 2
    th = (x[2] + np.pi) % (2 * np.pi) - np.pi
    return 10 * x[1] ** 2 + 100 * th**2 + 10 * x[3] ** 2


@pytest.mark.parametrize("name", IDS)
def test_reward_is_minus_the_documented_cost_and_truncation(name):
    T = 12
    env = make(name, horizon=T)
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    x = obs.copy()
    x0 = obs.copy()
    actions = []
    total = 0.0
    for t in range(T):
        a = rng.uniform(-1, 1, size=1).astype(np.float32) * np.float32(u.action_bound)
        actions.append(a.astype(np.float64))
        obs, r, term, trunc, info = env.step(a)
        want = hand_cost(name, x, float(a[0]))
        x = u.model.step(x, a.astype(np.float64))
        term_cost = hand_terminal(name, x) if t == T - 1 else 0.0
        assert_allclose(r, -(want + term_cost), rtol=1e-12, atol=1e-12)
        assert_allclose(info["stage_cost"], want, rtol=1e-12, atol=1e-12)
        assert_allclose(info["terminal_cost"], term_cost, rtol=1e-12, atol=1e-12)
        assert info["cost"] == info["stage_cost"] + info["terminal_cost"] == -r
        assert not term and trunc == (t == T - 1) and info["t"] == t + 1 == u.t
        # internal state = model step, angles wrapped
        xw = x.copy()
        xw[list(u.angle_indices)] = wrap_angle(xw[list(u.angle_indices)])
        assert_allclose(obs, xw, rtol=1e-12, atol=1e-12)
        total += r
    U = np.array(actions)
    assert_allclose(total, -u.cost.total(u.model.rollout(x0, U), U), rtol=1e-12)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(1, dtype=np.float32))
    env.reset()
    assert u.t == 0


def test_swingup_defaults_are_the_design_benchmark():
    env = make("PendulumSwingUp-v0")
    u = env.unwrapped
    m = u.model
    assert isinstance(m, PendulumModel)
    assert (m.g, m.l, m.m, m.dt, m.friction) == (10.0, 1.0, 1.0, 0.05, 0.0)
    assert u.horizon == 100 and u.action_bound == 3.0
    assert_array_equal(u.x0_mean, [np.pi, 0.0])
    assert_allclose(u.x0_cov, 0.01**2 * np.eye(2))
    c = u.cost
    assert isinstance(c, QuadraticCost)
    assert_array_equal(c.Q, np.diag([1.0, 0.1]))
    assert_array_equal(c.R, [[0.01]])
    assert_array_equal(c.Qf, np.diag([100.0, 10.0]))
    assert c.wrap == (0,)
    # hand-computed episode: hanging at rest with zero torque stays put (sin π ≈ 1e-16), so each of the
    # 100 stage costs is π² and the terminal cost 100 π²: return −200 π²
    env.reset(options={"x0": [np.pi, 0.0]})
    rewards = []
    for _ in range(100):
        _, r, _, trunc, info = env.step(np.zeros(1, dtype=np.float32))
        rewards.append(r)
    assert trunc
    assert_allclose(info["terminal_cost"], 100 * np.pi**2, rtol=1e-9)
    assert_allclose(sum(rewards), -200 * np.pi**2, rtol=1e-9)


@pytest.mark.parametrize("name", ["PendulumSwingUp-v0", "CartPoleSwingUp-v0"])
def test_actions_are_clipped_and_counted(name):
    env = make(name)
    u = env.unwrapped
    env.reset(seed=0)
    x = u.state.copy()
    _, _, _, _, info = env.step(np.array([100.0]))
    assert info["clipped"] and info["n_clipped"] == 1
    want = u.model.step(x, [u.action_bound])
    want[list(u.angle_indices)] = wrap_angle(want[list(u.angle_indices)])
    assert_allclose(u.state, want, rtol=1e-14)
    assert_allclose(info["stage_cost"], float(u.cost.stage(x, [u.action_bound])), rtol=1e-14)
    _, _, _, _, info = env.step(np.array([0.5 * u.action_bound], dtype=np.float32))
    assert not info["clipped"] and info["n_clipped"] == 1
    _, _, _, _, info = env.step(np.array([-np.inf]))
    assert info["clipped"] and info["n_clipped"] == 2
    env.reset()
    _, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
    assert info["n_clipped"] == 0


@pytest.mark.parametrize("name", IDS)
def test_bad_actions_are_refused(name):
    env = make(name)
    env.reset(seed=0)
    with pytest.raises(InvalidArgumentError, match=r"^action:.*NaN"):
        env.step(np.array([np.nan], dtype=np.float32))
    with pytest.raises(InvalidArgumentError, match=r"^action:"):
        env.step(np.zeros(2))
    assert env.unwrapped.t == 0  # nothing happened


def test_bad_kwargs_are_refused():
    with pytest.raises(InvalidArgumentError, match="horizon"):
        make("PendulumSwingUp-v0", horizon=0)
    with pytest.raises(InvalidArgumentError, match="action_bound"):
        make("CartPoleBalance-v0", action_bound=-1.0)
    from lqr_gym.envs.pendulum_balance import PendulumBalanceEnv

    with pytest.raises(InvalidArgumentError, match="render_mode"):
        PendulumBalanceEnv(render_mode="ascii")
    with pytest.raises(InvalidArgumentError, match=r"^l:"):
        make("PendulumBalance-v0", l=0.0)


@pytest.mark.parametrize("name", IDS)
def test_observe_time(name):
    env = make(name, observe_time=True, horizon=5)
    obs, _ = env.reset(seed=0)
    n = env.unwrapped.model.n
    assert obs.shape == (n + 1,) and obs[-1] == 0.0
    for t in range(5):
        obs, *_ = env.step(np.zeros(1, dtype=np.float32))
        assert obs[-1] == (t + 1) / 5 and obs in env.observation_space
        assert_array_equal(obs[:n], env.unwrapped.state)


# ---------------------------------------------------------------------- the balance tasks' bounds
@pytest.mark.parametrize("name", ["PendulumBalance-v0", "CartPoleBalance-v0"])
def test_lqr_of_the_linearisation_balances_without_saturating(name):
    env = make(name)
    u = env.unwrapped
    m, c = u.model, u.cost
    A, B = m.jacobians(np.zeros(m.n), np.zeros(m.k))
    problem = LQProblem.create(A, B, c.Q, c.R, horizon=u.horizon, Qf=c.Qf)
    sol = solve_lqr(problem)
    worst = 0.0
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        for t in range(u.horizon):
            a = sol.K[t] @ obs + sol.k[t]
            worst = max(worst, float(np.abs(a).max()))
            obs, _, _, trunc, info = env.step(a.astype(np.float32))
            assert not info["clipped"]
        # upright and at rest; the cart position is not penalised (Q[0, 0] = 0) and may drift
        cared = np.diag(c.Q) > 0
        assert trunc and np.abs(obs[cared]).max() < 0.05
    assert worst < 0.5 * u.action_bound


# ---------------------------------------------------------------------- rendering and pickling
@pytest.mark.parametrize("name", IDS)
def test_render_rgb_array(name):
    pytest.importorskip("pygame")
    env = make(name, render_mode="rgb_array")
    env.reset(seed=0)
    f0 = env.render()
    for _ in range(5):
        env.step(np.array([env.unwrapped.action_bound], dtype=np.float32))
    f1 = env.render()
    w, h = env.unwrapped.frame_size
    assert f0.shape == (h, w, 3) and f0.dtype == np.uint8
    assert (f0 != 255).any(axis=2).mean() > 0.01  # something is drawn (rod/cart), not a blank frame
    assert len(np.unique(f0.reshape(-1, 3), axis=0)) > 3
    assert not np.array_equal(f0, f1)
    env.close()
    env.close()


def test_render_human_and_without_mode():
    pytest.importorskip("pygame")
    env = make("CartPoleSwingUp-v0", render_mode="human")
    env.reset(seed=0)
    assert env.render() is None
    env.step(np.zeros(1, dtype=np.float32))
    env.close()
    quiet = make("PendulumBalance-v0").unwrapped
    with pytest.warns(UserWarning, match="render mode"):
        assert quiet.render() is None


@pytest.mark.parametrize("name", IDS)
def test_pickle_round_trip(name):
    env = make(name, render_mode="rgb_array").unwrapped
    env.reset(seed=4)
    env.step(np.ones(1, dtype=np.float32))
    if name == "PendulumSwingUp-v0":
        pytest.importorskip("pygame")
        env.render()  # a live renderer must not break pickling
    clone = pickle.loads(pickle.dumps(env))
    assert_array_equal(clone.state, env.state)
    assert clone.t == env.t
    a = np.array([0.3], dtype=np.float32)
    assert_array_equal(clone.step(a)[0], env.step(a)[0])
    assert isinstance(clone.model, (PendulumModel, CartPoleModel))


def test_missing_pygame_gives_a_clear_error(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "pygame", None)  # makes `import pygame` fail
    env = make("PendulumBalance-v0", render_mode="rgb_array")
    env.reset(seed=0)
    with pytest.raises(gym.error.DependencyNotInstalled, match=r"lqr_gym\[render\]"):
        env.render()


def test_closing_one_renderer_leaves_the_others_working():
    pytest.importorskip("pygame")
    a = make("PendulumSwingUp-v0", render_mode="rgb_array")
    b = make("CartPoleBalance-v0", render_mode="rgb_array")
    a.reset(seed=0)
    b.reset(seed=0)
    a.render()
    b.render()
    a.close()
    assert b.render().shape == (400, 600, 3)
    a.reset(seed=0)
    assert a.render().shape == (500, 500, 3)  # and a closed env renders again after reset
    a.close()
    b.close()
