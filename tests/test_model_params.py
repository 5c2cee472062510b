"""Dynamics models serialise their own parameters; iLQR agent files keep the model (and MPC) through them."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from numpy.typing import ArrayLike

import lqr_gym  # noqa: F401  (registers the envs)
from lqr_gym.agents.ilqr import ILQRAgent
from lqr_gym.costs import QuadraticCost
from lqr_gym.dynamics import AffineModel, CartPoleModel, DynamicsModel, FunctionDynamics, PendulumModel
from lqr_gym.dynamics import base as dynamics_base
from lqr_gym.dynamics.base import FloatArray, model_class, model_key, registered_models
from lqr_gym.errors import InvalidArgumentError, ModelSerializationError


class DraggedMass(DynamicsModel):
    """A user model (defined outside lqr_gym): a unit mass with linear drag, Euler step ``dt``."""

    n = 2
    m = 1

    def __init__(self, drag: float = 0.3, dt: float = 0.1) -> None:
        self.drag, self.dt = float(drag), float(dt)

    def params(self) -> dict[str, Any]:
        return {"drag": self.drag, "dt": self.dt}

    def step(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        xa, ua = self._xu(x, u)
        p, v = xa[..., 0], xa[..., 1]
        return np.stack([p + self.dt * v, v + self.dt * (ua[..., 0] - self.drag * v * np.abs(v))], axis=-1)

    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        xa, _ = self._xu(x, u)
        lead = xa.shape[:-1]
        A = np.zeros((*lead, 2, 2))
        A[..., 0, 0] = 1.0
        A[..., 0, 1] = self.dt
        A[..., 1, 1] = 1.0 - 2.0 * self.dt * self.drag * np.abs(xa[..., 1])
        B = np.zeros((*lead, 2, 1))
        B[..., 1, 0] = self.dt
        return A, B

    def hessians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        xa, _ = self._xu(x, u)
        lead = xa.shape[:-1]
        fxx = np.zeros((*lead, 2, 2, 2))
        fxx[..., 1, 1, 1] = -2.0 * self.dt * self.drag * np.sign(xa[..., 1])
        return fxx, np.zeros((*lead, 2, 2, 1)), np.zeros((*lead, 2, 1, 1))


def _actions_along_episode(agent: ILQRAgent, env_id: str, seed: int, steps: int) -> FloatArray:
    """The agent's actions over ``steps`` steps of one seeded episode (replanning with MPC at every step)."""
    env = gym.make(env_id)
    try:
        obs, _ = env.reset(seed=seed)
        out = []
        start = True
        for _ in range(steps):
            action, _ = agent.predict(obs[None], None, episode_start=np.array([start]), deterministic=True)
            start = False
            out.append(action[0])
            obs, *_ = env.step(action[0])
        return np.array(out)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ["lqr_gym/PendulumSwingUp-v0", "lqr_gym/CartPoleSwingUp-v0"])
def test_save_load_keeps_the_model_and_mpc(env_id: str, tmp_path: Path) -> None:
    env = gym.make(env_id)
    agent = ILQRAgent.from_env(env, mpc=True, replan_every=2, mpc_max_iter=2, max_iter=5)
    env.close()
    loaded = ILQRAgent.load(agent.save(tmp_path / "agent"))
    assert loaded.mpc and loaded.can_plan and loaded.replan_every == 2
    assert type(loaded.model) is type(agent.model)
    assert loaded.model is not None and agent.model is not None
    assert loaded.model.params() == agent.model.params()
    x, u = np.array([0.3, -0.2] * (agent.model.n // 2)), np.array([0.7])
    np.testing.assert_array_equal(loaded.model.step(x, u), agent.model.step(x, u))
    # the replanned actions (MPC at t = 2, 4) agree with the original agent's
    np.testing.assert_allclose(_actions_along_episode(loaded, env_id, 3, 5),
                               _actions_along_episode(agent, env_id, 3, 5), atol=1e-9)


@pytest.mark.parametrize("model", [PendulumModel(g=9.0, l=0.8, mass=1.3, dt=0.02, friction=0.1),
                                   CartPoleModel(m_cart=2.0, m_pole=0.2, half_length=0.4, g=9.7, dt=0.01),
                                   AffineModel([[1.0, 0.1], [0.0, 1.0]], [[0.0], [0.1]], c=[0.01, -0.02], dt=0.1),
                                   DraggedMass(drag=0.5, dt=0.05)])
def test_params_round_trip_through_json(model: DynamicsModel) -> None:
    spec = json.loads(json.dumps(model.to_json(), allow_nan=False))
    assert spec["class"] == model_key(type(model))
    clone = DynamicsModel.from_json(spec)
    assert type(clone) is type(model) and clone is not model
    rng = np.random.default_rng(0)
    X, U = rng.normal(size=(7, model.n)), rng.normal(size=(7, model.m))
    np.testing.assert_array_equal(clone.step(X, U), model.step(X, U))
    for a, b in zip(clone.jacobians(X, U), model.jacobians(X, U), strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_user_model_registers_itself_and_round_trips_in_an_agent_file(tmp_path: Path) -> None:
    assert registered_models()[model_key(DraggedMass)] is DraggedMass
    assert model_class(model_key(DraggedMass)) is DraggedMass

    class Local(DraggedMass):  # defined at run time: registered too (by module and qualified name)
        pass

    assert model_class(model_key(Local)) is Local and "<locals>" in model_key(Local)
    model = DraggedMass(drag=0.4, dt=0.1)
    cost = QuadraticCost(np.diag([1.0, 0.1]), 0.01 * np.eye(1), Qf=10 * np.eye(2), x_goal=[1.0, 0.0])
    agent = ILQRAgent(model, cost, 20, x0_mean=[0.0, 0.0], mpc=True, mpc_max_iter=3, max_iter=20)
    loaded = ILQRAgent.load(agent.save(tmp_path / "user"))
    assert type(loaded.model) is DraggedMass and loaded.mpc and loaded.model is not model
    assert loaded.model.params() == model.params()
    x = np.array([[0.2, -0.1]])
    for t in range(3):  # replanning from an off-plan state gives the same actions
        a, _ = agent.predict(x, None, episode_start=np.array([t == 0]))
        b, _ = loaded.predict(x, None, episode_start=np.array([t == 0]))
        np.testing.assert_allclose(a, b, atol=1e-9)
        x = model.step(x, a)


def test_a_model_that_cannot_serialise_makes_save_raise(tmp_path: Path) -> None:
    inner = PendulumModel()
    model = FunctionDynamics(inner.step, 2, 1, dt=inner.dt)
    cost = QuadraticCost(np.eye(2), np.eye(1), x_goal=[0.0, 0.0])
    agent = ILQRAgent(model, cost, 10, x0_mean=[0.1, 0.0], mpc=True, max_iter=3)
    with pytest.raises(ModelSerializationError, match="FunctionDynamics cannot be saved"):
        agent.save(tmp_path / "fd")
    assert not list(tmp_path.iterdir())  # nothing half-written

    class NotJson(DraggedMass):
        def params(self) -> dict[str, Any]:
            return {"drag": np.float64("nan"), "dt": self.dt}

    with pytest.raises(ModelSerializationError, match="JSON-safe"):
        ILQRAgent(NotJson(), cost, 10, x0_mean=[0.1, 0.0], max_iter=3).save(tmp_path / "nan")


def test_loading_an_unknown_model_class_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    class Vanishing(DraggedMass):
        pass

    cost = QuadraticCost(np.eye(2), np.eye(1), x_goal=[0.0, 0.0])
    path = ILQRAgent(Vanishing(), cost, 10, x0_mean=[0.1, 0.0], mpc=True, max_iter=3).save(tmp_path / "v")
    monkeypatch.delitem(dynamics_base._REGISTRY, model_key(Vanishing))  # as in a process that never defined it
    with pytest.raises(ModelSerializationError, match="unknown model class") as info:
        ILQRAgent.load(path)
    assert info.value.argument == "path" and isinstance(info.value, InvalidArgumentError)
    with pytest.raises(ModelSerializationError, match="unknown model class"):
        model_class("os:system")


def test_from_params_refuses_bad_parameters() -> None:
    with pytest.raises(ModelSerializationError, match="does not take"):
        PendulumModel.from_params({"g": 9.8, "length": 1.0})
    with pytest.raises(ModelSerializationError, match="string keys"):
        PendulumModel.from_params([("g", 9.8)])  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError, match="dt"):
        PendulumModel.from_params({"dt": -1.0})
    with pytest.raises(ModelSerializationError, match="malformed"):
        DynamicsModel.from_json({"class": model_key(PendulumModel)})


def test_legacy_bare_names_of_the_built_in_models_still_load() -> None:
    old = {"class": "PendulumModel", "params": {"g": 10.0, "l": 1.0, "m": 1.0, "dt": 0.05, "friction": 0.0}}
    assert type(DynamicsModel.from_json(old)) is PendulumModel
    assert model_class("CartPoleModel") is CartPoleModel


def test_agent_files_that_store_the_pendulum_mass_as_m_still_load(tmp_path: Path) -> None:
    """Before the (T, n, m) rename the pendulum's mass was the parameter ``"m"``; such files keep their mass."""
    from lqr_gym.agents import io

    model = PendulumModel(g=9.5, l=0.9, mass=1.3, dt=0.05, friction=0.1)
    assert model.params() == {"g": 9.5, "l": 0.9, "mass": 1.3, "dt": 0.05, "friction": 0.1} and model.m == 1
    cost = QuadraticCost(np.diag([1.0, 0.1]), 0.01 * np.eye(1), Qf=10 * np.eye(2), wrap=(0,))
    agent = ILQRAgent(model, cost, 15, x0_mean=[np.pi, 0.0], mpc=True, mpc_max_iter=2, max_iter=5)
    arrays, header, _ = io.read_agent_file(agent.save(tmp_path / "new"))
    metadata = json.loads(json.dumps(header["metadata"]))
    params = metadata["params"]["model"]["params"]
    params["m"] = params.pop("mass")  # the file an earlier version wrote
    old = io.write_agent_file(tmp_path / "old", arrays, cls_name=header["class"], metadata=metadata,
                              version=header["lqr_gym_version"])
    loaded = ILQRAgent.load(old)
    assert isinstance(loaded.model, PendulumModel) and loaded.mpc
    assert loaded.model.mass == 1.3 and loaded.model.m == 1  # the stored number keeps its meaning
    assert loaded.model.params() == model.params()
    x, u = np.array([0.4, -0.3]), np.array([0.7])
    np.testing.assert_array_equal(loaded.model.step(x, u), model.step(x, u))
    assert PendulumModel.from_params({"m": 2.0}).mass == 2.0
    with pytest.raises(ModelSerializationError, match="does not take"):
        PendulumModel.from_params({"m": 2.0, "mass": 2.0})
