"""Certainty-equivalent agent: least-squares identification + LQR of the estimate (agents/certainty_equivalent.py).

References used here are independent of the code under test: the dynamics documented for each task (DESIGN.md's
Laplacian matrix, the env's own problem), the exact cost of a linear policy from the one solver, SB3's
``evaluate_policy`` (Monte Carlo), and a hand-built unstabilisable system.
"""

from __future__ import annotations

import io
import warnings

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.evaluation import evaluate_policy

import lqr_gym  # noqa: F401
from lqr_gym.agents import BaseAgent, CertaintyEquivalentAgent, CertaintyEquivalentModel
from lqr_gym.agents.certainty_equivalent import NotStabilisableEstimateWarning, least_squares_model
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError, NotStabilisableError
from lqr_gym.solvers import evaluate_linear_policy, expected_cost, solve_lqr

# DESIGN.md, task catalogue: Dean et al. 2017 / Recht 2018 Laplacian system (B = I), in PHYSICAL units.
LAPLACIAN_A = np.array([[1.01, 0.01, 0.0], [0.01, 1.01, 0.01], [0.0, 0.01, 1.01]])
# Entry-wise tolerance of an OLS estimate in standard errors: with ~20 entries per test, the union bound on a
# |N(0, 1)| > 5 false alarm is 20 · 2Φ(−5) ≈ 1e-5.
Z_TOL = 5.0


class _CountTerminations(gym.Wrapper):
    """Counts the steps that end with ``terminated=True`` / only ``truncated=True`` (independent of the agent)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.terminations = self.truncations_only = 0

    def step(self, action):  # type: ignore[no-untyped-def]
        out = self.env.step(action)
        self.terminations += int(bool(out[2]))
        self.truncations_only += int(bool(out[3]) and not bool(out[2]))
        return out


def _ols_standard_errors(agent: CertaintyEquivalentAgent, noise_cov: np.ndarray) -> np.ndarray:
    """Standard errors of ``[Â B̂ (ĉ)]`` from the agent's data: ``Cov(row i) = Σ_ii (ZᵀZ)⁻¹`` (OLS, true noise)."""
    x, u, _ = agent.transitions()
    Z = np.hstack([x, u] + ([np.ones((len(x), 1))] if agent.fit_offset else []))
    return np.sqrt(np.outer(np.diag(noise_cov), np.diag(np.linalg.inv(Z.T @ Z))))


def _make(env_id: str, **kwargs: object) -> gym.Env:
    return gym.make(f"lqr_gym/{env_id}", **kwargs)


def _gap(env: gym.Env, agent: CertaintyEquivalentAgent) -> float:
    p = env.unwrapped.problem
    j_star = expected_cost(p, solve_lqr(p))
    return expected_cost(p, evaluate_linear_policy(p, agent.K, agent.k)) / j_star - 1.0


def _quiet_learn(agent: CertaintyEquivalentAgent, n: int) -> CertaintyEquivalentAgent:
    with warnings.catch_warnings():
        warnings.simplefilter("error", NotStabilisableEstimateWarning)  # none expected in these cases
        return agent.learn(n)


# --------------------------------------------------------------------------- accuracy
def test_linear_pendulum_noise_free_is_identified_exactly_and_reaches_j_star() -> None:
    env = _CountTerminations(_make("LinearPendulum-v0"))
    p = env.unwrapped.problem
    agent = _quiet_learn(CertaintyEquivalentAgent(env, seed=0), 3000)
    # every step counts; exactly the exits (terminated, clipped observation) are dropped
    assert agent.num_timesteps == 3000 and agent.samples_used == 3000 - env.terminations
    np.testing.assert_allclose(agent.A_hat, p.A[0], atol=1e-9)
    np.testing.assert_allclose(agent.B_hat, p.B[0], atol=1e-9)
    assert abs(_gap(env, agent)) < 1e-6
    assert agent.stabilisable is True


def test_laplacian_estimate_is_accurate_and_its_policy_within_a_few_percent() -> None:
    """In env units; the truth is ``env.unwrapped.problem``, itself checked against DESIGN.md's physical matrix."""
    env = _make("Laplacian-v0")
    p = env.unwrapped.problem
    sc = env.unwrapped.scales
    S, U = np.diag(sc.state), np.diag(sc.action)
    # the env-units truth is the documented system: A_phys = S A S⁻¹, B_phys = S B diag(u_scale)⁻¹ = I
    np.testing.assert_allclose(S @ p.A[0] @ np.linalg.inv(S), LAPLACIAN_A, atol=1e-12)
    np.testing.assert_allclose(S @ p.B[0] @ np.linalg.inv(U), np.eye(3), atol=1e-12)
    for seed in range(3):
        agent = _quiet_learn(CertaintyEquivalentAgent(env, seed=seed, exploration_std=0.5, rollout_length=200),
                             3000)
        assert agent.samples_used == agent.num_timesteps == 3000  # no exits on this task
        se = _ols_standard_errors(agent, p.noise_cov[0])
        err = np.hstack([agent.A_hat, agent.B_hat]) - np.hstack([p.A[0], p.B[0]])
        assert np.all(np.abs(err) < Z_TOL * se), np.max(np.abs(err) / se)
        gap = _gap(env, agent)
        assert 0.0 <= gap < 0.03  # Recht 2019: nominal control within a few percent from a few thousand samples
        # the agent's own analytic cost is the exact cost of its policy on the TRUE task
        assert agent.expected_cost() == pytest.approx(
            expected_cost(p, evaluate_linear_policy(p, agent.K, agent.k)))


def test_stochastic_pendulum_estimate_is_unbiased_at_the_default_excitation() -> None:
    """Exits select on the noise; the default restart box must keep the estimate within its standard errors.

    The mean error over 8 seeds of each entry is compared with ``Z_TOL`` times its standard error (the mean
    of 8 independent errors whose own standard errors ``se_s`` are known: ``sqrt(Σ se_s²) / 8``). The budget
    makes the test able to fail: with the old excitation (``exploration_std=0.5``, no restart box) the
    selection bias of ``B̂`` is 7.4 standard errors here (measured, seeds 0–7).
    """
    env = _make("StochasticPendulum-v0")
    p = env.unwrapped.problem
    truth = np.hstack([p.A[0], p.B[0]])
    errs, ses, used = [], [], []
    for seed in range(8):
        agent = _quiet_learn(CertaintyEquivalentAgent(env, seed=seed), 20000)
        errs.append(np.hstack([agent.A_hat, agent.B_hat]) - truth)
        ses.append(_ols_standard_errors(agent, p.noise_cov[0]))
        used.append(agent.samples_used / agent.num_timesteps)
    mean_err = np.mean(errs, axis=0)
    se_mean = np.sqrt(np.sum(np.square(ses), axis=0)) / len(errs)
    assert np.all(np.abs(mean_err) < Z_TOL * se_mean), np.abs(mean_err) / se_mean
    assert min(used) > 0.95  # budget not wasted on exits


def test_affine_offset_is_fitted() -> None:
    env = _make("AffinePendulum-v0")
    p = env.unwrapped.problem
    assert p.is_affine
    agent = _quiet_learn(CertaintyEquivalentAgent(env, seed=0), 500)
    assert agent.fit_offset
    np.testing.assert_allclose(agent.c_hat, p.c[0], atol=1e-9)
    assert abs(_gap(env, agent)) < 1e-6
    # without the offset the model is wrong and so is the policy
    no_offset = _quiet_learn(CertaintyEquivalentAgent(env, seed=0, fit_offset=False), 500)
    assert _gap(env, no_offset) > 1e-3


@pytest.mark.parametrize("env_id", ["Laplacian-v0", "StochasticPendulum-v0"])
def test_error_decreases_with_more_samples(env_id: str) -> None:
    """Median over 6 seeds of ‖[Â B̂] − [A B]‖: OLS error ~ 1/√N, so 10x the data should cut it ~3x."""
    env = _make(env_id)
    p = env.unwrapped.problem
    truth = np.hstack([p.A[0], p.B[0]])

    def error(n: int, seed: int) -> float:
        a = _quiet_learn(CertaintyEquivalentAgent(env, seed=seed), n)
        return float(np.linalg.norm(np.hstack([a.A_hat, a.B_hat]) - truth))

    small = np.median([error(400, s) for s in range(6)])
    large = np.median([error(4000, s) for s in range(6)])
    assert large < small / 1.8


def test_least_squares_model_matches_closed_form() -> None:
    rng = np.random.default_rng(3)
    A, B, c = rng.normal(size=(3, 3)), rng.normal(size=(3, 2)), rng.normal(size=3)
    x, u = rng.normal(size=(50, 3)), rng.normal(size=(50, 2))
    x_next = x @ A.T + u @ B.T + c + 0.01 * rng.normal(size=(50, 3))
    Ah, Bh, ch, S, rank = least_squares_model(x, u, x_next, fit_offset=True)
    Z = np.hstack([x, u, np.ones((50, 1))])
    theta = np.linalg.solve(Z.T @ Z, Z.T @ x_next)  # normal equations
    np.testing.assert_allclose(np.hstack([Ah, Bh, ch[:, None]]), theta.T, atol=1e-10)
    assert rank == 6 and np.all(np.linalg.eigvalsh(S) >= 0)


# --------------------------------------------------------------------------- unstabilisable estimates
def _unstabilisable_env() -> gym.Env:
    # mode 1 (λ = 1.1) is unstable and B cannot reach it; noise free, so least squares recovers it exactly
    return _make("LinearQuadratic-v0", A=[[1.1, 0.0], [0.0, 0.5]], B=[[0.0], [1.0]], Q=np.eye(2), R=[[1.0]],
                 horizon=50)


def test_unstabilisable_estimate_warns_and_doubles_the_data_up_to_the_budget() -> None:
    env = _unstabilisable_env()
    agent = CertaintyEquivalentAgent(env, seed=0, initial_timesteps=100)
    with pytest.warns(NotStabilisableEstimateWarning, match="not stabilisable") as record:
        agent.learn(800)
    assert [h["samples"] for h in agent.fit_history] == [100, 200, 400, 800]
    assert [h["stabilisable"] for h in agent.fit_history] == [False] * 4
    assert any("collecting more data (100 -> 200" in str(w.message) for w in record)
    assert any("budget of 800 steps exhausted" in str(w.message) for w in record)
    assert agent.num_timesteps == 800 and agent.stabilisable is False
    # the finite-horizon solve is still valid: it is the exact optimum here (the estimate is exact)
    assert abs(_gap(env, agent)) < 1e-8
    with pytest.warns(NotStabilisableEstimateWarning), pytest.raises(NotStabilisableError, match=r"λ=1\.1"):
        CertaintyEquivalentAgent(env, seed=0, infinite_horizon=True).learn(200)


def test_unidentifiable_tiny_budget_on_broken_motor_pendulums() -> None:
    env = _make("BrokenMotorPendulums-v0")  # n + m = 6 regressors
    agent = CertaintyEquivalentAgent(env, seed=0, initial_timesteps=2)
    with pytest.warns(NotStabilisableEstimateWarning, match="not identifiable"):
        agent.learn(4)
    assert [h["samples"] for h in agent.fit_history] == [2, 4]
    assert agent.stabilisable is False and agent.num_timesteps == 4


def test_stops_as_soon_as_the_estimate_is_stabilisable_and_reports_the_samples() -> None:
    env = _make("LinearPendulum-v0")  # 3 regressors [θ, θ̇, u]
    agent = CertaintyEquivalentAgent(env, seed=0, initial_timesteps=1)
    with pytest.warns(NotStabilisableEstimateWarning, match="not identifiable"):
        agent.learn(1000)
    assert [h["samples"] for h in agent.fit_history] == [1, 2, 4]
    assert agent.num_timesteps == 4 and agent.stabilisable is True
    assert abs(_gap(env, agent)) < 1e-6


# --------------------------------------------------------------------------- episode ends
class _TerminateEvery(gym.Wrapper):
    """Ends an episode with ``terminated=True`` every ``every`` steps and returns a garbage observation."""

    def __init__(self, env: gym.Env, every: int) -> None:
        super().__init__(env)
        self.every, self.count = every, 0

    def reset(self, **kwargs):  # type: ignore[no-untyped-def]
        self.count = 0
        return self.env.reset(**kwargs)

    def step(self, action):  # type: ignore[no-untyped-def]
        obs, r, term, trunc, info = self.env.step(action)
        self.count += 1
        if self.count % self.every == 0:
            return np.full_like(obs, 1e6), r, True, trunc, info
        return obs, r, term, trunc, info


def test_terminated_transitions_are_dropped_but_counted() -> None:
    env = _CountTerminations(_TerminateEvery(_make("LinearPendulum-v0"), every=7))
    agent = _quiet_learn(CertaintyEquivalentAgent(env, seed=0, rollout_length=None, restart_fraction=None), 700)
    # the wrapper's 1e6 observations never enter the fit (the estimate below is exact); every episode lasts
    # at most 7 steps and ends terminated (the wrapper's or the task's own exit), so >= 700 / 7 terminations
    assert env.terminations >= 100
    assert agent.num_timesteps == 700 and agent.samples_used == 700 - env.terminations
    np.testing.assert_allclose(agent.A_hat, env.unwrapped.problem.A[0], atol=1e-9)


def test_truncated_transitions_are_kept() -> None:
    env = _CountTerminations(_make("LinearPendulum-v0", horizon=10))
    agent = _quiet_learn(CertaintyEquivalentAgent(env, seed=0, rollout_length=None, restart_fraction=None), 95)
    assert env.truncations_only >= 1  # some episodes ran to their truncation, and those last steps are kept
    assert agent.samples_used == 95 - env.terminations
    np.testing.assert_allclose(agent.A_hat, env.unwrapped.problem.A[0], atol=1e-9)


# --------------------------------------------------------------------------- SB3 surface
def test_predict_through_sb3_evaluate_policy_matches_the_exact_cost() -> None:
    env = _make("Laplacian-v0")
    agent = _quiet_learn(CertaintyEquivalentAgent(env, seed=2, rollout_length=200), 3000)
    assert agent.horizon == 200  # time-varying gains of the finite-horizon LQR of the estimate
    from stable_baselines3.common.monitor import Monitor

    returns, _ = evaluate_policy(agent, Monitor(env), n_eval_episodes=200, return_episode_rewards=True)
    costs = -np.asarray(returns)
    half = 1.96 * costs.std(ddof=1) / np.sqrt(len(costs))
    assert abs(costs.mean() - agent.expected_cost()) < 1.5 * half


def test_stationary_variant() -> None:
    env = _make("Laplacian-v0")
    agent = _quiet_learn(CertaintyEquivalentAgent(env, seed=0, infinite_horizon=True, rollout_length=200), 3000)
    assert agent.horizon is None and agent.K.shape == (3, 3)
    p = env.unwrapped.problem  # env units
    assert np.max(np.abs(np.linalg.eigvals(p.A[0] + p.B[0] @ agent.K))) < 1.0
    action, state = agent.predict(np.zeros((4, 3)))
    assert action.shape == (4, 3) and state is None


def test_save_load_roundtrip(tmp_path) -> None:  # type: ignore[no-untyped-def]
    env = _make("AffinePendulum-v0")
    agent = _quiet_learn(CertaintyEquivalentAgent(env, seed=5), 300)
    path = agent.save(tmp_path / "ce")
    assert path is not None and path.suffix == ".npz"
    loaded = BaseAgent.load(tmp_path / "ce")
    assert isinstance(loaded, CertaintyEquivalentAgent)
    for name in ("K", "k", "A_hat", "B_hat", "c_hat", "noise_cov_hat"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(agent, name))
    assert (loaded.num_timesteps, loaded.stabilisable) == (300, True)
    assert loaded.samples_used == agent.samples_used and 0 < loaded.samples_used <= 300
    assert loaded.restart_fraction == agent.restart_fraction == 0.5
    assert loaded.fit_history == agent.fit_history
    obs = np.random.default_rng(0).normal(size=(5, 2))
    state = (np.array([0, 3, 7, 10, 199]),)
    np.testing.assert_array_equal(loaded.predict(obs, state)[0], agent.predict(obs, state)[0])
    assert loaded.expected_cost() == pytest.approx(agent.expected_cost(), rel=1e-12)
    # file objects too (as SB3's save), and the SB3-signature class round-trips as itself
    model = CertaintyEquivalentModel("LinearPolicy", env, seed=0)
    _quiet_learn(model, 200)
    buf = io.BytesIO()
    assert model.save(buf) is None
    (tmp_path / "m.npz").write_bytes(buf.getvalue())
    again = CertaintyEquivalentAgent.load(tmp_path / "m.npz")
    assert type(again) is CertaintyEquivalentModel
    np.testing.assert_array_equal(again.K, model.K)
    # an unfitted agent saves and loads too
    CertaintyEquivalentAgent(env).save(tmp_path / "empty")
    assert BaseAgent.load(tmp_path / "empty.npz").A_hat is None


def test_train_model_and_zoo_entry_through_a_vec_env() -> None:
    from lqr_gym.rl.training import EvalProtocol, exact_linear_policy_cost, train_model
    from lqr_gym.rl.zoo import load_zoo_entry

    entry = load_zoo_entry("ce", "lqr_gym/Laplacian-v0", overrides={"n_timesteps": 2000, "n_envs": 2})
    protocol = EvalProtocol("lqr_gym/Laplacian-v0", n_episodes=5)
    trained = train_model(entry, seed=0, protocol=protocol, curve_points=2, curve_episodes=3)
    model = trained.model
    assert isinstance(model, CertaintyEquivalentModel)
    assert trained.timesteps == model.num_timesteps == 2000
    # the zoo entry fits every 500 steps; the curve (every 1000 steps) scores the fits at 1000 and 2000
    assert entry.hyperparams["fit_every"] == 500
    assert [p.timesteps for p in trained.curve] == [0, 1000, 2000]
    assert [h["timesteps"] for h in model.fit_history] == [500, 1000, 1500, 2000]
    env = _make("Laplacian-v0")
    p = env.unwrapped.problem
    err = np.hstack([model.A_hat, model.B_hat]) - np.hstack([p.A[0], p.B[0]])
    assert np.all(np.abs(err) < Z_TOL * _ols_standard_errors(model, p.noise_cov[0]))
    exact = exact_linear_policy_cost(trained.policy, env)
    assert exact == pytest.approx(model.expected_cost())
    assert _gap(env, model) < 0.05


@pytest.mark.parametrize("n_envs", [1, 2])
def test_fit_every_keeps_the_data_and_its_curve_points_are_the_prefix_fits(n_envs: int) -> None:
    """``fit_every`` adds intermediate fits without changing the data: the final gains equal one-shot learning's,
    and each learning-curve point is the policy a fresh agent reaches with that many steps (its data prefix)."""
    from lqr_gym.rl.training import EvalProtocol, train_model
    from lqr_gym.rl.zoo import load_zoo_entry

    env_id = "lqr_gym/Laplacian-v0"
    base = {"n_timesteps": 600, "n_envs": n_envs, "rollout_length": 40, "fit_every": None}
    one_shot = train_model(load_zoo_entry("ce", env_id, overrides=base), seed=3,
                           protocol=EvalProtocol(env_id, n_episodes=4), curve_points=3, curve_episodes=4)
    staged = train_model(load_zoo_entry("ce", env_id, overrides={**base, "fit_every": 200}), seed=3,
                         protocol=EvalProtocol(env_id, n_episodes=4), curve_points=3, curve_episodes=4)
    np.testing.assert_array_equal(staged.model.K, one_shot.model.K)
    for a, b in zip(staged.model.transitions(), one_shot.model.transitions(), strict=True):
        np.testing.assert_array_equal(a, b)
    assert [h["timesteps"] for h in staged.model.fit_history] == [200, 400, 600]
    assert [p.timesteps for p in one_shot.curve] == [0, 600]  # no intermediate policy without fit_every
    assert [p.timesteps for p in staged.curve] == [0, 200, 400, 600]
    for point in staged.curve[1:]:
        fresh = train_model(load_zoo_entry("ce", env_id, overrides={**base, "n_timesteps": point.timesteps}),
                            seed=3, protocol=EvalProtocol(env_id, n_episodes=4), curve_points=1, curve_episodes=4)
        assert point.mean_cost == pytest.approx(fresh.curve[-1].mean_cost, rel=1e-12)
    assert len({p.mean_cost for p in staged.curve}) == len(staged.curve)  # each fit is a different policy


# --------------------------------------------------------------------------- refusals
def test_bad_inputs_are_refused() -> None:
    env = _make("LinearPendulum-v0")
    with pytest.raises(InvalidArgumentError, match="env"):
        CertaintyEquivalentAgent(_make("PendulumSwingUp-v0"))
    with pytest.raises(InvalidArgumentError, match="exploration_std"):
        CertaintyEquivalentAgent(env, exploration_std=0.0)
    with pytest.raises(InvalidArgumentError, match="rollout_length"):
        CertaintyEquivalentAgent(env, rollout_length=0)
    for bad in (0.0, 1.5, float("nan")):
        with pytest.raises(InvalidArgumentError, match="restart_fraction"):
            CertaintyEquivalentAgent(env, restart_fraction=bad)
    with pytest.raises(ArgumentTypeError, match="fit_offset"):
        CertaintyEquivalentAgent(env, fit_offset="yes")  # type: ignore[arg-type]
    for bad_every in (0, -5):
        with pytest.raises(InvalidArgumentError, match="fit_every"):
            CertaintyEquivalentAgent(env, fit_every=bad_every)
    with pytest.raises(InvalidArgumentError, match="total_timesteps"):
        CertaintyEquivalentAgent(env).learn(0)
    with pytest.raises(InvalidArgumentError, match="policy"):
        CertaintyEquivalentModel("MlpPolicy", env)
    with pytest.raises(InvalidArgumentError, match="env"):
        CertaintyEquivalentAgent(problem=env.unwrapped.problem).learn(10)
    with pytest.raises(InvalidArgumentError, match="env"):
        CertaintyEquivalentAgent(env).set_env(_make("Laplacian-v0"))
