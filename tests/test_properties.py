"""Hypothesis property tests of the LQ core on random stabilisable systems.

Hypothesis draws a seed and the sizes (n in 1..5, m in 1..3, and a few structural switches); the matrices
are built with NumPy from that seed, so every failing example is reproducible from the printed seed.
Stabilisability is decided independently of the package (PBH rank test written here) and systems that
fail it are discarded with ``assume``.

By default the examples are derandomised (the same ones on every run, so the suite is stable on CI); set
``LQR_GYM_HYPOTHESIS=explore`` to draw fresh random examples, and many more of them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from lqr_gym.problems import LQProblem
from lqr_gym.solvers import (
    dare_residual,
    evaluate_linear_policy,
    expected_cost,
    solve_dare,
    solve_lqr,
    stationary_lqr,
)

_EXPLORE = os.environ.get("LQR_GYM_HYPOTHESIS", "") == "explore"
PROPERTY = settings(
    max_examples=400 if _EXPLORE else 40,
    deadline=None,
    derandomize=not _EXPLORE,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)


@dataclass
class System:
    seed: int
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    P: np.ndarray | None

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def m(self) -> int:
        return self.B.shape[1]


def pbh_stabilisable(A: np.ndarray, B: np.ndarray, margin: float = 1e-6) -> bool:
    """Independent Hautus test with a safety margin: every |λ| ≥ 1 mode is clearly reachable by B."""
    n = A.shape[0]
    for lam in np.linalg.eigvals(A):
        if abs(lam) >= 1.0 - 1e-9:
            sv = np.linalg.svd(np.hstack([A - lam * np.eye(n), B]), compute_uv=False)
            if sv[-1] < margin * max(1.0, np.abs(A).max(), np.abs(B).max()):
                return False
    return True


@st.composite
def systems(draw: st.DrawFn) -> System:
    seed = draw(st.integers(min_value=0, max_value=2**32 - 1))
    n = draw(st.integers(min_value=1, max_value=5))
    m = draw(st.integers(min_value=1, max_value=3))
    radius = draw(st.floats(min_value=0.3, max_value=1.6))
    uncontrollable = draw(st.booleans()) and n >= 2
    cross = draw(st.booleans())
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    A *= radius / max(abs(np.linalg.eigvals(A)).max(), 1e-12)
    B = rng.normal(size=(n, m))
    if uncontrollable:
        nb = int(rng.integers(1, n))  # nb: dimension of the unreachable, stable block
        Au = rng.normal(size=(nb, nb))
        Au *= 0.9 / max(abs(np.linalg.eigvals(Au)).max(), 1e-12)
        A_blk = np.zeros((n, n))
        A_blk[: n - nb, : n - nb] = A[: n - nb, : n - nb]
        A_blk[: n - nb, n - nb :] = rng.normal(size=(n - nb, nb))
        A_blk[n - nb :, n - nb :] = Au
        B_blk = np.vstack([B[: n - nb], np.zeros((nb, m))])
        Tm, _ = np.linalg.qr(rng.normal(size=(n, n)))  # orthogonal change of coordinates
        A, B = Tm @ A_blk @ Tm.T, Tm @ B_blk
    # joint stage Hessian [[Q, P], [Pᵀ, R]] positive definite (so Q ≻ 0: (Q, A) detectable)
    L = rng.normal(size=(n + m, n + m))
    H = L @ L.T / (n + m) + 0.1 * np.eye(n + m)
    Q, R = H[:n, :n], H[n:, n:]
    P = H[:n, n:] if cross else None
    assume(pbh_stabilisable(A, B))
    # keep value iteration's linear convergence bounded: closed loop of the optimum not too close to |λ| = 1
    V = scipy.linalg.solve_discrete_are(A, B, Q, R, s=P)
    Pm = np.zeros((n, m)) if P is None else P
    K = -np.linalg.solve(R + B.T @ V @ B, Pm.T + B.T @ V @ A)
    assume(max(abs(np.linalg.eigvals(A + B @ K))) < 0.995)
    event(f"n={n}, m={m}")
    event("stable A" if radius < 1 else "unstable A")
    event("uncontrollable part" if uncontrollable else "controllable")
    return System(seed=seed, A=A, B=B, Q=Q, R=R, P=P)


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def closed_loop_residual(sys: System, V: np.ndarray) -> float:
    """Relative residual of (2.2.15) in the closed-loop form V = Q + PK + KᵀPᵀ + KᵀRK + (A+BK)ᵀV(A+BK)."""
    Pm = np.zeros((sys.n, sys.m)) if sys.P is None else sys.P
    K = -np.linalg.solve(sys.R + sys.B.T @ V @ sys.B, Pm.T + sys.B.T @ V @ sys.A)
    Acl = sys.A + sys.B @ K
    rhs = sys.Q + Pm @ K + K.T @ Pm.T + K.T @ sys.R @ K + Acl.T @ V @ Acl
    return float(np.linalg.norm(V - rhs) / np.linalg.norm(V))


@PROPERTY
@given(sys=systems())
def test_dare_methods_agree_and_solve_the_dare(sys: System) -> None:
    """schur = doubling = value iteration = scipy; tiny residual; V symmetric PSD; stable closed loop."""
    V_ref = scipy.linalg.solve_discrete_are(sys.A, sys.B, sys.Q, sys.R, s=sys.P)
    Vs = {}
    for method in ("schur", "doubling", "value_iteration", "scipy", "auto"):
        V, _ = solve_dare(sys.A, sys.B, sys.Q, sys.R, sys.P, method=method)
        Vs[method] = V
        assert rel(V, V_ref) < 1e-8, (method, rel(V, V_ref))
        assert dare_residual(sys.A, sys.B, sys.Q, sys.R, V, sys.P) <= 1e-10
        assert closed_loop_residual(sys, V) <= 1e-10
        assert np.array_equal(V, V.T) or np.abs(V - V.T).max() <= 1e-12 * np.abs(V).max()
        assert np.linalg.eigvalsh(0.5 * (V + V.T)).min() >= -1e-10 * np.abs(V).max()
    assert rel(Vs["doubling"], Vs["value_iteration"]) < 1e-8
    assert rel(Vs["schur"], Vs["doubling"]) < 1e-8
    # the problem-level solve, in the half form (V = 2 × standard), has a stable closed loop
    problem = LQProblem.create(sys.A, sys.B, sys.Q, sys.R, P=sys.P, horizon=1)
    for method in ("schur", "doubling", "value_iteration"):
        stat = stationary_lqr(problem, method=method)
        assert rel(stat.V, 2 * V_ref) < 1e-8
        assert max(abs(stat.closed_loop(sys.A, sys.B))) < 1.0
        assert max(abs(np.linalg.eigvals(sys.A + sys.B @ stat.K))) < 1.0


@st.composite
def finite_problems(draw: st.DrawFn) -> tuple[System, LQProblem, int]:
    sys = draw(systems())
    T = draw(st.integers(min_value=1, max_value=20))
    extra_seed = draw(st.integers(min_value=0, max_value=2**32 - 1))
    rng = np.random.default_rng(extra_seed)
    n, m = sys.n, sys.m
    Ls = 0.3 * rng.normal(size=(n, n))
    L0 = 0.5 * rng.normal(size=(n, n))
    Lf = rng.normal(size=(n, n))
    problem = LQProblem.create(
        sys.A, sys.B, sys.Q, sys.R, P=sys.P, horizon=T,
        gx=rng.normal(size=n), gu=rng.normal(size=m), const=1.0, offset=0.5 * rng.normal(size=n),
        noise_cov=Ls @ Ls.T, Qf=Lf @ Lf.T, gf=rng.normal(size=n),
        x0_mean=rng.normal(size=n), x0_cov=L0 @ L0.T,
    )
    return sys, problem, extra_seed


@PROPERTY
@given(data=finite_problems(), scale=st.sampled_from([1e-3, 1e-1, 1.0]))
def test_no_perturbation_of_the_optimal_gains_lowers_the_expected_cost(
    data: tuple[System, LQProblem, int], scale: float
) -> None:
    _, problem, seed = data
    sol = solve_lqr(problem)
    J_opt = expected_cost(problem, sol)
    ev = evaluate_linear_policy(problem, sol.K, sol.k)
    assert abs(expected_cost(problem, ev) - J_opt) <= 1e-9 * max(1.0, abs(J_opt))
    rng = np.random.default_rng(seed + 1)
    tol = 1e-9 * max(1.0, abs(J_opt))
    for which in ("K", "k", "both", "one step"):
        dK = scale * rng.normal(size=sol.K.shape) * max(1.0, np.abs(sol.K).max())
        dk = scale * rng.normal(size=sol.k.shape) * max(1.0, np.abs(sol.k).max())
        if which == "K":
            dk[:] = 0.0
        elif which == "k":
            dK[:] = 0.0
        elif which == "one step":
            t = int(rng.integers(problem.horizon))
            mask = np.arange(problem.horizon) == t
            dK[~mask] = 0.0
            dk[~mask] = 0.0
        J = expected_cost(problem, evaluate_linear_policy(problem, sol.K + dK, sol.k + dk))
        assert J >= J_opt - tol, (which, J, J_opt)


@PROPERTY
@given(data=finite_problems())
def test_finite_horizon_values_are_symmetric_psd(data: tuple[System, LQProblem, int]) -> None:
    """Every V_t of a problem with a PSD joint stage Hessian and PSD terminal cost is symmetric PSD."""
    _, problem, _ = data
    sol = solve_lqr(problem)
    for t in range(problem.horizon + 1):
        V = sol.V[t]
        scale = max(np.abs(V).max(), 1e-300)
        assert np.abs(V - V.T).max() <= 1e-12 * scale
        assert np.linalg.eigvalsh(0.5 * (V + V.T)).min() >= -1e-10 * scale


@PROPERTY
@given(
    seed=st.integers(min_value=0, max_value=2**32 - 1),
    n=st.integers(min_value=2, max_value=5),
    m=st.integers(min_value=1, max_value=3),
    radius_u=st.floats(min_value=0.3, max_value=1.6),
)
def test_check_stabilisable_agrees_with_an_independent_pbh_test(seed: int, n: int, m: int,
                                                                radius_u: float) -> None:
    """Block-triangular systems whose unreachable block is stable or not: refused iff PBH says so."""
    from lqr_gym.errors import NotStabilisableError
    from lqr_gym.solvers import check_stabilisable

    rng = np.random.default_rng(seed)
    nb = int(rng.integers(1, n))
    Au = rng.normal(size=(nb, nb))
    eig_u = np.linalg.eigvals(Au)
    Au *= radius_u / max(abs(eig_u).max(), 1e-12)
    assume(np.all(np.abs(np.abs(np.linalg.eigvals(Au)) - 1.0) > 1e-3))  # no borderline |λ| ≈ 1
    A = np.zeros((n, n))
    A[: n - nb, : n - nb] = 1.5 * rng.normal(size=(n - nb, n - nb))
    A[: n - nb, n - nb :] = rng.normal(size=(n - nb, nb))
    A[n - nb :, n - nb :] = Au
    B = np.vstack([rng.normal(size=(n - nb, m)), np.zeros((nb, m))])
    Tm, _ = np.linalg.qr(rng.normal(size=(n, n)))
    A, B = Tm @ A @ Tm.T, Tm @ B
    unstable_unreachable = bool(np.any(np.abs(np.linalg.eigvals(Au)) > 1.0))
    assert pbh_stabilisable(A, B) == (not unstable_unreachable)
    if unstable_unreachable:
        try:
            check_stabilisable(A, B)
        except NotStabilisableError as err:
            # the named mode is an unstable eigenvalue of the unreachable block, with wᵀB = 0, wᵀA = λwᵀ
            assert abs(err.eigenvalue) > 1.0
            assert np.min(np.abs(np.linalg.eigvals(Au) - err.eigenvalue)) < 1e-8
            w = np.asarray(err.left_eigenvector)
            assert np.abs(w @ B).max() <= 1e-8 * np.abs(w).max()
            assert np.abs(w @ A - err.eigenvalue * w).max() <= 1e-8 * np.abs(w).max()
        else:
            raise AssertionError("an unstable unreachable mode was not detected")
    else:
        check_stabilisable(A, B)


@PROPERTY
@given(data=finite_problems(), log_scale=st.floats(min_value=-150.0, max_value=150.0))
def test_gains_and_values_are_invariant_under_joint_cost_scaling(
    data: tuple[System, LQProblem, int], log_scale: float
) -> None:
    """Scaling every cost term (Q, P, R, g, const, Qf, ...) by s leaves K, k unchanged and scales V, G, W by s.

    Over s = 1e-150 .. 1e150 (issue #10): the solver's tolerances, fixed-point test and PD checks must be
    relative, never absolute.
    """
    _, p, _ = data
    s = 10.0**log_scale
    scaled = LQProblem.create(
        p.A[0], p.B[0], s * p.Q[0], s * p.R[0], horizon=p.horizon, P=s * p.P[0], gx=s * p.gx[0],
        gu=s * p.gu[0], const=s * p.const[0], offset=p.c[0], noise_cov=p.noise_cov[0], Qf=s * p.Qf,
        gf=s * p.gf, constf=s * p.constf, x0_mean=p.x0_mean, x0_cov=p.x0_cov, cost_form="half",
    )
    ref, sol = solve_lqr(p), solve_lqr(scaled)
    for name in ("K", "k"):
        a, b = getattr(sol, name), getattr(ref, name)
        assert np.abs(a - b).max() <= 1e-9 * max(np.abs(b).max(), 1e-300) + 1e-12, name
    for name in ("V", "G", "W"):
        a, b = getattr(sol, name) / s, getattr(ref, name)
        assert np.abs(a - b).max() <= 1e-9 * max(np.abs(b).max(), 1e-300), name
    J, J_ref = expected_cost(scaled, sol), expected_cost(p, ref)
    assert abs(J / s - J_ref) <= 1e-9 * max(abs(J_ref), 1e-300)
    ev = evaluate_linear_policy(scaled, ref.K, ref.k)
    assert abs(expected_cost(scaled, ev) / s - J_ref) <= 1e-9 * max(abs(J_ref), 1e-300)


@PROPERTY
@given(sys=systems(), log_scale=st.floats(min_value=-150.0, max_value=150.0))
def test_dare_is_invariant_under_joint_weight_scaling(sys: System, log_scale: float) -> None:
    s = 10.0**log_scale
    V_ref, _ = solve_dare(sys.A, sys.B, sys.Q, sys.R, sys.P)
    P = None if sys.P is None else s * sys.P
    for method in ("auto", "schur", "doubling"):
        V, _ = solve_dare(sys.A, sys.B, s * sys.Q, s * sys.R, P, method=method)
        assert rel(V / s, V_ref) <= 1e-9, method
        assert dare_residual(sys.A, sys.B, s * sys.Q, s * sys.R, V, P) <= 1e-10


# ======================================================================================= DARE accuracy (issue #10)
def _random_dare(kind: str, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Hard random DARE instances, built with NumPy from ``seed`` (n in 2..8, m in 1..3).

    ``scaled``: cheap control, ``Q·s, R/s`` with ``s`` in 1e5..1e6 (scipy ~1e-12, the old solver 6e-4);
    ``near_uncontrollable``: the largest (unstable) mode is reached only through a component of size
    1e-3..1e-2 of ``B``; ``oscillator``: lightly damped or slightly unstable rotations (|λ| = 1 ± 1e-5..1e-2)
    in a random basis; ``singular_Q``: rank-deficient PSD ``Q``; ``scaled_singular``: both of the first and last.
    """
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 9))
    m = int(rng.integers(1, min(n, 3) + 1))
    A = rng.normal(size=(n, n))
    A *= rng.uniform(0.5, 1.3) / max(abs(np.linalg.eigvals(A)))
    B = rng.normal(size=(n, m))
    L = rng.normal(size=(n, n))
    Q = L @ L.T
    Lr = rng.normal(size=(m, m))
    R = Lr @ Lr.T + 0.1 * np.eye(m)
    if kind in ("singular_Q", "scaled_singular"):
        Lq = rng.normal(size=(n, int(rng.integers(1, n))))
        Q = Lq @ Lq.T
    if kind in ("scaled", "scaled_singular"):
        s = 10.0 ** rng.uniform(5.0, 6.0)
        Q, R = Q * s, R / s
    if kind == "near_uncontrollable":
        w, vl = scipy.linalg.eig(A, left=True, right=False)
        i = int(np.argmax(abs(w)))
        A = A * 1.2 / abs(w[i])
        v = np.real(vl[:, i])
        v /= np.linalg.norm(v)
        B = B - np.outer(v, v @ B) + 10.0 ** rng.uniform(-3.0, -2.0) * np.outer(v, rng.normal(size=m))
    if kind == "oscillator":
        blocks = []
        for _ in range(n // 2):
            th = rng.uniform(0.05, 1.5)
            r = 1.0 + (1 if rng.random() < 0.5 else -1) * 10.0 ** rng.uniform(-5.0, -2.0)
            blocks.append(r * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]))
        if n % 2:
            blocks.append(np.array([[rng.uniform(-1.0, 1.0)]]))
        Tm = rng.normal(size=(n, n))
        A = Tm @ scipy.linalg.block_diag(*blocks) @ np.linalg.inv(Tm)
    return A, B, Q, R


def _open_loop_residual(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, V: np.ndarray) -> float:
    S = A.T @ V @ B
    rhs = Q + A.T @ V @ A - S @ np.linalg.solve(R + B.T @ V @ B, S.T)
    return float(np.linalg.norm(V - rhs) / np.linalg.norm(V))


_DARE_KINDS = ("scaled", "near_uncontrollable", "oscillator", "singular_Q", "scaled_singular")


def test_dare_residual_is_below_1e_10_on_hard_random_systems() -> None:
    """300 hard systems (60 per family): every method meets the 1e-10 residual contract, cross-checked independently."""
    import warnings

    worst: dict[tuple[str, str], float] = {}
    for kind in _DARE_KINDS:
        for seed in range(60):
            A, B, Q, R = _random_dare(kind, seed)
            try:
                V_ref = scipy.linalg.solve_discrete_are(A, B, Q, R)
                r_ref = _open_loop_residual(A, B, Q, R, V_ref)
            except ValueError:  # scipy's QZ reordering can fail on these ("very ill-conditioned")
                V_ref, r_ref = None, np.inf
            for method in ("auto", "schur", "doubling"):
                with warnings.catch_warnings():
                    warnings.simplefilter("error")  # no accuracy warning may be needed on these
                    V, _ = solve_dare(A, B, Q, R, method=method)
                r = _open_loop_residual(A, B, Q, R, V)
                worst[kind, method] = max(worst.get((kind, method), 0.0), r)
                # the solver's contract, in its own (closed-loop) residual: max|Res| / max|V| <= 1e-10
                assert dare_residual(A, B, Q, R, V) <= 1e-10
                # the independent open-loop evaluation in float64 carries its own rounding error: on
                # near_uncontrollable seed 2 (n = 7) it reads 1.5e-10 where the contract's residual is 5.2e-11
                # (and scipy's solution reads 1.3e-7), so it is held to 2e-10
                assert r <= 2e-10, (kind, seed, method, r, r_ref)
                K = -np.linalg.solve(R + B.T @ V @ B, B.T @ V @ A)
                assert max(abs(np.linalg.eigvals(A + B @ K))) < 1.0, (kind, seed, method)
                if V_ref is not None and r_ref <= 1e-12:  # scipy accurate: the two stabilising solutions coincide
                    assert rel(V, V_ref) <= 1e-6, (kind, seed, method, rel(V, V_ref))
    print({key: f"{value:.1e}" for key, value in worst.items()})  # shown with pytest -s


def test_dare_on_ill_conditioned_systems_is_never_worse_than_scipy_and_warns() -> None:
    """Unstable modes reached through 1e-4 of B: the residual floor is above 1e-10 for every method.

    solve_dare must then return its most accurate stabilising answer (no worse than scipy's) with a
    NumericalAccuracyWarning stating the residual — never a silent miss.
    """
    import warnings

    from lqr_gym.errors import NumericalAccuracyWarning

    warned = 0
    for seed in range(20):
        A, B, Q, R = _random_dare("near_uncontrollable", seed)
        w, vl = scipy.linalg.eig(A, left=True, right=False)
        v = np.real(vl[:, int(np.argmax(abs(w)))])
        v /= np.linalg.norm(v)
        B = B - np.outer(v, v @ B) + 1e-4 * np.outer(v, np.ones(B.shape[1]))
        try:
            r_ref = _open_loop_residual(A, B, Q, R, scipy.linalg.solve_discrete_are(A, B, Q, R))
        except ValueError:
            r_ref = np.inf
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            V, _ = solve_dare(A, B, Q, R)
        r = _open_loop_residual(A, B, Q, R, V)
        assert r <= max(1e-10, 1.01 * r_ref), (seed, r, r_ref)
        accuracy = [c for c in caught if issubclass(c.category, NumericalAccuracyWarning)]
        assert bool(accuracy) == (dare_residual(A, B, Q, R, V) > 1e-10), (seed, r)
        warned += bool(accuracy)
    print(f"warned on {warned} of 20")  # shown with pytest -s
