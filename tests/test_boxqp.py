"""Tests of the projected-Newton box QP and the control-limited backward-pass hook (:mod:`lqr_gym.boxqp`).

References, none of which uses the code under test: ``scipy.optimize.minimize`` (L-BFGS-B with bounds, run
to tight tolerances), a brute-force dense grid over the box for ``m <= 2``, and the closed-form 1-D clamp.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import lsq_linear, minimize

from lqr_gym.boxqp import BoxQPStatus, box_qp, control_solver
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.solvers import backward_pass


def _objective(H: np.ndarray, g: np.ndarray, x: np.ndarray) -> float:
    return float(0.5 * x @ H @ x + g @ x)


def _scipy_box_qp(H: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Reference: ``½xᵀHx + gᵀx = ½‖Lᵀx + L⁻¹g‖² + const`` (``H = LLᵀ``), a bounded least-squares problem
    solved exactly by ``scipy.optimize.lsq_linear`` (bounded-variable least squares, an active-set method)."""
    L = np.linalg.cholesky(H)
    res = lsq_linear(L.T, -np.linalg.solve(L, g), bounds=(lo, hi), method="bvls", tol=1e-14)
    return np.asarray(res.x)


def _lbfgsb_box_qp(H: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Second reference: L-BFGS-B with bounds, to tight tolerances."""
    bounds = [(None if np.isinf(a) else a, None if np.isinf(b) else b) for a, b in zip(lo, hi, strict=True)]
    res = minimize(lambda x: _objective(H, g, x), np.clip(np.zeros_like(g), lo, hi), jac=lambda x: H @ x + g,
                   bounds=bounds, method="L-BFGS-B", options={"ftol": 1e-15, "gtol": 1e-11, "maxiter": 10_000})
    return np.asarray(res.x)


def _random_case(rng: np.random.Generator, m: int) -> tuple[np.ndarray, ...]:
    M = rng.normal(size=(m, m))
    H = M @ M.T + 0.05 * np.eye(m)
    g = rng.normal(size=m) * rng.uniform(0.1, 5.0)
    lo = -rng.uniform(0.0, 1.5, size=m)
    hi = rng.uniform(0.0, 1.5, size=m)
    lo[rng.uniform(size=m) < 0.15] = -np.inf
    hi[rng.uniform(size=m) < 0.15] = np.inf
    return H, g, lo, hi


@pytest.mark.parametrize("m", [1, 2, 3, 5])
def test_box_qp_matches_scipy_on_random_cases(m: int) -> None:
    rng = np.random.default_rng(100 + m)
    n_active = 0
    for _ in range(40):
        H, g, lo, hi = _random_case(rng, m)
        res = box_qp(H, g, lo, hi)
        ref = _scipy_box_qp(H, g, lo, hi)
        assert res.ok
        assert np.all(res.x >= lo) and np.all(res.x <= hi)
        assert _objective(H, g, res.x) <= _objective(H, g, ref) + 1e-10 * (1 + abs(_objective(H, g, ref)))
        np.testing.assert_allclose(res.x, ref, atol=1e-7)
        if m <= 2:
            ref2 = _lbfgsb_box_qp(H, g, lo, hi)
            assert _objective(H, g, res.x) <= _objective(H, g, ref2) + 1e-9 * (1 + abs(_objective(H, g, ref2)))
        n_active += int(np.sum(~res.free))
    assert n_active > 5  # the cases really exercise active constraints


@pytest.mark.parametrize("seed", range(6))
def test_box_qp_matches_dense_grid(seed: int) -> None:
    """Brute force: evaluate the objective on a fine grid over a 2-D box (plus the box corners)."""
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(2, 2))
    H = M @ M.T + 0.1 * np.eye(2)
    g = rng.normal(size=2) * 3.0
    lo, hi = -rng.uniform(0.2, 1.0, 2), rng.uniform(0.2, 1.0, 2)
    a = np.linspace(lo[0], hi[0], 801)
    b = np.linspace(lo[1], hi[1], 801)
    Xg, Yg = np.meshgrid(a, b, indexing="ij")
    P = np.stack([Xg.ravel(), Yg.ravel()], axis=1)
    vals = 0.5 * np.einsum("ni,ij,nj->n", P, H, P) + P @ g
    x_grid = P[np.argmin(vals)]
    res = box_qp(H, g, lo, hi)
    assert _objective(H, g, res.x) <= vals.min() + 1e-12
    np.testing.assert_allclose(res.x, x_grid, atol=2.0 * (hi - lo).max() / 800)


def test_box_qp_one_dimension_is_the_clamped_newton_point() -> None:
    for h, g, lo, hi in [(2.0, -5.0, -1.0, 1.0), (2.0, 5.0, -1.0, 1.0), (2.0, 1.0, -1.0, 1.0), (0.5, 0.0, 0.2, 0.3)]:
        res = box_qp([[h]], [g], [lo], [hi])
        assert res.x[0] == pytest.approx(np.clip(-g / h, lo, hi), abs=1e-14)


def test_box_qp_statuses_and_free_set() -> None:
    H = np.array([[2.0, 0.3], [0.3, 1.0]])
    res = box_qp(H, [-100.0, 100.0], [-1.0, -1.0], [1.0, 1.0])
    assert res.status == BoxQPStatus.ALL_CLAMPED
    np.testing.assert_array_equal(res.x, [1.0, -1.0])
    assert not res.free.any() and res.chol is not None and res.chol.shape == (0, 0)
    res = box_qp(H, [1.0, -2.0], [-np.inf, -np.inf], [np.inf, np.inf])
    assert res.status == BoxQPStatus.UNCONSTRAINED
    np.testing.assert_allclose(res.x, -np.linalg.solve(H, [1.0, -2.0]), atol=1e-14)
    # one clamped, one free: the factor is the free block's Cholesky
    res = box_qp(H, [-100.0, 0.1], [-1.0, -1.0], [1.0, 1.0])
    np.testing.assert_array_equal(res.free, [False, True])
    assert res.chol is not None
    np.testing.assert_allclose(res.chol @ res.chol.T, H[1:, 1:])


def test_box_qp_reports_indefinite_hessian() -> None:
    res = box_qp([[1.0, 0.0], [0.0, -1.0]], [0.1, 0.1], [-1.0, -1.0], [1.0, 1.0])
    assert res.status == BoxQPStatus.HESSIAN_NOT_PD and not res.ok and res.chol is None


def test_box_qp_refuses_bad_input() -> None:
    with pytest.raises(InvalidArgumentError, match="lo, hi"):
        box_qp(np.eye(2), [0.0, 0.0], [1.0, -1.0], [0.0, 1.0])
    with pytest.raises(InvalidArgumentError, match="H"):
        box_qp(np.eye(3), [0.0, 0.0], [-1.0, -1.0], [1.0, 1.0])
    with pytest.raises(InvalidArgumentError, match="g"):
        box_qp(np.eye(2), [np.nan, 0.0], [-1.0, -1.0], [1.0, 1.0])
    with pytest.raises(InvalidArgumentError, match="lo"):
        box_qp(np.eye(2), [0.0, 0.0], [np.nan, -1.0], [1.0, 1.0])


@settings(max_examples=60, deadline=None)
@given(
    m=st.integers(1, 4),
    seed=st.integers(0, 2**31 - 1),
    warm=st.booleans(),
)
def test_box_qp_kkt_conditions(m: int, seed: int, warm: bool) -> None:
    """Optimality without a reference: projected gradient zero (KKT of the box QP)."""
    rng = np.random.default_rng(seed)
    H, g, lo, hi = _random_case(rng, m)
    x0 = rng.uniform(-2, 2, size=m) if warm else None
    res = box_qp(H, g, lo, hi, x0)
    grad = H @ res.x + g
    at_lo = res.x <= lo
    at_hi = res.x >= hi
    interior = ~(at_lo | at_hi)
    scale = 1.0 + np.abs(g).max()
    assert np.all(np.abs(grad[interior]) <= 1e-8 * scale)
    assert np.all(grad[at_lo] >= -1e-8 * scale)
    assert np.all(grad[at_hi] <= 1e-8 * scale)


# --------------------------------------------------------------------------- the backward-pass hook
@pytest.mark.parametrize("m", [1, 2, 3])
def test_control_solver_gains_zero_clamped_rows(m: int) -> None:
    rng = np.random.default_rng(7 + m)
    n = 3
    T = 4
    for _ in range(20):
        M = rng.normal(size=(m, m))
        Quu = M @ M.T + 0.1 * np.eye(m)
        Qux = rng.normal(size=(m, n + 1)) * 3.0
        lo = -rng.uniform(0.0, 1.0, size=(T, m))
        hi = rng.uniform(0.0, 1.0, size=(T, m))
        solver = control_solver(lo, hi)
        t = int(rng.integers(T))
        Kt = solver(t, Quu, Qux)
        assert Kt is not None and Kt.shape == (m, n + 1)
        ref = _scipy_box_qp(Quu, Qux[:, n], lo[t], hi[t])
        np.testing.assert_allclose(Kt[:, n], ref, atol=1e-6)
        res = box_qp(Quu, Qux[:, n], lo[t], hi[t])
        free = res.free
        np.testing.assert_array_equal(Kt[~free, :n], 0.0)
        if free.any():
            Hff = Quu[np.ix_(free, free)]
            np.testing.assert_allclose(Kt[free, :n], -np.linalg.solve(Hff, Qux[free, :n]), atol=1e-10)


def test_control_solver_scalar_and_general_paths_agree() -> None:
    rng = np.random.default_rng(3)
    T = 50
    lo = -rng.uniform(0.0, 1.0, size=(T, 1))
    hi = rng.uniform(0.0, 1.0, size=(T, 1))
    scalar = control_solver(lo, hi)
    for t in range(T):
        Quu = np.array([[rng.uniform(0.1, 3.0)]])
        Qux = rng.normal(size=(1, 4)) * 2
        Ks = scalar(t, Quu, Qux)
        res = box_qp(Quu, Qux[:, 3], lo[t], hi[t])
        assert Ks is not None
        np.testing.assert_allclose(Ks[:, 3], res.x, atol=1e-14)
        if res.free[0]:
            np.testing.assert_allclose(Ks[:, :3], -Qux[:, :3] / Quu[0, 0], atol=1e-14)
        else:
            np.testing.assert_array_equal(Ks[:, :3], 0.0)


def test_control_solver_regularisation_and_failure() -> None:
    Quu = np.array([[-0.5]])
    Qux = np.array([[1.0, 2.0, 0.5]])
    assert control_solver(None, None)(0, Quu, Qux) is None  # not PD: backward pass must raise μ
    K = control_solver(None, None, reg=1.5)(0, Quu, Qux)
    assert K is not None
    np.testing.assert_allclose(K, -Qux / 1.0)
    Quu2 = np.array([[1.0, 2.0], [2.0, 1.0]])  # indefinite
    Qux2 = np.ones((2, 3))
    assert control_solver(-np.ones((1, 2)), np.ones((1, 2)))(0, Quu2, Qux2) is None
    assert control_solver(-np.ones((1, 2)), np.ones((1, 2)), reg=3.0)(0, Quu2, Qux2) is not None
    with pytest.raises(InvalidArgumentError):
        control_solver(np.zeros((1, 1)), None)


def test_box_constrained_backward_pass_on_a_tiny_problem_matches_brute_force() -> None:
    """T = 1, n = 1, m = 2: the constrained minimiser of the one-stage Q-function, by grid search."""
    A = np.array([[[1.1]]])
    B = np.array([[[0.5, -0.3]]])
    Q = np.array([[[2.0]]])
    R = np.array([[[1.0, 0.2], [0.2, 0.5]]])
    P = np.zeros((1, 1, 2))
    gx, gu = np.array([[0.3]]), np.array([[1.5, -2.0]])
    Qf, gf = np.array([[4.0]]), np.array([-1.0])
    lo, hi = np.array([[-0.4, -0.5]]), np.array([[0.6, 0.25]])
    bp = backward_pass(A, B, np.zeros((1, 1)), Q, P, R, gx, gu, np.zeros(1), None, Qf, gf, 0.0,
                       control_solver=control_solver(lo, hi))
    assert bp.ok
    a = np.linspace(lo[0, 0], hi[0, 0], 1001)
    b = np.linspace(lo[0, 1], hi[0, 1], 1001)
    Ua, Ub = np.meshgrid(a, b, indexing="ij")
    Ug = np.stack([Ua.ravel(), Ub.ravel()], axis=1)
    for x in (0.0, 0.05):
        xn = A[0, 0, 0] * x + Ug @ B[0, 0]
        c = 0.5 * Q[0, 0, 0] * x * x + 0.5 * np.einsum("ni,ij,nj->n", Ug, R[0], Ug) + gx[0, 0] * x + Ug @ gu[0]
        c += 0.5 * Qf[0, 0] * xn * xn + gf[0] * xn
        u_best = Ug[np.argmin(c)]
        u_policy = bp.Kt[0, :, 0] * x + bp.Kt[0, :, 1]
        np.testing.assert_allclose(u_policy, u_best, atol=1.5e-3)


def test_box_qp_and_ilqr_share_one_bounds_check() -> None:
    """boxqp and the iLQR solver both validate limits with validation.as_bounds: same types, same messages."""
    import inspect

    import lqr_gym.boxqp
    import lqr_gym.optimizers
    from lqr_gym.errors import ArgumentTypeError
    from lqr_gym.optimizers import ilqr as ilqr_solve
    from lqr_gym.validation import as_bounds, control_bounds

    assert "as_bounds(" in inspect.getsource(lqr_gym.boxqp.box_qp)
    assert not hasattr(lqr_gym.boxqp, "_bounds") and lqr_gym.optimizers.control_bounds is control_bounds
    lo, hi = as_bounds(None, 2.0, 3)
    np.testing.assert_array_equal(lo, np.full(3, -np.inf))
    np.testing.assert_array_equal(hi, np.full(3, 2.0))
    assert control_bounds(None, [np.inf, np.inf], 2) == (None, None)
    for bad, err in (("abc", ArgumentTypeError), ([1.0, np.nan], InvalidArgumentError), ([1.0], InvalidArgumentError)):
        with pytest.raises(err, match="hi"):
            box_qp(np.eye(2), [0.0, 0.0], None, bad)
        with pytest.raises(err, match="upper"):
            control_bounds(None, bad, 2)
    with pytest.raises(InvalidArgumentError, match="lower, upper: inverted limits"):
        from lqr_gym.costs import QuadraticCost
        from lqr_gym.dynamics import PendulumModel

        ilqr_solve(PendulumModel(), QuadraticCost(np.eye(2), np.eye(1)), [0.1, 0.0], horizon=3, lower=1.0, upper=-1.0)
