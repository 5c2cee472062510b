"""``scripts/gap_anatomy.py``: the split of a gap by episode fate and time, checked against plain env loops."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import lqr_gym  # noqa: F401
from conftest import load_script
from lqr_gym.solvers import stationary_lqr

PEND = "lqr_gym/LinearPendulum-v0"
RESULTS = Path(__file__).resolve().parent.parent / "results" / "gap_anatomy.json"


@pytest.fixture(scope="module")
def ga():  # type: ignore[no-untyped-def]
    return load_script("gap_anatomy")


class Affine:
    """A stateless policy ``a = K o + δ`` on the observation (an SB3-like ``predict``)."""

    def __init__(self, K: np.ndarray, delta: float) -> None:
        self.K, self.delta = K, delta

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.atleast_2d(np.asarray(observation, dtype=np.float64))
        return (obs[:, : self.K.shape[1]] @ self.K.T + self.delta).astype(np.float32), state


def _stationary_gain() -> np.ndarray:
    return np.asarray(stationary_lqr(gym.make(PEND).unwrapped.problem).K)  # type: ignore[attr-defined]


def _hand_loop(agent: Any, episodes: int, seed: int, start: int, **kw: Any) -> tuple[np.ndarray, np.ndarray]:
    """Per-episode total and late (``t >= start``) excess from a plain single-env loop."""
    env = gym.make(PEND, **kw)
    total, late = np.zeros(episodes), np.zeros(episodes)
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        for t in range(10_000):
            action, _ = agent.predict(obs)
            obs, _, term, trunc, info = env.step(action[0])
            total[i] += info["excess_cost"]
            late[i] += info["excess_cost"] if t >= start else 0.0
            if term or trunc:
                break
    return total, late


def test_regulation_tasks_are_those_whose_optimal_action_at_rest_is_zero(ga) -> None:  # type: ignore[no-untyped-def]
    def problem(task: str, **kw: Any) -> Any:
        return gym.make(f"lqr_gym/{task}", **kw).unwrapped.problem  # type: ignore[attr-defined]

    assert ga.is_regulation(problem("LinearPendulum-v0")) and ga.is_regulation(problem("Laplacian-v0"))
    assert not ga.is_regulation(problem("AffinePendulum-v0"))
    assert not ga.is_regulation(problem("LinearTracking-v0", observe_reference=True))


def test_late_excess_matches_a_plain_env_loop(ga, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The step callback's second-half excess equals the one summed by hand, episode by episode."""
    kw = {"horizon": 40}
    monkeypatch.setitem(ga.TASK_ENV_KWARGS, "LinearPendulum-v0", kw)
    agent = Affine(0.6 * _stationary_gain(), 0.01)  # weak gain and an offset: pays to the end
    late = ga.LateExcess(30, 20)
    res = ga._evaluate(agent, "LinearPendulum-v0", 30, late)
    total, late_hand = _hand_loop(agent, 30, ga.EVAL_SEED, 20, **kw)
    np.testing.assert_allclose(res.excess_costs, total, rtol=1e-9)
    np.testing.assert_allclose(late.excess, late_hand, rtol=1e-9, atol=1e-15)
    row = ga.anatomy(res, late.excess, 1.0)
    assert row["late_share"] == pytest.approx(late_hand.sum() / total.sum())
    assert 0.05 < row["late_share"] < 1 and row["exit_fraction"] == 0.0


def test_exits_are_counted_with_their_share(ga, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """A destabilising gain leaves the region: every episode exits, all of the gap is the exits'."""
    monkeypatch.setitem(ga.TASK_ENV_KWARGS, "LinearPendulum-v0", {})
    agent = Affine(-1.0 * _stationary_gain(), 0.0)
    late = ga.LateExcess(10, 100)
    res = ga._evaluate(agent, "LinearPendulum-v0", 10, late)
    row = ga.anatomy(res, late.excess, 1.0)
    assert res.terminated is not None and res.terminated.all()
    assert row["exit_fraction"] == 1.0 and row["exit_share"] == pytest.approx(1.0) and row["late_share"] == 0.0
    assert row["excess_sorted"] == sorted(row["excess_sorted"], reverse=True)


def test_zero_offset_removes_a_constant_offset_exactly(ga) -> None:  # type: ignore[no-untyped-def]
    K = _stationary_gain()
    plain = ga._evaluate(Affine(K, 0.0), "LinearPendulum-v0", 20)
    biased = ga._evaluate(Affine(K, 0.02), "LinearPendulum-v0", 20)
    fixed = ga._evaluate(ga.ZeroOffset(Affine(K, 0.02), 2), "LinearPendulum-v0", 20)
    assert biased.excess_costs.mean() > 2 * plain.excess_costs.mean()
    np.testing.assert_allclose(fixed.excess_costs, plain.excess_costs, rtol=1e-5, atol=1e-9)


def test_gain_at_rest_and_last_states(ga, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The Jacobian of an affine policy is its gain; the last states are those of a plain env loop."""
    K = _stationary_gain()
    np.testing.assert_allclose(ga.gain_at_rest(Affine(0.7 * K, 0.03), 2, 2), 0.7 * K, rtol=1e-4)
    kw = {"horizon": 25}
    monkeypatch.setitem(ga.TASK_ENV_KWARGS, "LinearPendulum-v0", kw)
    agent = Affine(0.8 * K, 0.02)
    rec = ga.LastStates(agent, 2)
    res = ga._evaluate(rec, "LinearPendulum-v0", 6)
    env, last = gym.make(PEND, **kw), []
    for i in range(6):
        obs, _ = env.reset(seed=ga.EVAL_SEED + i)
        for _ in range(25):
            prev = obs
            obs, _, term, trunc, _ = env.step(agent.predict(obs)[0][0])
            if term or trunc:
                break
        last.append(np.max(np.abs(prev)))
    np.testing.assert_allclose(rec.last(res.lengths), last, rtol=1e-12)


def test_action_projection_reads_the_gain_far_from_rest(ga) -> None:  # type: ignore[no-untyped-def]
    """A scaled optimal gain reads its scale at every start; a saturating one reads < 1 only far from rest."""
    K = _stationary_gain()
    starts = ga.start_observations("LinearPendulum-v0", 40)
    np.testing.assert_allclose(ga.action_projection(Affine(0.6 * K, 0.0), starts, K), 0.6, rtol=1e-6)
    np.testing.assert_allclose(ga.action_projection(Affine(-K, 0.0), starts, K), -1.0, rtol=1e-6)

    class Saturating(Affine):
        def predict(self, observation: Any, **kw: Any) -> tuple[np.ndarray, Any]:
            action, state = super().predict(observation, **kw)
            return np.clip(action, -0.1, 0.1), state

    proj = ga.action_projection(Saturating(K, 0.0), starts, K)
    optimal = np.abs(starts[:, :2] @ K.T).ravel()
    np.testing.assert_allclose(proj[optimal <= 0.1], 1.0, rtol=1e-6)
    np.testing.assert_allclose(proj[optimal > 0.1], 0.1 / optimal[optimal > 0.1], rtol=1e-5)
    assert (optimal > 0.1).any() and (optimal <= 0.1).any()


def test_zero_offset_keeps_the_observed_time(ga) -> None:  # type: ignore[no-untyped-def]
    seen: list[np.ndarray] = []

    class Probe:
        def predict(self, observation: Any, **_: Any) -> tuple[np.ndarray, None]:
            seen.append(np.array(observation))
            return np.zeros((len(observation), 1)), None

    ga.ZeroOffset(Probe(), 2).predict(np.array([[0.5, -0.2, 0.25]]))
    np.testing.assert_array_equal(seen[1], [[0.0, 0.0, 0.25]])  # the state zeroed, t/T kept


def test_committed_anatomy_reproduces_the_gap_table_per_seed() -> None:
    """The script's own rollouts of each trained model give the gap the table recorded for it (two paths)."""
    all_rows = json.loads(RESULTS.read_text())["rows"]
    optimum = [r for r in all_rows if r["algo"] == "lqr"]
    assert len(optimum) == 11 and all(abs(r["gap"]) < 1e-9 for r in optimum)  # the optimum's excess is 0
    rows = [r for r in all_rows if r["algo"] not in ("zero", "lqr")]
    assert len(rows) >= 150
    for r in rows:
        assert r["gap"] == pytest.approx(r["table_gap"], rel=1e-9, abs=1e-12), (r["task"], r["algo"], r["seed"])
        assert 0.0 <= r["exit_share"] <= 1.0 + 1e-12 and 0.0 <= r["late_share"] <= 1.0 + 1e-12


def test_an_update_replaces_only_the_recomputed_task_and_algorithm_rows(ga) -> None:  # type: ignore[no-untyped-def]
    tasks = [t for t, _ in ga.EXACT_TASKS[:2]]
    old = [{"task": t, "algo": a, "seed": s, "v": "old"} for t in tasks for a in ("zero", "lqr", "sac", "td3")
           for s in ((None,) if a in ("zero", "lqr") else (0, 1))]
    # sac seed 1's model is "not on disk": its old row stays
    new = [{"task": tasks[1], "algo": a, "seed": s, "v": "new"} for a, s in (("zero", None), ("sac", 0))]
    rows = ga.updated_rows({"episodes": 500, "rows": old}, new, 500)
    assert len(rows) == len(old)
    changed = {(r["task"], r["algo"], r["seed"]) for r in rows if r["v"] == "new"}
    assert changed == {(tasks[1], "zero", None), (tasks[1], "sac", 0)}
    assert [r["task"] for r in rows] == sorted((r["task"] for r in rows), key=tasks.index)  # the table's order
    with pytest.raises(ga.InvalidArgumentError, match="episodes"):
        ga.updated_rows({"episodes": 100, "rows": old}, new, 500)


def test_committed_anatomy_rows_are_those_of_the_committed_units() -> None:
    """Every model row was computed from the unit the table holds now (its content digest), so no row is stale."""
    units = RESULTS.parent / "gap_table" / "units"
    for r in json.loads(RESULTS.read_text())["rows"]:
        if r["algo"] in ("zero", "lqr"):
            continue
        unit = json.loads((units / r["task"] / r["algo"] / f"seed{r['seed']}.json").read_text())
        assert r["unit_digest"] == unit["content_digest"], (r["task"], r["algo"], r["seed"])
