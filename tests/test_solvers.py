"""Tests of the LQ math core (:mod:`lqr_gym.solvers`) against independent references.

References used here, none of which calls the package's backward pass:

* ``riccati_loop`` — the plain per-step NumPy loop of (2.2.11) / (2.3.4) in the chapter-2.2 standard form;
* ``direct_recursion`` — the appendix recursion (2.7.15)–(2.7.17), (2.7.23) with separate ``V, G, W``
  (``2PK`` read as ``PK + KᵀPᵀ``), extended by the dynamics-offset terms derived below and the noise trace
  term of (2.5.8);
* ``scipy.linalg.solve_discrete_are`` and ``solve_discrete_lyapunov``;
* forward propagation of the state mean and covariance, and Monte Carlo rollouts written with NumPy.

Conventions: the solver's ``V`` is the half-form value matrix, i.e. 2 × the standard-form ``V`` of (2.2.12).
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
import scipy.linalg

from lqr_gym import _lazy
from lqr_gym.errors import InvalidArgumentError, LQRGymError, NotStabilisableError
from lqr_gym.problems import LQProblem
from lqr_gym.solvers import (
    LQSolution,
    backward_pass,
    check_stabilisable,
    dare_residual,
    evaluate_linear_policy,
    expected_cost,
    solve_dare,
    solve_lqr,
    stationary_lqr,
)

# Corrected discretisation of (2.1.3) (docs/theory.md, (2.1.3)): θ̈ = αθ + τ, ml² = 1.
DT, ALPHA = 0.05, 10.0
A_PEND = np.array([[1.0 + 0.5 * DT**2 * ALPHA, DT], [ALPHA * DT, 1.0]])
B_PEND = np.array([[0.5 * DT**2], [DT]])
Q_PEND = np.diag([1.0, 0.1])
R_PEND = np.array([[0.01]])

# Laplacian benchmark of the design brief (Dean et al. 2017).
A_LAP = np.array([[1.01, 0.01, 0.0], [0.01, 1.01, 0.01], [0.0, 0.01, 1.01]])


def smooth_pendulum(r_du: float = 0.05, r_u: float = 0.001) -> tuple[np.ndarray, ...]:
    """Pendulum with the previous control in the state and a cost on control changes (needs the cross term P).

    State ``[θ, θ̇, u_prev]``; standard-form cost ``xᵀQx + r_du (u − u_prev)² + r_u u²``:
    ``Q[2,2] += r_du``, ``P[2,0] = −r_du``, ``R = r_du + r_u``.
    """
    A = np.zeros((3, 3))
    A[:2, :2] = A_PEND
    B = np.array([[B_PEND[0, 0]], [B_PEND[1, 0]], [1.0]])
    Q = np.diag([1.0, 0.1, r_du])
    P = np.array([[0.0], [0.0], [-r_du]])
    R = np.array([[r_du + r_u]])
    return A, B, Q, R, P


def rel(a: Any, b: Any) -> float:
    """Max-abs difference relative to the max-abs size of ``b``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


# ======================================================================================= references
def riccati_loop(As: list[np.ndarray], Bs: list[np.ndarray], Qs: list[np.ndarray], Rs: list[np.ndarray],
                 Qf: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Plain per-step loop of (2.2.11) / (2.3.4), standard form: returns ``K (T,m,n)``, ``V (T+1,n,n)``.

    ``V_T = Qf`` (zero in the notes' chapter 2.2, so that ``K_{T−1} = 0``, ``V_{T−1} = Q`` as in (2.2.4)).
    """
    T = len(As)
    n = As[0].shape[0]
    V = np.zeros((n, n)) if Qf is None else Qf
    Ks = [np.empty(0)] * T
    Vs = [np.empty(0)] * (T + 1)
    Vs[T] = V
    for t in range(T - 1, -1, -1):
        A, B, Q, R = As[t], Bs[t], Qs[t], Rs[t]
        K = -np.linalg.solve(R + B.T @ V @ B, B.T @ V @ A)
        Acl = A + B @ K
        V = Q + K.T @ R @ K + Acl.T @ V @ Acl
        Ks[t], Vs[t] = K, V
    return np.array(Ks), np.array(Vs)


@dataclass
class Half:
    """Half-form data of an LQ problem as lists over t (the appendix's notation)."""

    A: list[np.ndarray]
    B: list[np.ndarray]
    c: list[np.ndarray]
    Q: list[np.ndarray]
    P: list[np.ndarray]
    R: list[np.ndarray]
    gx: list[np.ndarray]
    gu: list[np.ndarray]
    const: list[float]
    Sigma: list[np.ndarray]
    Qf: np.ndarray
    gf: np.ndarray
    constf: float


def direct_recursion(h: Half, gains: tuple[np.ndarray, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """The appendix's (2.7.15)–(2.7.17), (2.7.23) with separate ``V, G, W``, plus offset ``c``, noise ``Σ``.

    With ``x' = A x + B u + c + ε`` and ``J'(x') = ½x'ᵀV'x' + G'ᵀx' + W'``, the Q-function has
    ``Q_uu = R + BᵀV'B``, ``Q_ux = Pᵀ + BᵀV'A``, ``q_u = g_u + Bᵀ(G' + V'c)`` so (2.7.23) gives
    ``K = −Q_uu⁻¹Q_ux``, ``k = −Q_uu⁻¹q_u``. For any ``u = Kx + k`` the next state is ``A_cl x + d`` with
    ``A_cl = A + BK``, ``d = Bk + c``, and collecting terms (the offset enters only through ``d``)::

        V = Q + PK + KᵀPᵀ + KᵀRK + A_clᵀV'A_cl                          (2.7.15)
        G = Pk + KᵀRk + g_x + Kᵀg_u + A_clᵀ(V'd + G')                   (2.7.16)
        W = ½kᵀRk + g_uᵀk + const + ½dᵀV'd + G'ᵀd + W' + ½tr(V'Σ)        (2.7.17), (2.5.8)

    For ``c = 0`` these are exactly the appendix's equations.
    """
    T = len(h.A)
    V, G, W = h.Qf, h.gf, h.constf
    out: dict[str, list[Any]] = {"K": [None] * T, "k": [None] * T, "V": [None] * (T + 1),
                                 "G": [None] * (T + 1), "W": [None] * (T + 1)}
    out["V"][T], out["G"][T], out["W"][T] = V, G, W
    for t in range(T - 1, -1, -1):
        A, B, c = h.A[t], h.B[t], h.c[t]
        Q, P, R, gx, gu = h.Q[t], h.P[t], h.R[t], h.gx[t], h.gu[t]
        Quu = R + B.T @ V @ B
        if gains is None:
            K = -np.linalg.solve(Quu, P.T + B.T @ V @ A)
            k = -np.linalg.solve(Quu, gu + B.T @ (G + V @ c))
        else:
            K, k = gains[0][t], gains[1][t]
        Acl = A + B @ K
        d = B @ k + c
        V_new = Q + P @ K + K.T @ P.T + K.T @ R @ K + Acl.T @ V @ Acl
        G_new = P @ k + K.T @ R @ k + gx + K.T @ gu + Acl.T @ (V @ d + G)
        W_new = (0.5 * k @ R @ k + gu @ k + h.const[t] + 0.5 * d @ V @ d + G @ d + W
                 + 0.5 * np.trace(V @ h.Sigma[t]))
        V, G, W = V_new, G_new, W_new
        out["K"][t], out["k"][t] = K, k
        out["V"][t], out["G"][t], out["W"][t] = V, G, W
    return {key: np.array(val) for key, val in out.items()}


def random_cost(rng: np.random.Generator, n: int, m: int, scale: float = 1.0) -> dict[str, Any]:
    """A random standard-form cost whose homogeneous matrix [[Q,P,gx],[Pᵀ,R,gu],[gxᵀ,guᵀ,const]] is PSD."""
    L = rng.normal(size=(n + m + 1, n + m + 1)) * scale
    H = L @ L.T
    H[n : n + m, n : n + m] += 0.5 * np.eye(m)
    return {"Q": H[:n, :n], "P": H[:n, n : n + m], "R": H[n : n + m, n : n + m], "gx": H[:n, n + m],
            "gu": H[n : n + m, n + m], "const": float(H[n + m, n + m])}


def random_affine_kwargs(rng: np.random.Generator, n: int, m: int, T: int, *, time_varying: bool,
                         noise: bool = True, cross: bool = True) -> dict[str, Any]:
    """Standard-form kwargs of a random affine (maybe noisy, time-varying) problem with a terminal cost."""
    def one_A() -> np.ndarray:
        A = rng.normal(size=(n, n))
        return 1.05 * A / max(abs(np.linalg.eigvals(A)))  # mildly unstable

    steps = T if time_varying else 1
    As = [one_A() for _ in range(steps)]
    Bs = [rng.normal(size=(n, m)) for _ in range(steps)]
    costs = [random_cost(rng, n, m, 0.7) for _ in range(steps)]
    offs = [0.3 * rng.normal(size=n) for _ in range(steps)]
    sig = []
    for _ in range(steps):
        L = 0.2 * rng.normal(size=(n, n))
        sig.append(L @ L.T if noise else np.zeros((n, n)))
    Lf = rng.normal(size=(n + 1, n + 1))
    Hf = Lf @ Lf.T  # PSD terminal cost on [x; 1], so the homogeneous form (2.3.7) is a valid problem too

    def pick(vals: list[Any]) -> Any:
        return np.array(vals) if time_varying else vals[0]

    kw: dict[str, Any] = {
        "A": pick(As), "B": pick(Bs), "offset": pick(offs), "noise_cov": pick(sig), "horizon": T,
        "Qf": Hf[:n, :n], "gf": Hf[:n, n], "constf": float(Hf[n, n]),
        "x0_mean": rng.normal(size=n), "x0_cov": 0.1 * np.eye(n) + 0.05 * np.ones((n, n)),
    }
    for name in ("Q", "P", "R", "gx", "gu", "const"):
        kw[name] = pick([cst[name] for cst in costs])
    if not cross:
        kw["P"] = np.zeros_like(kw["P"])
    return kw


def make(kw: dict[str, Any], **overrides: Any) -> LQProblem:
    kw = {**kw, **overrides}
    return LQProblem.create(kw.pop("A"), kw.pop("B"), kw.pop("Q"), kw.pop("R"), **kw)


def half_of(kw: dict[str, Any]) -> Half:
    """Half-form lists over t from standard-form kwargs (doubling Q, P, R, g; constants unchanged)."""
    T = kw["horizon"]

    def seq(name: str, shape_ndim: int) -> list[Any]:
        arr = np.asarray(kw[name], dtype=float)
        return list(arr) if arr.ndim == shape_ndim + 1 else [arr] * T

    Q = [0.5 * (q + q.T) for q in seq("Q", 2)]
    R = [0.5 * (r + r.T) for r in seq("R", 2)]
    return Half(
        A=seq("A", 2), B=seq("B", 2), c=seq("offset", 1),
        Q=[2 * q for q in Q], P=[2 * p for p in seq("P", 2)], R=[2 * r for r in R],
        gx=[2 * g for g in seq("gx", 1)], gu=[2 * g for g in seq("gu", 1)],
        const=[float(c) for c in seq("const", 0)], Sigma=seq("noise_cov", 2),
        Qf=2 * np.asarray(kw["Qf"]), gf=2 * np.asarray(kw["gf"]), constf=float(kw["constf"]),
    )


def assert_solution_matches(sol: LQSolution, ref: dict[str, np.ndarray], tol: float = 1e-10) -> None:
    for name in ("K", "k", "V", "G", "W"):
        assert rel(getattr(sol, name), ref[name]) < tol, (name, rel(getattr(sol, name), ref[name]))


def standard_stage_cost(kw: dict[str, Any], t: int, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Standard-form stage cost from the caller's kwargs, batched over rows."""
    def at(name: str, ndim: int) -> np.ndarray:
        arr = np.asarray(kw[name], dtype=float)
        return arr[t] if arr.ndim == ndim + 1 else arr

    Q, P, R, gx, gu, c = at("Q", 2), at("P", 2), at("R", 2), at("gx", 1), at("gu", 1), at("const", 0)
    return (np.einsum("ni,ij,nj->n", x, Q, x) + 2 * np.einsum("ni,ij,nj->n", x, P, u)
            + np.einsum("ni,ij,nj->n", u, R, u) + 2 * x @ gx + 2 * u @ gu + c)


def rollout_costs(kw: dict[str, Any], K: np.ndarray, k: np.ndarray, x0: np.ndarray,
                  rng: np.random.Generator | None) -> np.ndarray:
    """Total standard-form cost of ``u_t = K_t x_t + k_t`` from each row of ``x0``; noise drawn if ``rng``."""
    T = kw["horizon"]

    def at(name: str, t: int, ndim: int) -> np.ndarray:
        arr = np.asarray(kw[name], dtype=float)
        return arr[t] if arr.ndim == ndim + 1 else arr

    x = np.array(x0, dtype=float)
    total = np.zeros(x.shape[0])
    for t in range(T):
        u = x @ K[t].T + k[t]
        total += standard_stage_cost(kw, t, x, u)
        x = x @ at("A", t, 2).T + u @ at("B", t, 2).T + at("offset", t, 1)
        if rng is not None:
            S = at("noise_cov", t, 2)
            x = x + rng.multivariate_normal(np.zeros(x.shape[1]), S, size=x.shape[0], method="cholesky")
    Qf, gf = np.asarray(kw["Qf"]), np.asarray(kw["gf"])
    total += np.einsum("ni,ij,nj->n", x, Qf, x) + 2 * x @ gf + kw["constf"]
    return total


def moment_expected_cost(kw: dict[str, Any], K: np.ndarray, k: np.ndarray) -> float:
    """E[total standard-form cost] of ``u = K_t x + k_t``, propagating the state mean and covariance."""
    T = kw["horizon"]

    def at(name: str, t: int, ndim: int) -> np.ndarray:
        arr = np.asarray(kw[name], dtype=float)
        return arr[t] if arr.ndim == ndim + 1 else arr

    mu, S = np.asarray(kw["x0_mean"], dtype=float), np.asarray(kw["x0_cov"], dtype=float)
    total = 0.0
    for t in range(T):
        Q, P, R = at("Q", t, 2), at("P", t, 2), at("R", t, 2)
        gx, gu, c = at("gx", t, 1), at("gu", t, 1), float(at("const", t, 0))
        Exx = S + np.outer(mu, mu)
        mu_u = K[t] @ mu + k[t]
        Eux = K[t] @ Exx + np.outer(k[t], mu)  # E[u xᵀ]
        Euu = K[t] @ S @ K[t].T + np.outer(mu_u, mu_u)
        total += (np.trace(Q @ Exx) + 2 * np.trace(P @ Eux) + np.trace(R @ Euu)
                  + 2 * gx @ mu + 2 * gu @ mu_u + c)
        A, B = at("A", t, 2), at("B", t, 2)
        Acl = A + B @ K[t]
        mu = A @ mu + B @ mu_u + at("offset", t, 1)
        S = Acl @ S @ Acl.T + at("noise_cov", t, 2)
    Qf, gf = np.asarray(kw["Qf"]), np.asarray(kw["gf"])
    return float(total + np.trace(Qf @ (S + np.outer(mu, mu))) + 2 * gf @ mu + kw["constf"])


def bp_of(problem: LQProblem, *, time_invariant: bool) -> LQSolution:
    bp = backward_pass(problem.A, problem.B, problem.c, problem.Q, problem.P, problem.R, problem.gx,
                       problem.gu, problem.const, problem.noise_cov, problem.Qf, problem.gf, problem.constf,
                       time_invariant=time_invariant)
    assert bp.ok
    return LQSolution.from_backward(bp)


# ======================================================================================= references' sanity
def test_references_agree_with_each_other() -> None:
    """The two references used below agree (so each checks the other, and then the package)."""
    rng = np.random.default_rng(0)
    kw = random_affine_kwargs(rng, 3, 2, 12, time_varying=True, noise=False, cross=False)
    kw.update(gx=np.zeros((12, 3)), gu=np.zeros((12, 2)), const=np.zeros(12), offset=np.zeros((12, 3)),
              gf=np.zeros(3), constf=0.0)
    K_ref, V_ref = riccati_loop(list(kw["A"]), list(kw["B"]), list(kw["Q"]), list(kw["R"]), kw["Qf"])
    d = direct_recursion(half_of(kw))
    assert rel(d["K"], K_ref) < 1e-12
    assert rel(d["V"], 2 * V_ref) < 1e-12


# ======================================================================================= DARE
DARE_CASES = {
    "pendulum": (A_PEND, B_PEND, Q_PEND, R_PEND, None),
    "laplacian": (A_LAP, np.eye(3), 1e-3 * np.eye(3), np.eye(3), None),
    "smooth-pendulum-P": smooth_pendulum(),
    "random-P": (
        np.array([[1.1, 0.3, 0.0], [0.0, 0.9, 0.5], [0.2, 0.0, 1.2]]),
        np.array([[1.0, 0.0], [0.3, 0.5], [0.0, 1.0]]),
        np.diag([2.0, 1.0, 0.5]),
        np.array([[1.0, 0.2], [0.2, 0.8]]),
        np.array([[0.3, 0.0], [0.1, 0.2], [0.0, -0.4]]),
    ),
}


DARE_METHODS = ["schur", "doubling", "value_iteration", "scipy", "auto"]


def independent_dare_residual(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
                              P: np.ndarray | None, V: np.ndarray) -> float:
    """Relative residual of (2.2.15) in its closed-loop ("Joseph") form with the cross term."""
    P = np.zeros_like(B) if P is None else P
    K = -np.linalg.solve(R + B.T @ V @ B, P.T + B.T @ V @ A)
    Acl = A + B @ K
    rhs = Q + P @ K + K.T @ P.T + K.T @ R @ K + Acl.T @ V @ Acl
    return float(np.linalg.norm(V - rhs) / np.linalg.norm(V))


@pytest.mark.parametrize("case", list(DARE_CASES))
def test_dare_methods_agree_with_scipy(case: str) -> None:
    A, B, Q, R, P = DARE_CASES[case]
    V_ref = scipy.linalg.solve_discrete_are(A, B, Q, R, s=P)
    for method in DARE_METHODS:
        V, it = solve_dare(A, B, Q, R, P, method=method)
        assert rel(V, V_ref) < 1e-9, (method, rel(V, V_ref))
        assert np.allclose(V, V.T, rtol=0, atol=1e-12 * np.abs(V).max())
        assert dare_residual(A, B, Q, R, V, P) <= 1e-10
        assert independent_dare_residual(A, B, Q, R, P, V) <= 1e-10
        if method == "value_iteration":
            assert it > 1
    # dare_residual itself: scipy's solution passes, a perturbed one does not
    assert dare_residual(A, B, Q, R, V_ref, P) <= 1e-10
    assert dare_residual(A, B, Q, R, V_ref * (1 + 1e-6), P) > 1e-8


@pytest.mark.parametrize("case", list(DARE_CASES))
@pytest.mark.parametrize("method", DARE_METHODS)
def test_stationary_lqr_is_twice_the_standard_form_dare(case: str, method: str) -> None:
    """Internal half form: the solver's V is 2 × scipy's standard-form V; K = −(R + BᵀVB)⁻¹(Pᵀ + BᵀVA)."""
    A, B, Q, R, P = DARE_CASES[case]
    problem = LQProblem.create(A, B, Q, R, P=P, horizon=1)
    st = stationary_lqr(problem, method=method)
    V_std = scipy.linalg.solve_discrete_are(A, B, Q, R, s=P)
    Pm = np.zeros_like(B) if P is None else P
    K_ref = -np.linalg.solve(R + B.T @ V_std @ B, Pm.T + B.T @ V_std @ A)
    assert rel(st.V, 2 * V_std) < 1e-9
    assert rel(st.K, K_ref) < 1e-8
    assert np.all(np.abs(st.k) < 1e-12) and np.all(np.abs(st.G) < 1e-12)
    assert st.average_cost == pytest.approx(0.0, abs=1e-12)
    assert st.method == method or method == "auto"
    assert max(abs(st.closed_loop(A, B))) < 1.0
    # same stationary K from a half-form problem with doubled weights
    half = LQProblem.create(A, B, 2 * Q, 2 * R, P=None if P is None else 2 * P, horizon=1, cost_form="half")
    st_half = stationary_lqr(half, method=method)
    assert rel(st_half.K, st.K) < 1e-9 and rel(st_half.V, st.V) < 1e-9


def test_dare_rejects_unknown_method_and_time_varying_problem() -> None:
    with pytest.raises(ValueError, match="method"):
        solve_dare(A_PEND, B_PEND, Q_PEND, R_PEND, method="newton")  # type: ignore[arg-type]
    tv = LQProblem.create(np.stack([A_PEND, A_PEND]), B_PEND, Q_PEND, R_PEND)
    with pytest.raises(ValueError) as ei:
        stationary_lqr(tv)
    assert isinstance(ei.value, LQRGymError)


# ======================================================================================= finite horizon
def test_finite_horizon_gain_converges_to_the_dare_gain() -> None:
    """K_0 of horizon T → K∞ of (2.2.15), the error decreasing (monotone-ish), and V_0(T) non-decreasing."""
    A, B, Q, R, P = smooth_pendulum()
    base = LQProblem.create(A, B, Q, R, P=P, horizon=1)
    K_inf = -np.linalg.solve(
        R + B.T @ scipy.linalg.solve_discrete_are(A, B, Q, R, s=P) @ B,
        P.T + B.T @ scipy.linalg.solve_discrete_are(A, B, Q, R, s=P) @ A,
    )
    horizons = [2, 4, 8, 16, 32, 64, 128, 256, 512, 1024]
    errors = []
    V_prev = None
    for T in horizons:
        sol = solve_lqr(base.with_horizon(T))
        errors.append(rel(sol.K[0], K_inf))
        if V_prev is not None:  # Qf = 0: a longer horizon can only cost more (PSD order)
            assert np.linalg.eigvalsh(sol.V[0] - V_prev).min() > -1e-9 * np.abs(V_prev).max()
        V_prev = sol.V[0]
    for e_prev, e_next in itertools.pairwise(errors):
        assert e_next <= 1.05 * e_prev + 1e-12, errors
    assert errors[0] > 0.1 and errors[-1] < 1e-10, errors
    # and the whole sequence of K_t of a long horizon approaches K∞ going back from T
    sol = solve_lqr(base.with_horizon(400))
    assert rel(sol.K[0], K_inf) < 1e-10
    # Qf = 0: the last step is myopic, K_{T−1} = −R⁻¹Pᵀ (zero without a cross term, notes (2.2.3))
    assert rel(sol.K[-1], -np.linalg.solve(R, P.T)) < 1e-13


@pytest.mark.parametrize("Qf", [None, np.diag([5.0, 1.0])], ids=["no-terminal", "terminal"])
def test_solve_lqr_equals_plain_loop_time_invariant(Qf: np.ndarray | None) -> None:
    T = 60
    problem = LQProblem.create(A_PEND, B_PEND, Q_PEND, R_PEND, horizon=T, Qf=Qf)
    sol = solve_lqr(problem)
    K_ref, V_ref = riccati_loop([A_PEND] * T, [B_PEND] * T, [Q_PEND] * T, [R_PEND] * T, Qf)
    assert rel(sol.K, K_ref) < 1e-10
    assert rel(sol.V, 2 * V_ref) < 1e-10  # half form
    if Qf is None:  # notes (2.2.3)-(2.2.4): u_{T-1} = 0 and V_{T-1} = Q
        assert np.all(sol.K[T - 1] == 0.0)
        assert rel(sol.V[T - 1], 2 * Q_PEND) < 1e-15
    assert np.all(sol.k == 0.0) and np.all(sol.G == 0.0) and np.all(sol.W == 0.0)
    # J*(x, t) = xᵀ V_t x (2.2.12) in standard form = the solution's value
    x = np.array([0.1, -0.3])
    for t in (0, 17, T):
        assert float(sol.value(t, x)) == pytest.approx(x @ V_ref[t] @ x, rel=1e-10)


def test_solve_lqr_equals_plain_loop_time_varying() -> None:
    """(2.3.4): A_t, B_t, Q_t, R_t changing every step (a pendulum being reeled in)."""
    T = 40
    rng = np.random.default_rng(5)
    lengths = np.linspace(1.0, 0.5, T)
    As = [np.array([[1 + 0.5 * DT**2 * 10 / ell, DT], [10 / ell * DT, 1.0]]) for ell in lengths]
    Bs = [np.array([[0.5 * DT**2 / ell**2], [DT / ell**2]]) for ell in lengths]
    Qs = [np.diag(rng.uniform(0.1, 2.0, size=2)) for _ in range(T)]
    Rs = [np.array([[rng.uniform(0.005, 0.05)]]) for _ in range(T)]
    Qf = np.diag([10.0, 1.0])
    problem = LQProblem.create(np.array(As), np.array(Bs), np.array(Qs), np.array(Rs), Qf=Qf)
    assert not problem.time_invariant and problem.horizon == T
    sol = solve_lqr(problem)
    K_ref, V_ref = riccati_loop(As, Bs, Qs, Rs, Qf)
    assert rel(sol.K, K_ref) < 1e-10
    assert rel(sol.V, 2 * V_ref) < 1e-10
    # a random multi-input time-varying system as well
    kw = random_affine_kwargs(rng, 4, 2, 25, time_varying=True, noise=False, cross=False)
    p2 = LQProblem.create(kw["A"], kw["B"], kw["Q"], kw["R"], Qf=kw["Qf"])
    K2, V2 = riccati_loop(list(kw["A"]), list(kw["B"]), list(kw["Q"]), list(kw["R"]), kw["Qf"])
    s2 = solve_lqr(p2)
    assert rel(s2.K, K2) < 1e-9 and rel(s2.V, 2 * V2) < 1e-9


@pytest.mark.parametrize(
    ("label", "T"),
    [("pendulum", 3000), ("affine-noisy-P", 2000), ("affine-noisy-k1", 1500), ("laplacian-noisy", 5000),
     ("short", 3)],
)
def test_time_invariant_shortcut_is_exact(label: str, T: int) -> None:
    """backward_pass(time_invariant=True) — the fixed-point shortcut — equals the full loop (K, k, V, G, W)."""
    rng = np.random.default_rng(6)
    if label == "pendulum":
        problem = LQProblem.create(A_PEND, B_PEND, Q_PEND, R_PEND, horizon=T)
    elif label == "laplacian-noisy":
        problem = LQProblem.create(A_LAP, np.eye(3), 1e-3 * np.eye(3), np.eye(3), horizon=T,
                                   noise_cov=np.eye(3))
    else:
        kw = random_affine_kwargs(rng, 3, 1 if label.endswith("k1") else 2, T, time_varying=False)
        problem = make(kw)
    assert problem.time_invariant
    fast = bp_of(problem, time_invariant=True)
    full = bp_of(problem, time_invariant=False)
    for name in ("K", "k", "V", "G", "W"):
        assert rel(getattr(fast, name), getattr(full, name)) < 1e-12, (name, rel(getattr(fast, name),
                                                                               getattr(full, name)))
    # solve_lqr uses the problem's own flag, and gives the same answer
    assert_solution_matches(solve_lqr(problem), {n: getattr(full, n) for n in "KkVGW"}, tol=1e-12)
    if label.startswith("affine"):  # and both equal the independent direct recursion
        d = direct_recursion(half_of(kw))
        assert_solution_matches(full, d, tol=1e-10)


@pytest.mark.parametrize("m", [1, 2])
def test_time_invariant_shortcut_at_every_horizon_near_convergence(m: int) -> None:
    """Off-by-one guard: horizons around the step where the fixed point is reached give the full loop's answer."""
    rng = np.random.default_rng(61)
    kw = random_affine_kwargs(rng, 2, m, 1, time_varying=False)
    kw["A"] = 0.3 * kw["A"]  # fast convergence: the shortcut triggers after a few dozen steps
    base = make(kw)
    for T in range(20, 61):
        problem = base.with_horizon(T)
        fast = bp_of(problem, time_invariant=True)
        full = bp_of(problem, time_invariant=False)
        for name in ("K", "k", "V", "G", "W"):
            assert rel(getattr(fast, name), getattr(full, name)) < 1e-12, (T, name)


def test_cost_conventions_give_the_same_gains_and_costs() -> None:
    """cost_form='standard' with Q vs cost_form='half' with 2Q: same K, k, V, G, W; standard V = V/2."""
    rng = np.random.default_rng(7)
    kw = random_affine_kwargs(rng, 3, 2, 30, time_varying=True)
    std = make(kw)
    doubled = {name: 2 * np.asarray(kw[name]) for name in ("Q", "P", "R", "gx", "gu", "Qf", "gf")}
    half = make(kw, cost_form="half", **doubled)
    s1, s2 = solve_lqr(std), solve_lqr(half)
    assert_solution_matches(s1, {n: getattr(s2, n) for n in "KkVGW"}, tol=1e-13)
    assert expected_cost(std, s1) == pytest.approx(expected_cost(half, s2), rel=1e-13)
    # standard-form value matrix is V/2: compare with the plain (2.2.11) loop on the quadratic part
    quad = make(kw, P=np.zeros((30, 3, 2)), gx=np.zeros((30, 3)), gu=np.zeros((30, 2)),
                const=np.zeros(30), offset=np.zeros((30, 3)), gf=np.zeros(3), constf=0.0,
                noise_cov=np.zeros((30, 3, 3)))
    K_ref, V_ref = riccati_loop(list(kw["A"]), list(kw["B"]), list(kw["Q"]), list(kw["R"]), kw["Qf"])
    sq = solve_lqr(quad)
    assert rel(sq.K, K_ref) < 1e-10 and rel(sq.V / 2, V_ref) < 1e-10


# ======================================================================================= stochastic (2.5.8)
@pytest.mark.parametrize("time_varying", [False, True], ids=["constant-noise", "time-varying-noise"])
def test_noise_keeps_gains_and_shifts_value_by_the_trace_terms(time_varying: bool) -> None:
    T, n = 50, 2
    rng = np.random.default_rng(8)
    if time_varying:
        Ls = 0.05 * rng.normal(size=(T, n, n))
        Sigma = np.einsum("tij,tkj->tik", Ls, Ls)
    else:
        Sigma = np.array([[1e-3, 2e-4], [2e-4, 5e-3]])
    Qf = np.diag([3.0, 0.5])
    quiet = LQProblem.create(A_PEND, B_PEND, Q_PEND, R_PEND, horizon=T, Qf=Qf)
    noisy = LQProblem.create(A_PEND, B_PEND, Q_PEND, R_PEND, horizon=T, Qf=Qf, noise_cov=Sigma)
    s0, s1 = solve_lqr(quiet), solve_lqr(noisy)
    assert rel(s1.K, s0.K) < 1e-13 and np.all(np.abs(s1.k) < 1e-14)
    assert rel(s1.V, s0.V) < 1e-13 and np.all(np.abs(s1.G) < 1e-14)
    # independent: standard-form (2.5.8) adds tr(V_{t+1}Σ) per step (half form: ½tr(V_{t+1}Σ), V = 2V_std)
    _, V_std = riccati_loop([A_PEND] * T, [B_PEND] * T, [Q_PEND] * T, [R_PEND] * T, Qf)
    Sig_t = Sigma if time_varying else np.broadcast_to(Sigma, (T, n, n))
    trace_terms = np.array([np.trace(V_std[t + 1] @ Sig_t[t]) for t in range(T)])
    W_ref = np.append(np.cumsum(trace_terms[::-1])[::-1], 0.0)
    assert rel(s1.W, W_ref) < 1e-12
    assert rel(s1.W - s0.W, W_ref) < 1e-12


# ======================================================================================= affine
@pytest.mark.parametrize("m", [1, 2])
@pytest.mark.parametrize("time_varying", [False, True], ids=["time-invariant", "time-varying"])
def test_affine_equals_homogeneous_augmented_problem(time_varying: bool, m: int) -> None:
    """(2.3.7): x̃ = [x; 1], Ã = [[A, c], [0, 1]], B̃ = [B; 0]; cost with the linear terms in the corner.

    The affine problem's ``[K, k]`` must equal the augmented problem's ``K̃``, and its ``V, G, W`` the blocks
    of ``Ṽ`` (``W`` = ½Ṽ_nn plus the augmented problem's own noise constant).
    """
    T, n = 20, 3
    rng = np.random.default_rng(9)
    kw = random_affine_kwargs(rng, n, m, T, time_varying=time_varying)
    h = half_of(kw)

    def aug(t: int) -> dict[str, np.ndarray]:
        At = np.zeros((n + 1, n + 1))
        At[:n, :n], At[:n, n], At[n, n] = h.A[t], h.c[t], 1.0
        Bt = np.vstack([h.B[t], np.zeros((1, m))])
        Qt = np.zeros((n + 1, n + 1))
        Qt[:n, :n], Qt[:n, n], Qt[n, :n], Qt[n, n] = h.Q[t], h.gx[t], h.gx[t], 2 * h.const[t]
        Pt = np.vstack([h.P[t], h.gu[t][None, :]])
        St = np.zeros((n + 1, n + 1))
        St[:n, :n] = h.Sigma[t]
        return {"A": At, "B": Bt, "Q": Qt, "P": Pt, "S": St}

    steps = [aug(t) for t in range(T)]
    Qft = np.zeros((n + 1, n + 1))
    Qft[:n, :n], Qft[:n, n], Qft[n, :n], Qft[n, n] = h.Qf, h.gf, h.gf, 2 * h.constf
    stack = (lambda key: np.array([s[key] for s in steps])) if time_varying else (lambda key: steps[0][key])
    augmented = LQProblem.create(stack("A"), stack("B"), stack("Q"), h.R[0] if not time_varying else
                                 np.array(h.R), P=stack("P"), noise_cov=stack("S"), Qf=Qft, horizon=T,
                                 cost_form="half")
    assert not augmented.is_affine
    sa = solve_lqr(augmented)
    affine = make(kw)
    s = solve_lqr(affine)
    assert rel(s.K, sa.K[:, :, :n]) < 1e-10
    assert rel(s.k, sa.K[:, :, n]) < 1e-10
    assert rel(s.V, sa.V[:, :n, :n]) < 1e-10
    assert rel(s.G, sa.V[:, :n, n]) < 1e-10
    assert rel(s.W, 0.5 * sa.V[:, n, n] + sa.W) < 1e-10
    # (b) and the direct derivation with separate V, G, W
    assert_solution_matches(s, direct_recursion(h), tol=1e-10)


def test_affine_dynamics_only_with_blockdiag_cost() -> None:
    """(2.3.7) with Q̃ = blockdiag(Q, 0): the constant state is not penalised; only the offset is affine."""
    T = 30
    c = np.array([0.0, 0.2])  # a constant disturbance torque, Δt-scaled
    affine = LQProblem.create(A_PEND, B_PEND, Q_PEND, R_PEND, horizon=T, offset=c)
    At = np.block([[A_PEND, c[:, None]], [np.zeros((1, 2)), np.ones((1, 1))]])
    Bt = np.vstack([B_PEND, [[0.0]]])
    Qt = scipy.linalg.block_diag(Q_PEND, 0.0)
    K_ref, V_ref = riccati_loop([At] * T, [Bt] * T, [Qt] * T, [R_PEND] * T)
    s = solve_lqr(affine)
    assert np.any(np.abs(s.k) > 1e-3)  # the offset matters
    assert rel(s.K, K_ref[:, :, :2]) < 1e-10
    assert rel(s.k, K_ref[:, :, 2]) < 1e-10
    assert rel(s.V, 2 * V_ref[:, :2, :2]) < 1e-10
    assert rel(s.G, 2 * V_ref[:, :2, 2]) < 1e-10
    assert rel(s.W, V_ref[:, 2, 2]) < 1e-10


# ======================================================================================= tracking
@pytest.mark.parametrize("control_reference", [True, False], ids=["2.3.8", "2.3.9"])
def test_tracking_as_linear_cost_terms_equals_homogeneous_construction(control_reference: bool) -> None:
    """A reference (x*_t, u*_t) as linear cost terms (standard form: g_x = −Qx*, g_u = −Ru*,
    const = x*ᵀQx* + u*ᵀRu*) gives the gains of the notes' Q̃_t = [[Q, −q_t], [−q_tᵀ, d_t]] with the
    dynamics (2.3.10) on ũ = u − u*, and u = ũ + u*."""
    T = 80
    ts = np.arange(T)
    x_ref = np.stack([0.3 * np.sin(0.1 * ts), 0.3 * 0.1 / DT * np.cos(0.1 * ts)], axis=1)
    u_ref = (np.stack([0.5 * np.cos(0.07 * ts)], axis=1) if control_reference else np.zeros((T, 1)))
    c = np.array([0.001, 0.01])
    Q, R = Q_PEND, R_PEND
    problem = LQProblem.create(
        A_PEND, B_PEND, Q, R, horizon=T, offset=c,
        gx=-(x_ref @ Q), gu=-(u_ref @ R),
        const=np.einsum("ti,ij,tj->t", x_ref, Q, x_ref) + np.einsum("ti,ij,tj->t", u_ref, R, u_ref),
    )
    # the stage cost really is (2.3.8) / (2.3.9)
    rng = np.random.default_rng(10)
    x, u = rng.normal(size=(10, 2)), rng.normal(size=(10, 1))
    for t in (0, 33, T - 1):
        want = np.einsum("ni,ij,nj->n", x - x_ref[t], Q, x - x_ref[t]) + np.einsum(
            "ni,ij,nj->n", u - u_ref[t], R, u - u_ref[t])
        np.testing.assert_allclose(problem.stage_cost(t, x, u), want, rtol=1e-12)
    # the notes' construction, solved with the plain loop on the augmented (time-varying) system
    As, Bs, Qs = [], [], []
    for t in range(T):
        q, d = Q @ x_ref[t], x_ref[t] @ Q @ x_ref[t]
        As.append(np.block([[A_PEND, (c + B_PEND @ u_ref[t])[:, None]], [np.zeros((1, 2)), np.ones((1, 1))]]))
        Bs.append(np.vstack([B_PEND, [[0.0]]]))
        Qs.append(np.block([[Q, -q[:, None]], [-q[None, :], np.array([[d]])]]))
    Kt_ref, Vt_ref = riccati_loop(As, Bs, Qs, [R] * T)
    sol = solve_lqr(problem)
    assert rel(sol.K, Kt_ref[:, :, :2]) < 1e-10
    assert rel(sol.k, Kt_ref[:, :, 2] + u_ref) < 1e-10  # u = ũ + u*
    assert rel(sol.V, 2 * Vt_ref[:, :2, :2]) < 1e-10
    assert rel(sol.G, 2 * Vt_ref[:, :2, 2]) < 1e-10
    assert rel(sol.W, Vt_ref[:, 2, 2]) < 1e-10
    # J_0(x) is the (2.3.8)/(2.3.9) tracking cost of a rollout of the policy, written with x − x*, u − u*
    xs = np.array([0.1, -0.2])
    J0 = float(sol.value(0, xs))
    total = 0.0
    for t in range(T):
        us = sol.K[t] @ xs + sol.k[t]
        total += (xs - x_ref[t]) @ Q @ (xs - x_ref[t]) + (us - u_ref[t]) @ R @ (us - u_ref[t])
        xs = A_PEND @ xs + B_PEND @ us + c
    assert J0 == pytest.approx(total, rel=1e-10)


# ======================================================================================= policy evaluation
def test_evaluate_optimal_gains_reproduces_solve_lqr() -> None:
    rng = np.random.default_rng(11)
    kw = random_affine_kwargs(rng, 3, 2, 25, time_varying=True)
    problem = make(kw)
    sol = solve_lqr(problem)
    ev = evaluate_linear_policy(problem, sol.K, sol.k)
    assert_solution_matches(ev, {n: getattr(sol, n) for n in "KkVGW"}, tol=1e-10)
    assert expected_cost(problem, ev) == pytest.approx(expected_cost(problem, sol), rel=1e-12)


def test_evaluate_random_gains_equals_deterministic_rollout() -> None:
    """From a fixed x0 without noise, J_0(x0) of any linear-affine policy is exactly the rollout's cost."""
    rng = np.random.default_rng(12)
    T, n, m = 15, 3, 2
    kw = random_affine_kwargs(rng, n, m, T, time_varying=True, noise=False)
    kw["x0_cov"] = np.zeros((n, n))
    problem = make(kw)
    K = 0.3 * rng.normal(size=(T, m, n))
    k = rng.normal(size=(T, m))
    ev = evaluate_linear_policy(problem, K, k)
    x0 = np.asarray(kw["x0_mean"])
    total = float(rollout_costs(kw, K, k, x0[None, :], rng=None)[0])
    assert float(ev.value(0, x0)) == pytest.approx(total, rel=1e-10)
    assert expected_cost(problem, ev) == pytest.approx(total, rel=1e-10)
    # every intermediate J_t too: the rollout from x_t of the remaining steps
    x = x0.copy()
    for t in range(T):
        x = kw["A"][t] @ x + kw["B"][t] @ (K[t] @ x + k[t]) + kw["offset"][t]
    Qf, gf = kw["Qf"], kw["gf"]
    assert float(ev.value(T, x)) == pytest.approx(x @ Qf @ x + 2 * gf @ x + kw["constf"], rel=1e-12)
    # the independent direct recursion with these gains
    assert_solution_matches(ev, direct_recursion(half_of(kw), gains=(K, k)), tol=1e-10)
    # stationary (m, n) gains are broadcast over time
    ev2 = evaluate_linear_policy(problem, K[0], k[0])
    total2 = float(rollout_costs(kw, np.broadcast_to(K[0], K.shape), np.broadcast_to(k[0], k.shape),
                                 x0[None, :], rng=None)[0])
    assert expected_cost(problem, ev2) == pytest.approx(total2, rel=1e-10)
    # a non-optimal policy costs more than the optimum from the same x0
    assert expected_cost(problem, solve_lqr(problem)) < expected_cost(problem, ev)


def mc_mean_and_halfwidth(costs: np.ndarray) -> tuple[float, float]:
    return float(costs.mean()), float(1.96 * costs.std(ddof=1) / np.sqrt(costs.size))


def test_evaluate_random_gains_matches_monte_carlo_with_noise() -> None:
    rng = np.random.default_rng(13)
    T, n, m = 20, 3, 2
    kw = random_affine_kwargs(rng, n, m, T, time_varying=False)
    problem = make(kw)
    opt = solve_lqr(problem)
    K = opt.K + 0.2 * rng.normal(size=opt.K.shape)
    k = opt.k + 0.3 * rng.normal(size=opt.k.shape)
    ev = evaluate_linear_policy(problem, K, k)
    J = expected_cost(problem, ev)
    assert J == pytest.approx(moment_expected_cost(kw, K, k), rel=1e-10)
    N = 20000
    x0 = rng.multivariate_normal(kw["x0_mean"], kw["x0_cov"], size=N)
    mean, hw = mc_mean_and_halfwidth(rollout_costs(kw, K, k, x0, rng))
    assert hw < 0.02 * abs(J)  # the check has power
    assert abs(mean - J) <= hw, (mean, J, hw)


def test_evaluate_linear_policy_refuses_bad_gains() -> None:
    problem = LQProblem.create(A_PEND, B_PEND, Q_PEND, R_PEND, horizon=4)
    for K, k, name in [(np.ones((2, 1)), None, "K"), (np.ones((3, 1, 2)), None, "K"),
                       (np.ones((1, 2)), np.ones(2), "k"), (np.full((1, 2), np.nan), None, "K")]:
        with pytest.raises(ValueError) as ei:
            evaluate_linear_policy(problem, K, k)
        assert isinstance(ei.value, LQRGymError) and getattr(ei.value, "argument", None) == name


# ======================================================================================= expected cost
def test_expected_cost_closed_form_moments_and_monte_carlo() -> None:
    """E[J_0] = ½μᵀV₀μ + ½tr(V₀S) + G₀ᵀμ + W₀ (2.5.7) for a stochastic affine problem, three ways."""
    rng = np.random.default_rng(14)
    T, n, m = 25, 3, 2
    kw = random_affine_kwargs(rng, n, m, T, time_varying=True)
    problem = make(kw)
    sol = solve_lqr(problem)
    J = expected_cost(problem, sol)
    d = direct_recursion(half_of(kw))
    mu, S = np.asarray(kw["x0_mean"]), np.asarray(kw["x0_cov"])
    closed = 0.5 * mu @ d["V"][0] @ mu + 0.5 * np.trace(d["V"][0] @ S) + d["G"][0] @ mu + d["W"][0]
    assert J == pytest.approx(closed, rel=1e-10)
    assert J == pytest.approx(moment_expected_cost(kw, d["K"], d["k"]), rel=1e-10)
    N = 20000
    x0 = rng.multivariate_normal(mu, S, size=N)
    mean, hw = mc_mean_and_halfwidth(rollout_costs(kw, sol.K, sol.k, x0, rng))
    assert hw < 0.02 * abs(J)
    assert abs(mean - J) <= hw, (mean, J, hw)
    # other initial distributions through the arguments
    mu2, S2 = np.ones(n), np.zeros((n, n))
    assert expected_cost(problem, sol, x0_mean=mu2, x0_cov=S2) == pytest.approx(float(sol.value(0, mu2)),
                                                                                 rel=1e-12)


# ======================================================================================= stationary affine
def test_stationary_affine_average_cost_and_limits() -> None:
    """average_cost = long-run cost per step; k∞, G∞ = limits of the finite-horizon k_0, G_0."""
    rng = np.random.default_rng(15)
    n, m = 3, 2
    kw = random_affine_kwargs(rng, n, m, 1, time_varying=False)
    kw["Qf"] = np.zeros((n, n))
    kw["gf"] = np.zeros(n)
    problem = make(kw)
    st = stationary_lqr(problem)
    h = half_of(kw)
    A, B, c, Sig = h.A[0], h.B[0], h.c[0], h.Sigma[0]
    # finite-horizon limits
    T = 600
    fin = solve_lqr(problem.with_horizon(T))
    assert rel(fin.K[0], st.K) < 1e-9
    assert rel(fin.k[0], st.k) < 1e-9
    assert rel(fin.V[0], st.V) < 1e-9
    assert rel(fin.G[0], st.G) < 1e-9
    assert (fin.W[0] - fin.W[1]) == pytest.approx(st.average_cost, rel=1e-9)
    # independent closed form: steady-state mean cost + stationary covariance (discrete Lyapunov) cost
    Acl = A + B @ st.K
    x_ss = np.linalg.solve(np.eye(n) - Acl, B @ st.k + c)
    u_ss = st.K @ x_ss + st.k
    Pi = scipy.linalg.solve_discrete_lyapunov(Acl, Sig)
    Qcl = h.Q[0] + h.P[0] @ st.K + st.K.T @ h.P[0].T + st.K.T @ h.R[0] @ st.K
    c_ss = float(standard_stage_cost(kw, 0, x_ss[None, :], u_ss[None, :])[0])
    assert st.average_cost == pytest.approx(c_ss + 0.5 * np.trace(Qcl @ Pi), rel=1e-9)
    # a long simulation: chains started at x_ss, burn-in discarded
    chains, steps, burn = 400, 1500, 100
    x = np.tile(x_ss, (chains, 1))
    per_chain = np.zeros(chains)
    L = np.linalg.cholesky(Sig)
    for t in range(steps):
        u = x @ st.K.T + st.k
        if t >= burn:
            per_chain += standard_stage_cost(kw, 0, x, u)
        x = x @ A.T + u @ B.T + c + rng.normal(size=(chains, n)) @ L.T
    mean, hw = mc_mean_and_halfwidth(per_chain / (steps - burn))
    assert abs(mean - st.average_cost) <= hw, (mean, st.average_cost, hw)
    # deterministic version: the per-step cost converges to c(x_ss, u_ss)
    quiet = make(kw, noise_cov=np.zeros((n, n)))
    stq = stationary_lqr(quiet)
    assert stq.average_cost == pytest.approx(c_ss, rel=1e-9)
    assert rel(stq.k, st.k) < 1e-12 and rel(stq.K, st.K) < 1e-12


@pytest.mark.parametrize("method", DARE_METHODS)
def test_stationary_affine_methods_agree(method: str) -> None:
    rng = np.random.default_rng(16)
    kw = random_affine_kwargs(rng, 3, 2, 1, time_varying=False)
    ref = stationary_lqr(make(kw), method="scipy")
    st = stationary_lqr(make(kw), method=method)
    for name in ("K", "k", "V", "G"):
        assert rel(getattr(st, name), getattr(ref, name)) < 1e-8
    assert st.average_cost == pytest.approx(ref.average_cost, rel=1e-8)


# ======================================================================================= stabilisability
def broken_motor() -> tuple[np.ndarray, np.ndarray]:
    """Two decoupled inverted pendulums; the motor of the second is broken (notes §2.2)."""
    A = scipy.linalg.block_diag(A_PEND, A_PEND)
    B = np.vstack([B_PEND, np.zeros((2, 1))])
    return A, B


def numbers_in(text: str) -> list[float]:
    return [float(s) for s in re.findall(r"[-+]?\d+\.\d+(?:e[-+]?\d+)?", text)]


def test_broken_motor_is_not_stabilisable_and_names_the_mode() -> None:
    A, B = broken_motor()
    lam = max(np.linalg.eigvals(A_PEND).real)  # the pendulum's unstable eigenvalue ≈ 1.1645
    assert lam > 1.0
    with pytest.raises(NotStabilisableError) as ei:
        check_stabilisable(A, B)
    err = ei.value
    assert isinstance(err, ValueError) and isinstance(err, LQRGymError)
    assert abs(err.eigenvalue - lam) < 1e-9
    assert any(abs(v - lam) < 1e-4 for v in numbers_in(str(err))), str(err)
    # the reported mode is the unreachable one: wᵀA = λwᵀ, wᵀB = 0, i.e. the broken pendulum's. (The two
    # pendulums share λ, so an eigenvector of A alone could belong to the good one, which B does reach.)
    w = np.asarray(err.left_eigenvector)
    assert np.abs(w).max() > 0
    assert np.abs(w @ A - err.eigenvalue * w).max() < 1e-9 * np.abs(w).max()
    assert np.abs(w @ B).max() < 1e-9 * np.abs(w).max(), w
    assert np.abs(w[:2]).max() < 1e-9 * np.abs(w[2:]).max()
    problem = LQProblem.create(A, B, np.eye(4), R_PEND, horizon=50)
    for method in DARE_METHODS:
        with pytest.raises(NotStabilisableError) as ei2:
            stationary_lqr(problem, method=method)
        assert any(abs(v - lam) < 1e-4 for v in numbers_in(str(ei2.value)))
    with pytest.raises(NotStabilisableError):
        solve_dare(A, B, np.eye(4), R_PEND)


def test_broken_motor_finite_horizon_is_valid() -> None:
    """Notes §2.2: the finite-horizon solve works (the good motor does its best), matching the plain loop."""
    A, B = broken_motor()
    T = 120
    Q = np.diag([1.0, 0.1, 1.0, 0.1])
    problem = LQProblem.create(A, B, Q, R_PEND, horizon=T, x0_mean=[0.05, 0.0, 0.05, 0.0])
    sol = solve_lqr(problem)
    K_ref, V_ref = riccati_loop([A] * T, [B] * T, [Q] * T, [R_PEND] * T)
    assert rel(sol.K, K_ref) < 1e-10
    assert rel(sol.V, 2 * V_ref) < 1e-10
    assert np.all(np.isfinite(sol.V))
    # V stays block-diagonal, so the good motor's gain ignores the broken pendulum entirely
    assert np.all(sol.K[:, :, 2:] == 0.0) or np.abs(sol.K[:, :, 2:]).max() < 1e-12 * np.abs(sol.K).max()
    assert np.abs(sol.V[0]).max() > 1e3 * np.abs(sol.V[T - 1]).max()  # diverging value estimate
    x0 = np.array([0.05, 0.0, 0.05, 0.0])
    kw = {"A": A, "B": B, "Q": Q, "R": R_PEND, "P": np.zeros((4, 1)), "gx": np.zeros(4), "gu": np.zeros(1),
          "const": 0.0, "offset": np.zeros(4), "noise_cov": np.zeros((4, 4)), "Qf": np.zeros((4, 4)),
          "gf": np.zeros(4), "constf": 0.0, "horizon": T}
    total = float(rollout_costs(kw, sol.K, sol.k, x0[None, :], rng=None)[0])
    assert expected_cost(problem, sol) == pytest.approx(total, rel=1e-9)


def test_stabilisable_but_uncontrollable_passes() -> None:
    """A stable mode B cannot reach does not block the infinite-horizon solve (PBH only needs |λ| ≥ 1)."""
    A = scipy.linalg.block_diag(A_PEND, 0.5)
    B = np.vstack([B_PEND, [[0.0]]])
    ctrb = np.hstack([np.linalg.matrix_power(A, i) @ B for i in range(3)])
    assert np.linalg.matrix_rank(ctrb) == 2  # not controllable
    check_stabilisable(A, B)
    Q = np.diag([1.0, 0.1, 1.0])
    st = stationary_lqr(LQProblem.create(A, B, Q, R_PEND, horizon=1))
    V_std = scipy.linalg.solve_discrete_are(A, B, Q, R_PEND)
    assert rel(st.V, 2 * V_std) < 1e-9
    assert max(abs(st.closed_loop(A, B))) < 1.0
    # rotated so that the uncontrollable mode is not axis-aligned, and a complex unstable pair that B reaches
    rng = np.random.default_rng(17)
    Tm = rng.normal(size=(3, 3))
    check_stabilisable(Tm @ A @ np.linalg.inv(Tm), Tm @ B)
    rot = 1.1 * np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    check_stabilisable(rot, np.array([[1.0], [0.0]]))


def test_marginal_and_complex_unreachable_modes_are_refused() -> None:
    # |λ| = 1 exactly (an integrator B cannot reach) is not stabilisable
    with pytest.raises(NotStabilisableError) as ei:
        check_stabilisable(np.diag([0.5, 1.0]), np.array([[1.0], [0.0]]))
    assert abs(ei.value.eigenvalue - 1.0) < 1e-12
    # an unstable complex pair B cannot reach
    rot = 1.1 * np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    A = scipy.linalg.block_diag(0.9, rot)
    with pytest.raises(NotStabilisableError) as ei:
        check_stabilisable(A, np.array([[1.0], [0.0], [0.0]]))
    assert abs(abs(ei.value.eigenvalue) - 1.1) < 1e-9


def test_non_detectable_cost_gets_the_stabilising_solution_or_a_clear_error() -> None:
    """Q = 0 on an unstable mode: only the stabilising DARE solution is acceptable (never V = 0)."""
    from lqr_gym.errors import SolverError

    A = np.array([[1.2, 0.0], [0.0, 0.5]])
    B = np.array([[1.0], [1.0]])
    Q = np.zeros((2, 2))
    R = np.eye(1)
    reference = scipy.linalg.solve_discrete_are(A, B, Q, R)
    for method in ("auto", "schur", "doubling"):
        V, _ = solve_dare(A, B, Q, R, method=method)
        np.testing.assert_allclose(V, reference, atol=1e-10)
    with pytest.raises(SolverError, match="detectable"):
        solve_dare(A, B, Q, R, method="value_iteration")


# ======================================================================================= extremes (issue #10)
# Each bullet of issue #10's "Correctness at extremes" is one test here; the hypothesis test over scales is
# in tests/test_properties.py.
def _overflow_error() -> type[Exception]:
    from lqr_gym.errors import NumericalOverflowError

    return NumericalOverflowError


@pytest.mark.parametrize("scale", [1e-150, 1e-100, 1e155, 1e200])
def test_fixed_point_shortcut_is_scale_invariant(scale: float) -> None:
    """Q = s·I, R = s: the squared-norm fixed-point test overflowed (inf <= inf passed) above ~1e154."""
    A = np.array([[1.1, 0.1], [0.0, 0.9]])
    B = np.array([[0.0], [1.0]])
    T = 300
    ref = solve_lqr(LQProblem.create(A, B, np.eye(2), np.eye(1), horizon=T, Qf=np.eye(2)))
    sol = solve_lqr(LQProblem.create(A, B, scale * np.eye(2), scale * np.eye(1), horizon=T,
                                     Qf=scale * np.eye(2)))
    assert rel(sol.K, ref.K) < 1e-12
    assert rel(sol.V / scale, ref.V) < 1e-12
    K_loop, V_loop = riccati_loop([A] * T, [B] * T, [np.eye(2)] * T, [np.eye(1)] * T, Qf=np.eye(2))
    assert rel(sol.K, K_loop) < 1e-10
    assert rel(sol.V / scale, 2 * V_loop) < 1e-10


def test_broken_motor_long_horizon_value_is_not_truncated() -> None:
    """The broken pendulum's value grows like λ^2T; at T = 1500 it is ≈1e200 and must not stop at 1e154."""
    A, B = broken_motor()
    T = 1500
    Q = np.diag([1.0, 0.1, 1.0, 0.1])
    sol = solve_lqr(LQProblem.create(A, B, Q, R_PEND, horizon=T))
    K_ref, V_ref = riccati_loop([A] * T, [B] * T, [Q] * T, [R_PEND] * T)
    assert np.abs(V_ref[0]).max() > 1e190  # the plain loop has no squared norms: an independent reference
    assert rel(sol.V[0], 2 * V_ref[0]) < 1e-9
    assert rel(sol.K[0], K_ref[0]) < 1e-9


def test_optimal_value_beyond_float64_raises_a_typed_overflow_error() -> None:
    """At T = 3000 the broken pendulum's value is ≈1e400: no finite answer, and never 'Quu not PD'."""
    A, B = broken_motor()
    problem = LQProblem.create(A, B, np.eye(4), R_PEND, horizon=3000)
    with pytest.raises(_overflow_error(), match="float64") as ei:
        solve_lqr(problem)
    assert isinstance(ei.value, OverflowError) and isinstance(ei.value, LQRGymError)
    assert "positive definite" not in str(ei.value)
    huge = LQProblem.create(np.array([[1e200]]), np.eye(1), np.eye(1), np.eye(1), horizon=5)
    with pytest.raises(_overflow_error()):
        solve_lqr(huge)


def test_destabilising_policy_cost_is_plus_inf_never_nan() -> None:
    """expected_cost of a policy whose value overflows is +inf (it returned NaN)."""
    A = np.array([[2.0, 0.3], [-0.2, 1.5]])
    B = np.array([[1.0], [0.5]])
    K = np.array([[0.4, -0.3]])  # makes A + BK more unstable
    assert max(abs(np.linalg.eigvals(A + B @ K))) > 1.5
    problem = LQProblem.create(A, B, np.eye(2), np.eye(1), horizon=3000, x0_mean=[1.0, -1.0],
                               noise_cov=0.01 * np.eye(2))
    ev = evaluate_linear_policy(problem, K)
    assert not np.isnan(ev.V).any() and not np.isnan(ev.G).any() and not np.isnan(ev.W).any()
    assert expected_cost(problem, ev) == np.inf
    assert expected_cost(problem, ev, x0_mean=[1e-3, 0.0], x0_cov=np.zeros((2, 2))) == np.inf
    value = ev.value(0, np.array([1.0, 1.0]))
    assert not np.isnan(value)
    # x0 = 0 exactly and no noise: the cost is exactly zero however unstable the loop is
    quiet = LQProblem.create(A, B, np.eye(2), np.eye(1), horizon=3000)
    assert expected_cost(quiet, evaluate_linear_policy(quiet, K)) == 0.0
    # a shorter horizon of the same policy stays finite and matches the plain evaluation
    short = LQProblem.create(A, B, np.eye(2), np.eye(1), horizon=30, x0_mean=[1.0, -1.0])
    J = expected_cost(short, evaluate_linear_policy(short, K))
    x = np.array([1.0, -1.0])
    total = 0.0
    for _ in range(30):
        u = K @ x
        total += x @ x + u @ u
        x = A @ x + B @ u
    assert J == pytest.approx(total, rel=1e-12)


def test_create_converts_to_half_form_before_checking_finiteness() -> None:
    """Q = 1e308 in the standard form is 2e308 in the half form: refused by name, never stored as inf."""
    A, B = np.eye(2), np.ones((2, 1))
    with pytest.raises(InvalidArgumentError, match=r"^Q"):
        LQProblem.create(A, B, 1e308 * np.eye(2), np.eye(1), horizon=2)
    with pytest.raises(InvalidArgumentError, match=r"^R"):
        LQProblem.create(A, B, np.eye(2), 1e308 * np.eye(1), horizon=2)
    with pytest.raises(InvalidArgumentError, match=r"^Qf"):
        LQProblem.create(A, B, np.eye(2), np.eye(1), Qf=1e308 * np.eye(2), horizon=2)
    ok = LQProblem.create(A, B, 1e308 * np.eye(2), np.eye(1), horizon=2, cost_form="half")
    assert np.isfinite(ok.Q).all()


def test_pbh_threshold_scales_with_a() -> None:
    """A = [[1e100]], B = 1 is stabilisable (it was called 'not stabilisable'); scale-free both ways."""
    check_stabilisable(np.array([[1e100]]), np.eye(1))
    check_stabilisable(np.array([[1e-3, 0.0], [0.0, 2.0]]), np.array([[0.0], [1e-100]]))
    with pytest.raises(NotStabilisableError):
        check_stabilisable(np.array([[1e100, 0.0], [0.0, 0.5]]), np.array([[0.0], [1e100]]))
    for s in (1e-120, 1.0, 1e120):
        A, B = broken_motor()
        with pytest.raises(NotStabilisableError):
            check_stabilisable(A, s * B)
        check_stabilisable(A_PEND, s * B_PEND)


def test_solve_dare_refuses_singular_r() -> None:
    """R = 0 returned the R = I answer. Refused by name: the DARE needs R positive definite here."""
    A = np.array([[1.1, 0.1], [0.0, 0.9]])
    B = np.array([[0.0], [1.0]])
    for R in (np.zeros((1, 1)), -np.eye(1)):
        with pytest.raises(InvalidArgumentError, match=r"^R.*positive definite"):
            solve_dare(A, B, np.eye(2), R)
    B2 = np.array([[1.0, 1.0], [0.0, 0.0]])
    with pytest.raises(InvalidArgumentError, match=r"^R"):
        solve_dare(A, B2, np.eye(2), np.array([[1.0, 1.0], [1.0, 1.0]]))


def test_solve_dare_symmetrises_a_non_symmetric_q() -> None:
    """xᵀQx only sees (Q + Qᵀ)/2: the answer is the DARE of the symmetric part (it solved neither)."""
    A = np.array([[1.1, 0.1], [0.0, 0.9]])
    B = np.array([[0.0], [1.0]])
    Qn = np.array([[1.0, 2.0], [0.0, 1.0]])
    Qs = 0.5 * (Qn + Qn.T)
    assert np.linalg.eigvalsh(Qs).min() >= 0.0
    ref = scipy.linalg.solve_discrete_are(A, B, Qs, np.eye(1))
    for method in DARE_METHODS:
        V, _ = solve_dare(A, B, Qn, np.eye(1), method=method)
        assert rel(V, ref) < 1e-10, method
        assert dare_residual(A, B, Qn, np.eye(1), V) < 1e-12
    with pytest.raises(InvalidArgumentError, match=r"^Q.*positive semi-definite"):
        solve_dare(A, B, np.array([[1.0, 0.0], [0.0, -1.0]]), np.eye(1))


def test_stationary_lqr_with_huge_a_never_returns_nan() -> None:
    """A = 1e200: V ≈ 1e400 is beyond float64. A typed overflow error (it returned K = NaN silently)."""
    problem = LQProblem.create(np.array([[1e200]]), np.eye(1), np.eye(1), np.eye(1), horizon=1)
    with pytest.raises(_overflow_error(), match="float64"):
        stationary_lqr(problem)
    # large but representable: K is exact (scalar DARE in closed form)
    a = 1e100
    st = stationary_lqr(LQProblem.create(np.array([[a]]), np.eye(1), np.eye(1), np.eye(1), horizon=1))
    assert np.isfinite(st.K).all() and np.isfinite(st.V).all()
    v = 0.5 * st.V[0, 0]  # standard form: v² − a²v − 1 = 0 with b = q = r = 1 ⇒ v ≈ a²
    assert v == pytest.approx(a * a, rel=1e-12)
    assert st.K[0, 0] == pytest.approx(-a * v / (1.0 + v), rel=1e-12)


@pytest.mark.parametrize(
    ("call", "argument"),
    [
        (lambda: solve_dare(np.eye(2), np.ones((2, 1)), np.eye(3), np.eye(1)), "Q"),
        (lambda: solve_dare(np.eye(2), np.ones((3, 1)), np.eye(2), np.eye(1)), "B"),
        (lambda: solve_dare(np.ones((2, 3)), np.ones((2, 1)), np.eye(2), np.eye(1)), "A"),
        (lambda: solve_dare(np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(2)), "R"),
        (lambda: solve_dare(np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(1), np.ones((1, 2))), "P"),
        (lambda: solve_dare(np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(1), np.full((2, 1), 9.0)), "P"),
        (lambda: solve_dare(np.eye(2), np.ones((2, 1)), np.eye(2) * np.nan, np.eye(1)), "Q"),
        (lambda: solve_dare(np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(1), tol=-1.0), "tol"),
        (lambda: solve_dare(np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(1), max_iter=0), "max_iter"),
        (lambda: check_stabilisable(np.eye(2), np.eye(3)), "B"),
        (lambda: check_stabilisable(np.ones((2, 3)), np.eye(2)), "A"),
        (lambda: check_stabilisable(np.eye(2) * np.inf, np.eye(2)), "A"),
        (lambda: dare_residual(np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(1), np.eye(3)), "V"),
        (lambda: dare_residual(np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(1), np.full((2, 2), np.nan)), "V"),
    ],
)
def test_public_dare_functions_validate_like_lqproblem(call: Any, argument: str) -> None:
    with pytest.raises(InvalidArgumentError) as ei:
        call()
    assert ei.value.argument == argument


def test_public_dare_functions_refuse_wrong_types() -> None:
    from lqr_gym.errors import ArgumentTypeError

    with pytest.raises(ArgumentTypeError):
        solve_dare("A", np.ones((2, 1)), np.eye(2), np.eye(1))
    with pytest.raises(ArgumentTypeError):
        check_stabilisable(np.eye(2), None)
    with pytest.raises(ArgumentTypeError):
        stationary_lqr("problem")  # type: ignore[arg-type]
    with pytest.raises(ArgumentTypeError):
        solve_lqr({"A": 1})  # type: ignore[arg-type]


def test_expected_cost_validates_the_initial_distribution_and_solution() -> None:
    """An indefinite x0_cov gave a negative expected cost; wrong shapes gave raw NumPy errors."""
    problem = LQProblem.create(A_PEND, B_PEND, Q_PEND, R_PEND, horizon=10)
    sol = solve_lqr(problem)
    with pytest.raises(InvalidArgumentError, match=r"^x0_cov.*positive semi-definite"):
        expected_cost(problem, sol, x0_cov=-np.eye(2))
    with pytest.raises(InvalidArgumentError) as ei:
        expected_cost(problem, sol, x0_cov=np.eye(3))
    assert ei.value.argument == "x0_cov"
    with pytest.raises(InvalidArgumentError) as ei:
        expected_cost(problem, sol, x0_mean=[1.0, 2.0, 3.0])
    assert ei.value.argument == "x0_mean"
    other = solve_lqr(LQProblem.create(np.eye(3), np.ones((3, 1)), np.eye(3), np.eye(1), horizon=10))
    with pytest.raises(InvalidArgumentError) as ei:
        expected_cost(problem, other)
    assert ei.value.argument == "solution"
    from lqr_gym.errors import ArgumentTypeError

    with pytest.raises(ArgumentTypeError):
        expected_cost(problem, "solution")  # type: ignore[arg-type]
    # a non-symmetric but PSD-symmetric-part covariance is symmetrised, like LQProblem.create does
    S = np.array([[1.0, 0.4], [0.0, 1.0]])
    assert expected_cost(problem, sol, x0_cov=S) == pytest.approx(
        expected_cost(problem, sol, x0_cov=0.5 * (S + S.T)), rel=1e-15)


def test_overflow_is_not_reported_as_quu_not_positive_definite() -> None:
    """Values reaching inf used to surface as 'Quu not positive definite'."""
    problem = LQProblem.create(np.array([[1e160]]), np.eye(1), np.eye(1), np.eye(1), horizon=3)
    with pytest.raises(_overflow_error()) as ei:
        solve_lqr(problem)
    assert "positive definite" not in str(ei.value)


# ======================================================================================= compiled = Python path
@pytest.mark.parametrize(
    ("option", "m"),
    [(o, m) for o in ("plain", "gains", "noise", "mu", "control_reg", "second_order") for m in (1, 2)]
    + [("box", 1)],  # the box QP of m > 1 always runs in Python (projected Newton)
)
def test_compiled_backward_pass_equals_the_python_lqr_step_loop(option: str, m: int) -> None:
    """The compiled sweep (riccati_kernel) against the loop over lqr_step that user hooks run through."""
    from lqr_gym.boxqp import control_solver
    from lqr_gym.solvers import lqr_gain

    rng = np.random.default_rng(11 + m)
    T, n = 25, 3
    A = 0.9 * np.eye(n) + 0.2 * rng.normal(size=(T, n, n))
    B = rng.normal(size=(T, n, m))
    c = 0.1 * rng.normal(size=(T, n))
    L = rng.normal(size=(T, n + m, n + m))
    H = L @ np.swapaxes(L, 1, 2) + 0.1 * np.eye(n + m)
    Q, P, R = H[:, :n, :n], H[:, :n, n:], H[:, n:, n:]
    gx, gu, const = rng.normal(size=(T, n)), rng.normal(size=(T, m)), rng.normal(size=T)
    Lf = rng.normal(size=(n, n))
    gf = rng.normal(size=n)
    args = (A, B, c, Q, P, R, gx, gu, const)
    noise = None
    kw: dict[str, Any] = {}
    python: dict[str, Any] = {"control_solver": lambda t, Quu, Qux: lqr_gain(Quu, Qux)}
    if option == "gains":
        kw["gains"] = rng.normal(size=(T, m, n + 1))
        python = {"hessian_correction": lambda t, g: np.zeros((n + m, n + m))}
    elif option == "noise":
        Ln = 0.3 * rng.normal(size=(T, n, n))
        noise = Ln @ np.swapaxes(Ln, 1, 2)
    elif option == "mu":
        kw["mu"] = 0.7
    elif option == "control_reg":
        kw["control_reg"] = 0.3
        python = {"control_solver": control_solver(None, None, reg=0.3)}
    elif option == "box":
        lo, hi = -0.2 * np.ones((T, 1)), 0.3 * np.ones((T, 1))
        kw.update(lower=lo, upper=hi)
        python = {"control_solver": control_solver(lo, hi)}
    elif option == "second_order":
        F = 0.1 * rng.normal(size=(T, n, n + m, n + m))
        kw["second_order"] = F + np.swapaxes(F, 2, 3)
        python["hessian_correction"] = None
    compiled = backward_pass(*args, noise, Lf @ Lf.T, gf, 0.5, engine="compiled", **kw)
    assert _lazy.is_loaded("lqr_gym.riccati_kernel")
    plain = backward_pass(*args, noise, Lf @ Lf.T, gf, 0.5, engine="python", **kw)  # same loop, no user hook
    kw_py = {key: value for key, value in kw.items() if key not in ("lower", "upper", "control_reg")}
    if option == "second_order":
        from lqr_gym.solvers import _second_order_hook

        kw_py.pop("second_order")
        python["hessian_correction"] = _second_order_hook(kw["second_order"])
    reference = backward_pass(*args, noise, Lf @ Lf.T, gf, 0.5, **kw_py, **python)
    assert compiled.ok and reference.ok
    if option == "box":
        assert np.any(compiled.Kt[:, 0, n] == 0.3) or np.any(compiled.Kt[:, 0, n] == -0.2)  # clamps active
    assert rel(compiled.Kt, reference.Kt) < 1e-11
    assert rel(compiled.Vt, reference.Vt) < 1e-11
    assert rel(compiled.Quu, reference.Quu) < 1e-11
    assert compiled.dJ1 == pytest.approx(reference.dJ1, rel=1e-10, abs=1e-12)
    assert compiled.dJ2 == pytest.approx(reference.dJ2, rel=1e-10, abs=1e-12)
    for name in ("Kt", "Vt", "Quu"):
        assert rel(getattr(plain, name), getattr(reference, name)) < 1e-12
