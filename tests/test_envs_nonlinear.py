"""The nonlinear envs: API conformance, seeding, reward = −cost, truncation, the benchmark defaults,
clipping, (cos θ, sin θ) observations and their bounds, the step/reset contract of the linear envs,
refusals, rendering and pickling."""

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
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.problems import LQProblem
from lqr_gym.solvers import solve_lqr

IDS = ["PendulumBalance-v0", "PendulumSwingUp-v0", "CartPoleBalance-v0", "CartPoleSwingUp-v0"]
ALL_IDS = [*IDS, "PendulumTracking-v0"]  # the tracking pendulum has its own class, with the same contracts
#: the one warning both checkers give for any action space that is not [-1, 1]: the envs use physical
#: units on purpose (DESIGN.md), so this recommendation is expected and nothing else is allowed
NORMALISED_ACTION = ("symmetric and normalized",)


def make(name: str, **kwargs):
    return gym.make(f"lqr_gym/{name}", **kwargs)


def only_expected(record: list[warnings.WarningMessage]) -> list[str]:
    return [str(w.message) for w in record if not any(s in str(w.message) for s in NORMALISED_ACTION)]


def trig(name: str, x: np.ndarray) -> np.ndarray:
    """The documented observation of a state, written out by hand (independent of AngleObservation)."""
    x = np.asarray(x, dtype=float)
    if name.startswith("Pendulum"):
        return np.array([math.cos(x[0]), math.sin(x[0]), x[1]])
    return np.array([x[0], x[1], math.cos(x[2]), math.sin(x[2]), x[3]])


# ---------------------------------------------------------------------- conformance
@pytest.mark.parametrize("name", ALL_IDS)
def test_gymnasium_env_checker(name):
    from gymnasium.utils.env_checker import check_env

    env = make(name)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=False)
    assert only_expected(record) == []
    env.close()


@pytest.mark.parametrize("name", ALL_IDS)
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
    assert_allclose(obs, trig(name, u.state), rtol=0, atol=1e-15)  # [cos θ, sin θ, ...]: Pendulum-v1's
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
    draws = []
    for s in range(400):
        env.reset(seed=s)
        draws.append(u.state.copy())
    draws = np.array(draws)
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
    assert_array_equal(env.unwrapped.state, x0)
    assert_allclose(obs, trig(name, x0), rtol=0, atol=1e-15)
    # angles are wrapped to (−π, π] in the state
    big = x0.copy()
    idx = env.unwrapped.angle_indices[0]
    big[idx] = 2 * np.pi + 0.25
    env.reset(options={"x0": big})
    assert_allclose(env.unwrapped.state[idx], 0.25, atol=1e-12)
    with pytest.raises(InvalidArgumentError, match=r"^x0"):
        env.reset(options={"x0": np.zeros(n + 1)})
    with pytest.raises(InvalidArgumentError, match=r"^x0"):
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
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    x = u.state.copy()
    x0 = u.state.copy()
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
        # info["t"] is the index of the stage just paid (as in the linear envs); u.t the next one
        assert not term and trunc == (t == T - 1) and info["t"] == t and u.t == t + 1
        # internal state = model step, angles wrapped; the observation is its (cos, sin) form
        xw = x.copy()
        xw[list(u.angle_indices)] = wrap_angle(xw[list(u.angle_indices)])
        assert_allclose(u.state, xw, rtol=1e-12, atol=1e-12)
        assert_allclose(obs, trig(name, xw), rtol=1e-12, atol=1e-12)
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
    model = u.model
    assert isinstance(model, PendulumModel)
    assert (model.g, model.l, model.mass, model.dt, model.friction) == (10.0, 1.0, 1.0, 0.05, 0.0)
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
    _, _, _, _, info = env.step(np.array([-1e6]))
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


# ---------------------------------------------------------------------- the linear envs' step/reset contract
BAD_ACTIONS = [
    (np.array([1.0 + 2.0j]), "complex"),
    ("1.0", "str"),
    (np.array(["1.0"]), "dtype"),
    (np.array([np.inf]), "NaN or inf"),
    (np.array([-np.inf], dtype=np.float32), "NaN or inf"),
    (np.array([np.nan]), "NaN or inf"),
    ([None], "dtype object"),
    (np.zeros(2), "shape"),
    (np.zeros((1, 1)), "shape"),
]


@pytest.mark.parametrize("name", ALL_IDS)
@pytest.mark.parametrize(("action", "why"), BAD_ACTIONS, ids=[w for _, w in BAD_ACTIONS])
def test_invalid_actions_are_refused_like_the_linear_envs(name, action, why):
    from lqr_gym.envs.linear_pendulum import LinearPendulumEnv

    env = make(name).unwrapped
    env.reset(seed=0)
    state, t = env.state.copy(), env.t
    with pytest.raises((InvalidArgumentError, ArgumentTypeError), match=r"^action:") as got:
        env.step(action)
    assert_array_equal(env.state, state)  # nothing happened
    assert env.t == t
    # the linear envs refuse exactly the same actions, with the same error class
    linear = LinearPendulumEnv()
    linear.reset(seed=0)
    with pytest.raises(type(got.value), match=r"^action:"):
        linear.step(action)
    # and the env still works
    env.step(np.zeros(1, dtype=np.float32))


@pytest.mark.parametrize("name", ALL_IDS)
def test_step_before_reset_and_after_the_end_needs_reset(name):
    cls = gym.spec(f"lqr_gym/{name}").entry_point
    assert isinstance(cls, str)
    module, attr = cls.split(":")
    import importlib

    raw = getattr(importlib.import_module(module), attr)(horizon=3) if name != "PendulumTracking-v0" else \
        getattr(importlib.import_module(module), attr)(hold_steps=0)
    with pytest.raises(gym.error.ResetNeeded):
        raw.step(np.zeros(1, dtype=np.float32))
    obs, info = raw.reset(seed=0)
    assert info == {}  # the linear envs' reset info
    assert obs in raw.observation_space
    for t in range(raw.horizon):
        _, _, term, trunc, info = raw.step(np.zeros(1, dtype=np.float32))
        assert info["t"] == t  # the stage just paid
        assert set(info) >= {"t", "stage_cost", "terminal_cost", "cost", "clipped", "n_clipped"}
    assert trunc and not term
    with pytest.raises(gym.error.ResetNeeded):
        raw.step(np.zeros(1, dtype=np.float32))


@pytest.mark.parametrize("name", ALL_IDS)
def test_unknown_reset_options_are_refused(name):
    env = make(name)
    with pytest.raises(InvalidArgumentError, match=r"^options:.*x0_mean"):
        env.reset(seed=0, options={"x0_mean": [0.0, 0.0]})
    with pytest.raises(InvalidArgumentError, match=r"^options:"):
        env.reset(options={"x0": None, "seed": 3})
    obs, info = env.reset(seed=0, options={})  # empty and None options are fine
    assert info == {} and obs in env.observation_space
    assert env.reset(options=None)[1] == {}


def test_linear_env_contract_reference():
    """The contract above is the linear envs' (read from LinearQuadraticEnv, not assumed)."""
    from lqr_gym.envs.linear_pendulum import LinearPendulumEnv

    lin = LinearPendulumEnv()
    with pytest.raises(gym.error.ResetNeeded):
        lin.step(np.zeros(1))
    with pytest.raises(InvalidArgumentError, match=r"^options:"):
        lin.reset(options={"bogus": 1})
    _, info = lin.reset(seed=0)
    assert info == {}
    assert lin.step(np.zeros(1))[4]["t"] == 0


# ---------------------------------------------------------------------- observation bounds, whatever the policy
@pytest.mark.parametrize("name", ALL_IDS)
def test_observations_and_rewards_stay_bounded_under_any_policy(name):
    """Energy-pumping and random bang-bang torques for whole episodes: every observation in its Box, every reward
    finite in float32; the pendulums clamp θ̇ (Pendulum-v1), the cart-poles end the episode (CartPole)."""
    env = make(name).unwrapped
    f32 = float(np.finfo(np.float32).max)
    rng = np.random.default_rng(0)
    seen_limit = False
    for episode in range(4):
        obs, _ = env.reset(seed=episode)
        b = float(np.max(env.action_space.high))
        done = False
        t = 0
        while not done:
            speed = env.state[-1]  # θ̇ (pendulums) / θ̇ of the pole (cart-poles)
            # energy pumping (u = b·sign θ̇, defeats the weak swing-up motor) or random bang-bang
            a = b * (1.0 if speed >= 0 else -1.0) if episode % 2 == 0 else b * rng.choice([-1.0, 1.0])
            obs, r, term, trunc, _ = env.step(np.array([a], dtype=np.float32))
            assert obs in env.observation_space, (t, obs)
            assert math.isfinite(r) and abs(r) < f32
            done = term or trunc
            t += 1
            if name.startswith("Pendulum"):
                seen_limit |= bool(abs(env.state[1]) == env.observation_space.high[2])
                assert not term
            elif term:
                seen_limit = True
    assert seen_limit  # the bound is reached (and kept) by these policies
    assert np.all(np.isfinite(env.observation_space.low)) and np.all(np.isfinite(env.observation_space.high))


@pytest.mark.parametrize("name", ["PendulumBalance-v0", "PendulumSwingUp-v0", "PendulumTracking-v0"])
def test_pendulum_speed_is_clamped_like_pendulum_v1(name):
    env = make(name).unwrapped
    assert_array_equal(env.observation_space.high[:3], [1.0, 1.0, 8.0])
    assert_array_equal(env.observation_space.low[:3], [-1.0, -1.0, -8.0])
    x = np.array([0.5, 7.99])
    env.reset(options={"x0": x})
    env.step(np.array([np.max(env.action_space.high)], dtype=np.float32))
    assert env.state[1] == 8.0  # the model alone would exceed it
    with pytest.raises(InvalidArgumentError, match="x0"):
        env.reset(options={"x0": [0.0, 8.5]})
    custom = make(name, max_speed=20.0).unwrapped
    assert custom.observation_space.high[2] == 20.0


@pytest.mark.parametrize("name", ["CartPoleBalance-v0", "CartPoleSwingUp-v0"])
def test_cartpole_leaving_the_limits_terminates_with_the_documented_penalty(name):
    env = make(name).unwrapped
    T, F = env.horizon, env.action_bound
    assert_array_equal(env.observation_space.high, [20.0, 10.0, 1.0, 1.0, 25.0])
    # hand-computed bounds of the documented weights at the limits (v = 10, ω = 25, F = action bound)
    cbar = 0.01 * 10**2 + np.pi**2 + 0.1 * 25**2 + 0.01 * F**2
    cbar_f = 10 * 10**2 + 100 * np.pi**2 + 10 * 25**2
    x0 = np.array([19.99, 9.99, 0.0, 0.0])
    env.reset(options={"x0": x0})
    stage = hand_cost(name, x0, F)
    _, r, term, trunc, info = env.step(np.array([F], dtype=np.float32))
    assert term and not trunc
    assert_allclose(info["stage_cost"], stage, rtol=1e-12)
    assert_allclose(info["terminal_cost"], (T - 1) * cbar + cbar_f, rtol=1e-12)
    assert_allclose(-r, stage + (T - 1) * cbar + cbar_f, rtol=1e-12)
    assert env.state[0] > 20.0  # the true state; the observation is clamped into the Box
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(1, dtype=np.float32))
    # the penalty bounds what any policy staying inside could still pay: leaving never pays
    for t in (0, T // 2, T - 1):
        assert env.exit_penalty(t) == pytest.approx((T - 1 - t) * cbar + cbar_f, rel=1e-12)
    with pytest.raises(InvalidArgumentError, match=r"^x0"):
        env.reset(options={"x0": [25.0, 0.0, 0.0, 0.0]})
    wide = make(name, x_limit=50.0, v_limit=30.0, omega_limit=40.0).unwrapped
    assert_array_equal(wide.observation_space.high, [50.0, 30.0, 1.0, 1.0, 40.0])
    with pytest.raises(InvalidArgumentError, match="v_limit"):
        make(name, v_limit=0.0)


@pytest.mark.parametrize("name", ["CartPoleBalance-v0", "CartPoleSwingUp-v0"])
def test_the_ilqr_plan_stays_well_inside_the_cartpole_limits(name):
    from lqr_gym.agents.ilqr import ILQRAgent

    env = make(name)
    agent = ILQRAgent.from_env(env)
    X = agent.plan.X
    high = env.unwrapped.state_bound
    plain = [0, 1, 3]
    assert np.all(np.abs(X[:, plain]) < 0.5 * high[plain])


# ---------------------------------------------------------------------- the observation map
def test_angle_observation_round_trip_jacobians_and_json():
    from lqr_gym.observations import AngleObservation

    rng = np.random.default_rng(0)
    obs_map = AngleObservation(4, (2,))
    assert obs_map.obs_dim == 5 and not obs_map.is_identity
    X = rng.uniform(-10, 10, size=(7, 3, 4))
    X[..., 2] = wrap_angle(X[..., 2])
    Z = obs_map.observation_from_state(X)
    assert Z.shape == (7, 3, 5)
    assert_allclose(Z[..., [0, 1, 4]], X[..., [0, 1, 3]], rtol=0, atol=0)
    assert_allclose(Z[..., 2], np.cos(X[..., 2]))
    assert_allclose(Z[..., 3], np.sin(X[..., 2]))
    assert_allclose(obs_map.state_from_observation(Z), X, rtol=0, atol=1e-12)
    # only the direction of (cos, sin) matters; −π maps to π (the house's (−π, π])
    assert obs_map.state_from_observation(3.0 * Z[0, 0])[2] == pytest.approx(X[0, 0, 2])
    assert AngleObservation(2, (0,)).state_from_observation([-1.0, -0.0, 0.0])[0] == np.pi
    # Jacobians against central differences; E D = I
    x = X[0, 0]
    h = 1e-6
    D_fd = np.stack([(obs_map.observation_from_state(x + h * e) - obs_map.observation_from_state(x - h * e)) / (2 * h)
                     for e in np.eye(4)], axis=1)
    assert_allclose(obs_map.observation_jacobian(x), D_fd, atol=1e-8)
    z = obs_map.observation_from_state(x)
    E_fd = np.stack([(obs_map.state_from_observation(z + h * e) - obs_map.state_from_observation(z - h * e)) / (2 * h)
                     for e in np.eye(5)], axis=1)
    assert_allclose(obs_map.state_jacobian(x), E_fd, atol=1e-6)
    assert_allclose(obs_map.state_jacobian(x) @ obs_map.observation_jacobian(x), np.eye(4), atol=1e-14)
    assert AngleObservation.from_json(obs_map.to_json()) == obs_map
    import json

    assert json.loads(json.dumps(obs_map.to_json())) == {"n": 4, "angles": [2]}
    for bad in ({"n": 4}, {"n": 4, "angles": [4]}, {"n": True, "angles": []}, {"n": 2, "angles": ["0"]},
                {"n": 2, "angles": [0, 0]}, [2, [0]], None):
        with pytest.raises(InvalidArgumentError, match="observation"):
            AngleObservation.from_json(bad)
    with pytest.raises(InvalidArgumentError, match="angles"):
        AngleObservation(2, (2,))
    ident = AngleObservation.identity(3)
    assert ident.is_identity
    assert_array_equal(ident.state_from_observation(X[0, :, :3]), X[0, :, :3])


def test_lifted_problem_has_the_same_optimum():
    """The LQ problem written in observations (cos, sin) has the same E[J*] and, on the reachable set, the
    same optimal controls as the problem in states — checked against the state problem's solve_lqr."""
    from lqr_gym.observations import AngleObservation
    from lqr_gym.optimizers import linearized_problem
    from lqr_gym.solvers import expected_cost

    rng = np.random.default_rng(3)
    for name in ("PendulumBalance-v0", "CartPoleBalance-v0"):
        u = make(name).unwrapped
        p = linearized_problem(u.model, u.cost, 30, x0_mean=u.x0_mean, x0_cov=u.x0_cov)
        for x_bar in (np.zeros(u.model.n), rng.normal(size=u.model.n)):  # also off the upright point
            obs_map = AngleObservation(u.model.n, u.angle_indices)
            lifted = obs_map.lift_problem(p, x_bar)
            assert lifted.n == obs_map.obs_dim and lifted.time_invariant
            sx, sz = solve_lqr(p), solve_lqr(lifted)
            assert expected_cost(lifted, sz) == pytest.approx(expected_cost(p, sx), rel=1e-9, abs=1e-12)
            D = obs_map.observation_jacobian(x_bar)
            zb = obs_map.observation_from_state(x_bar)
            for _ in range(3):
                x = rng.normal(size=u.model.n)
                z = zb + D @ (x - x_bar)  # a point of the lifted problem's reachable set
                for t in (0, 17):
                    assert_allclose(sz.K[t] @ z + sz.k[t], sx.K[t] @ x + sx.k[t], rtol=1e-7, atol=1e-9)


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
    assert obs.shape == (n + 2,) and obs[-1] == 0.0
    for t in range(5):
        obs, *_ = env.step(np.zeros(1, dtype=np.float32))
        assert obs[-1] == (t + 1) / 5 and obs in env.observation_space
        assert_allclose(obs[:-1], trig(name, env.unwrapped.state), rtol=0, atol=1e-15)
        assert_allclose(env.unwrapped.state_from_observation(obs), env.unwrapped.state, rtol=0, atol=1e-12)


# ---------------------------------------------------------------------- the balance tasks' bounds
@pytest.mark.parametrize("name", ["PendulumBalance-v0", "CartPoleBalance-v0"])
def test_lqr_of_the_linearisation_balances_without_saturating(name):
    env = make(name)
    u = env.unwrapped
    model, c = u.model, u.cost
    A, B = model.jacobians(np.zeros(model.n), np.zeros(model.m))
    problem = LQProblem.create(A, B, c.Q, c.R, horizon=u.horizon, Qf=c.Qf)
    sol = solve_lqr(problem)
    worst = 0.0
    for seed in range(10):
        env.reset(seed=seed)
        for t in range(u.horizon):
            a = sol.K[t] @ u.state + sol.k[t]
            worst = max(worst, float(np.abs(a).max()))
            _, _, term, trunc, info = env.step(a.astype(np.float32))
            assert not info["clipped"] and not term
        # upright and at rest; the cart position is not penalised (Q[0, 0] = 0) and may drift
        cared = np.diag(c.Q) > 0
        assert trunc and np.abs(u.state[cared]).max() < 0.05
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
