"""Tests of :class:`lqr_gym.problems.LQProblem`: what it accepts, what it refuses, and how it stores costs.

The references here are plain NumPy evaluations of the cost the caller wrote down (standard form
``[x; u; 1]ᵀ [[Q, P, g_x], [Pᵀ, R, g_u], [g_xᵀ, g_uᵀ, const]] [x; u; 1]`` or the appendix half form), never
the package's own helpers.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

from lqr_gym.errors import ArgumentTypeError, InvalidArgumentError, LQRGymError
from lqr_gym.problems import LQProblem

N, K, T = 2, 1, 5

# Corrected discretisation of (2.1.3) (see docs/theory.md, (2.1.3)): g/l = 10, ml² = 1, Δt = 0.05.
DT, ALPHA = 0.05, 10.0
A_PEND = np.array([[1.0 + 0.5 * DT**2 * ALPHA, DT], [ALPHA * DT, 1.0]])
B_PEND = np.array([[0.5 * DT**2], [DT]])


def base_kwargs() -> dict[str, Any]:
    """A small valid problem with every optional argument given a valid value."""
    return {
        "A": A_PEND.copy(),
        "B": B_PEND.copy(),
        "Q": np.diag([1.0, 0.1]),
        "R": np.array([[0.01]]),
        "horizon": T,
        "P": np.array([[0.001], [0.0]]),
        "gx": np.array([0.1, -0.2]),
        "gu": np.array([0.05]),
        "const": 0.3,
        "offset": np.array([0.01, -0.02]),
        "noise_cov": np.diag([1e-4, 2e-4]),
        "Qf": np.diag([10.0, 1.0]),
        "gf": np.array([0.5, 0.0]),
        "constf": 1.5,
        "x0_mean": np.array([0.1, 0.0]),
        "x0_cov": np.diag([0.01, 0.02]),
    }


def create(**overrides: Any) -> LQProblem:
    kw = base_kwargs()
    kw.update(overrides)
    A, B, Q, R = kw.pop("A"), kw.pop("B"), kw.pop("Q"), kw.pop("R")
    return LQProblem.create(A, B, Q, R, **kw)


def assert_refused(exc_info: pytest.ExceptionInfo[BaseException], argument: str) -> None:
    """The error is one of ours, a ValueError or TypeError, and names ``argument``."""
    err = exc_info.value
    assert isinstance(err, LQRGymError), type(err)
    assert isinstance(err, (ValueError, TypeError)), type(err)
    assert getattr(err, "argument", None) == argument, (getattr(err, "argument", None), str(err))
    assert argument in str(err)


# ----------------------------------------------------------------------------------- accepted input
def test_base_problem_is_valid_and_shapes_are_stacks() -> None:
    p = create()
    assert (p.horizon, p.n, p.m) == (T, N, K)
    assert p.time_invariant
    assert p.is_affine and p.is_stochastic
    assert p.A.shape == (T, N, N) and p.B.shape == (T, N, K) and p.c.shape == (T, N)
    assert p.Q.shape == (T, N, N) and p.P.shape == (T, N, K) and p.R.shape == (T, K, K)
    assert p.gx.shape == (T, N) and p.gu.shape == (T, K) and p.const.shape == (T,)
    assert p.noise_cov.shape == (T, N, N)
    assert p.Qf.shape == (N, N) and p.gf.shape == (N,) and isinstance(p.constf, float)
    assert p.x0_mean.shape == (N,) and p.x0_cov.shape == (N, N)
    for t in range(T):
        np.testing.assert_array_equal(p.A[t], A_PEND)
        np.testing.assert_array_equal(p.B[t], B_PEND)


def test_defaults_are_the_plain_regulator() -> None:
    p = LQProblem.create(A_PEND, B_PEND, np.eye(2), np.eye(1), horizon=3)
    assert not p.is_affine and not p.is_stochastic
    for arr in (p.c, p.P, p.gx, p.gu, p.const, p.noise_cov, p.Qf, p.gf, p.x0_mean, p.x0_cov):
        assert not np.any(arr)
    assert p.constf == 0.0


def test_arrays_are_read_only_and_copied_from_the_caller() -> None:
    kw = base_kwargs()
    Q_user = kw["Q"]
    p = create(Q=Q_user)
    Q_user[0, 0] = 1e6  # mutating the caller's array must not change the problem
    assert p.Q[0, 0, 0] == pytest.approx(2.0)
    for name in ("A", "B", "c", "Q", "P", "R", "gx", "gu", "const", "Qf", "gf", "noise_cov", "x0_mean",
                 "x0_cov"):
        arr = getattr(p, name)
        with pytest.raises(ValueError):
            arr[(0,) * arr.ndim] = 1.0


def test_time_varying_stacks_fix_the_horizon() -> None:
    rng = np.random.default_rng(1)
    A_stack = A_PEND + 0.01 * rng.normal(size=(7, N, N))
    p = LQProblem.create(A_stack, B_PEND, np.eye(N), np.eye(K))
    assert p.horizon == 7 and not p.time_invariant
    np.testing.assert_array_equal(p.A, A_stack)
    # horizon given and consistent with the stack is fine too
    q = LQProblem.create(A_PEND, B_PEND, np.eye(N), np.eye(K), horizon=7, const=np.arange(7.0))
    assert q.horizon == 7 and not q.time_invariant
    np.testing.assert_array_equal(q.const, np.arange(7.0))


def test_integral_float_horizon_is_accepted() -> None:
    assert create(horizon=5.0).horizon == 5
    assert create(horizon=np.int64(4)).horizon == 4


def stage_cost_standard(kw: dict[str, Any], x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The standard form ``[x;u;1]ᵀ H [x;u;1]`` evaluated from the caller's (non-symmetrised) data."""
    Q, P, R = kw["Q"], kw["P"], kw["R"]
    gx, gu, const = kw["gx"], kw["gu"], kw["const"]
    H = np.block(
        [
            [Q, P, gx[:, None]],
            [P.T, R, gu[:, None]],
            [gx[None, :], gu[None, :], np.array([[const]])],
        ]
    )
    z = np.concatenate([x, u, np.ones((*x.shape[:-1], 1))], axis=-1)
    return np.einsum("...i,ij,...j->...", z, H, z)


def test_standard_form_stage_and_terminal_cost() -> None:
    kw = base_kwargs()
    p = create()
    rng = np.random.default_rng(2)
    x, u = rng.normal(size=(50, N)), rng.normal(size=(50, K))
    for t in range(T):
        np.testing.assert_allclose(p.stage_cost(t, x, u), stage_cost_standard(kw, x, u),
                                   rtol=1e-13, atol=1e-13)
    # one (n,) pair at a time gives the same numbers as the batch
    assert float(p.stage_cost(0, x[3], u[3])) == pytest.approx(float(stage_cost_standard(kw, x[3], u[3])))
    term = np.einsum("ni,ij,nj->n", x, kw["Qf"], x) + 2 * x @ kw["gf"] + kw["constf"]
    np.testing.assert_allclose(p.terminal_cost(x), term, rtol=1e-13, atol=1e-13)


def test_internal_fields_are_the_half_form() -> None:
    """Internal fields are 2× the standard-form ones, the constants unchanged (problems module docstring)."""
    kw = base_kwargs()
    p = create()
    for name in ("Q", "P", "R", "gx", "gu"):
        np.testing.assert_allclose(getattr(p, name)[0], 2.0 * np.asarray(kw[name]))
    np.testing.assert_allclose(p.Qf, 2.0 * kw["Qf"])
    np.testing.assert_allclose(p.gf, 2.0 * kw["gf"])
    assert p.const[0] == kw["const"] and p.constf == kw["constf"]


def test_half_form_input_means_the_half_form_cost() -> None:
    kw = base_kwargs()
    half = create(cost_form="half")
    rng = np.random.default_rng(3)
    x, u = rng.normal(size=(20, N)), rng.normal(size=(20, K))
    Q, P, R, gx, gu, c = kw["Q"], kw["P"], kw["R"], kw["gx"], kw["gu"], kw["const"]
    want = (
        0.5 * np.einsum("ni,ij,nj->n", x, Q, x)
        + np.einsum("ni,ij,nj->n", x, P, u)
        + 0.5 * np.einsum("ni,ij,nj->n", u, R, u)
        + x @ gx
        + u @ gu
        + c
    )
    np.testing.assert_allclose(half.stage_cost(1, x, u), want, rtol=1e-13, atol=1e-13)
    # "standard" with Q and "half" with 2Q, 2P, 2R, 2g describe the same cost and the same stored fields
    doubled = {name: 2.0 * np.asarray(kw[name]) for name in ("Q", "P", "R", "gx", "gu", "Qf", "gf")}
    h2 = create(cost_form="half", **doubled)
    std = create()
    for name in ("Q", "P", "R", "gx", "gu", "const", "Qf", "gf"):
        np.testing.assert_allclose(getattr(h2, name), getattr(std, name), rtol=1e-15)
    np.testing.assert_allclose(h2.stage_cost(0, x, u), std.stage_cost(0, x, u), rtol=1e-13)


def test_non_symmetric_weights_are_symmetrised_with_the_same_cost() -> None:
    """Notes §2.1 exercise: xᵀQx only sees (Q + Qᵀ)/2, so a non-symmetric Q is accepted and means the same."""
    kw = base_kwargs()
    Q_ns = np.array([[1.0, 0.7], [-0.3, 0.5]])  # symmetric part [[1, .2], [.2, .5]] is PD
    R_ns = np.array([[0.01]])
    p = create(Q=Q_ns, R=R_ns, P=np.zeros((N, K)))
    np.testing.assert_allclose(p.Q[0], p.Q[0].T)
    np.testing.assert_allclose(p.Q[0], Q_ns + Q_ns.T)  # 2 × symmetric part (half form)
    rng = np.random.default_rng(4)
    x, u = rng.normal(size=(30, N)), rng.normal(size=(30, K))
    kw.update(Q=Q_ns, R=R_ns, P=np.zeros((N, K)))
    np.testing.assert_allclose(p.stage_cost(0, x, u), stage_cost_standard(kw, x, u), rtol=1e-13)
    # the same for a non-symmetric Qf and x0_cov
    Qf_ns = np.array([[2.0, 1.0], [0.0, 1.0]])
    pf = create(Qf=Qf_ns)
    np.testing.assert_allclose(pf.terminal_cost(x) - kw["constf"] - 2 * x @ kw["gf"],
                               np.einsum("ni,ij,nj->n", x, Qf_ns, x), rtol=1e-13)
    S_ns = np.array([[0.02, 0.01], [0.0, 0.02]])
    np.testing.assert_allclose(create(x0_cov=S_ns).x0_cov, 0.5 * (S_ns + S_ns.T))


def test_non_symmetric_weights_give_the_solution_of_their_symmetric_part() -> None:
    """Multi-input: a non-symmetric R (and Q, Qf) must be solved as its symmetric part, not half-read."""
    from lqr_gym.solvers import expected_cost, solve_lqr

    rng = np.random.default_rng(5)
    n, m = 3, 2
    A, B = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    Q_ns = np.diag([1.0, 2.0, 0.5]) + np.triu(rng.normal(size=(n, n)), 1)
    R_ns = np.array([[1.0, 0.9], [-0.5, 1.0]])
    Qf_ns = np.eye(n) + np.tril(rng.normal(size=(n, n)), -1)
    sym = lambda M: 0.5 * (M + M.T)  # noqa: E731
    kw = {"horizon": 12, "x0_mean": np.ones(n), "x0_cov": np.eye(n)}
    assert np.linalg.eigvalsh(sym(Q_ns)).min() > 0 and np.linalg.eigvalsh(sym(Qf_ns)).min() > 0
    p_ns = LQProblem.create(A, B, Q_ns, R_ns, Qf=Qf_ns, **kw)
    p_s = LQProblem.create(A, B, sym(Q_ns), sym(R_ns), Qf=sym(Qf_ns), **kw)
    np.testing.assert_array_equal(p_ns.R, np.swapaxes(p_ns.R, 1, 2))
    s_ns, s_s = solve_lqr(p_ns), solve_lqr(p_s)
    np.testing.assert_allclose(s_ns.K, s_s.K, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(s_ns.V, s_s.V, rtol=1e-12, atol=1e-12)
    assert expected_cost(p_ns, s_ns) == pytest.approx(expected_cost(p_s, s_s), rel=1e-12)


def test_psd_but_singular_weights_and_a_convex_cross_term_are_accepted() -> None:
    p = create(Q=np.diag([1.0, 0.0]), Qf=np.zeros((N, N)), noise_cov=np.diag([0.0, 1e-3]),
               x0_cov=np.zeros((N, N)))
    assert p.horizon == T
    # P with [[Q, P], [Pᵀ, R]] PSD but singular: cost (x₀ − u)² in standard form
    q = LQProblem.create(np.eye(1), np.eye(1), [[1.0]], [[1.0]], P=[[-1.0]], horizon=2)
    assert q.P[0, 0, 0] == -2.0


def test_with_horizon_keeps_the_problem() -> None:
    p = create()
    q = p.with_horizon(11)
    assert q.horizon == 11 and q.time_invariant
    for name in ("A", "B", "c", "Q", "P", "R", "gx", "gu", "const", "noise_cov"):
        np.testing.assert_array_equal(getattr(q, name)[5], getattr(p, name)[0])
    for name in ("Qf", "gf", "x0_mean", "x0_cov"):
        np.testing.assert_array_equal(getattr(q, name), getattr(p, name))
    assert q.constf == p.constf
    tv = LQProblem.create(np.stack([A_PEND] * 3), B_PEND, np.eye(N), np.eye(K))
    with pytest.raises(InvalidArgumentError) as ei:
        tv.with_horizon(5)
    assert_refused(ei, "horizon")
    with pytest.raises(InvalidArgumentError) as ei:
        p.with_horizon(0)
    assert_refused(ei, "horizon")


# ----------------------------------------------------------------------------------- refused input
SHAPE_ERRORS = [
    ("A", np.ones((2, 3))),  # non-square
    ("A", np.ones((3, 2, 3))),  # non-square stack
    ("A", np.ones(2)),  # 1-D
    ("A", np.zeros((0, 0))),  # empty state
    ("B", np.ones((3, 1))),  # rows != n
    ("B", np.ones(2)),
    ("B", np.zeros((2, 0))),  # empty control
    ("Q", np.eye(3)),
    ("Q", np.eye(2)[None, None]),
    ("R", np.eye(2)),
    ("R", np.ones(1)),
    ("P", np.zeros((1, 2))),
    ("P", np.zeros((2, 2))),
    ("gx", np.zeros(3)),
    ("gu", np.zeros(2)),
    ("const", np.zeros((2, 2))),
    ("offset", np.zeros(3)),
    ("noise_cov", np.eye(3)),
    ("Qf", np.eye(3)),
    ("gf", np.zeros(3)),
    ("constf", np.zeros(2)),
    ("x0_mean", np.zeros(3)),
    ("x0_cov", np.eye(3)),
]


@pytest.mark.parametrize(("name", "value"), SHAPE_ERRORS, ids=[f"{n}-{np.shape(v)}" for n, v in SHAPE_ERRORS])
def test_wrong_shapes_are_refused(name: str, value: Any) -> None:
    with pytest.raises(InvalidArgumentError) as ei:
        create(**{name: value})
    assert_refused(ei, name)


ALL_ARRAY_ARGS = ["A", "B", "Q", "R", "P", "gx", "gu", "const", "offset", "noise_cov", "Qf", "gf",
                  "constf", "x0_mean", "x0_cov"]


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("name", ALL_ARRAY_ARGS)
def test_nan_and_inf_are_refused_everywhere(name: str, bad: float) -> None:
    value = np.array(base_kwargs()[name], dtype=float)
    value[(0,) * value.ndim] = bad
    with pytest.raises(InvalidArgumentError) as ei:
        create(**{name: value})
    assert_refused(ei, name)
    assert "nan" in str(ei.value).lower() or "inf" in str(ei.value).lower()


def test_nan_in_one_entry_of_a_time_varying_stack_is_refused() -> None:
    stack = np.stack([A_PEND] * T)
    stack[3, 1, 0] = np.nan
    with pytest.raises(InvalidArgumentError) as ei:
        create(A=stack)
    assert_refused(ei, "A")


SPECTRUM_ERRORS = [
    ("Q", np.diag([1.0, -1.0])),
    ("Q", np.array([[0.0, 2.0], [0.0, 0.0]])),  # non-symmetric with an indefinite symmetric part
    ("Q", -1e-3 * np.eye(2)),
    ("R", np.zeros((1, 1))),
    ("R", np.array([[-0.5]])),
    ("noise_cov", np.diag([1.0, -0.1])),
    ("noise_cov", np.array([[1.0, 2.0], [2.0, 1.0]])),
    ("x0_cov", np.diag([-1e-3, 1.0])),
    ("x0_cov", np.array([[1.0, 3.0], [3.0, 1.0]])),
    ("Qf", np.diag([1.0, -2.0])),
]


@pytest.mark.parametrize(("name", "value"), SPECTRUM_ERRORS,
                         ids=[f"{n}-{i}" for i, (n, _) in enumerate(SPECTRUM_ERRORS)])
def test_non_psd_weights_and_covariances_are_refused(name: str, value: Any) -> None:
    with pytest.raises(InvalidArgumentError) as ei:
        create(**{name: value})
    assert_refused(ei, name)


@pytest.mark.parametrize(
    "R",
    [np.zeros((2, 2)), np.diag([1.0, 0.0]), np.diag([1.0, -1.0]), np.array([[1.0, 2.0], [2.0, 1.0]])],
    ids=["zero", "singular", "indefinite-diag", "indefinite-offdiag"],
)
def test_r_must_be_positive_definite(R: np.ndarray) -> None:
    with pytest.raises(InvalidArgumentError) as ei:
        LQProblem.create(np.eye(2), np.eye(2), np.eye(2), R, horizon=3)
    assert_refused(ei, "R")


def test_one_bad_step_of_a_time_varying_q_is_refused_and_located() -> None:
    Qs = np.stack([np.eye(N)] * T)
    Qs[2] = np.diag([1.0, -1.0])
    with pytest.raises(InvalidArgumentError) as ei:
        create(Q=Qs)
    assert_refused(ei, "Q")
    assert "t=2" in str(ei.value)


@pytest.mark.parametrize("P", [np.array([[0.0], [1.0]]), np.array([[0.2], [0.0]])],
                         ids=["big", "just-too-big"])
def test_cross_term_making_the_joint_hessian_indefinite_is_refused(P: np.ndarray) -> None:
    # Q = diag(1, 0.1), R = 0.01: the Schur complement R − Pᵀ Q⁻¹ P is negative for both P.
    assert np.linalg.eigvalsh(np.block([[np.diag([1.0, 0.1]), P], [P.T, np.array([[0.01]])]])).min() < 0
    with pytest.raises(InvalidArgumentError) as ei:
        create(P=P)
    assert_refused(ei, "P")
    with pytest.raises(InvalidArgumentError) as ei:
        create(P=2 * P, Q=2 * np.diag([1.0, 0.1]), R=np.array([[0.02]]), cost_form="half")
    assert_refused(ei, "P")


@pytest.mark.parametrize("horizon", [0, -3])
def test_horizon_below_one_is_refused(horizon: int) -> None:
    with pytest.raises(InvalidArgumentError) as ei:
        create(horizon=horizon)
    assert_refused(ei, "horizon")


@pytest.mark.parametrize("horizon", [True, False, 2.5, "5", 5 + 0j, [5], None], ids=repr)
def test_horizon_of_the_wrong_type_is_refused(horizon: Any) -> None:
    with pytest.raises((ArgumentTypeError, InvalidArgumentError)) as ei:
        create(horizon=horizon)
    assert_refused(ei, "horizon")
    if horizon is not None:  # None means "infer it", which fails here because nothing is a stack
        assert isinstance(ei.value, TypeError)


@pytest.mark.parametrize(
    ("overrides", "name"),
    [
        ({"A": np.stack([A_PEND] * 4)}, "A"),  # horizon=5 but 4 matrices
        ({"B": np.stack([B_PEND] * 6)}, "B"),
        ({"Q": np.stack([np.eye(2)] * 4)}, "Q"),
        ({"const": np.zeros(4)}, "const"),
        ({"noise_cov": np.zeros((3, 2, 2))}, "noise_cov"),
        ({"horizon": None, "A": np.stack([A_PEND] * 5), "R": np.stack([np.eye(1)] * 3)}, "R"),
        ({"horizon": None, "Q": np.stack([np.eye(2)] * 5), "offset": np.zeros((6, 2))}, "offset"),
    ],
    ids=["A", "B", "Q", "const", "noise_cov", "R-vs-A", "offset-vs-Q"],
)
def test_stacks_with_the_wrong_number_of_entries_are_refused(overrides: dict[str, Any], name: str) -> None:
    with pytest.raises(InvalidArgumentError) as ei:
        create(**overrides)
    assert_refused(ei, name)
    assert "entries" in str(ei.value) or "shape" in str(ei.value)


NON_NUMERIC = [
    ("A", "not a matrix"),
    ("A", [["a", "b"], ["c", "d"]]),
    ("B", b"\x00\x01"),
    ("Q", {"a": 1}),
    ("R", np.array([[object()]], dtype=object)),
    ("P", [[1 + 2j], [0.0]]),
    ("gx", {1.0, 2.0}),
    ("noise_cov", "diag"),
    ("x0_mean", ["0", "1"]),
    ("B", None),
]


@pytest.mark.parametrize(("name", "value"), NON_NUMERIC,
                         ids=[f"{n}-{type(v).__name__}" for n, v in NON_NUMERIC])
def test_non_numeric_input_is_a_type_error(name: str, value: Any) -> None:
    with pytest.raises(ArgumentTypeError) as ei:
        create(**{name: value})
    assert_refused(ei, name)
    assert isinstance(ei.value, TypeError)


def test_missing_required_weight_and_ragged_input_are_refused() -> None:
    with pytest.raises(LQRGymError) as ei:
        create(Q=None)
    assert_refused(ei, "Q")
    with pytest.raises(LQRGymError) as ei:
        create(A=[[1.0, 0.0], [1.0]])
    assert_refused(ei, "A")


def test_bad_cost_form_is_refused() -> None:
    with pytest.raises(InvalidArgumentError) as ei:
        create(cost_form="quarter")  # type: ignore[arg-type]
    assert_refused(ei, "cost_form")


def test_error_messages_say_what_was_wrong() -> None:
    with pytest.raises(InvalidArgumentError) as ei:
        create(Q=np.diag([1.0, -0.25]))
    # the smallest eigenvalue is reported
    nums = [float(s) for s in re.findall(r"-?\d+\.?\d*(?:e-?\d+)?", str(ei.value))]
    assert any(abs(v + 0.25) < 1e-9 for v in nums), str(ei.value)
    with pytest.raises(InvalidArgumentError) as ei:
        create(B=np.ones((3, 1)))
    assert "n=2" in str(ei.value)
