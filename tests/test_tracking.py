"""Trajectory tracking (notes §2.3, (2.3.6)–(2.3.11), Figure 2.3.1): tasks, tracking-LQR and replay agents.

Independent references: the tracking cost expanded by hand here, the generic LQRAgent on the env's problem
(which writes the reference as linear cost terms in ``u``, while TrackingLQRAgent builds the notes'
transformed problem (2.3.10) in ``ũ = u − u*``), LinearPendulum-v0's regulator, Monte Carlo through SB3's
``evaluate_policy``, finite differences and the nominal model's own rollout.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import lqr_gym  # noqa: F401  (registers the tasks)
from lqr_gym import reference as refmod
from lqr_gym.agents import BaseAgent, LQRAgent
from lqr_gym.agents.tracking import ReplayAgent, TrackingLQRAgent, linearize_along, tracking_problem
from lqr_gym.costs import swingup_cost
from lqr_gym.dynamics import PendulumModel, wrap_angle
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.evaluation import evaluate
from lqr_gym.reference import (
    Reference,
    TrackingCost,
    angle_profile,
    load_swingup_demo,
    swingup_reference,
    tracking_cost_terms,
)
from lqr_gym.solvers import evaluate_linear_policy, expected_cost

LT = "lqr_gym/LinearTracking-v0"  # its tests check the physical tracking cost: units="physical"
PT = "lqr_gym/PendulumTracking-v0"
NO_NOISE: dict[str, Any] = {"noise_std": 0.0, "x0_std": 0.0}


def mismatch(s: float) -> dict[str, float]:
    """Model mismatch level ``s`` (1 = the env's defaults: +20% mass, +10% length, friction 0.1)."""
    return {"mass_scale": 1 + 0.2 * s, "length_scale": 1 + 0.1 * s, "friction": 0.1 * s}


def rollout(env: gym.Env[Any, Any], agent: Any, seed: int | None = None,
            options: dict[str, Any] | None = None) -> tuple[np.ndarray, np.ndarray, float, dict[str, Any]]:
    """One episode by hand: true states (unwrapped), actions, cost, last info."""
    obs, _ = env.reset(seed=seed, options=options)
    xs, us, cost, state, info = [env.unwrapped.state], [], 0.0, None, {}
    done = False
    while not done:
        u, state = agent.predict(obs, state)
        obs, r, term, trunc, info = env.step(u)
        xs.append(env.unwrapped.state)
        us.append(np.asarray(u, dtype=np.float64))
        cost -= float(r)
        done = term or trunc
    return np.array(xs), np.array(us), cost, info


# =========================================================================== LinearTracking-v0
@pytest.mark.parametrize("cost", ["2.3.8", "2.3.9"])
def test_problem_and_rewards_are_the_tracking_cost(cost: str) -> None:
    Qf = np.diag([3.0, 1.0]) * 1e5
    env = gym.make(LT, units="physical", cost=cost, Qf=Qf, horizon=30)
    base = env.unwrapped
    x_ref, u_ref = base.reference
    Q, R = base.tracking_Q, base.tracking_R
    u_nom = u_ref if cost == "2.3.8" else np.zeros_like(u_ref)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=1)
    total = 0.0
    for t in range(30):
        x = obs.copy()
        u = rng.uniform(-0.5, 0.5, size=1).astype(np.float32).astype(np.float64)
        d, e = x - x_ref[t], u - u_nom[t]
        by_hand = d @ Q @ d + e @ R @ e
        assert float(base.problem.stage_cost(t, x, u)) == pytest.approx(by_hand, rel=1e-10)
        obs, r, _, trunc, info = env.step(u.astype(np.float32))
        total += -float(r)
        if t < 29:
            assert -float(r) == pytest.approx(by_hand, rel=1e-9, abs=1e-9)
    dT = obs - x_ref[30]
    assert trunc and info["terminal_cost"] == pytest.approx(dT @ Qf @ dT, rel=1e-9)
    # x̃ᵀQ̃x̃ with the notes' Q̃ = [[Q, −q], [−qᵀ, d]] is the same state term.
    x = rng.standard_normal(2)
    q, dd = Q @ x_ref[5], x_ref[5] @ Q @ x_ref[5]
    Qt = np.block([[Q, -q[:, None]], [-q[None, :], np.array([[dd]])]])
    xt = np.r_[x, 1.0]
    terms = tracking_cost_terms(Q, R, x_ref, u_ref, cost=cost)
    assert xt @ Qt @ xt == pytest.approx(x @ Q @ x + 2 * terms["gx"][5] @ x + x_ref[5] @ Q @ x_ref[5])


@pytest.mark.parametrize("cost", ["2.3.8", "2.3.9"])
def test_tracking_agent_equals_lqr_on_the_env_problem(cost: str) -> None:
    """(2.3.10) in ũ = u − u* (TrackingLQRAgent) and the linear-term form in u (LQRAgent) agree exactly."""
    env = gym.make(LT, units="physical", cost=cost, Qf=1e5 * np.eye(2), noise_cov=1e-6 * np.eye(2),
                   profile="smooth_step")
    trk, lqr = TrackingLQRAgent.from_env(env), LQRAgent.from_env(env)
    np.testing.assert_allclose(trk.K, lqr.K, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(trk.k, lqr.k, rtol=1e-9, atol=1e-10)
    assert trk.expected_cost() == pytest.approx(lqr.expected_cost(), rel=1e-10)
    assert trk.tracking_lq is not None and trk.tracking_lq.horizon == env.unwrapped.horizon


@pytest.mark.parametrize("cost", ["2.3.8", "2.3.9"])
def test_monte_carlo_cost_matches_the_analytic_optimum(cost: str) -> None:
    agent = TrackingLQRAgent.from_env(gym.make(LT, units="physical", cost=cost))
    j_star = agent.expected_cost()
    res = evaluate(agent, LT, env_kwargs={"cost": cost, "units": "physical"}, n_episodes=120, n_envs=4,
                   evaluator="sb3", seed=3)
    assert res.ci_low <= j_star <= res.ci_high, (res.mean_cost, res.ci_low, res.ci_high, j_star)
    assert np.all(res.lengths == 200)


def test_monte_carlo_cost_of_replay_matches_its_exact_open_loop_cost() -> None:
    # Open loop, the unstable pendulum drifts off the reference (x1.16 per step) and would leave the task's
    # region within 40 steps: an exit hands the rest of the episode to the optimum (exit penalty J*_τ), so
    # the Monte Carlo cost would be the STOPPED policy's. A wide region (b = 1000) keeps every episode whole,
    # and then its cost is the replay's exact open-loop cost.
    kw = {"horizon": 40, "region": 1000.0}
    agent = ReplayAgent.from_env(gym.make(LT, **kw))
    res = evaluate(agent, LT, env_kwargs=kw, n_episodes=200, n_envs=4, evaluator="sb3", seed=5)
    assert np.all(res.lengths == 40)
    assert res.ci_low <= agent.expected_cost() <= res.ci_high


def test_zero_reference_reproduces_the_regulator() -> None:
    kw = {"horizon": 120, "Q": np.diag([2.0, 0.5]), "R": [[0.3]]}
    tracking = gym.make(LT, units="physical", amplitude=0.0, **kw)
    regulator = gym.make(
        "lqr_gym/LinearPendulum-v0", units="physical", x0_cov=tracking.unwrapped.problem.x0_cov, **kw
    )
    trk, lqr = TrackingLQRAgent.from_env(tracking), LQRAgent.from_env(regulator)
    np.testing.assert_allclose(trk.K, lqr.K, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(trk.k, 0.0, atol=1e-14)
    assert trk.expected_cost() == pytest.approx(lqr.expected_cost(), rel=1e-12)
    assert LQRAgent.from_env(tracking).expected_cost() == pytest.approx(lqr.expected_cost(), rel=1e-12)


def test_the_two_cost_forms_have_different_optima() -> None:
    e8, e9 = gym.make(LT, units="physical", cost="2.3.8"), gym.make(LT, units="physical", cost="control")
    p8, p9 = e8.unwrapped.problem, e9.unwrapped.problem
    a8, a9 = TrackingLQRAgent.from_env(e8), TrackingLQRAgent.from_env(e9)
    # Same Q, R: the same feedback gains; different feedforward (2.3.8 pays for u − u*, 2.3.9 for u).
    np.testing.assert_allclose(a8.K, a9.K, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(a8.k - a9.k)) > 0.2
    J88, J89, J98, J99 = a8.expected_cost(p8), a9.expected_cost(p8), a8.expected_cost(p9), a9.expected_cost(p9)
    assert J88 < 0.01 * J89 and J99 < 0.6 * J98
    # Each is optimal for its own cost: any perturbation of its feedforward costs more.
    rng = np.random.default_rng(0)
    for agent, p, j in ((a8, p8, J88), (a9, p9, J99)):
        for _ in range(3):
            dk = 0.01 * rng.standard_normal(agent.k.shape)
            worse = expected_cost(p, evaluate_linear_policy(p, agent.K, agent.k + dk))
            assert worse > j
    # The documented behaviour: (2.3.9) uses well under the reference's torque.
    x8, u8, _, _ = rollout(e8, a8, options={"x0": p8.x0_mean})
    x9, u9, _, _ = rollout(e9, a9, options={"x0": p9.x0_mean})
    u_ref = e8.unwrapped.u_ref
    assert np.max(np.abs(u8)) == pytest.approx(np.max(np.abs(u_ref)), rel=0.05)
    assert np.max(np.abs(u9)) < 0.5 * np.max(np.abs(u_ref))
    err8 = np.max(np.abs(x8[:, 0] - e8.unwrapped.x_ref[:, 0]))
    err9 = np.max(np.abs(x9[:, 0] - e9.unwrapped.x_ref[:, 0]))
    assert err8 < 0.002 < 0.01 < err9


@pytest.mark.parametrize("profile", ["raised_cosine", "sine", "smooth_step"])
def test_optimum_never_clips_and_follows_the_profile(profile: str) -> None:
    env = gym.make(LT, units="physical", profile=profile)
    agent = TrackingLQRAgent.from_env(env)
    for seed in range(3):
        x, u, _, info = rollout(env, agent, seed=seed)
        assert info["n_clipped"] == 0 and np.max(np.abs(u)) < 0.95
        assert np.max(np.abs(x[:, 0] - env.unwrapped.x_ref[:, 0])) < 0.01


@pytest.mark.parametrize("kind", ["raised_cosine", "sine", "smooth_step"])
def test_angle_profiles_have_consistent_derivatives(kind: str) -> None:
    dt = 1e-3
    th, om, ac = angle_profile(kind, horizon=4000, dt=dt, amplitude=0.1, period=2.0)
    np.testing.assert_allclose(np.gradient(th, dt)[1:-1], om[1:-1], atol=2e-3)
    np.testing.assert_allclose(np.gradient(om, dt)[2:-2], ac[2:-2], atol=0.05)
    if kind != "sine":
        assert th[0] == 0.0 and om[0] == 0.0 and np.max(th) == pytest.approx(0.1, rel=1e-3)


def test_make_vec_builds_the_tracking_task_and_matches_single_envs() -> None:
    venv = gym.make_vec(LT, num_envs=3, cost="2.3.9", horizon=50)
    assert type(venv.unwrapped).__name__ == "LinearTrackingVectorEnv"
    assert venv.unwrapped.tracking_cost_form == "2.3.9"
    agent = TrackingLQRAgent.from_env(venv)
    obs, _ = venv.reset(seed=10)
    state, returns = None, np.zeros(3)
    for _ in range(50):
        u, state = agent.predict(obs, state)
        obs, r, _, trunc, _ = venv.step(u)
        returns += r
    assert trunc.all()
    for i in range(3):
        env = gym.make(LT, cost="2.3.9", horizon=50)  # the venv's own units (RL), where the agent was built
        _, _, cost, _ = rollout(env, agent, seed=10 + i)
        assert -returns[i] == pytest.approx(cost, rel=1e-10)
    venv.close()


def test_env_arguments_are_checked() -> None:
    with pytest.raises(InvalidArgumentError, match="cost"):
        gym.make(LT, units="physical", cost="2.3.7")
    with pytest.raises(InvalidArgumentError, match="reference"):
        gym.make(LT, units="physical", reference=(np.zeros((11, 2)), np.zeros((10, 1))), amplitude=0.1)
    with pytest.raises(InvalidArgumentError, match="horizon"):
        gym.make(LT, units="physical", reference=(np.zeros((11, 2)), np.zeros((10, 1))), horizon=20)
    with pytest.raises(InvalidArgumentError, match="x_ref"):
        gym.make(LT, units="physical", reference=(np.zeros((10, 2)), np.zeros((10, 1))))
    with pytest.raises(InvalidArgumentError, match="profile"):
        gym.make(LT, units="physical", profile="square")
    env = gym.make(LT, units="physical", reference=(np.full((11, 2), 0.01), np.zeros((10, 1))))
    assert env.unwrapped.horizon == 10 and env.unwrapped.problem.x0_mean.tolist() == [0.01, 0.01]


# =========================================================================== the demonstration
def test_reference_is_the_ilqr_swing_up_demo_on_the_nominal_model() -> None:
    demo = load_swingup_demo()
    assert load_swingup_demo() is demo  # cached in-process
    nominal = PendulumModel()
    np.testing.assert_allclose(nominal.rollout([np.pi, 0.0], demo.U), demo.X, atol=1e-10)
    assert np.max(np.abs(demo.U)) <= 3.0 + 1e-12
    assert abs(demo.X[-1, 0]) < 0.03 and abs(demo.X[-1, 1]) < 0.03  # it ends upright
    assert swingup_cost().total(demo.X, demo.U) == pytest.approx(demo.cost, rel=1e-9)
    ref = swingup_reference(hold_steps=20)
    assert ref.horizon == 120 and ref.wrap == (0,)
    np.testing.assert_array_equal(ref.x[:101], demo.X)
    np.testing.assert_array_equal(ref.x[101:], 0.0)
    np.testing.assert_array_equal(ref.u[100:], 0.0)
    resid = ref.consistency_residual(nominal.step)
    assert np.max(np.abs(resid[:100])) < 1e-10 and np.max(np.abs(resid[100])) > 1e-5  # the hold's jump


def test_demo_files_are_validated_and_the_cache_is_used(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    demo = load_swingup_demo()
    good = tmp_path / "cache" / "swingup_demo.npz"
    refmod._write(demo, good)
    assert refmod._read(good).cost == demo.cost
    bad = tmp_path / "bad.npz"
    header = json.dumps({"format": "lqr_gym.swingup_demo", "version": 1, "cost": 1.0, "info": demo.info})
    U = np.array(demo.U)
    U[50] += 0.1  # no longer the controls of X
    np.savez(bad, X=demo.X, U=U, __header__=np.array(header))
    with pytest.raises(ValueError, match="rollout"):
        refmod._read(bad)
    # Shipped file missing or invalid → the user cache is read (no recomputation needed).
    monkeypatch.setattr(refmod, "_package_file", lambda: bad)
    monkeypatch.setenv("LQR_GYM_CACHE_DIR", str(tmp_path / "cache"))
    refmod.load_swingup_demo.cache_clear()
    try:
        with pytest.warns(RuntimeWarning, match="ignoring invalid"):
            loaded = refmod.load_swingup_demo()
        assert loaded.source == str(good)
        np.testing.assert_array_equal(loaded.U, demo.U)
    finally:
        refmod.load_swingup_demo.cache_clear()


# =========================================================================== PendulumTracking-v0
def test_pendulum_tracking_env_dynamics_costs_and_noise() -> None:
    env = gym.make(PT, mass_scale=1.3, length_scale=0.9, friction=0.2, noise_std=0.0, x0_std=0.0)
    base = env.unwrapped
    true = base.true_model
    assert (true.mass, true.l, true.friction) == pytest.approx((1.3, 0.9, 0.2))
    assert (base.nominal_model.mass, base.nominal_model.l, base.nominal_model.friction) == (1.0, 1.0, 0.0)
    assert isinstance(base.cost, TrackingCost)
    obs, _ = env.reset()
    np.testing.assert_allclose(obs, [-1.0, 0.0, 0.0], atol=1e-15)  # [cos θ, sin θ, θ̇] at θ = π
    rng = np.random.default_rng(1)
    for t in range(base.horizon):
        x = base.state
        u = rng.uniform(-7, 7, size=1).astype(np.float32)
        uc = np.clip(u.astype(np.float64), -6, 6)
        obs, r, term, trunc, info = env.step(u)
        np.testing.assert_allclose(base.state, true.step(x, uc), rtol=1e-13, atol=1e-13)
        d = x - base.x_ref[t]
        d[0] = wrap_angle(d[0])
        e = uc - base.u_ref[t]
        by_hand = d @ np.diag([1.0, 0.1]) @ d + 0.01 * e @ e
        assert info["stage_cost"] == pytest.approx(by_hand, rel=1e-12)
        assert info["stage_cost"] == pytest.approx(float(base.cost.stage(x, uc, t)), rel=1e-12)
        assert info["clipped"] == bool(abs(u[0]) > 6) and not term and info["t"] == t
        # the observation is the documented [cos θ, sin θ, θ̇] of the (unwrapped) true state, written by hand
        th, om = base.state
        np.testing.assert_allclose(obs, [math.cos(th), math.sin(th), om], rtol=0, atol=1e-15)
        np.testing.assert_allclose(obs, base.observation_map.observation_from_state(base.state), rtol=0, atol=0)
        back = base.state_from_observation(obs)
        assert back[0] == pytest.approx(wrap_angle(th), abs=1e-12) and back[1] == om
        assert obs in env.observation_space
        assert -float(r) == pytest.approx(info["cost"], rel=1e-15)
    assert trunc and info["terminal_cost"] == pytest.approx(float(base.cost.terminal(base.state)), rel=1e-12)
    # Noise: seeded, reproducible, different across seeds.
    noisy = gym.make(PT)
    replay = ReplayAgent.from_env(noisy)
    a, _, _, _ = rollout(noisy, replay, seed=4)
    b, _, _, _ = rollout(noisy, replay, seed=4)
    c, _, _, _ = rollout(noisy, replay, seed=5)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 1e-3


@pytest.mark.parametrize("cost", ["2.3.9", "swingup"])
def test_pendulum_tracking_other_costs(cost: str) -> None:
    env = gym.make(PT, cost=cost, **NO_NOISE)
    base = env.unwrapped
    env.reset()
    x, u = base.state, np.array([1.5], dtype=np.float32)
    _, r, _, _, _ = env.step(u)
    d = x - (0.0 if cost == "swingup" else base.x_ref[0])
    d[0] = wrap_angle(d[0])
    assert -float(r) == pytest.approx(d @ np.diag([1.0, 0.1]) @ d + 0.01 * 1.5**2, rel=1e-12)
    agent = TrackingLQRAgent.from_env(gym.make(PT, cost=cost))  # "swingup" pays another cost: tracks (2.3.8)
    assert agent.cost_form == ("2.3.9" if cost == "2.3.9" else "2.3.8")
    x, _, _, _ = rollout(gym.make(PT, cost=cost), agent, seed=0)
    assert abs(wrap_angle(x[-1, 0])) < 0.02
    with pytest.raises(InvalidArgumentError, match="cost"):
        gym.make(PT, cost="other")


def test_linearisation_along_the_reference() -> None:
    model, ref = PendulumModel(), swingup_reference()
    A, B, c = linearize_along(model, ref)
    X, U = ref.x[:-1], ref.u
    np.testing.assert_allclose(np.einsum("tij,tj->ti", A, X) + np.einsum("tij,tj->ti", B, U) + c,
                               model.step(X, U), atol=1e-12)
    h = 1e-6
    for t in (0, 37, 80):
        for j in range(2):
            dx = np.zeros(2)
            dx[j] = h
            fd = (model.step(X[t] + dx, U[t]) - model.step(X[t] - dx, U[t])) / (2 * h)
            np.testing.assert_allclose(A[t][:, j], fd, atol=1e-7)
        fd_u = (model.step(X[t], U[t] + h) - model.step(X[t], U[t] - h)) / (2 * h)
        np.testing.assert_allclose(B[t][:, 0], fd_u, atol=1e-7)
    lq, shift = tracking_problem(A, B, c, ref, np.eye(2), [[0.1]], cost="2.3.8")
    np.testing.assert_array_equal(shift, ref.u)
    np.testing.assert_allclose(lq.c, c + np.einsum("tij,tj->ti", B, ref.u))


def test_nominal_replay_reproduces_the_demo_and_tracking_does_not_disturb_it() -> None:
    env = gym.make(PT, mass_scale=1.0, length_scale=1.0, friction=0.0, hold_steps=0, **NO_NOISE)
    for agent in (ReplayAgent.from_env(env), TrackingLQRAgent.from_env(env)):
        x, _, cost, _ = rollout(env, agent)
        assert np.max(np.abs(x - env.unwrapped.x_ref)) < 1e-4 and cost < 1e-6


def test_tracking_reaches_and_holds_upright_where_replay_does_not() -> None:
    env = gym.make(PT)
    base = env.unwrapped
    trk, rep = TrackingLQRAgent.from_env(env), ReplayAgent.from_env(env)
    demo_T = base.reference.meta["demo_horizon"]
    for seed in range(4):
        x_t, _, _, info = rollout(env, trk, seed=seed)
        x_r, _, _, _ = rollout(env, rep, seed=seed)
        hold_t = np.abs(wrap_angle(x_t[demo_T:, 0]))
        assert np.max(hold_t) < 0.05 and abs(wrap_angle(x_t[-1, 0])) < 0.02  # reaches and holds
        assert abs(wrap_angle(x_r[-1, 0])) > 0.5 and np.max(np.abs(wrap_angle(x_r[demo_T:, 0]))) > 1.0
        assert info["n_clipped"] <= 5
    # Costs through SB3's evaluate_policy on the same seeded episodes.
    j_trk = evaluate(trk, PT, n_episodes=16, n_envs=4, evaluator="sb3", seed=0)
    j_rep = evaluate(rep, PT, n_episodes=16, n_envs=4, evaluator="sb3", seed=0)
    assert j_rep.mean_cost > 3 * j_trk.mean_cost
    assert j_rep.mean_cost > 100 * j_trk.mean_cost  # in fact far more than "several times"


def test_model_mismatch_degrades_replay_far_faster_than_tracking() -> None:
    levels = (0.0, 0.1, 0.25, 0.5)
    costs: dict[str, list[float]] = {"track": [], "replay": []}
    for s in levels:
        env = gym.make(PT, hold_steps=0, **mismatch(s), **NO_NOISE)
        for name, agent in (("track", TrackingLQRAgent.from_env(env)), ("replay", ReplayAgent.from_env(env))):
            costs[name].append(rollout(env, agent)[2])
    track, replay = np.array(costs["track"]), np.array(costs["replay"])
    assert track[0] < 1e-6 and replay[0] < 1e-6  # no mismatch, no noise: both follow the demo
    assert np.all(np.diff(track) > 0) and track[-1] < 2.0  # tracking degrades gently...
    slope_ratio = (replay[1:] - replay[0]) / (track[1:] - track[0])
    assert np.all(replay[1:] > 100.0) and np.all(slope_ratio > 100.0), (track, replay)  # ...replay collapses


# =========================================================================== agents
@pytest.mark.filterwarnings("ignore::lqr_gym.errors.StatelessPredictWarning")  # deliberate t = 0 probes
def test_agents_predict_batches_keep_time_and_wrap_angles() -> None:
    env = gym.make(PT)
    trk = TrackingLQRAgent.from_env(env)
    x_ref = env.unwrapped.x_ref
    states = np.array([[np.pi - 0.01, 0.1], [-np.pi + 0.02, -0.1], [3.0, 0.0]])
    obs = np.array([[math.cos(a), math.sin(a), b] for a, b in states])  # [cos θ, sin θ, θ̇] by hand
    u, state = trk.predict(obs)
    assert u.shape == (3, 1) and u.dtype == np.float32 and state is not None and state[0].tolist() == [1, 1, 1]
    for i in range(3):
        ui, _ = trk.predict(obs[i])
        assert ui == pytest.approx(u[i])
        # only the direction of (cos θ, sin θ) matters
        assert trk.predict(obs[i] * [2.0, 2.0, 1.0])[0] == pytest.approx(ui, abs=1e-5)
        # the branch nearest θ*_0 is used
        xhat = x_ref[0] + np.r_[wrap_angle(states[i, 0] - x_ref[0, 0]), states[i, 1] - x_ref[0, 1]]
        assert float(ui[0]) == pytest.approx(float((trk.K[0] @ xhat + trk.k[0])[0]), abs=1e-5)
    _, state = trk.predict(obs, state)
    u2, state = trk.predict(obs, state, episode_start=np.array([True, False, False]))
    assert state[0].tolist() == [1, 3, 3] and u2[0] == pytest.approx(u[0])
    rep = ReplayAgent.from_env(env)
    ur, _ = rep.predict(obs, (np.array([0, 5, 70]),))
    np.testing.assert_allclose(ur[:, 0], env.unwrapped.u_ref[[0, 5, 70], 0], rtol=1e-6)


def test_agents_run_under_sb3_evaluate_policy_and_vector_envs() -> None:
    venv = make_vec_env(PT, n_envs=2, seed=0)
    for cls in (TrackingLQRAgent, ReplayAgent):
        agent = cls.from_env(venv)
        rewards, lengths = evaluate_policy(agent, venv, n_eval_episodes=2, return_episode_rewards=True)
        assert lengths == [160, 160] and all(np.isfinite(rewards))
    venv.close()
    sync = gym.make_vec(PT, num_envs=2)
    assert TrackingLQRAgent.from_env(sync).horizon == 160
    sync.close()
    obs_t = gym.make(PT, observe_time=True)
    agent = TrackingLQRAgent.from_env(obs_t)
    assert agent.observe_time and agent.observation_width == 4
    obs, _ = obs_t.reset(seed=0)
    assert agent.predict(obs)[0].shape == (1,)
    # SubprocVecEnv: the observation map is fetched across processes (get_attr)
    from stable_baselines3.common.vec_env import SubprocVecEnv

    sub = make_vec_env(PT, n_envs=2, seed=0, vec_env_cls=SubprocVecEnv, vec_env_kwargs={"start_method": "fork"})
    try:
        far = TrackingLQRAgent.from_env(sub)
        assert far.observation_map == agent.observation_map and far.observation_width == 3
        rewards, _ = evaluate_policy(far, sub, n_eval_episodes=2, return_episode_rewards=True)
        assert all(np.isfinite(rewards))
    finally:
        sub.close()


def test_from_env_refuses_envs_without_a_reference() -> None:
    with pytest.raises(InvalidArgumentError, match="env"):
        TrackingLQRAgent.from_env(gym.make("lqr_gym/LinearPendulum-v0"))
    with pytest.raises(InvalidArgumentError, match="env"):
        ReplayAgent.from_env(gym.make("lqr_gym/LinearPendulum-v0"))
    with pytest.raises(InvalidArgumentError, match="env"):
        LQRAgent.from_env(gym.make(PT))


@pytest.mark.parametrize("env_id", [LT, PT])
def test_save_load_round_trip(env_id: str, tmp_path: Path) -> None:
    env = gym.make(env_id)
    obs = np.array([[0.01, -0.02], [3.1, 0.3]])
    if env_id == PT:
        obs = env.unwrapped.observation_map.observation_from_state(obs)  # [cos θ, sin θ, θ̇]
    state = (np.array([0, 17]),)
    for agent in (TrackingLQRAgent.from_env(env), ReplayAgent.from_env(env)):
        path = agent.save(tmp_path / type(agent).__name__)
        loaded = BaseAgent.load(path)
        assert type(loaded) is type(agent)
        assert loaded.observation_width == agent.observation_width == obs.shape[1]
        if isinstance(agent, TrackingLQRAgent):  # the map is in the file: no env needed to read observations
            assert loaded.observation_map == agent.observation_map
        np.testing.assert_array_equal(loaded.predict(obs, state)[0], agent.predict(obs, state)[0])
        if env_id == LT:
            assert loaded.expected_cost() == pytest.approx(agent.expected_cost(), rel=1e-12)
        else:
            assert loaded.problem is None
    with pytest.raises(InvalidArgumentError, match="path"):
        ReplayAgent.load(TrackingLQRAgent.from_env(env).save(tmp_path / "t2"))


def test_tracking_agent_weights_and_cost_can_be_overridden() -> None:
    env = gym.make(PT, **NO_NOISE)
    soft = TrackingLQRAgent.from_env(env, Q=np.diag([0.1, 0.01]), R=[[1.0]], cost="control")
    assert soft.cost_form == "2.3.9"
    default = TrackingLQRAgent.from_env(env)
    assert np.max(np.abs(soft.K[:100])) < np.max(np.abs(default.K[:100]))
    ref = Reference(np.zeros((6, 2)), np.zeros((5, 1)))
    with pytest.raises(InvalidArgumentError, match="model"):
        linearize_along(PendulumModel(), Reference(np.zeros((6, 3)), np.zeros((5, 1))))
    agent = TrackingLQRAgent.from_model(PendulumModel(), ref, np.eye(2), [[1.0]])
    assert agent.horizon == 5 and np.all(agent.K[:-1, 0, 0] < 0)  # K_{T-1} = 0: no terminal cost


def test_env_checkers_pass() -> None:
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    for env_id in (LT, PT):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # SB3's "normalise the action space" advice for PT's ±6 N·m
            gym_check(gym.make(env_id).unwrapped)
            sb3_check(gym.make(env_id))
    frame = gym.make(PT, render_mode="rgb_array")
    frame.reset(seed=0)
    img = frame.render()
    assert img is not None and img.shape == (500, 500, 3)
    frame.close()
