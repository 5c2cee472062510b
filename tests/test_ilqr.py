"""Tests of iLQR / DDP (:mod:`lqr_gym.optimizers`) and their agents (:mod:`lqr_gym.agents.ilqr`).

Independent references used here (none calls the code under test):

* the exact LQR optimum of :func:`lqr_gym.solvers.solve_lqr` on ``LinearPendulum-v0``'s linear model —
  iLQR is Newton's method on the controls, so on an LQ problem it must land on it in one iteration;
* ``scipy.optimize.minimize(method="L-BFGS-B")`` with bounds over the 100 swing-up controls, with the
  pendulum, the cost and the adjoint gradient written out here in plain Python floats;
* finite-step checks (actual vs expected improvement), Monte Carlo under process noise, and SB3's
  ``evaluate_policy``.
"""

from __future__ import annotations

import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from scipy.optimize import minimize

import lqr_gym
import lqr_gym.optimizers as ilqr_module
from lqr_gym.agents.ilqr import DDPAgent, ILQRAgent
from lqr_gym.costs import Cost, QuadraticCost, swingup_cost
from lqr_gym.dynamics import CartPoleModel, FunctionDynamics, PendulumModel
from lqr_gym.dynamics.base import DynamicsModel
from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError
from lqr_gym.optimizers import (
    ILQROptions,
    closed_loop_rollout,
    ddp,
    diagonal_regularization,
    expected_improvement,
    float_step,
    ilqr,
    linearized_problem,
    lq_approximation,
    lq_backward_pass,
    psd_projection,
    solve_multistart,
    trajectory_cost,
)
from lqr_gym.problems import LQProblem
from lqr_gym.solvers import solve_lqr

REFERENCE_COST = 632.19  # DESIGN.md: box-constrained L-BFGS-B from 33 starts
BEST_KNOWN_SWINGUP = 406.045  # DESIGN.md: best known swing-up cost (θ wrapped), independently re-costed
X0_SWINGUP = np.array([np.pi, 0.0])


# --------------------------------------------------------------------------- small models and costs
class LinearModel(DynamicsModel):
    """``x' = A x + B u`` as a DynamicsModel (exact Jacobians, zero Hessians)."""

    def __init__(self, A: np.ndarray, B: np.ndarray, dt: float = 0.05) -> None:
        self.A, self.B = np.asarray(A, float), np.asarray(B, float)
        self.n, self.m, self.dt = self.A.shape[0], self.B.shape[1], dt

    def step(self, x, u):  # type: ignore[no-untyped-def]
        return np.asarray(x) @ self.A.T + np.asarray(u) @ self.B.T

    def jacobians(self, x, u):  # type: ignore[no-untyped-def]
        T = np.asarray(x).shape[0]
        return np.broadcast_to(self.A, (T, self.n, self.n)).copy(), np.broadcast_to(self.B, (T, self.n, self.m)).copy()

    def hessians(self, x, u):  # type: ignore[no-untyped-def]
        T = np.asarray(x).shape[0]
        n, m = self.n, self.m
        return np.zeros((T, n, n, n)), np.zeros((T, n, n, m)), np.zeros((T, n, m, m))


class FragileLinearModel(LinearModel):
    """A linear model that returns NaN (silently) once a control exceeds ``limit`` — a diverging simulator."""

    def __init__(self, A: np.ndarray, B: np.ndarray, limit: float) -> None:
        super().__init__(A, B)
        self.limit = limit

    def step(self, x, u):  # type: ignore[no-untyped-def]
        out = super().step(x, u)
        bad = np.abs(np.asarray(u)).max(axis=-1) > self.limit
        return np.where(bad[..., None], np.nan, out)


class CrossTermCost(Cost):
    """Standard-form LQ cost with a cross term: ``xᵀQx + 2xᵀPu + uᵀRu``, terminal ``xᵀQf x``."""

    def __init__(self, Q: np.ndarray, P: np.ndarray, R: np.ndarray, Qf: np.ndarray) -> None:
        self.Q, self.P, self.R, self.Qf = Q, P, R, Qf
        self.n, self.m = P.shape

    def stage(self, x, u, t=0):  # type: ignore[no-untyped-def]
        x, u = np.asarray(x), np.asarray(u)
        out = np.einsum("...i,ij,...j->...", x, self.Q, x) + 2 * np.einsum("...i,ij,...j->...", x, self.P, u)
        return out + np.einsum("...i,ij,...j->...", u, self.R, u) + np.zeros(np.shape(t))

    def terminal(self, x):  # type: ignore[no-untyped-def]
        return np.einsum("...i,ij,...j->...", x, self.Qf, x)

    def stage_derivatives(self, X, U):  # type: ignore[no-untyped-def]
        T = X.shape[0]
        lx = 2 * X @ self.Q + 2 * U @ self.P.T
        lu = 2 * U @ self.R + 2 * X @ self.P
        rep = lambda M: np.broadcast_to(M, (T, *M.shape)).copy()  # noqa: E731
        return lx, lu, rep(2 * self.Q), rep(2 * self.P.T), rep(2 * self.R)

    def terminal_derivatives(self, x):  # type: ignore[no-untyped-def]
        return 2 * self.Qf @ x, 2 * self.Qf


@pytest.fixture(scope="module")
def linear_pendulum() -> LQProblem:
    env = gym.make("lqr_gym/LinearPendulum-v0", units="physical")  # the pendulum model is physical
    problem = env.unwrapped.problem
    env.close()
    return problem


def _std(problem: LQProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The problem's weights in the standard form (the package stores 2× them, the half form)."""
    return problem.Q[0] / 2, problem.R[0] / 2, problem.Qf / 2


# --------------------------------------------------------------------------- iLQR = LQR on an LQ problem
def test_ilqr_reproduces_the_lqr_optimum_in_one_iteration(linear_pendulum: LQProblem) -> None:
    """Newton on a quadratic: one iteration from zero controls lands on ``solve_lqr``'s optimum.

    T = 50 rather than the env's 200: the upright pendulum is open-loop unstable (|λ| ≈ 1.17), so the
    zero-control nominal grows like 1.17^T and the deviation coordinates ``x − x̄`` lose ``log10(1.17^T)``
    digits (≈ 14 at T = 200, leaving ~1e-7 after one step); the next test covers T = 200.
    """
    p = linear_pendulum.with_horizon(50)
    Q, R, Qf = _std(p)
    model = LinearModel(p.A[0], p.B[0])
    cost = QuadraticCost(Q, R, Qf)
    x0 = np.array([0.01, -0.02])
    res = ilqr(model, cost, x0, horizon=p.horizon)
    sol = solve_lqr(p)
    J_star = float(sol.value(0, x0))
    assert res.costs[1] == pytest.approx(J_star, rel=1e-9)  # after ONE iteration
    assert res.cost == pytest.approx(J_star, rel=1e-9)
    assert res.iterations == 1 and res.log[0].alpha == 1.0 and res.converged
    assert res.log[0].ratio == pytest.approx(1.0, abs=1e-6)  # the quadratic model is exact
    # the feedback law is the LQR gain, the trajectory the LQR closed loop
    np.testing.assert_allclose(res.K, sol.K, rtol=1e-7, atol=1e-9 * np.abs(sol.K).max())
    np.testing.assert_allclose(res.U[:, 0], np.einsum("tij,tj->ti", sol.K, res.X[:-1])[:, 0] + sol.k[:, 0],
                               atol=1e-9 * np.abs(res.U).max())


def test_ilqr_on_the_full_linear_pendulum_horizon(linear_pendulum: LQProblem) -> None:
    p = linear_pendulum
    Q, R, Qf = _std(p)
    x0 = np.array([0.01, -0.02])
    res = ilqr(LinearModel(p.A[0], p.B[0]), QuadraticCost(Q, R, Qf), x0, horizon=p.horizon)
    J_star = float(solve_lqr(p).value(0, x0))
    assert res.costs[1] == pytest.approx(J_star, rel=1e-5)  # one step, up to the rounding of x − x̄
    assert res.cost == pytest.approx(J_star, rel=1e-9) and res.iterations <= 3 and res.converged


def test_cross_term_cost_matches_lqr() -> None:
    rng = np.random.default_rng(0)
    n, m, T = 3, 2, 30
    A = np.eye(n) + 0.1 * rng.normal(size=(n, n))
    B = rng.normal(size=(n, m))
    Q = np.diag([1.0, 0.5, 2.0])
    R = np.diag([0.3, 0.7])
    P = 0.1 * rng.normal(size=(n, m))  # small enough that [[Q, P], [Pᵀ, R]] is PD
    Qf = np.eye(n) * 3
    problem = LQProblem.create(A, B, Q, R, P=P, Qf=Qf, horizon=T)
    x0 = rng.normal(size=n)
    res = ilqr(LinearModel(A, B), CrossTermCost(Q, P, R, Qf), x0, horizon=T)
    J_star = float(solve_lqr(problem).value(0, x0))
    assert res.cost == pytest.approx(J_star, rel=1e-9)
    assert res.iterations == 1


def test_ddp_equals_ilqr_on_linear_dynamics(linear_pendulum: LQProblem) -> None:
    p = linear_pendulum
    Q, R, Qf = _std(p)
    model = LinearModel(p.A[0], p.B[0])
    cost = QuadraticCost(Q, R, Qf)
    x0 = np.array([0.02, 0.01])
    a = ilqr(model, cost, x0, horizon=50)
    b = ddp(model, cost, x0, horizon=50)
    assert b.cost == pytest.approx(a.cost, rel=1e-12)
    np.testing.assert_allclose(b.U, a.U, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(b.K, a.K, rtol=1e-9, atol=1e-12)


def test_ilqr_on_function_dynamics_reaches_the_lqr_optimum(linear_pendulum: LQProblem) -> None:
    p = linear_pendulum
    Q, R, Qf = _std(p)
    A, B = p.A[0], p.B[0]
    model = FunctionDynamics(lambda x, u: A @ x + B @ u, 2, 1, 0.05)
    x0 = np.array([0.01, -0.02])
    res = ilqr(model, QuadraticCost(Q, R, Qf), x0, horizon=60)
    J_star = float(solve_lqr(p.with_horizon(60)).value(0, x0))
    assert res.cost == pytest.approx(J_star, rel=1e-7)


def test_box_constrained_linear_problem_matches_lbfgsb(linear_pendulum: LQProblem) -> None:
    """With active control limits iLQR's answer is the constrained optimum of the (convex) LQ problem."""
    p = linear_pendulum
    Q, R, Qf = _std(p)
    A, B = p.A[0], p.B[0]
    T, x0, bound = 40, np.array([0.3, 0.0]), 0.5
    res = ilqr(LinearModel(A, B), QuadraticCost(Q, R, Qf), x0, horizon=T, lower=-bound, upper=bound)
    assert np.abs(res.U).max() == pytest.approx(bound)  # the limit is active

    def J(U: np.ndarray) -> tuple[float, np.ndarray]:
        X = [x0]
        for u in U:
            X.append(A @ X[-1] + B[:, 0] * u)
        total = sum(X[t] @ Q @ X[t] + R[0, 0] * U[t] ** 2 for t in range(T)) + X[T] @ Qf @ X[T]
        lam = 2 * Qf @ X[T]
        g = np.empty(T)
        for t in range(T - 1, -1, -1):
            g[t] = 2 * R[0, 0] * U[t] + B[:, 0] @ lam
            lam = 2 * Q @ X[t] + A.T @ lam
        return float(total), g

    ref = minimize(J, np.zeros(T), jac=True, method="L-BFGS-B", bounds=[(-bound, bound)] * T,
                   options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 5000})
    assert res.cost <= ref.fun * (1 + 1e-7)
    assert res.cost == pytest.approx(ref.fun, rel=1e-6)


# --------------------------------------------------------------------------- the quadratic model
def _improvement_ratios(mu: float, bounded: bool, alphas: tuple[float, ...]) -> np.ndarray:
    model, cost = PendulumModel(), swingup_cost()
    lo, hi = (np.array([-3.0]), np.array([3.0])) if bounded else (None, None)
    U = np.full((100, 1), 0.5)
    X = model.rollout(X0_SWINGUP, U)
    J = float(trajectory_cost(cost, X[:, None], U[:, None])[0])
    bp = lq_backward_pass(lq_approximation(model, cost, X, U), U, lo, hi, mu=mu)
    assert bp.ok and bp.dJ1 < 0
    Xs, Us = closed_loop_rollout(model, X0_SWINGUP, X, U, bp.Kt[:, :, :2], bp.Kt[:, :, 2], alphas, lo, hi)
    Js = trajectory_cost(cost, Xs, Us)
    return np.array([(J - Js[j]) / expected_improvement(bp.dJ1, bp.dJ2, a) for j, a in enumerate(alphas)])


def test_expected_improvement_matches_actual_for_small_steps() -> None:
    alphas = (1e-2, 1e-3, 1e-4, 1e-5)
    err = np.abs(_improvement_ratios(0.0, False, alphas) - 1.0)
    assert err[-1] < 1e-6
    np.testing.assert_allclose(err[:-1] / err[1:], 10.0, rtol=0.1)  # the model error is O(α)
    # with μ > 0 the gains are not Newton's and ΔJ₁ is exact only to O(μ)
    assert np.all(np.abs(_improvement_ratios(1e-3, False, alphas[1:]) - 1.0) < 1e-3)


def test_expected_improvement_with_clamped_controls_accepts_small_steps() -> None:
    """With clamped controls Tassa's ``ΔJ₁ = Σ kᵀq_u`` (the q_u of the clamped value update, as in
    Tassa, Mansard & Todorov 2014) is not the exact slope, but the realised decrease stays of the same
    sign and order (here about twice the prediction), so small steps pass the ``z ≥ c1`` test."""
    z = _improvement_ratios(0.0, True, (1e-1, 1e-2, 1e-3, 1e-4))
    assert np.all(z > 0.5) and np.all(z < 3.0)


# --------------------------------------------------------------------------- the swing-up benchmark
def _wrap(a: float) -> float:
    return math.pi - (math.pi - a) % (2 * math.pi)


def _swingup_cost_and_gradient(U: np.ndarray) -> tuple[float, np.ndarray]:
    """Independent reference: the benchmark (DESIGN.md) in plain floats, gradient by the adjoint method."""
    T, dt, h = len(U), 0.05, 0.5 * 0.05**2
    th, om = [math.pi], [0.0]
    for t in range(T):
        acc = 10.0 * math.sin(th[t]) + U[t]
        th.append(th[t] + dt * om[t] + h * acc)
        om.append(om[t] + dt * acc)
    total = sum(_wrap(th[t]) ** 2 + 0.1 * om[t] ** 2 + 0.01 * U[t] ** 2 for t in range(T))
    total += 100.0 * _wrap(th[T]) ** 2 + 10.0 * om[T] ** 2
    l_th, l_om = 200.0 * _wrap(th[T]), 20.0 * om[T]
    g = np.empty(T)
    for t in range(T - 1, -1, -1):
        d = 10.0 * math.cos(th[t])
        g[t] = 0.02 * U[t] + h * l_th + dt * l_om
        l_th, l_om = 2 * _wrap(th[t]) + l_th * (1 + h * d) + l_om * dt * d, 0.2 * om[t] + dt * l_th + l_om
    return total, g


def _lbfgsb(U0: np.ndarray, maxiter: int = 1000) -> float:
    res = minimize(_swingup_cost_and_gradient, np.clip(U0, -3, 3), jac=True, method="L-BFGS-B",
                   bounds=[(-3.0, 3.0)] * len(U0), options={"maxiter": maxiter, "ftol": 1e-12, "gtol": 1e-7})
    return float(res.fun)


@pytest.fixture(scope="module")
def swingup_solution() -> ilqr_module.ILQRResult:
    return solve_multistart(PendulumModel(), swingup_cost(), X0_SWINGUP, horizon=100, lower=-3.0, upper=3.0)


def test_swingup_reaches_the_reference_optimum_and_holds_upright(
    swingup_solution: ilqr_module.ILQRResult,
) -> None:
    """DESIGN.md's reference (632.19, L-BFGS-B from 33 starts) is an upper bound here, not the optimum: with
    θ wrapped as specified, iLQR from the start portfolio reaches 406.04 and L-BFGS-B from random starts
    ≈436–465 (scripts/bench_ilqr.py); ≈605–640 is what L-BFGS-B finds when θ is *not* wrapped, which is
    likely how 632.19 was obtained. So the checks are: at least as good as the reference (+1%) and as
    the best of several independent L-BFGS-B runs (+1%)."""
    res = swingup_solution
    assert res.converged
    assert np.abs(res.U).max() <= 3.0 + 1e-12
    # the plan is a true rollout and its cost is the benchmark cost, recomputed independently
    assert _swingup_cost_and_gradient(res.U[:, 0])[0] == pytest.approx(res.cost, rel=1e-10)
    theta_T, omega_T = _wrap(float(res.X[-1, 0])), float(res.X[-1, 1])
    assert abs(theta_T) < 0.03 and abs(omega_T) < 0.03
    assert res.cost <= REFERENCE_COST * 1.01  # at least as good as DESIGN.md's reference (within 1%)
    # L-BFGS-B (box constraints) from iLQR's answer and from independent starts: iLQR ≤ best + 1%
    rng = np.random.default_rng(0)
    starts = [res.U[:, 0], np.zeros(100), rng.uniform(-3, 3, 100), 3.0 * np.sign(np.sin(np.arange(100) * 0.157))]
    ref = [_lbfgsb(U0) for U0 in starts]
    assert res.cost <= min(ref) * 1.01
    assert ref[0] == pytest.approx(res.cost, rel=1e-6)  # polishing iLQR's answer does not improve it


def test_ddp_and_variants_reach_the_same_swingup_optimum(swingup_solution: ilqr_module.ILQRResult) -> None:
    model, cost = PendulumModel(), swingup_cost()
    U0 = 3.0 * np.sign(np.sin(2 * np.pi * np.arange(100) * 0.05 / 2.0) + 1e-12)[:, None]
    target = swingup_solution.cost
    # DDP has the same stationary points: from a perturbation of iLQR's optimum it returns to it
    U_near = np.clip(swingup_solution.U + 1e-3 * np.random.default_rng(0).normal(size=(100, 1)), -3, 3)
    res = ddp(model, cost, X0_SWINGUP, U_near, lower=-3, upper=3)
    assert res.cost == pytest.approx(target, rel=1e-6) and res.converged
    for solve, kwargs in [
        (ilqr, {}),
        (ilqr, {"regularization": "control"}),
        (ilqr, {"control_damping": 1e-3, "state_damping": 1e-3}),
        (ilqr, {"hessian_fix": "diagonal"}),
    ]:
        res = solve(model, cost, X0_SWINGUP, U0, lower=-3, upper=3, **kwargs)
        assert res.cost == pytest.approx(target, rel=1e-6), (solve.__name__, kwargs)


def test_iteration_log(swingup_solution: ilqr_module.ILQRResult, capsys: pytest.CaptureFixture[str]) -> None:
    res = swingup_solution
    accepted = [e for e in res.log if e.accepted]
    assert accepted and all(e.ratio >= ILQROptions().c1 for e in accepted)
    costs = np.array(res.costs)
    assert np.all(np.diff(costs) <= 1e-12 * costs[:-1])  # monotone descent
    assert all(b.time >= a.time for a, b in zip(res.log, res.log[1:], strict=False))
    assert set(res.log[0].as_dict()) >= {"cost", "expected", "actual", "mu", "alpha", "time"}
    ilqr(PendulumModel(), swingup_cost(), X0_SWINGUP, horizon=100, lower=-3, upper=3, verbose=True, max_iter=2)
    out = capsys.readouterr().out
    assert "iter" in out and "alpha" in out


@pytest.mark.parametrize("variant", ["pendulum", "control_reg", "damping", "cartpole"])
def test_compiled_and_plain_python_rollouts_give_the_same_solve(monkeypatch: pytest.MonkeyPatch,
                                                                 variant: str) -> None:
    """The compiled iteration (fast_ilqr: kernels + QuadraticCost) against the general Python path."""
    kw: dict[str, object] = {"lower": -3, "upper": 3, "max_iter": 15}
    model: DynamicsModel = PendulumModel()
    plain: DynamicsModel = PendulumModel()
    cost = swingup_cost()
    x0 = X0_SWINGUP
    U0 = np.full((100, 1), 1.0)
    if variant == "control_reg":
        kw.update(regularization="control", mu_init=1e-3)
    elif variant == "damping":
        kw.update(state_damping=0.1, control_damping=0.05)
    elif variant == "cartpole":
        model, plain = CartPoleModel(), CartPoleModel()
        cost = QuadraticCost(np.diag([1.0, 0.1, 5.0, 0.1]), [[0.01]], np.diag([10.0, 1.0, 50.0, 1.0]), wrap=(2,))
        x0 = np.array([0.0, 0.0, np.pi, 0.0])
        U0 = np.full((60, 1), 2.0)
        kw.update(lower=-10, upper=10)
    a = ilqr(model, cost, x0, U0, **kw)  # type: ignore[arg-type]
    monkeypatch.setattr(plain, "kernel", lambda: None)
    assert plain.kernel() is None
    b = ilqr(plain, cost, x0, U0, **kw)  # type: ignore[arg-type]
    assert b.iterations == a.iterations
    assert b.cost == pytest.approx(a.cost, rel=1e-9)
    np.testing.assert_allclose(b.U, a.U, atol=1e-7)


def test_cartpole_swings_up() -> None:
    env = gym.make("lqr_gym/CartPoleSwingUp-v0")
    base = env.unwrapped
    bound = base.action_bound
    res = solve_multistart(base.model, base.cost, base.x0_mean, horizon=base.horizon, lower=-bound, upper=bound)
    theta_T, omega_T = _wrap(float(res.X[-1, 2])), float(res.X[-1, 3])
    assert abs(theta_T) < 0.05 and abs(omega_T) < 0.1
    assert np.abs(res.U).max() <= bound + 1e-12
    assert res.cost < 0.7 * res.initial_cost


# --------------------------------------------------------------------------- robustness and bad inputs
def test_nan_rollouts_are_rejected_by_the_line_search(linear_pendulum: LQProblem) -> None:
    p = linear_pendulum
    Q, R, Qf = _std(p)
    A, B = p.A[0], p.B[0]
    x0 = np.array([0.2, 0.0])
    cost = QuadraticCost(Q, R, Qf)
    free = ilqr(LinearModel(A, B), cost, x0, horizon=40)
    limit = 0.5 * np.abs(free.U).max()  # the full Newton step (α = 1) needs more than this: NaN
    for model in (
        FragileLinearModel(A, B, limit),
        FunctionDynamics(lambda x, u: (A @ x + B @ u) if abs(u[0]) <= limit else np.full(2, np.nan), 2, 1, 0.05),
    ):
        res = ilqr(model, cost, x0, horizon=40, max_iter=30)
        first = res.log[0]
        assert first.accepted and first.alpha < 1.0
        assert np.isfinite(res.X).all() and np.isfinite(res.U).all() and math.isfinite(res.cost)
        assert res.cost < res.initial_cost


def test_bad_inputs_raise_typed_errors() -> None:
    model, cost = PendulumModel(), swingup_cost()
    with pytest.raises(InvalidArgumentError) as exc:
        ilqr(model, cost, [np.nan, 0.0], horizon=10)
    assert exc.value.argument == "x0"
    with pytest.raises(InvalidArgumentError) as exc:
        ilqr(model, cost, [np.inf, 0.0], horizon=10)
    assert exc.value.argument == "x0"
    with pytest.raises(InvalidArgumentError) as exc:
        ilqr(model, cost, X0_SWINGUP, horizon=10, lower=1.0, upper=-1.0)
    assert exc.value.argument == "lower, upper"
    with pytest.raises(InvalidArgumentError) as exc:
        ilqr(model, cost, X0_SWINGUP, horizon=10, lower=[np.nan])
    assert exc.value.argument == "lower"
    with pytest.raises(InvalidArgumentError, match="U0"):
        ilqr(model, cost, X0_SWINGUP, np.zeros((10, 2)))
    with pytest.raises(InvalidArgumentError, match="U0"):
        ilqr(model, cost, X0_SWINGUP, np.full((10, 1), np.nan))
    with pytest.raises(InvalidArgumentError, match="horizon"):
        ilqr(model, cost, X0_SWINGUP)
    with pytest.raises(InvalidArgumentError, match="cost"):
        ilqr(CartPoleModel(), cost, np.zeros(4), horizon=5)
    with pytest.raises(ArgumentTypeError):
        ilqr("pendulum", cost, X0_SWINGUP, horizon=5)  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError, match="unknown"):
        ilqr(model, cost, X0_SWINGUP, horizon=5, step_size=1.0)
    with pytest.raises(InvalidArgumentError, match="regularization"):
        ilqr(model, cost, X0_SWINGUP, horizon=5, regularization="tikhonov")
    with pytest.raises(InvalidArgumentError, match="alphas"):
        ILQROptions(alphas=(1.0, 0.0))
    with pytest.raises(InvalidArgumentError, match="mu_max"):
        ILQROptions(mu_min=1.0, mu_max=0.5)


def test_nan_from_user_dynamics_is_a_clear_error() -> None:
    cost = swingup_cost()
    nan_fn = FunctionDynamics(lambda x, u: np.full(2, np.nan), 2, 1, 0.05)
    with pytest.raises(InvalidArgumentError, match="NaN"):
        ilqr(nan_fn, cost, X0_SWINGUP, horizon=5)

    class SilentNaN(LinearModel):
        def step(self, x, u):  # type: ignore[no-untyped-def]
            return np.full(np.shape(x), np.nan)

    with pytest.raises(InvalidArgumentError) as exc:
        ilqr(SilentNaN(np.eye(2), np.ones((2, 1))), cost, X0_SWINGUP, horizon=5)
    assert exc.value.argument == "model" and "t=0" in str(exc.value)

    class NaNJacobian(LinearModel):
        def jacobians(self, x, u):  # type: ignore[no-untyped-def]
            A, B = super().jacobians(x, u)
            A[3] = np.nan
            return A, B

    with pytest.raises(InvalidArgumentError) as exc:
        ilqr(NaNJacobian(np.eye(2), np.ones((2, 1))), cost, X0_SWINGUP, horizon=5)
    assert exc.value.argument == "model" and "t=3" in str(exc.value)


def test_float_step_is_the_models_own_step() -> None:
    """float_step (kept for callers stepping one state on floats) is model.step, for any model."""
    rng = np.random.default_rng(1)
    models: list[DynamicsModel] = [
        PendulumModel(), PendulumModel(g=9.81, l=0.7, mass=1.3, dt=0.02, friction=0.3),
        CartPoleModel(), CartPoleModel(m_cart=2.0, m_pole=0.3, half_length=0.8, g=9.81, dt=0.01),
        FunctionDynamics(lambda x, u: 0.9 * x + u[0], 2, 1, 0.1),
    ]

    class Heavier(PendulumModel):
        def step(self, x, u):  # type: ignore[no-untyped-def]
            return super().step(x, 2 * np.asarray(u))

    models.append(Heavier())
    for model in models:
        fstep = float_step(model)
        X = rng.uniform(-7, 7, size=(20, model.n))
        U = rng.uniform(-10, 10, size=(20, model.m))
        got = np.array([fstep(X[i].tolist(), U[i].tolist()) for i in range(20)])
        np.testing.assert_allclose(got, model.step(X, U), rtol=1e-14, atol=1e-14)


def test_hessian_fixes() -> None:
    rng = np.random.default_rng(2)
    M = rng.normal(size=(5, 4, 4))
    H = M + np.swapaxes(M, 1, 2)
    P = psd_projection(H)
    w = np.linalg.eigvalsh(P)
    assert w.min() >= -1e-12
    # nearest PSD matrix in Frobenius norm: H − P is negative semi-definite and orthogonal to P
    assert np.linalg.eigvalsh(H - P).max() <= 1e-12
    np.testing.assert_allclose(np.einsum("tij,tij->t", H - P, P), 0.0, atol=1e-10)
    D = diagonal_regularization(H, 1e-3)
    assert np.linalg.eigvalsh(D).min() == pytest.approx(1e-3, abs=1e-10) or np.linalg.eigvalsh(H).min() > 1e-3
    np.testing.assert_allclose(D - H, np.einsum("t,ij->tij", (D - H)[:, 0, 0], np.eye(4)))
    Hpd = np.eye(3)[None] * 2
    assert psd_projection(Hpd) is Hpd and diagonal_regularization(Hpd) is Hpd


# --------------------------------------------------------------------------- LQR baseline on the balance tasks
def test_linearized_problem_is_the_linear_pendulum(linear_pendulum: LQProblem) -> None:
    env = gym.make("lqr_gym/PendulumBalance-v0")
    base = env.unwrapped
    p = linearized_problem(base.model, base.cost, base.horizon, x0_mean=base.x0_mean, x0_cov=base.x0_cov)
    np.testing.assert_array_equal(p.A[0], linear_pendulum.A[0])
    np.testing.assert_array_equal(p.B[0], linear_pendulum.B[0])
    np.testing.assert_allclose(p.Q[0], 2 * base.cost.Q)
    np.testing.assert_allclose(p.R[0], 2 * base.cost.R)
    assert not p.is_affine
    # off the equilibrium the expansion is the affine (2.3.5) one: it reproduces f and c to first order
    xb, ub = np.array([0.3, -0.2]), np.array([0.5])
    q = linearized_problem(base.model, base.cost, 10, xb, ub)
    np.testing.assert_allclose(q.A[0] @ xb + q.B[0] @ ub + q.c[0], base.model.step(xb, ub), atol=1e-14)
    assert float(q.stage_cost(0, xb, ub)) == pytest.approx(float(base.cost.stage(xb, ub)), rel=1e-12)


# --------------------------------------------------------------------------- agents
@pytest.fixture(scope="module")
def swingup_env() -> gym.Env:
    return gym.make("lqr_gym/PendulumSwingUp-v0")


@pytest.fixture(scope="module")
def swingup_agent(swingup_env: gym.Env, swingup_solution: ilqr_module.ILQRResult) -> ILQRAgent:
    base = swingup_env.unwrapped
    return ILQRAgent(base.model, base.cost, base.horizon, x0_mean=base.x0_mean, action_bound=base.action_bound,
                     angle_indices=base.angle_indices, plan=swingup_solution, observation_map=base.observation_map)


def _trig(x: np.ndarray) -> np.ndarray:
    """The pendulum's documented observation ``[cos θ, sin θ, θ̇]`` of states ``(..., 2)``, by hand."""
    x = np.asarray(x, dtype=float)
    return np.stack([np.cos(x[..., 0]), np.sin(x[..., 0]), x[..., 1]], axis=-1)


def test_agent_from_env_and_evaluate_policy(swingup_env: gym.Env, swingup_agent: ILQRAgent) -> None:
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    agent = ILQRAgent.from_env(swingup_env)
    assert agent.plan_cost() == pytest.approx(swingup_agent.plan_cost(), rel=1e-9)
    env = Monitor(gym.make("lqr_gym/PendulumSwingUp-v0"))
    env.reset(seed=3)
    returns, _ = evaluate_policy(agent, env, n_eval_episodes=4, return_episode_rewards=True)
    # x0 is perturbed by N(0, 0.01²): each episode's plan from the observed x0 costs about the nominal
    assert np.allclose(-np.array(returns), agent.plan_cost(), rtol=0.02)
    # exactly the nominal start: the closed loop, reading [cos θ, sin θ, θ̇], reproduces the planned cost,
    # which is DESIGN.md's best known swing-up cost
    obs, _ = env.reset(options={"x0": X0_SWINGUP})
    assert obs.shape == (3,) and agent.observation_width == 3
    total, state, start = 0.0, None, True
    for _ in range(agent.horizon):
        action, state = agent.predict(obs, state, episode_start=np.array([start]))
        start = False
        obs, reward, _terminated, truncated, _ = env.step(action)
        total -= float(reward)
    assert truncated and total == pytest.approx(agent.plan_cost(), rel=1e-5)
    assert total == pytest.approx(BEST_KNOWN_SWINGUP, abs=1e-3)


def test_agent_batches_with_per_env_plans(swingup_agent: ILQRAgent) -> None:
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import DummyVecEnv

    vec = DummyVecEnv([lambda: gym.make("lqr_gym/PendulumSwingUp-v0") for _ in range(2)])
    vec.seed(11)
    returns, _ = evaluate_policy(swingup_agent, vec, n_eval_episodes=4, return_episode_rewards=True)
    assert np.allclose(-np.array(returns), swingup_agent.plan_cost(), rtol=0.02)
    # two different start states in one batch: each env follows its own plan
    x_a, x_b = _trig(X0_SWINGUP), _trig(np.array([-np.pi + 0.02, 0.01]))
    act, state = swingup_agent.predict(np.stack([x_a, x_b]), None, episode_start=np.array([True, True]))
    single_b, _ = swingup_agent.predict(x_b, None, episode_start=np.array([True]))
    assert act.shape == (2, 1)
    np.testing.assert_allclose(act[1], single_b, atol=1e-12)
    assert state is not None and state[0].tolist() == [1, 1]
    # Gymnasium's own vector env: the map is read with get_attr, the batch is one predict per step
    gvec = gym.make_vec("lqr_gym/PendulumSwingUp-v0", num_envs=2, vectorization_mode="sync")
    try:
        agent = ILQRAgent.from_env(gvec)
        assert agent.observation_map == swingup_agent.observation_map
        obs, _ = gvec.reset(seed=2)
        totals, state, start = np.zeros(2), None, np.ones(2, dtype=bool)
        for _ in range(agent.horizon):
            action, state = agent.predict(obs, state, episode_start=start)
            start[:] = False
            obs, reward, _terminated, truncated, _ = gvec.step(action)
            totals -= reward
        assert truncated.all() and np.allclose(totals, agent.plan_cost(), rtol=0.02)
    finally:
        gvec.close()


def test_agent_works_with_subproc_vec_env_and_pickles(swingup_agent: ILQRAgent) -> None:
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import SubprocVecEnv

    clone = pickle.loads(pickle.dumps(swingup_agent))
    assert clone.plan_cost() == swingup_agent.plan_cost()
    vec = SubprocVecEnv([lambda: gym.make("lqr_gym/PendulumSwingUp-v0") for _ in range(2)], start_method="fork")
    try:
        agent = ILQRAgent.from_env(vec, max_iter=100)  # attributes fetched across processes (get_attr)
        assert agent.plan_cost() == pytest.approx(swingup_agent.plan_cost(), rel=1e-6)
        vec.seed(5)
        returns, _ = evaluate_policy(clone, vec, n_eval_episodes=2, return_episode_rewards=True)
        assert np.allclose(-np.array(returns), swingup_agent.plan_cost(), rtol=0.02)
    finally:
        vec.close()


def test_agent_save_load_roundtrip(swingup_agent: ILQRAgent, tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = swingup_agent.save(tmp_path / "swingup")
    loaded = ILQRAgent.load(path)
    assert isinstance(loaded, ILQRAgent) and loaded.can_plan
    assert loaded.plan_cost() == swingup_agent.plan_cost()
    assert loaded.observation_map == swingup_agent.observation_map  # from the file's JSON header, no env
    obs = _trig(np.array([[np.pi - 0.01, 0.02]]))
    a, _ = swingup_agent.predict(obs, None, episode_start=np.array([True]))
    b, _ = loaded.predict(obs, None, episode_start=np.array([True]))
    np.testing.assert_allclose(a, b, atol=1e-9)
    # a file without the map (written before observations encoded angles) reads states, as it did
    meta = swingup_agent._state_metadata()
    assert meta["observation"] == {"n": 2, "angles": [0]}
    del meta["observation"]
    legacy = ILQRAgent._from_state(swingup_agent._state_arrays(), meta, observe_time=False, action_dtype="float64")
    assert legacy.observation_width == 2 and legacy.observation_map.is_identity
    c, _ = legacy.predict(np.array([[np.pi - 0.01, 0.02]]), None, episode_start=np.array([True]))
    np.testing.assert_allclose(c, a, atol=1e-9)
    with pytest.raises(InvalidArgumentError, match="observation"):
        ILQRAgent._from_state(swingup_agent._state_arrays(), {**meta, "observation": {"n": 2, "angles": [5]}},
                              observe_time=False, action_dtype="float64")
    assert lqr_gym.agents.BaseAgent.load(path).__class__ is ILQRAgent
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(InvalidArgumentError):
        ILQRAgent.load(tmp_path / "junk.npz")


def test_ddp_agent_and_observe_time() -> None:
    env = gym.make("lqr_gym/PendulumSwingUp-v0", observe_time=True, horizon=60)
    agent = DDPAgent.from_env(env, max_iter=60)
    assert agent.options.second_order and agent.observe_time
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4,)  # [cos θ, sin θ, θ̇, t/T]
    action, _ = agent.predict(obs, None, episode_start=np.array([True]))
    assert action.shape == (1,) and action.dtype == np.float32 and abs(float(action[0])) <= 3.0
    with pytest.raises(InvalidArgumentError, match="TimeVaryingPendulum-v0 has time-varying dynamics"):
        ILQRAgent.from_env(gym.make("lqr_gym/TimeVaryingPendulum-v0"))


def _simulate(agent_or_controls, model: PendulumModel, cost: QuadraticCost, seed: int, sigma: float) -> float:  # type: ignore[no-untyped-def]
    """Closed loop under process noise ``x' = f(x, u) + w``, ``w ~ N(0, σ²I)``; observations ``[cos θ, sin θ, θ̇]``."""
    rng = np.random.default_rng(seed)
    x, J, state = X0_SWINGUP.copy(), 0.0, None
    for t in range(100):
        obs = _trig(x)
        if isinstance(agent_or_controls, np.ndarray):
            u = agent_or_controls[t]
        else:
            u, state = agent_or_controls.predict(obs, state, episode_start=np.array([t == 0]))
        J += float(cost.stage(x, u))
        x = model.step(x, u) + sigma * rng.normal(size=2)
    return J + float(cost.terminal(x))


def test_mpc_beats_replaying_the_first_plan_under_noise(swingup_solution: ilqr_module.ILQRResult) -> None:
    model, cost = PendulumModel(), swingup_cost()
    from lqr_gym.observations import AngleObservation

    mpc = ILQRAgent(model, cost, 100, x0_mean=X0_SWINGUP, action_bound=3.0, plan=swingup_solution,
                    mpc=True, replan_every=5, observation_map=AngleObservation(2, (0,)))
    seeds, sigma = range(4), 0.01
    replay = np.mean([_simulate(swingup_solution.U, model, cost, s, sigma) for s in seeds])
    receding = np.mean([_simulate(mpc, model, cost, s, sigma) for s in seeds])
    assert receding < replay
    assert receding < 1.5 * swingup_solution.cost  # and it still swings up


@pytest.mark.parametrize("task", ["PendulumBalance-v0", "CartPoleBalance-v0"])
def test_lqr_agent_on_the_balance_tasks_through_linearisation(task: str) -> None:
    from stable_baselines3.common.evaluation import evaluate_policy

    from lqr_gym.agents import LQRAgent

    env = gym.make(f"lqr_gym/{task}")
    base = env.unwrapped
    agent = LQRAgent.from_env(env)
    direct = linearized_problem(base.model, base.cost, base.horizon, x0_mean=base.x0_mean, x0_cov=base.x0_cov)
    # the agent reads the observations (cos θ, sin θ): its gains are the state LQR's on (sin θ, ...), none on cos θ
    sx = solve_lqr(direct)
    cos_col = base.angle_indices[0]  # one angle: its cos is at its own index, its sin next
    assert agent.K.shape == (base.horizon, 1, base.model.n + 1)
    np.testing.assert_allclose(agent.K[:, :, cos_col], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.delete(agent.K, cos_col, axis=2), sx.K, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(agent.k, 0.0, atol=1e-12)
    from lqr_gym.solvers import expected_cost

    assert agent.expected_cost() == pytest.approx(expected_cost(direct, sx), rel=1e-9)
    env.reset(seed=1)
    returns, _ = evaluate_policy(agent, env, n_eval_episodes=40, return_episode_rewards=True, warn=False)
    costs = -np.array(returns)
    half_width = 3.0 * costs.std(ddof=1) / np.sqrt(len(costs))
    # near upright the nonlinear closed loop costs what the linearisation's analytic E[J] predicts
    assert abs(costs.mean() - agent.expected_cost()) < half_width + 0.02 * agent.expected_cost()
    # and iLQR (planning on the true model from each observed start) is at least as good
    ilqr_agent = ILQRAgent.from_env(env)
    env.reset(seed=1)
    ilqr_returns, _ = evaluate_policy(ilqr_agent, env, n_eval_episodes=15, return_episode_rewards=True, warn=False)
    assert -np.mean(ilqr_returns) <= costs[:15].mean() * (1 + 1e-6)  # the same 15 start states


def test_ilqr_agent_on_a_linear_problem_is_the_lqr_agent(linear_pendulum: LQProblem) -> None:
    """On an LQ task the iLQR agent's affine law is the exact finite-horizon LQR policy (same J*)."""
    from lqr_gym.agents import LQRAgent

    p = linear_pendulum.with_horizon(50)
    Q, R, Qf = _std(p)
    agent = ILQRAgent(LinearModel(p.A[0], p.B[0]), QuadraticCost(Q, R, Qf), p.horizon, x0_mean=[0.01, -0.02])
    lqr = LQRAgent(p)
    law = agent.as_linear_feedback()
    np.testing.assert_allclose(law.K, lqr.K, rtol=1e-7, atol=1e-9 * np.abs(lqr.K).max())
    assert law.expected_cost(p) == pytest.approx(lqr.expected_cost(), rel=1e-7)
    assert agent.plan_cost() == pytest.approx(float(lqr.solution.value(0, [0.01, -0.02])), rel=1e-9)


def test_ddp_second_order_terms_give_the_exact_hessian() -> None:
    """T = 2 pendulum, nominal ``ū_1`` optimal for ``ū_0``: DDP's ``Q_uu`` at t = 0 is the exact second
    derivative of ``min_{u_1} J(u_0, u_1)`` (Schur complement of the finite-difference Hessian of ``J``),
    iLQR's (no ``Σ V'_x ∇²f`` term) is not."""
    from scipy.optimize import minimize_scalar

    model, cost = PendulumModel(dt=0.3), swingup_cost()  # a long step: the curvature of f matters
    x0 = np.array([2.0, 0.5])

    def J(u0: float, u1: float) -> float:
        U = np.array([[u0], [u1]])
        return float(cost.total(model.rollout(x0, U), U))

    u0 = 0.7
    u1 = float(minimize_scalar(lambda v: J(u0, v), bracket=(-5, 5), tol=1e-12).x)
    h = 1e-3
    H00 = (J(u0 + h, u1) - 2 * J(u0, u1) + J(u0 - h, u1)) / h**2
    H11 = (J(u0, u1 + h) - 2 * J(u0, u1) + J(u0, u1 - h)) / h**2
    H01 = (J(u0 + h, u1 + h) - J(u0 + h, u1 - h) - J(u0 - h, u1 + h) + J(u0 - h, u1 - h)) / (4 * h**2)
    exact = H00 - H01**2 / H11
    U = np.array([[u0], [u1]])
    X = model.rollout(x0, U)
    quu = {}
    for second_order in (True, False):
        approx = lq_approximation(model, cost, X, U, ILQROptions(second_order=second_order))
        bp = lq_backward_pass(approx, U, None, None, mu=0.0)
        quu[second_order] = float(bp.Quu[0, 0, 0])
    assert quu[True] == pytest.approx(exact, rel=1e-5)
    assert abs(quu[False] - exact) > 100 * abs(quu[True] - exact)


class CosineCost(Cost):
    """``w(1 − cos θ) + 0.1θ̇² + 0.01u²``, terminal ``10w(1 − cos θ) + 10θ̇²``: ``l_θθ = w cos θ < 0`` near hanging."""

    n, m = 2, 1

    def __init__(self, w: float = 5.0) -> None:
        self.w = w

    def stage(self, x, u, t=0):  # type: ignore[no-untyped-def]
        x, u = np.asarray(x), np.asarray(u)
        return self.w * (1 - np.cos(x[..., 0])) + 0.1 * x[..., 1] ** 2 + 0.01 * u[..., 0] ** 2 + np.zeros(np.shape(t))

    def terminal(self, x):  # type: ignore[no-untyped-def]
        x = np.asarray(x)
        return 10 * self.w * (1 - np.cos(x[..., 0])) + 10 * x[..., 1] ** 2

    def stage_derivatives(self, X, U):  # type: ignore[no-untyped-def]
        T = X.shape[0]
        lx = np.stack([self.w * np.sin(X[:, 0]), 0.2 * X[:, 1]], axis=1)
        lxx = np.zeros((T, 2, 2))
        lxx[:, 0, 0] = self.w * np.cos(X[:, 0])
        lxx[:, 1, 1] = 0.2
        return lx, 0.02 * U, lxx, np.zeros((T, 1, 2)), np.full((T, 1, 1), 0.02)

    def terminal_derivatives(self, x):  # type: ignore[no-untyped-def]
        return (np.array([10 * self.w * np.sin(x[0]), 20 * x[1]]),
                np.diag([10 * self.w * np.cos(x[0]), 20.0]))


@pytest.mark.parametrize("fix", ["project", "diagonal", "none"])
def test_indefinite_cost_hessians(fix: str) -> None:
    """Non-convex cost (notes §2.4, "Issues with iLQR"): every fix yields a finite, monotone descent."""
    model, cost = PendulumModel(), CosineCost()
    U0 = 3.0 * np.sign(np.sin(2 * np.pi * np.arange(100) * 0.05 / 2.0) + 1e-12)[:, None]
    x0 = np.array([np.pi - 0.1, 0.0])
    X0 = model.rollout(x0, U0)
    approx = lq_approximation(model, cost, X0, U0, ILQROptions(hessian_fix=fix))  # type: ignore[arg-type]
    eig = np.linalg.eigvalsh(approx.lxx)
    if fix == "none":
        assert eig.min() < 0  # the raw expansion is indefinite
    else:
        assert eig.min() >= -1e-12
    res = ilqr(model, cost, x0, U0, lower=-3, upper=3, hessian_fix=fix, max_iter=100)
    assert np.isfinite(res.X).all() and res.cost < res.initial_cost
    assert np.all(np.diff(res.costs) <= 1e-12 * np.abs(res.costs[:-1]))
    assert abs(math.cos(res.X[-1, 0]) - 1.0) < 1e-2  # (nearly) upright at the end


@pytest.mark.parametrize("kind", ["regulator", "affine_noise_cross", "terminal"])
def test_ilqr_and_ddp_on_an_lq_problem_reproduce_lqr(kind: str) -> None:
    """Solver side of issue #10 item 5: one iLQR iteration on an LQProblem is the exact LQR solve."""
    from lqr_gym.optimizers import lq_model_and_cost
    from lqr_gym.solvers import evaluate_linear_policy, expected_cost

    rng = np.random.default_rng(5)
    A = np.array([[1.0125, 0.05], [0.5, 1.0]])
    B = np.array([[0.00125], [0.05]])
    kw: dict[str, object] = {"x0_mean": [0.3, -0.2], "x0_cov": 0.01 * np.eye(2)}
    if kind == "affine_noise_cross":
        kw.update(P=[[0.01], [0.0]], gx=rng.normal(size=2), gu=[0.1], const=2.0, offset=[0.01, -0.02],
                  noise_cov=1e-4 * np.eye(2), Qf=np.eye(2), gf=[0.5, 0.0], constf=1.0)
    elif kind == "terminal":
        kw.update(Qf=10 * np.eye(2))
    problem = LQProblem.create(A, B, np.diag([1.0, 0.1]), [[0.01]], horizon=60, **kw)  # type: ignore[arg-type]
    ref = solve_lqr(problem)
    model, cost = lq_model_and_cost(problem)
    for solver in (ilqr, ddp):
        res = solver(model, cost, problem.x0_mean, horizon=60)
        K = res.K
        k = res.U + res.k - np.einsum("tij,tj->ti", res.K, res.X[:-1])
        assert np.abs(K - ref.K).max() <= 1e-9 * max(1.0, np.abs(ref.K).max())
        assert np.abs(k - ref.k).max() <= 1e-9 * max(1.0, np.abs(ref.k).max())
        J = expected_cost(problem, evaluate_linear_policy(problem, K, k))
        assert J == pytest.approx(expected_cost(problem, ref), rel=1e-9)
    tv = LQProblem.create(np.stack([A, 1.01 * A]), B, np.eye(2), [[1.0]])
    with pytest.raises(InvalidArgumentError, match="time-invariant"):
        lq_model_and_cost(tv)
