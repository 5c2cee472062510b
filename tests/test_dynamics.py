"""Nonlinear models, their analytic derivatives, the three linearisation methods and the task costs.

References are independent of the code under test: central finite differences, torch autodiff of
separately written torch versions of the models (Gymnasium's cart-pole formulas), Gymnasium's own
``CartPoleEnv`` step, closed-form values, and the linear env's ``A, B``.
"""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from lqr_gym.costs import QuadraticCost, swingup_cost
from lqr_gym.dynamics import (
    CartPoleModel,
    DynamicsModel,
    FunctionDynamics,
    PendulumModel,
    linearize_autodiff,
    linearize_finite_differences,
    linearize_statistical,
    wrap_angle,
)
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError

torch = pytest.importorskip("torch")

RNG = np.random.default_rng(20240501)


# ---------------------------------------------------------------------- independent references
def torch_pendulum(g: float, l: float, m: float, dt: float, friction: float):
    def f(x, u):
        acc = g / l * torch.sin(x[0]) + (u[0] - friction * x[1]) / (m * l * l)
        return torch.stack([x[0] + dt * x[1] + 0.5 * dt * dt * acc, x[1] + dt * acc])

    return f


def torch_cartpole(mc: float, mp: float, l: float, g: float, dt: float):
    """Gymnasium CartPole-v1's formulas (temp / thetaacc / xacc), Taylor step."""

    def f(x, u):
        M = mc + mp
        s, c = torch.sin(x[2]), torch.cos(x[2])
        temp = (u[0] + mp * l * x[3] ** 2 * s) / M
        thacc = (g * s - c * temp) / (l * (4.0 / 3.0 - mp * c**2 / M))
        xacc = temp - mp * l * thacc * c / M
        return torch.stack(
            [
                x[0] + dt * x[1] + 0.5 * dt * dt * xacc,
                x[1] + dt * xacc,
                x[2] + dt * x[3] + 0.5 * dt * dt * thacc,
                x[3] + dt * thacc,
            ]
        )

    return f


def torch_derivatives(f, x: np.ndarray, u: np.ndarray):
    """A, B, fxx, fxu, fuu of ``f`` at one point by torch autodiff (jacobian of jacobian)."""
    xt = torch.tensor(x, dtype=torch.float64)
    ut = torch.tensor(u, dtype=torch.float64)
    A, B = torch.autograd.functional.jacobian(f, (xt, ut))
    H = torch.autograd.functional.hessian  # noqa: F841 - per output component below
    n, m = len(x), len(u)
    fxx = np.zeros((n, n, n))
    fxu = np.zeros((n, n, m))
    fuu = np.zeros((n, m, m))
    for i in range(n):
        (hxx, hxu), (_, huu) = torch.autograd.functional.hessian(lambda a, b, i=i: f(a, b)[i], (xt, ut))
        fxx[i], fxu[i], fuu[i] = hxx.numpy(), hxu.numpy(), huu.numpy()
    return A.numpy(), B.numpy(), fxx, fxu, fuu


def fd_jacobians(step, x, u, eps=1e-6):
    n, m = len(x), len(u)
    A = np.zeros((n, n))
    B = np.zeros((n, m))
    for a in range(n):
        e = np.zeros(n)
        e[a] = eps
        A[:, a] = (step(x + e, u) - step(x - e, u)) / (2 * eps)
    for b in range(m):
        e = np.zeros(m)
        e[b] = eps
        B[:, b] = (step(x, u + e) - step(x, u - e)) / (2 * eps)
    return A, B


def fd_second(step, x, u, h=1e-4):
    """Second derivatives of ``step`` by central second differences over z = (x, u)."""
    n, m = len(x), len(u)
    nz = n + m
    z = np.concatenate([x, u])

    def f(zz):
        return step(zz[:n], zz[n:])

    H = np.zeros((n, nz, nz))
    for a in range(nz):
        for b in range(nz):
            ea = np.zeros(nz)
            eb = np.zeros(nz)
            ea[a] = h
            eb[b] = h
            H[:, a, b] = (f(z + ea + eb) - f(z + ea - eb) - f(z - ea + eb) + f(z - ea - eb)) / (4 * h * h)
    return H[:, :n, :n], H[:, :n, n:], H[:, n:, n:]


PENDULUMS = [PendulumModel(), PendulumModel(g=9.81, l=0.7, mass=1.3, dt=0.02, friction=0.4)]
CARTPOLES = [CartPoleModel(), CartPoleModel(m_cart=0.7, m_pole=0.3, half_length=0.3, g=9.81, dt=0.02)]


def torch_version(model: DynamicsModel):
    if isinstance(model, PendulumModel):
        return torch_pendulum(model.g, model.l, model.mass, model.dt, model.friction)
    assert isinstance(model, CartPoleModel)
    return torch_cartpole(model.m_cart, model.m_pole, model.half_length, model.g, model.dt)


def random_points(model: DynamicsModel, T: int = 6):
    X = RNG.normal(size=(T, model.n)) * 2.0
    U = RNG.normal(size=(T, model.m)) * 5.0
    return X, U


# ---------------------------------------------------------------------- pendulum vs the linear task
def test_pendulum_jacobian_at_upright_is_the_corrected_notes_formula():
    dt, alpha = 0.05, 10.0
    A, B = PendulumModel().jacobians(np.zeros((1, 2)), np.zeros((1, 1)))
    assert_array_equal(A[0], np.array([[1 + 0.5 * dt**2 * alpha, dt], [alpha * dt, 1.0]]))
    assert_array_equal(B[0], np.array([[0.5 * dt**2], [dt]]))


@pytest.mark.parametrize(
    "params", [{}, {"g": 9.81, "l": 0.7, "m": 1.3, "dt": 0.02}, {"g": 3.0, "l": 2.0, "m": 0.25, "dt": 0.1}]
)
def test_pendulum_jacobian_at_upright_equals_linear_pendulum_env(params):
    """DESIGN.md: nonlinear and linear pendulums are the same physics (exactly, at the defaults)."""
    import gymnasium as gym

    import lqr_gym  # noqa: F401 - registers the envs

    assert importlib.util.find_spec("lqr_gym.envs.linear_pendulum") is not None
    env = gym.make("lqr_gym/LinearPendulum-v0", units="physical", **params)
    problem = env.unwrapped.problem
    model_params = {("mass" if key == "m" else key): value for key, value in params.items()}  # env kwarg m
    A, B = PendulumModel(**model_params).jacobians(np.zeros(2), np.zeros(1))
    if not params:
        assert_array_equal(A, problem.A[0])
        assert_array_equal(B, problem.B[0])
    assert_allclose(A, problem.A[0], rtol=1e-15, atol=1e-15)
    assert_allclose(B, problem.B[0], rtol=1e-15, atol=1e-15)
    env.close()


def test_pendulum_step_closed_form():
    model = PendulumModel(g=9.0, l=2.0, mass=0.5, dt=0.1, friction=0.2)
    th, om, tau = 0.7, -1.3, 0.9
    acc = 9.0 / 2.0 * math.sin(th) + (tau - 0.2 * om) / (0.5 * 4.0)
    assert_allclose(model.step([th, om], [tau]), [th + 0.1 * om + 0.005 * acc, om + 0.1 * acc], rtol=1e-15)


# ---------------------------------------------------------------------- cart-pole vs Gymnasium
def test_cartpole_accelerations_match_gymnasium_cartpole():
    import gymnasium as gym

    env = gym.make("CartPole-v1").unwrapped
    model = CartPoleModel(dt=env.tau)
    for _ in range(10):
        state = RNG.normal(size=4) * np.array([1.0, 2.0, 1.5, 3.0])
        F = float(RNG.uniform(1.0, 20.0))
        env.force_mag = F
        env.state = state.copy()
        env.steps_beyond_terminated = None
        nxt, *_ = env.step(1)  # pushes with +force_mag, explicit Euler: v' = v + tau * acc
        acc_gym = (np.asarray(nxt)[[1, 3]] - state[[1, 3]]) / env.tau
        assert_allclose(model.accelerations(state[2], state[3], F), acc_gym, rtol=1e-5, atol=1e-5)
        # Gymnasium returns float32 observations, hence the tolerance


def test_cartpole_rest_and_hanging_are_equilibria():
    model = CartPoleModel()
    for x in ([0.3, 0.0, 0.0, 0.0], [-1.0, 0.0, math.pi, 0.0]):
        assert_allclose(model.step(x, [0.0]), x, atol=1e-15)


# ---------------------------------------------------------------------- analytic derivatives
@pytest.mark.parametrize("model", PENDULUMS + CARTPOLES, ids=repr)
def test_jacobians_match_finite_differences_and_autodiff(model: DynamicsModel):
    X, U = random_points(model)
    A, B = model.jacobians(X, U)
    assert A.shape == (len(X), model.n, model.n) and B.shape == (len(X), model.n, model.m)
    f = torch_version(model)
    for t in range(len(X)):
        Af, Bf = fd_jacobians(model.step, X[t], U[t])
        assert_allclose(A[t], Af, atol=2e-8)
        assert_allclose(B[t], Bf, atol=2e-8)
        At, Bt, *_ = torch_derivatives(f, X[t], U[t])
        assert_allclose(A[t], At, rtol=1e-12, atol=1e-12)
        assert_allclose(B[t], Bt, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("model", PENDULUMS + CARTPOLES, ids=repr)
def test_hessians_match_finite_differences_and_autodiff(model: DynamicsModel):
    X, U = random_points(model, T=4)
    fxx, fxu, fuu = model.hessians(X, U)
    n, m = model.n, model.m
    assert fxx.shape == (4, n, n, n) and fxu.shape == (4, n, n, m) and fuu.shape == (4, n, m, m)
    assert_allclose(fxx, np.swapaxes(fxx, 2, 3), atol=1e-14)
    f = torch_version(model)
    for t in range(len(X)):
        _, _, txx, txu, tuu = torch_derivatives(f, X[t], U[t])
        assert_allclose(fxx[t], txx, rtol=1e-10, atol=1e-12)
        assert_allclose(fxu[t], txu, rtol=1e-10, atol=1e-12)
        assert_allclose(fuu[t], tuu, rtol=1e-10, atol=1e-12)
        hxx, hxu, huu = fd_second(model.step, X[t], U[t])
        assert_allclose(fxx[t], hxx, atol=2e-6)
        assert_allclose(fxu[t], hxu, atol=2e-6)
        assert_allclose(fuu[t], huu, atol=2e-6)


@pytest.mark.parametrize("model", [PENDULUMS[1], CARTPOLES[0]], ids=repr)
def test_step_is_vectorised_over_leading_dims(model: DynamicsModel):
    X = RNG.normal(size=(3, 5, model.n))
    U = RNG.normal(size=(3, 5, model.m))
    Y = model.step(X, U)
    A, B = model.jacobians(X, U)
    fxx, _, _ = model.hessians(X, U)
    assert Y.shape == X.shape and Y.dtype == np.float64
    for i in range(3):
        for j in range(5):
            assert_array_equal(Y[i, j], model.step(X[i, j], U[i, j]))
            assert_array_equal(A[i, j], model.jacobians(X[i, j], U[i, j])[0])
            assert_array_equal(B[i, j], model.jacobians(X[i, j], U[i, j])[1])
            assert_array_equal(fxx[i, j], model.hessians(X[i, j], U[i, j])[0])
    # broadcasting one control over many states
    assert_array_equal(model.step(X[0], U[0, 0]), model.step(X[0], np.broadcast_to(U[0, 0], (5, model.m))))


def test_rollout():
    model = CartPoleModel()
    U = RNG.normal(size=(7, 1))
    X = model.rollout([0.0, 0.0, 0.2, 0.0], U)
    assert X.shape == (8, 4)
    x = np.array([0.0, 0.0, 0.2, 0.0])
    for t in range(7):
        x = model.step(x, U[t])
        assert_array_equal(X[t + 1], x)
    with pytest.raises(InvalidArgumentError, match="U"):
        model.rollout(np.zeros(4), np.zeros((7, 2)))


def test_model_parameters_are_validated():
    with pytest.raises(InvalidArgumentError, match=r"^l:"):
        PendulumModel(l=0.0)
    with pytest.raises(InvalidArgumentError, match="dt"):
        PendulumModel(dt=float("nan"))
    with pytest.raises(ArgumentTypeError, match="m_pole"):
        CartPoleModel(m_pole="heavy")  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError, match="x"):
        PendulumModel().step(np.zeros(3), np.zeros(1))


# ---------------------------------------------------------------------- the three linearisations
@pytest.mark.parametrize("model", [PENDULUMS[0], PENDULUMS[1], CARTPOLES[0]], ids=repr)
def test_three_linearisation_methods_agree(model: DynamicsModel):
    X, U = random_points(model, T=8)
    A, B = model.jacobians(X, U)
    Afd, Bfd = linearize_finite_differences(model.step, X, U)
    Afv, Bfv = linearize_finite_differences(model.step, X, U, vectorized=True)
    Aad, Bad = linearize_autodiff(torch_version(model), X, U)
    Ast, Bst = linearize_statistical(model.step, X, U, scale=1e-2, rng=0, vectorized=True)
    assert Afd.shape == A.shape and Bst.shape == B.shape
    assert_allclose(Afd, A, atol=1e-8)
    assert_allclose(Bfd, B, atol=1e-8)
    assert_allclose(Afv, Afd, atol=1e-12)
    assert_allclose(Bfv, Bfd, atol=1e-12)
    assert_allclose(Aad, A, rtol=1e-12, atol=1e-13)
    assert_allclose(Bad, B, rtol=1e-12, atol=1e-13)
    assert_allclose(Ast, A, atol=1e-3)  # O(scale²) from third derivatives
    assert_allclose(Bst, B, atol=1e-3)
    # smaller deviations, closer fit: the statistical estimate converges to the Jacobian
    Ast2, _ = linearize_statistical(model.step, X, U, scale=1e-4, rng=1, vectorized=True)
    assert np.abs(Ast2 - A).max() < np.abs(Ast - A).max()


def test_statistical_linearisation_is_exact_for_quadratic_dynamics_and_seeded():
    Aq = np.array([[1.0, 0.1], [0.2, 0.9]])
    Bq = np.array([[0.0], [0.5]])

    def quad(x, u):
        return Aq @ x + Bq @ u + np.array([x[0] * x[1], u[0] ** 2])

    x = np.array([[0.3, -0.2]])
    u = np.array([[0.4]])
    A, B = linearize_statistical(quad, x, u, n_samples=12, scale=0.5, rng=3)
    assert_allclose(A[0], Aq + np.array([[-0.2, 0.3], [0.0, 0.0]]), atol=1e-12)
    assert_allclose(B[0], Bq + np.array([[0.0], [0.8]]), atol=1e-12)
    again = linearize_statistical(quad, x, u, n_samples=12, scale=0.5, rng=3)
    assert_array_equal(again[0], A)


def test_single_point_linearisation_shapes():
    model = PendulumModel()
    A, B = linearize_finite_differences(model.step, np.array([0.1, 0.2]), np.array([0.3]))
    assert A.shape == (2, 2) and B.shape == (2, 1)


# ---------------------------------------------------------------------- FunctionDynamics
@pytest.mark.parametrize("method", ["finite_differences", "autodiff", "statistical"])
def test_function_dynamics_matches_the_analytic_model(method):
    model = CARTPOLES[0]
    step = torch_version(model) if method == "autodiff" else model.step
    fd = FunctionDynamics(step, 4, 1, model.dt, method=method)
    X, U = random_points(model, T=3)
    assert_allclose(fd.step(X, U), model.step(X, U), rtol=1e-13, atol=1e-13)
    A, B = fd.jacobians(X, U)
    tol = 1e-3 if method == "statistical" else 1e-7
    assert_allclose(A, model.jacobians(X, U)[0], atol=tol)
    assert_allclose(B, model.jacobians(X, U)[1], atol=tol)
    for got, want in zip(fd.hessians(X, U), model.hessians(X, U), strict=True):
        assert_allclose(got, want, atol=2e-6 if method != "autodiff" else 1e-8)
    assert_allclose(fd.rollout(X[0], U), model.rollout(X[0], U), rtol=1e-12, atol=1e-12)


def blows_up(x, u):
    """Fine until the angle passes 1 rad, then NaN."""
    if x[0] > 1.0:
        return np.array([np.nan, x[1]])
    return np.array([x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]])


def test_nan_user_dynamics_are_refused_naming_function_and_time_step():
    X = np.array([[0.0, 1.0], [0.5, 1.0], [1.5, 1.0]])
    U = np.zeros((3, 1))
    with pytest.raises(InvalidArgumentError, match=r"blows_up.*time step t=2"):
        linearize_finite_differences(blows_up, X, U)
    with pytest.raises(InvalidArgumentError, match=r"blows_up.*time step t=2"):
        linearize_statistical(blows_up, X, U, rng=0)
    fdyn = FunctionDynamics(blows_up, 2, 1, 0.1)
    with pytest.raises(InvalidArgumentError, match=r"blows_up.*t=2"):
        fdyn.jacobians(X, U)
    with pytest.raises(InvalidArgumentError, match=r"rollout failed at time step t=5: .*blows_up.*NaN"):
        fdyn.rollout([0.55, 1.0], np.zeros((10, 1)))  # θ_t = 0.55 + 0.1·t passes 1 at t = 5

    def torch_blows_up(x, u):
        return torch.stack([torch.log(x[0]), x[1] + u[0]])

    with pytest.raises(InvalidArgumentError, match=r"torch_blows_up.*time step t=1"):
        linearize_autodiff(torch_blows_up, np.array([[1.0, 0.0], [-1.0, 0.0]]), np.zeros((2, 1)))


def test_function_dynamics_refuses_bad_arguments():
    with pytest.raises(ArgumentTypeError, match="step"):
        FunctionDynamics("not callable", 2, 1, 0.1)  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError, match="method"):
        FunctionDynamics(blows_up, 2, 1, 0.1, method="guess")  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError, match="step"):
        FunctionDynamics(lambda x, u: x[:1], 2, 1, 0.1).step(np.zeros(2), np.zeros(1))
    with pytest.raises(InvalidArgumentError, match="x"):
        linearize_finite_differences(blows_up, np.array([[np.nan, 0.0]]), np.zeros((1, 1)))


# ---------------------------------------------------------------------- costs
def test_wrap_angle_range():
    th = np.array([-3 * np.pi, -np.pi, -0.5, 0.0, np.pi, np.pi + 0.1, 7.0])
    w = wrap_angle(th)
    assert np.all(w > -np.pi) and np.all(w <= np.pi)
    assert_allclose(np.cos(w), np.cos(th), atol=1e-12)
    assert_allclose(np.sin(w), np.sin(th), atol=1e-12)
    assert w[4] == np.pi and w[1] == np.pi and w[3] == 0.0
    inside = RNG.uniform(-np.pi, np.pi, 100)
    assert_array_equal(wrap_angle(inside), inside)


def test_swingup_cost_hand_computed():
    c = swingup_cost()
    # stage at (θ, θ̇, u) = (2π + 0.5, −2, 1.5): θ wraps to 0.5
    assert_allclose(c.stage([2 * np.pi + 0.5, -2.0], [1.5]), 0.25 + 0.1 * 4 + 0.01 * 2.25, rtol=1e-12)
    # terminal 100θ² + 10θ̇² at (−0.1, 0.3), and θ = 3π ≡ π
    assert_allclose(c.terminal([-0.1, 0.3]), 100 * 0.01 + 10 * 0.09, rtol=1e-12)
    assert_allclose(c.terminal([3 * np.pi, 0.0]), 100 * np.pi**2, rtol=1e-12)
    X = np.array([[np.pi, 0.0], [3.0, 0.2], [3.1, -0.1]])
    U = np.array([[1.0], [-2.0]])
    want = (np.pi**2 + 0.01) + (9 + 0.004 + 0.04) + (100 * 3.1**2 + 10 * 0.01)
    assert_allclose(c.total(X, U), want, rtol=1e-12)


def test_quadratic_cost_derivatives_match_finite_differences():
    L = np.array([[1.0, 0.0], [0.3, 1.0], [0.0, 0.2]])
    Q = L @ L.T  # PSD, singular
    R = np.array([[0.5, 0.1], [0.1, 0.2]])
    goal = np.array([0.5, -1.0, 2.0])
    c = QuadraticCost(Q, R, Qf=3 * Q, x_goal=goal, wrap=(1,))
    X = RNG.normal(size=(5, 3)) * 2
    U = RNG.normal(size=(5, 2))
    lx, lu, lxx, lux, luu = c.stage_derivatives(X, U)
    assert (lx.shape, lu.shape, lxx.shape, lux.shape, luu.shape) == ((5, 3), (5, 2), (5, 3, 3), (5, 2, 3), (5, 2, 2))
    eps = 1e-6
    for t in range(5):
        for a in range(3):
            e = np.zeros(3)
            e[a] = eps
            g = (c.stage(X[t] + e, U[t]) - c.stage(X[t] - e, U[t])) / (2 * eps)
            assert_allclose(lx[t, a], g, atol=1e-6)
        for b in range(2):
            e = np.zeros(2)
            e[b] = eps
            g = (c.stage(X[t], U[t] + e) - c.stage(X[t], U[t] - e)) / (2 * eps)
            assert_allclose(lu[t, b], g, atol=1e-6)
    assert_allclose(lxx, np.broadcast_to(2 * Q, (5, 3, 3)))
    assert_allclose(luu, np.broadcast_to(2 * R, (5, 2, 2)))
    assert_array_equal(lux, 0.0)
    gx, gxx = c.terminal_derivatives(X[0])
    d = X[0] - goal
    d[1] = wrap_angle(d[1])
    assert_allclose(gx, 6 * Q @ d)
    assert_allclose(gxx, 6 * Q)
    # wrapped coordinate: the cost and its gradient are 2π-periodic
    shift = np.array([0.0, 2 * np.pi, 0.0])
    assert_allclose(c.stage(X + shift, U), c.stage(X, U), rtol=1e-12)
    assert_allclose(c.stage_derivatives(X + shift, U)[0], lx, atol=1e-12)


def test_quadratic_cost_vectorised_and_time_argument():
    c = swingup_cost()
    X = RNG.normal(size=(4, 3, 2))
    U = RNG.normal(size=(4, 3, 1))
    S = c.stage(X, U, np.arange(4)[:, None])
    assert S.shape == (4, 3)
    assert_allclose(S[2, 1], c.stage(X[2, 1], U[2, 1], 2))


def test_quadratic_cost_refuses_bad_weights():
    with pytest.raises(InvalidArgumentError, match=r"^Q:.*semi-definite"):
        QuadraticCost(np.diag([1.0, -1.0]), [[1.0]])
    with pytest.raises(InvalidArgumentError, match=r"^R:.*positive definite"):
        QuadraticCost(np.eye(2), [[0.0]])
    with pytest.raises(InvalidArgumentError, match="Qf"):
        QuadraticCost(np.eye(2), [[1.0]], Qf=np.eye(3))
    with pytest.raises(InvalidArgumentError, match="wrap"):
        QuadraticCost(np.eye(2), [[1.0]], wrap=(2,))
    with pytest.raises(InvalidArgumentError, match="Q"):
        QuadraticCost(np.array([[1.0, np.nan], [0.0, 1.0]]), [[1.0]])
    with pytest.raises(InvalidArgumentError, match="X, U"):
        swingup_cost().stage_derivatives(np.zeros((3, 2)), np.zeros((2, 1)))


def _reference_step(model: PendulumModel | CartPoleModel, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The discrete dynamics written here from the class docstrings (independent of the kernels)."""
    dt = model.dt
    if isinstance(model, PendulumModel):
        th, om = x
        acc = model.g / model.l * np.sin(th) + (u[0] - model.friction * om) / (model.mass * model.l**2)
        return np.array([th + dt * om + 0.5 * dt**2 * acc, om + dt * acc])
    xc, vc, th, om = x
    mp, lh, M = model.m_pole, model.half_length, model.m_cart + model.m_pole
    Mm = np.array([[M, mp * lh * np.cos(th)], [mp * lh * np.cos(th), 4.0 / 3.0 * mp * lh**2]])
    rhs = np.array([u[0] + mp * lh * om**2 * np.sin(th), mp * model.g * lh * np.sin(th)])
    ax, ath = np.linalg.solve(Mm, rhs)
    return np.array([xc + dt * vc + 0.5 * dt**2 * ax, vc + dt * ax, th + dt * om + 0.5 * dt**2 * ath,
                     om + dt * ath])


@pytest.mark.parametrize("model", [PendulumModel(friction=0.3), CartPoleModel(), PendulumModel(g=9.81, l=0.7, mass=1.3,
                                   dt=0.02), CartPoleModel(m_cart=2.0, m_pole=0.3, half_length=0.8, dt=0.01)],
                         ids=["pendulum", "cartpole", "pendulum-params", "cartpole-params"])
def test_compiled_step_and_rollout_match_an_independent_reference(model: PendulumModel | CartPoleModel) -> None:
    """The compiled kernel (the models' one copy of their dynamics) against the equations written here,
    in ``step`` (any batch shape) and in the compiled rollout against the plain-Python rollout."""
    from lqr_gym.dynamics import FunctionDynamics

    rng = np.random.default_rng(3)
    X = rng.uniform(-4, 4, (20, model.n))
    U = rng.uniform(-5, 5, (20, model.m))
    ref = np.array([_reference_step(model, x, u) for x, u in zip(X, U, strict=True)])
    np.testing.assert_allclose(model.step(X, U), ref, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(model.step(X.reshape(4, 5, -1), U.reshape(4, 5, -1)), ref.reshape(4, 5, -1),
                               rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(model.step(X[0], U[0]), ref[0], rtol=1e-12, atol=1e-13)
    assert model.kernel() is not None
    plain = FunctionDynamics(lambda x, u: np.array([_reference_step(model, xi, ui) for xi, ui in
                                                    zip(np.atleast_2d(x), np.atleast_2d(u), strict=True)]).reshape(
                                 np.shape(x)), model.n, model.m, model.dt)
    assert plain.kernel() is None
    Useq = rng.uniform(-2, 2, (30, 3, model.m))
    batch = model.rollout(X[:3], Useq)  # compiled, a batch of 3 starts
    for i in range(3):
        np.testing.assert_allclose(batch[:, i], plain.rollout(X[i], Useq[:, i]), rtol=1e-10, atol=1e-10)


def test_a_subclass_that_changes_the_physics_gets_no_kernel() -> None:
    class Heavier(PendulumModel):
        def step(self, x, u):  # type: ignore[no-untyped-def]
            return super().step(x, 2 * np.asarray(u))

    model = Heavier()
    assert model.kernel() is None and PendulumModel().kernel() is not None
    U = np.full((5, 1), 0.3)
    X = model.rollout([0.1, 0.0], U)
    x = np.array([0.1, 0.0])
    for t in range(5):
        x = PendulumModel().step(x, 2 * U[t])
        np.testing.assert_allclose(X[t + 1], x, rtol=1e-14)
