"""Agents: the PolicyPredictor plumbing of BaseAgent, LinearFeedbackAgent, LQRAgent, and safe save/load.

References used here are independent of the code under test: closed forms for scalar problems, gains
applied by hand from the solver's stacks, ``scipy.linalg.solve_discrete_are``, and files built by NumPy,
``zipfile`` and stable-baselines3 themselves.
"""

from __future__ import annotations

import json
import pickle
import typing
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg

import lqr_gym
from lqr_gym import LQProblem
from lqr_gym.agents import BaseAgent, LinearFeedbackAgent, LQRAgent, read_env
from lqr_gym.agents import io as agent_io
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError, NotStabilisableError
from lqr_gym.solvers import DareMethod, evaluate_linear_policy, expected_cost, solve_lqr

DT, ALPHA = 0.05, 10.0
A_PEND = np.array([[1 + 0.5 * DT**2 * ALPHA, DT], [ALPHA * DT, 1.0]])
B_PEND = np.array([[0.5 * DT**2], [DT]])


def pendulum(horizon: int = 30, **kw: Any) -> LQProblem:
    """The linear pendulum (2.1.3) built here, independently of the env modules."""
    kw.setdefault("x0_cov", 0.01 * np.eye(2))
    return LQProblem.create(A_PEND, B_PEND, np.diag([1.0, 0.1]), [[0.01]], horizon=horizon, **kw)


def affine_noisy(horizon: int = 25) -> LQProblem:
    return LQProblem.create(
        A_PEND, B_PEND, np.diag([1.0, 0.1]), [[0.01]], horizon=horizon, offset=[0.0, 0.02],
        noise_cov=1e-4 * np.eye(2), gx=[0.1, 0.0], Qf=np.eye(2), x0_mean=[0.05, 0.0], x0_cov=0.01 * np.eye(2),
    )


def time_varying(horizon: int = 12) -> LQProblem:
    rng = np.random.default_rng(3)
    A = np.stack([A_PEND + 0.01 * rng.standard_normal((2, 2)) for _ in range(horizon)])
    B = np.stack([B_PEND * (1 + 0.1 * t) for t in range(horizon)])
    return LQProblem.create(A, B, np.eye(2), [[0.1]], x0_cov=np.eye(2))


# --------------------------------------------------------------------------- predict: shapes and time
@pytest.mark.filterwarnings("ignore::lqr_gym.errors.StatelessPredictWarning")  # deliberate t = 0 probes
def test_single_and_batched_observations_give_matching_actions() -> None:
    agent = LQRAgent.from_problem(pendulum())
    xs = np.array([[0.1, -0.2], [0.3, 0.0], [-0.05, 0.4]])
    batch, state = agent.predict(xs)
    assert batch.shape == (3, 1) and batch.dtype == np.float64
    assert state is not None and state[0].tolist() == [1, 1, 1]
    for i, x in enumerate(xs):
        one, s1 = agent.predict(x)
        assert one.shape == (1,) and one.dtype == batch.dtype
        assert s1 is not None and s1[0].tolist() == [1]
        np.testing.assert_array_equal(one, batch[i])
    # the gain of t = 0, applied by hand
    np.testing.assert_allclose(batch, xs @ agent.solution.K[0].T, rtol=1e-14)


def test_time_index_follows_state_and_resets_on_episode_start() -> None:
    problem = time_varying()
    agent = LQRAgent.from_problem(problem)
    K = solve_lqr(problem).K
    x = np.array([[0.3, -0.1], [0.2, 0.5]])
    state = None
    for t in range(5):
        u, state = agent.predict(x, state, episode_start=np.array([t == 0, t == 0]))
        np.testing.assert_allclose(u[:, 0], [K[t][0] @ x[0], K[t][0] @ x[1]], rtol=1e-13)
    assert state is not None and state[0].tolist() == [5, 5]
    # env 1 starts a new episode: its counter restarts at 0, env 0 continues at t = 5
    u, state = agent.predict(x, state, episode_start=np.array([False, True]))
    np.testing.assert_allclose(u[:, 0], [K[5][0] @ x[0], K[0][0] @ x[1]], rtol=1e-13)
    assert state is not None and state[0].tolist() == [6, 1]
    # the caller's state array is never modified in place
    t_in = np.array([3, 4])
    agent.predict(x, (t_in,), episode_start=np.array([True, True]))
    assert t_in.tolist() == [3, 4]
    # a bare int array is accepted as the state too
    u2, s2 = agent.predict(x, np.array([5, 0]))
    np.testing.assert_allclose(u2[:, 0], [K[5][0] @ x[0], K[0][0] @ x[1]], rtol=1e-13)
    assert s2 is not None and s2[0].tolist() == [6, 1]


def test_time_index_past_the_horizon_raises() -> None:
    agent = LQRAgent.from_problem(pendulum(horizon=3))
    x = np.zeros(2)
    state = None
    for _ in range(3):
        _, state = agent.predict(x, state)
    with pytest.raises(InvalidArgumentError, match=r"state: time index t=3 is past the agent's horizon T=3"):
        agent.predict(x, state)
    # ... unless the episode restarts
    _, state = agent.predict(x, state, episode_start=np.array([True]))
    assert state is not None and state[0].tolist() == [1]


def test_stationary_agent_ignores_state_and_matches_dare() -> None:
    problem = pendulum()
    agent = LQRAgent.from_problem(problem, infinite_horizon=True)
    V = scipy.linalg.solve_discrete_are(A_PEND, B_PEND, 2 * np.diag([1.0, 0.1]), 2 * np.array([[0.01]]))
    K_ref = -np.linalg.solve(2 * 0.01 + B_PEND.T @ V @ B_PEND, B_PEND.T @ V @ A_PEND)
    x = np.array([[0.2, 0.1], [0.0, -0.3]])
    u, state = agent.predict(x, state=(np.array([999, 5]),))
    assert state is None
    np.testing.assert_allclose(u, x @ K_ref.T, rtol=1e-9)
    np.testing.assert_allclose(agent.V0, V, rtol=1e-9)
    eig = np.linalg.eigvals(A_PEND + B_PEND @ K_ref)
    np.testing.assert_allclose(np.sort_complex(agent.closed_loop_eigenvalues()), np.sort_complex(eig), rtol=1e-8)
    assert agent.spectral_radius < 1


def test_default_stationary_solve_is_accurate_on_badly_scaled_weights() -> None:
    """LinearPendulum-v0's weights are scaled by 1/σ₀² = 2.5e5; the default DARE solve must still be exact."""
    s = 0.002**-2
    problem = LQProblem.create(A_PEND, B_PEND, np.diag([1.0, 0.1]) * s, [[0.01 * s]], horizon=10,
                               x0_cov=0.002**2 * np.eye(2))
    agent = LQRAgent.from_problem(problem, infinite_horizon=True)
    assert agent.method == "doubling"
    V = scipy.linalg.solve_discrete_are(A_PEND, B_PEND, problem.Q[0], problem.R[0])
    np.testing.assert_allclose(agent.V0, V, rtol=1e-9)
    K_ref = -np.linalg.solve(problem.R[0] + B_PEND.T @ V @ B_PEND, B_PEND.T @ V @ A_PEND)
    np.testing.assert_allclose(agent.K, K_ref, rtol=1e-9)


def test_observe_time_feature_is_dropped() -> None:
    problem = pendulum(horizon=10)
    agent = LQRAgent.from_problem(problem, observe_time=True)
    assert agent.observation_width == 3
    u_with, _ = agent.predict(np.array([0.1, 0.2, 0.7]))  # the t/T feature does not enter the control
    u_plain, _ = LQRAgent.from_problem(problem).predict(np.array([0.1, 0.2]))
    np.testing.assert_array_equal(u_with, u_plain)
    with pytest.raises(InvalidArgumentError, match=r"observation: .*does not append it"):
        agent.predict(np.array([0.1, 0.2]))
    with pytest.raises(InvalidArgumentError, match=r"observation: .*observe_time=True"):
        LQRAgent.from_problem(problem).predict(np.array([0.1, 0.2, 0.3]))


@pytest.mark.parametrize(
    "obs",
    [np.zeros(3), np.zeros((2, 3)), np.zeros((1, 2, 2)), np.array([np.nan, 0.0]), np.array([[0.0, np.inf]]),
     np.zeros((0, 2)), [[1.0], [2.0]], np.zeros(())],
    ids=["wrong-n", "batch-wrong-n", "3d", "nan", "inf", "empty", "list-wrong-n", "scalar"],
)
def test_wrong_observations_are_refused(obs: Any) -> None:
    agent = LQRAgent.from_problem(pendulum())
    with pytest.raises(InvalidArgumentError) as info:
        agent.predict(obs)
    assert info.value.argument == "observation"


@pytest.mark.filterwarnings("ignore::lqr_gym.errors.StatelessPredictWarning")  # deliberate t = 0 probes
def test_observation_types_are_refused() -> None:
    agent = LQRAgent.from_problem(pendulum())
    for bad in ({"x": np.zeros(2)}, "0.1 0.2", None):
        with pytest.raises(ArgumentTypeError) as info:
            agent.predict(bad)  # type: ignore[arg-type]
        assert info.value.argument == "observation"
    # lists and float32 / int arrays of the right shape are fine
    agent.predict([0.1, 0.2])
    agent.predict(np.array([[1, 2]], dtype=np.int32))
    agent.predict(np.array([0.1, 0.2], dtype=np.float32))


@pytest.mark.parametrize(
    ("state", "episode_start", "argument"),
    [((np.array([0, 1]),), None, "state"), ((np.array([0.0]),), None, "state"), ((np.array([-1]),), None, "state"),
     ((np.array([0]), np.array([0])), None, "state"), (None, np.array([True, False]), "episode_start")],
    ids=["too-many", "float", "negative", "two-arrays", "episode-start-shape"],
)
def test_bad_state_is_refused(state: Any, episode_start: Any, argument: str) -> None:
    agent = LQRAgent.from_problem(pendulum())
    with pytest.raises(InvalidArgumentError) as info:
        agent.predict(np.zeros(2), state, episode_start)
    assert info.value.argument == argument


@pytest.mark.filterwarnings("ignore::lqr_gym.errors.StatelessPredictWarning")  # deliberate t = 0 probes
def test_action_dtype_is_consistent() -> None:
    agent = LQRAgent.from_problem(pendulum(), action_dtype=np.float32)
    for obs in (np.zeros(2), np.zeros((4, 2)), np.zeros(2, dtype=np.float32), [0.0, 1.0]):
        u, _ = agent.predict(obs)
        assert u.dtype == np.float32
    with pytest.raises(InvalidArgumentError, match="action_dtype"):
        LQRAgent.from_problem(pendulum(), action_dtype=np.int64)


# --------------------------------------------------------------------------- LQR quantities
def test_scalar_one_step_closed_form() -> None:
    """T = 1: u = −b qf a x/(r + b² qf), J* = (q + a² qf r/(r + b² qf)) E[x0²] (standard form)."""
    a, b, q, r, qf, mu0, s2 = 1.3, 0.7, 2.0, 0.5, 3.0, 0.4, 0.25
    problem = LQProblem.create([[a]], [[b]], [[q]], [[r]], horizon=1, Qf=[[qf]], x0_mean=[mu0], x0_cov=[[s2]])
    agent = LQRAgent.from_problem(problem)
    u, _ = agent.predict(np.array([1.0]))
    assert u[0] == pytest.approx(-b * qf * a / (r + b * b * qf), rel=1e-13)
    assert agent.expected_cost() == pytest.approx((q + a * a * qf * r / (r + b * b * qf)) * (mu0 * mu0 + s2), rel=1e-13)


@pytest.mark.parametrize("make", [pendulum, affine_noisy], ids=["pendulum", "affine-noisy"])
def test_expected_costs_match_the_solver_definitions(make: Any) -> None:
    problem = make()
    finite = LQRAgent.from_problem(problem)
    stationary = LQRAgent.from_problem(problem, infinite_horizon=True, method="scipy")
    assert finite.expected_cost() == expected_cost(problem, solve_lqr(problem))
    assert stationary.expected_cost() == pytest.approx(
        expected_cost(problem, evaluate_linear_policy(problem, stationary.K, stationary.k)), rel=1e-12
    )
    # the finite-horizon optimum is never worse than the stationary policy (analytic comparison)
    assert finite.expected_cost() <= stationary.expected_cost() * (1 + 1e-12)
    # LinearFeedbackAgent with the same gains has the same analytic cost
    assert LinearFeedbackAgent(finite.K, finite.k).expected_cost(problem) == pytest.approx(finite.expected_cost())


def test_finite_horizon_strictly_beats_stationary_on_a_short_horizon() -> None:
    problem = LQProblem.create([[1.0]], [[1.0]], [[0.01]], [[1.0]], horizon=5, Qf=[[100.0]], x0_cov=[[1.0]])
    finite = LQRAgent.from_problem(problem).expected_cost()
    stationary = LQRAgent.from_problem(problem, infinite_horizon=True).expected_cost()
    assert stationary > 2 * finite


def test_broken_motor_is_finite_horizon_only() -> None:
    """Two pendulums, the second one's motor broken (notes §2.2): not stabilisable."""
    A = scipy.linalg.block_diag(A_PEND, A_PEND)
    B = np.vstack([B_PEND, np.zeros((2, 1))])
    problem = LQProblem.create(A, B, np.eye(4), [[0.1]], horizon=20, x0_cov=0.01 * np.eye(4))
    agent = LQRAgent.from_problem(problem)
    assert np.isfinite(agent.expected_cost())
    for method in typing.get_args(DareMethod):  # whatever the DARE solver returns, no unstable K gets out
        with pytest.raises(NotStabilisableError, match=r"λ=1\.16"):
            LQRAgent.from_problem(problem, infinite_horizon=True, method=method)


def test_constructor_arguments_are_checked() -> None:
    with pytest.raises(ArgumentTypeError, match="problem"):
        LQRAgent("not a problem")  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError, match="method"):
        LQRAgent.from_problem(pendulum(), method="doubling")  # method without infinite_horizon
    with pytest.raises(InvalidArgumentError, match="method"):
        LQRAgent.from_problem(pendulum(), infinite_horizon=True, method="magic")  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError, match="problem"):
        LQRAgent.from_problem(time_varying(), infinite_horizon=True)
    with pytest.raises(InvalidArgumentError, match="k: has 3 time steps but K has 4"):
        LinearFeedbackAgent(np.zeros((4, 1, 2)), np.zeros((3, 1)))
    with pytest.raises(InvalidArgumentError, match="problem: has horizon"):
        LinearFeedbackAgent(np.zeros((4, 1, 2)), problem=pendulum(horizon=5))


def test_linear_feedback_agent_replays_open_loop_controls() -> None:
    controls = np.array([[0.5], [-0.25], [1.0]])
    agent = LinearFeedbackAgent(np.zeros((1, 2)), controls)  # K = 0, k_t = u_t: open-loop replay
    assert agent.horizon == 3
    state = None
    for t in range(3):
        u, state = agent.predict(np.array([9.0, 9.0]), state)
        assert u[0] == controls[t, 0]


# --------------------------------------------------------------------------- envs
def _env_or_skip(env_id: str, **kwargs: Any) -> gym.Env[Any, Any]:
    if env_id not in gym.registry:
        pytest.skip(f"{env_id} is not available yet")
    return gym.make(env_id, **kwargs)


def test_from_env_reads_problem_time_feature_and_action_dtype() -> None:
    env = _env_or_skip("lqr_gym/LinearPendulum-v0", horizon=40, observe_time=True)
    agent = LQRAgent.from_env(env)
    assert agent.problem is env.unwrapped.problem  # type: ignore[attr-defined]
    assert agent.observe_time and agent.horizon == 40
    assert agent.action_dtype == env.action_space.dtype
    obs, _ = env.reset(seed=1)
    u, _ = agent.predict(obs)
    assert env.action_space.contains(u)
    vec_agent = LQRAgent.from_env(gym.make_vec("lqr_gym/LinearPendulum-v0", num_envs=2, horizon=40,
                                               observe_time=True))
    np.testing.assert_array_equal(vec_agent.K, agent.K)
    assert vec_agent.observe_time


def test_from_env_refuses_an_env_without_lq_problem() -> None:
    env = gym.make("CartPole-v1")
    with pytest.raises(InvalidArgumentError) as info:
        LQRAgent.from_env(env)
    assert info.value.argument == "env"
    assert read_env(env).problem is None


# --------------------------------------------------------------------------- save / load
@pytest.mark.parametrize(
    "make",
    [
        lambda: LQRAgent.from_problem(pendulum()),
        lambda: LQRAgent.from_problem(affine_noisy(), infinite_horizon=True, method="value_iteration"),
        lambda: LQRAgent.from_problem(time_varying(), observe_time=True, action_dtype=np.float32),
        lambda: LinearFeedbackAgent(np.ones((1, 2)), [0.5]),
        lambda: LinearFeedbackAgent(np.zeros((3, 1, 2)), np.ones((3, 1)), problem=pendulum(horizon=3)),
    ],
    ids=["lqr", "lqr-inf-affine", "lqr-time-varying-observe-time", "linear-stationary", "linear-with-problem"],
)
def test_save_load_round_trip_gives_identical_actions(make: Any, tmp_path: Path) -> None:
    agent = make()
    written = agent.save(tmp_path / "agent")
    assert written == tmp_path / "agent.npz" and written.is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["agent.npz"]  # one file, no temporaries left
    for path in (tmp_path / "agent", tmp_path / "agent.npz", str(tmp_path / "agent")):
        loaded = BaseAgent.load(path)
        assert type(loaded) is type(agent)
        rng = np.random.default_rng(0)
        obs = rng.standard_normal((4, agent.observation_width))
        s1 = s2 = None
        for _ in range(3):
            u1, s1 = agent.predict(obs, s1)
            u2, s2 = loaded.predict(obs, s2)
            np.testing.assert_array_equal(u1, u2)
            assert u1.dtype == u2.dtype
        if agent.problem is not None:
            assert loaded.expected_cost() == pytest.approx(agent.expected_cost(), rel=1e-12)
    assert type(agent).load(tmp_path / "agent").horizon == agent.horizon


def test_save_appends_the_suffix_like_numpy(tmp_path: Path) -> None:
    agent = LinearFeedbackAgent(np.ones((1, 2)))
    assert agent.save(tmp_path / "a.npz").name == "a.npz"
    assert agent.save(tmp_path / "b.bin").name == "b.bin.npz"
    np.savez(tmp_path / "c.bin", x=np.zeros(1))
    assert (tmp_path / "c.bin.npz").is_file()  # numpy.savez does the same
    assert BaseAgent.load(tmp_path / "b.bin").action_dim == 1


def test_file_holds_arrays_and_json_header_not_pickle(tmp_path: Path) -> None:
    path = LQRAgent.from_problem(pendulum()).save(tmp_path / "agent")
    with np.load(path, allow_pickle=False) as npz:
        header = json.loads(str(npz[agent_io.HEADER_KEY][()]))
        assert all(npz[name].dtype == np.float64 for name in npz.files if name != agent_io.HEADER_KEY)
    assert header["format"] == "lqr_gym.agent" and header["format_version"] == 1
    assert header["class"] == "LQRAgent" and header["lqr_gym_version"] == lqr_gym.__version__
    assert header["metadata"]["params"]["infinite_horizon"] is False
    with zipfile.ZipFile(path) as zf:
        assert all(name.endswith(".npy") for name in zf.namelist())


def test_a_subclass_load_refuses_another_class(tmp_path: Path) -> None:
    LinearFeedbackAgent(np.ones((1, 2))).save(tmp_path / "lin")
    with pytest.raises(InvalidArgumentError, match="holds a LinearFeedbackAgent, not a LQRAgent"):
        LQRAgent.load(tmp_path / "lin")


def _rewrite(path: Path, out: Path, *, header: Any = None, arrays: dict[str, Any] | None = None,
             drop: tuple[str, ...] = ()) -> Path:
    """Copy an agent file, replacing the header and/or arrays (no validation: for building bad files)."""
    with np.load(path, allow_pickle=False) as npz:
        content = {name: npz[name] for name in npz.files if name not in drop}
    if header is not None:
        content[agent_io.HEADER_KEY] = np.array(json.dumps(header))
    content.update(arrays or {})
    np.savez(out, **content)
    return out


class _Boom:
    """Unpickling this would create a file: proof that load never unpickles."""

    def __init__(self, target: str) -> None:
        self.target = target

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (Path.touch, (Path(self.target),))


def test_load_refuses_corrupted_foreign_and_truncated_files(tmp_path: Path) -> None:
    good = LQRAgent.from_problem(pendulum()).save(tmp_path / "good")
    data = good.read_bytes()
    with np.load(good, allow_pickle=False) as npz:
        header = json.loads(str(npz[agent_io.HEADER_KEY][()]))

    bad: dict[str, Path] = {}
    (bad_path := tmp_path / "random.npz").write_bytes(np.random.default_rng(0).bytes(4096))
    bad["random bytes"] = bad_path
    (bad_path := tmp_path / "truncated.npz").write_bytes(data[: len(data) // 2])
    bad["truncated"] = bad_path
    flipped = bytearray(data)
    flipped[len(flipped) // 3] ^= 0xFF
    (bad_path := tmp_path / "flipped.npz").write_bytes(bytes(flipped))
    bad["corrupted byte"] = bad_path
    (bad_path := tmp_path / "empty.npz").write_bytes(b"")
    bad["empty"] = bad_path
    np.savez(tmp_path / "plain.npz", K=np.zeros((1, 2)), k=np.zeros(1))
    bad["plain np.savez"] = tmp_path / "plain.npz"
    with zipfile.ZipFile(tmp_path / "notnpz.npz", "w") as zf:
        zf.writestr("readme.txt", "hello")
    bad["zip that is not npz"] = tmp_path / "notnpz.npz"
    with zipfile.ZipFile(tmp_path / "sb3like.zip", "w") as zf:  # the layout of an SB3 model file
        zf.writestr("data", json.dumps({"policy_class": {":type:": "<class 'abc.ABCMeta'>"}}))
        zf.writestr("pytorch_variables.pth", b"PK\x03\x04")
        zf.writestr("policy.pth", b"\x80\x02}q\x00.")
        zf.writestr("_stable_baselines3_version", "2.9.0")
    bad["SB3-style zip"] = tmp_path / "sb3like.zip"
    sentinel = tmp_path / "pwned"
    np.save(tmp_path / "evil.npy", np.array([_Boom(str(sentinel))], dtype=object), allow_pickle=True)
    bad["pickle .npy"] = tmp_path / "evil.npy"
    with zipfile.ZipFile(tmp_path / "evil_member.npz", "w") as zf:
        zf.write(tmp_path / "evil.npy", "K.npy")
        zf.writestr(agent_io.HEADER_KEY + ".npy", (tmp_path / "evil.npy").read_bytes())
    bad["pickled members"] = tmp_path / "evil_member.npz"
    bad["wrong marker"] = _rewrite(good, tmp_path / "marker.npz", header={**header, "format": "other"})
    bad["future version"] = _rewrite(good, tmp_path / "version.npz", header={**header, "format_version": 99})
    bad["unknown class"] = _rewrite(good, tmp_path / "class.npz", header={**header, "class": "os.system"})
    bad["header lists other arrays"] = _rewrite(good, tmp_path / "listed.npz", header={**header, "arrays": ["K"]})
    bad["missing array"] = _rewrite(good, tmp_path / "missing.npz", drop=("k",),
                                    header={**header, "arrays": [a for a in header["arrays"] if a != "k"]})
    bad["float32 array"] = _rewrite(good, tmp_path / "f32.npz", arrays={"K": np.zeros((30, 1, 2), np.float32)})
    bad["NaN gain"] = _rewrite(good, tmp_path / "nan.npz", arrays={"K": np.full((30, 1, 2), np.nan)})
    bad["wrong gain shape"] = _rewrite(good, tmp_path / "shape.npz", arrays={"K": np.zeros((29, 1, 2))})
    bad["gains not of the problem"] = _rewrite(good, tmp_path / "gains.npz", arrays={"K": np.zeros((30, 1, 2))})
    bad["non-PSD problem"] = _rewrite(good, tmp_path / "psd.npz", arrays={"problem.Q": -np.eye(2)})
    extra_header = {**header, "arrays": sorted([*header["arrays"], "extra"])}
    bad["extra array"] = _rewrite(good, tmp_path / "extra.npz", header=extra_header, arrays={"extra": np.zeros(1)})
    bad["header not JSON"] = _rewrite(good, tmp_path / "notjson.npz", arrays={agent_io.HEADER_KEY: np.array("{x")})
    bad["header is an array"] = _rewrite(good, tmp_path / "hdr.npz", arrays={agent_io.HEADER_KEY: np.zeros(3)})

    for what, path in bad.items():
        with pytest.raises(InvalidArgumentError) as info:
            BaseAgent.load(path)
        assert info.value.argument == "path", what
    assert not sentinel.exists()
    with pytest.raises(InvalidArgumentError, match="no such file"):
        BaseAgent.load(tmp_path / "does-not-exist")
    with pytest.raises(InvalidArgumentError, match="path"):
        BaseAgent.load(123)  # type: ignore[arg-type]
    assert BaseAgent.load(good).horizon == 30  # the original is still fine


def test_real_sb3_model_file_is_refused(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import A2C

    model = A2C("MlpPolicy", gym.make("Pendulum-v1"), n_steps=4, device="cpu")
    model.save(tmp_path / "model.zip")
    with pytest.raises(InvalidArgumentError, match=r"path: .*is not an lqr_gym agent file"):
        BaseAgent.load(tmp_path / "model.zip")


def test_registry_dispatch_is_limited_to_registered_classes(tmp_path: Path) -> None:
    class Outsider(LinearFeedbackAgent):  # defined outside lqr_gym: not registered by default
        pass

    assert "Outsider" not in BaseAgent.registered()
    assert {"LQRAgent", "LinearFeedbackAgent"} <= set(BaseAgent.registered())
    Outsider(np.ones((1, 2))).save(tmp_path / "outsider")  # saved under its own class name ...
    with pytest.raises(InvalidArgumentError, match="unknown class 'Outsider'"):
        BaseAgent.load(tmp_path / "outsider")  # ... which load refuses to resolve

    class Insider(LinearFeedbackAgent, register=True):  # explicit opt-in
        pass

    try:
        Insider(np.ones((1, 2))).save(tmp_path / "insider")
        assert type(BaseAgent.load(tmp_path / "insider")) is Insider
        with pytest.raises(TypeError, match="already registered"):
            type("LQRAgent", (LinearFeedbackAgent,), {}, register=True)
    finally:
        BaseAgent._REGISTRY.pop("Insider", None)


def test_pickle_module_is_never_needed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Loading works with pickle disabled: proof it is not used."""
    path = LQRAgent.from_problem(pendulum()).save(tmp_path / "agent")

    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("pickle used")

    monkeypatch.setattr(pickle, "load", refuse)
    monkeypatch.setattr(pickle, "loads", refuse)
    assert BaseAgent.load(path).horizon == 30


def test_read_env_reads_gymnasium_and_sb3_vector_envs() -> None:
    """One reader for every env flavour: Gymnasium's get_attr takes no indices, SB3's does."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    gym_vec = gym.vector.SyncVectorEnv([lambda: gym.make("lqr_gym/LinearPendulum-v0") for _ in range(2)])
    sb3_vec = DummyVecEnv([lambda: gym.make("lqr_gym/LinearPendulum-v0")])
    single = gym.make("lqr_gym/LinearPendulum-v0").unwrapped.problem
    for env in (gym_vec, sb3_vec):
        info = read_env(env)
        assert info.problem is not None
        np.testing.assert_array_equal(info.problem.A, single.A)
        assert info.observe_time is False


# --------------------------------------------------------------------------- the state=None trap
def test_a_loop_that_drops_the_state_is_warned_once_and_passing_it_back_never_is(tmp_path: Path) -> None:
    """``predict(obs)`` in a loop acts as ``t = 0`` every step (the session-7 barrier bug): warned, once."""
    import warnings

    from lqr_gym.errors import StatelessPredictWarning

    problem = time_varying()
    agent = LQRAgent.from_problem(problem)
    K = solve_lqr(problem).K
    x = np.array([0.3, -0.1])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        u0, _ = agent.predict(x)  # one probe of t = 0: fine
        assert not caught
        for _ in range(4):
            u, _ = agent.predict(x)  # the bug: the returned state is dropped
            np.testing.assert_allclose(u, K[0] @ x, rtol=1e-13)  # always K_0, which is why it must warn
    assert [w.category for w in caught] == [StatelessPredictWarning]  # once per agent, not per call
    assert "state=None" in str(caught[0].message) and caught[0].filename == __file__  # points at the caller
    np.testing.assert_array_equal(u0, u)

    # the state passed back (as evaluate_policy does), an explicit initial state, or episode_start: no warning
    for fresh in (LQRAgent.from_problem(problem), LQRAgent.load(agent.save(tmp_path / "tv"))):
        with warnings.catch_warnings():
            warnings.simplefilter("error", StatelessPredictWarning)
            state = None
            for t in range(problem.horizon):
                u, state = fresh.predict(x, state)
                np.testing.assert_allclose(u, K[t] @ x, rtol=1e-13)
            for _ in range(3):
                fresh.predict(x, fresh.initial_state())
                fresh.predict(x, None, episode_start=True)
            fresh.predict(x)  # a None after stateful calls is a first call again
    # a stationary agent has no time index to lose
    stationary = LQRAgent.from_problem(pendulum(), infinite_horizon=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error", StatelessPredictWarning)
        for _ in range(3):
            stationary.predict(x)
