"""How :class:`lqr_gym.problems.LQProblem` stores its stages: a time-invariant problem holds ONE stage.

A quantity given once is kept as a zero-stride broadcast view of one stage, so a time-invariant problem costs
``O(n²)`` memory at any horizon (issue 11: "do not allocate per-step stacks for time-invariant problems").
The references are the materialised stacks (``np.ascontiguousarray`` of every field, as the problem used to
store them) run through the same backward pass: results must agree bit for bit. Memory is measured with
:mod:`tracemalloc` (NumPy reports its allocations to it), never with timings.
"""

from __future__ import annotations

import copy
import pickle
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from lqr_gym.agents import io
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.problems import LQProblem
from lqr_gym.solvers import (
    LQSolution,
    backward_pass,
    default_engine,
    evaluate_linear_policy,
    expected_cost,
    solve_lqr,
    stationary_lqr,
)

STAGE_FIELDS = ("A", "B", "c", "Q", "P", "R", "gx", "gu", "const", "noise_cov")
HUGE_T = 10**7
KIB = 1024


def peak_bytes(f: Callable[[], Any]) -> tuple[Any, int]:
    """``(f(), peak traced allocation in bytes while f ran)``."""
    tracemalloc.start()
    try:
        out = f()
        return out, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def affine_noisy(T: int, n: int = 2, m: int = 1, seed: int = 0) -> LQProblem:
    """A time-invariant problem with every optional term non-zero (cross term, offsets, noise, terminal)."""
    rng = np.random.default_rng(seed)
    A = np.eye(n) + 0.05 * rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    return LQProblem.create(
        A, B, np.eye(n), 0.1 * np.eye(m), horizon=T, P=0.01 * rng.standard_normal((n, m)),
        gx=0.1 * rng.standard_normal(n), gu=0.1 * rng.standard_normal(m), const=0.2,
        offset=0.01 * rng.standard_normal(n), noise_cov=1e-3 * np.eye(n), Qf=2 * np.eye(n),
        gf=rng.standard_normal(n), constf=0.5, x0_mean=rng.standard_normal(n), x0_cov=0.1 * np.eye(n),
    )


def materialised(p: LQProblem) -> dict[str, np.ndarray]:
    """Every stage field as a contiguous ``(T, ...)`` copy: the storage before broadcast stages."""
    return {name: np.ascontiguousarray(getattr(p, name)) for name in STAGE_FIELDS}


def assert_one_stage_storage(p: LQProblem) -> None:
    """Every stage field is a read-only view with stride 0 in t over a base holding one stage."""
    assert p.time_invariant
    for name in STAGE_FIELDS:
        arr = getattr(p, name)
        assert arr.shape[0] == p.horizon and arr.strides[0] == 0, (name, arr.strides)
        assert not arr.flags.writeable, name
        assert arr.base is not None and arr.base.size == arr[0].size, (name, arr.base.shape)


# --------------------------------------------------------------------------- memory independent of T
def test_a_time_invariant_problem_with_a_huge_horizon_is_created_in_constant_memory() -> None:
    affine_noisy(3)  # warm-up: lazy imports and caches are not the problem's memory
    small, peak_small = peak_bytes(lambda: affine_noisy(10))
    p, peak_huge = peak_bytes(lambda: affine_noisy(HUGE_T))
    assert p.horizon == HUGE_T
    assert_one_stage_storage(p)
    assert_one_stage_storage(small)
    # one stage of the materialised stacks alone would be 23 floats x 1e7 steps = 1.8 GB
    assert peak_huge < 256 * KIB, f"{peak_huge / KIB:.0f} KiB"
    assert abs(peak_huge - peak_small) < 16 * KIB, (peak_small, peak_huge)
    for name in STAGE_FIELDS:
        np.testing.assert_array_equal(getattr(p, name)[HUGE_T - 1], getattr(small, name)[0])


def test_cheap_queries_and_derived_problems_stay_one_stage() -> None:
    p = affine_noisy(HUGE_T)
    flags, peak = peak_bytes(lambda: (p.is_affine, p.is_stochastic, p.time_invariant, p.constant_in_time()))
    assert flags == (True, True, True, True)
    assert peak < 16 * KIB
    for derive in (lambda: p.with_horizon(HUGE_T + 1),
                   lambda: p.rescaled(np.array([2.0, 0.5]), np.array([3.0]), 4.0)):
        q, peak = peak_bytes(derive)
        assert_one_stage_storage(q)
        assert peak < 256 * KIB, f"{peak / KIB:.0f} KiB"
    stationary_lqr(affine_noisy(3))  # warm-up: loads the compiled DARE kernel
    st, peak = peak_bytes(lambda: stationary_lqr(p))  # the infinite-horizon policy needs no per-step storage
    assert peak < 256 * KIB and np.all(np.abs(np.linalg.eigvals(p.A[0] + p.B[0] @ st.K)) < 1)


def test_rescaled_broadcast_stages_equal_the_rescaled_materialised_stacks() -> None:
    p = affine_noisy(6)
    s, d, c = np.array([2.0, 0.5]), np.array([3.0]), 4.0
    q = p.rescaled(s, d, c)
    S, D = np.diag(s), np.diag(d)
    Si = np.linalg.inv(S)
    refs = {"A": Si @ p.A @ S, "B": Si @ p.B @ D, "c": p.c @ Si, "Q": S @ p.Q @ S / c, "P": S @ p.P @ D / c,
            "R": D @ p.R @ D / c, "gx": p.gx @ S / c, "gu": p.gu @ D / c, "const": p.const / c,
            "noise_cov": Si @ p.noise_cov @ Si}
    for name, ref in refs.items():
        np.testing.assert_allclose(getattr(q, name), ref, rtol=1e-15, atol=0, err_msg=name)


def test_a_stack_given_in_full_is_stored_in_full_and_the_rest_once() -> None:
    T = 5
    p = LQProblem.create(np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(1), horizon=T, const=np.arange(T, dtype=float))
    assert not p.time_invariant
    assert p.const.strides[0] != 0 and p.A.strides[0] == 0 and p.Q.strides[0] == 0
    assert p.constant_in_time("A", "B", "Q", "R") and not p.constant_in_time("const")
    # a full stack that happens to repeat one stage is time-varying by storage, constant by value
    q = LQProblem.create(np.stack([np.eye(2)] * T), np.ones((2, 1)), np.eye(2), np.eye(1))
    assert not q.time_invariant and q.constant_in_time()
    with pytest.raises(InvalidArgumentError, match=r"^names: 'K' is not a stage quantity"):
        q.constant_in_time("K")


@pytest.mark.parametrize("T", [1, 7])
@pytest.mark.parametrize("duplicate", [pickle.loads, copy.deepcopy, copy.copy], ids=["pickle", "deepcopy", "copy"])
def test_pickle_and_copies_keep_the_storage(T: int, duplicate: Callable[[Any], Any]) -> None:
    invariant = affine_noisy(T)
    varying = LQProblem.create(np.stack([np.eye(2)] * T), np.ones((2, 1)), np.eye(2), np.eye(1))
    for p in (invariant, varying):
        q = duplicate(pickle.dumps(p)) if duplicate is pickle.loads else duplicate(p)
        assert q.time_invariant == p.time_invariant and q.horizon == T
        for name in (*STAGE_FIELDS, "Qf", "gf", "x0_mean", "x0_cov"):
            np.testing.assert_array_equal(getattr(q, name), getattr(p, name))
            assert getattr(q, name).strides == getattr(p, name).strides, name
            assert not getattr(q, name).flags.writeable, name
        assert q.constf == p.constf
    assert len(pickle.dumps(affine_noisy(HUGE_T))) < 8 * KIB


def test_agent_file_arrays_hold_one_stage_and_load_back_one_stage() -> None:
    p = affine_noisy(HUGE_T)
    arrays, ti = io.problem_to_arrays(p)
    assert ti and sum(a.nbytes for a in arrays.values()) < 2 * KIB
    T = 300_000  # a horizon the file format accepts without a stored per-stage array (MAX_DECLARED_BYTES)
    q, peak = peak_bytes(lambda: io.problem_from_arrays(arrays, horizon=T, time_invariant=True))
    assert q.horizon == T and peak < 256 * KIB
    assert_one_stage_storage(q)
    for name in STAGE_FIELDS:
        np.testing.assert_array_equal(getattr(q, name)[T - 1], getattr(p, name)[0])


# --------------------------------------------------------------------------- per-step solutions
def test_per_step_solutions_beyond_the_budget_are_refused_naming_the_limit() -> None:
    p = affine_noisy(HUGE_T)
    for solve in (lambda: solve_lqr(p), lambda: evaluate_linear_policy(p, np.zeros((1, 2)))):
        tracemalloc.start()
        try:
            with pytest.raises(InvalidArgumentError, match=r"^horizon: would need [\d.]+ GiB for the per-step "
                               r"solution .* of horizon T=10000000 .*MAX_ALLOCATION_BYTES") as ei:
                solve()
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        assert ei.value.argument == "horizon"
        assert peak < 256 * KIB  # refused before allocating


def old_solution(p: LQProblem, gains: np.ndarray | None = None, time_invariant: bool = True) -> LQSolution:
    """The backward pass on the materialised stacks, as the problem used to feed it."""
    S = materialised(p)
    bp = backward_pass(S["A"], S["B"], S["c"], S["Q"], S["P"], S["R"], S["gx"], S["gu"], S["const"],
                       S["noise_cov"], p.Qf, p.gf, p.constf, gains=gains, time_invariant=time_invariant)
    return LQSolution.from_backward(bp)


def assert_same_solution(new: LQSolution, old: LQSolution) -> None:
    for name in ("K", "k", "V", "G", "W"):
        np.testing.assert_array_equal(getattr(new, name), getattr(old, name), err_msg=name)


@pytest.mark.parametrize(("engine", "T"), [("compiled", 10**5), ("python", 10**4)])
def test_long_time_invariant_solves_match_the_materialised_stacks_bit_for_bit(engine: Any, T: int) -> None:
    p = affine_noisy(T, n=3, m=2, seed=1)
    with default_engine(engine):
        new = solve_lqr(p)
        assert_same_solution(new, old_solution(p))
        assert expected_cost(p, new) == expected_cost(p, old_solution(p))
        # a fixed policy's evaluation: one packed stage reused at every t against T packed copies
        K, k = new.K[0], new.k[0]
        gains = np.concatenate([np.broadcast_to(K, (T, *K.shape)), np.broadcast_to(k, (T, 2))[:, :, None]], axis=2)
        ev = evaluate_linear_policy(p, K, k)
        ev_old = old_solution(p, gains=np.ascontiguousarray(gains), time_invariant=False)
        assert_same_solution(ev, ev_old)
        assert expected_cost(p, ev) == expected_cost(p, ev_old)
    # and the materialised problem, solved as the time-varying problem it then is, agrees to rounding
    full = LQProblem(**materialised(p), Qf=p.Qf, gf=p.gf, constf=p.constf, x0_mean=p.x0_mean, x0_cov=p.x0_cov)
    assert not full.time_invariant
    assert expected_cost(full, solve_lqr(full)) == pytest.approx(expected_cost(p, new), rel=1e-9)
