"""Units of a comparison: what one (task, agent, seed) is, its hash, and how it is run.

A :class:`UnitSpec` fixes everything that determines a unit's numbers; :attr:`UnitSpec.config_hash` is what
resume compares. :func:`execute_unit` trains (RL) or builds (analytic) the agent, scores it on the
evaluation protocol and returns a :class:`UnitOutcome` (the result JSON and the model bytes); it writes
nothing, so any backend can run it. :func:`check_unit_result` is the schema a stored result must satisfy.
"""

from __future__ import annotations

import hashlib
import io
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from lqr_gym.rl.provenance import environment_info
from lqr_gym.rl.store import canonical_json
from lqr_gym.rl.tasks import ANALYTIC_AGENTS, task_info, task_slug
from lqr_gym.rl.zoo import ALGORITHMS, ZooEntry

__all__ = [
    "DEFAULT_EVAL_SEED",
    "FORMAT_VERSION",
    "UnitOutcome",
    "UnitReporter",
    "UnitSpec",
    "check_unit_result",
    "execute_unit",
]

#: Seed of the evaluation episodes shared by every agent (distinct from every training seed).
DEFAULT_EVAL_SEED = 1_000_003

#: Version of the unit-file format (2: content digest, model SHA-256, curve points with excess costs).
FORMAT_VERSION = 2


@dataclass(frozen=True)
class UnitSpec:
    """One unit of work: an agent on a task (with a training seed for RL agents), scored on the protocol.

    Attributes
    ----------
    task
        Registered Gymnasium id.
    agent
        An RL algorithm of :data:`~lqr_gym.rl.zoo.ALGORITHMS` or an analytic agent of
        :data:`~lqr_gym.rl.tasks.ANALYTIC_AGENTS` (canonical name).
    seed
        Training seed (``None`` for analytic agents).
    env_kwargs, episodes, eval_seed, evaluator
        The evaluation protocol (shared by all units of a task); ``evaluator`` is ``"batched"`` or
        ``"sb3"`` (:data:`lqr_gym.evaluation.EVALUATORS`).
    hyperparams, zoo_source
        The zoo entry (RL only), overrides applied.
    curve_points, curve_episodes
        Learning-curve resolution (RL only).
    tensorboard
        Directory for TensorBoard logs, or ``None`` (does not enter the hash).
    """

    task: str
    agent: str
    seed: int | None
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    episodes: int = 100
    eval_seed: int = DEFAULT_EVAL_SEED
    evaluator: str = "batched"
    hyperparams: Mapping[str, Any] | None = None
    zoo_source: str = ""
    curve_points: int = 10
    curve_episodes: int = 20
    tensorboard: str | None = None

    @property
    def kind(self) -> str:
        """``"rl"`` or ``"analytic"``."""
        return "rl" if self.agent in ALGORITHMS else "analytic"

    @property
    def key(self) -> str:
        """``<task>/<agent>/seed<k>`` (RL) or ``<task>/<agent>`` (analytic)."""
        base = f"{task_slug(self.task)}/{self.agent}"
        return base if self.seed is None else f"{base}/seed{self.seed}"

    @property
    def unit_path(self) -> str:
        """Path of the unit's result file, relative to the results directory."""
        return f"units/{self.key}.json"

    @property
    def model_path(self) -> str | None:
        """Path of the unit's model zip, relative to the results directory (RL only)."""
        if self.kind != "rl":
            return None
        return f"models/{task_slug(self.task)}/{self.agent}_seed{self.seed}.zip"

    def config(self) -> dict[str, Any]:
        """Everything that determines the unit's numbers (JSON)."""
        d = asdict(self)
        d.pop("tensorboard")
        d.pop("zoo_source")
        d["env_kwargs"] = dict(self.env_kwargs)
        d["hyperparams"] = None if self.hyperparams is None else dict(self.hyperparams)
        if self.kind == "analytic":
            d.pop("curve_points")
        return d

    @property
    def config_hash(self) -> str:
        """SHA-256 of :meth:`config` and the file format (what resume compares)."""
        payload = canonical_json({"format_version": FORMAT_VERSION, **self.config()})
        return hashlib.sha256(payload.encode()).hexdigest()[:16]


@dataclass
class UnitOutcome:
    """What a worker returns: the unit's result (JSON) and its files (relative path → bytes)."""

    result: dict[str, Any]
    files: dict[str, bytes] = field(default_factory=dict)


#: ``reporter(key, phase, done, total)``: progress of the unit ``key``.
UnitReporter = Callable[[str, str, int, int], None]

#: ``execute(spec, reporter) -> outcome``: what a backend runs per unit (:func:`execute_unit`).
Executor = Callable[["UnitSpec", "UnitReporter | None"], UnitOutcome]


def _eval_stats(res: Any) -> dict[str, Any]:
    import numpy as np

    costs = np.asarray(res.costs, dtype=float)
    excess = getattr(res, "excess_costs", None)
    return {
        "mean_cost": float(res.mean_cost),
        "ci_low": float(res.ci_low),
        "ci_high": float(res.ci_high),
        "n_episodes": int(costs.size),
        "costs": costs.tolist(),
        # per-episode sums of info["excess_cost"] (exact tasks only): the exact gap's data
        "excess_costs": None if excess is None else np.asarray(excess, dtype=float).tolist(),
    }


def execute_unit(spec: UnitSpec, reporter: UnitReporter | None = None) -> UnitOutcome:
    """Run one unit (train if RL, then evaluate) and return its result; writes nothing.

    An analytic agent that cannot be built on the task gives a result with ``status="unavailable"`` and the
    reason; every other error propagates.
    """
    from lqr_gym.rl.training import EvalProtocol

    protocol = EvalProtocol(spec.task, dict(spec.env_kwargs), spec.episodes, spec.eval_seed, spec.evaluator)
    base: dict[str, Any] = {
        "format_version": FORMAT_VERSION,
        "key": spec.key,
        "task": spec.task,
        "agent": spec.agent,
        "kind": spec.kind,
        "seed": spec.seed,
        "config_hash": spec.config_hash,
        "config": spec.config(),
        # informational (not in config_hash): which machine and package versions produced the numbers
        "environment": environment_info(),
    }

    def report(phase: str, done: int, total: int) -> None:
        if reporter is not None:
            reporter(spec.key, phase, done, total)

    if spec.kind == "analytic":
        return _execute_analytic(spec, protocol, base, report)
    return _execute_rl(spec, protocol, base, report)


def _execute_analytic(
    spec: UnitSpec, protocol: Any, base: dict[str, Any], report: Callable[[str, int, int], None]
) -> UnitOutcome:
    import gymnasium as gym

    named = ANALYTIC_AGENTS[spec.agent]
    label = named.label
    info = task_info(spec.task)
    if spec.agent == "lqr" and (info is None or not info.exact_optimum):
        label = "LQR (of the linearisation)"
    env = gym.make(spec.task, **dict(spec.env_kwargs))
    start = time.perf_counter()
    try:
        agent = named.build(env)
    except (ImportError, AttributeError, TypeError, ValueError, NotImplementedError) as exc:
        env.close()
        msg = f"{type(exc).__name__}: {exc}"
        return UnitOutcome({**base, "status": "unavailable", "label": label, "reason": msg})
    build_time = time.perf_counter() - start
    env.close()
    expected: float | None = None
    exp_fn = getattr(agent, "expected_cost", None)
    if callable(exp_fn):
        try:
            expected = float(exp_fn())
        except (NotImplementedError, ValueError, TypeError):
            expected = None
    report("eval", 0, spec.episodes)
    start = time.perf_counter()
    res = protocol.evaluate(agent, reporter=report)
    curve_ref = protocol.evaluate(agent, n_episodes=spec.curve_episodes)
    eval_time = time.perf_counter() - start
    return UnitOutcome({
        **base,
        "status": "ok",
        "label": label,
        "expected_cost": expected,
        **_eval_stats(res),
        "curve_episodes_cost": float(curve_ref.mean_cost),
        "timesteps": 0,
        "train_wall_time_s": build_time,
        "eval_wall_time_s": eval_time,
        "curve": [],
    })


def _execute_rl(
    spec: UnitSpec, protocol: Any, base: dict[str, Any], report: Callable[[str, int, int], None]
) -> UnitOutcome:
    from lqr_gym.rl.training import (
        exact_linear_policy_cost,
        save_model,
        single_threaded_torch,
        train_model,
    )

    assert spec.hyperparams is not None and spec.seed is not None
    entry = ZooEntry(spec.agent, spec.task, dict(spec.hyperparams), spec.zoo_source)
    trained = train_model(
        entry,
        seed=spec.seed,
        protocol=protocol,
        curve_points=spec.curve_points,
        curve_episodes=spec.curve_episodes,
        tensorboard_log=spec.tensorboard,
        reporter=report,
    )
    report("eval", 0, spec.episodes)
    start = time.perf_counter()
    with single_threaded_torch():
        res = protocol.evaluate(trained.policy, reporter=report)
        environment = environment_info()  # torch's thread count as training and evaluation ran
    eval_time = time.perf_counter() - start
    exact = None
    try:
        import gymnasium as gym

        env = gym.make(spec.task, **dict(spec.env_kwargs))
        exact = exact_linear_policy_cost(trained.policy, env)
        env.close()
    except Exception:  # pragma: no cover - the exact cost is a bonus, never a failure
        exact = None
    buf = io.BytesIO()
    save_model(trained.model, buf)
    assert spec.model_path is not None
    return UnitOutcome(
        {
            **base,
            "status": "ok",
            "label": spec.agent.upper(),
            "expected_cost": exact,
            **_eval_stats(res),
            "timesteps": trained.timesteps,
            "train_wall_time_s": trained.train_wall_time,
            "eval_wall_time_s": eval_time + trained.eval_wall_time,
            "curve": [asdict(p) for p in trained.curve],
            **({} if trained.selection is None else {"selection": trained.selection}),
            "hyperparams": dict(spec.hyperparams),
            "zoo_source": spec.zoo_source,
            "model": spec.model_path,
            "environment": environment,
        },
        {spec.model_path: buf.getvalue()},
    )


# --------------------------------------------------------------------------- schema
def _is_number(x: Any, *, finite: bool = True) -> bool:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    return math.isfinite(x) or not finite


def _number_list(x: Any, n: int | None = None) -> bool:
    return isinstance(x, list) and (n is None or len(x) == n) and all(_is_number(v, finite=False) for v in x)


def _check_curve(curve: Any) -> str | None:
    if not isinstance(curve, list):
        return "curve is not a list"
    for i, p in enumerate(curve):
        if not isinstance(p, dict) or not isinstance(p.get("timesteps"), int) or isinstance(p["timesteps"], bool):
            return f"curve[{i}] has no integer timesteps"
        if not all(_is_number(p.get(k), finite=False) for k in ("mean_cost", "ci_low", "ci_high")):
            return f"curve[{i}] has a non-numeric cost"
        for k in ("excess_mean", "excess_ci_low", "excess_ci_high"):
            if p.get(k) is not None and not _is_number(p[k], finite=False):
                return f"curve[{i}].{k} is not a number"
    return None


def check_unit_result(result: Mapping[str, Any]) -> str | None:
    """``None`` if ``result`` is a well-formed unit result, else what is wrong (one phrase).

    What the aggregation reads must be there with the right types: ``status``, ``label``; for ``ok`` units
    the cost statistics (numbers), ``costs`` (``n_episodes`` numbers), ``excess_costs`` (``None`` or as
    many numbers), ``timesteps``, ``train_wall_time_s`` and the learning curve.
    """
    status = result.get("status")
    if status not in ("ok", "unavailable"):
        return f"status {status!r} is neither 'ok' nor 'unavailable'"
    if not isinstance(result.get("label"), str):
        return "label is not a string"
    if status == "unavailable":
        return None
    for key in ("mean_cost", "ci_low", "ci_high", "train_wall_time_s"):
        if not _is_number(result.get(key), finite=key == "train_wall_time_s"):
            return f"{key} is not a number"
    n = result.get("n_episodes")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        return "n_episodes is not a positive integer"
    if not _number_list(result.get("costs"), n):
        return f"costs is not a list of {n} numbers"
    ex = result.get("excess_costs")
    if ex is not None and not _number_list(ex, n):
        return f"excess_costs is not a list of {n} numbers"
    for key in ("expected_cost", "curve_episodes_cost"):
        if result.get(key) is not None and not _is_number(result[key], finite=False):
            return f"{key} is not a number"
    ts = result.get("timesteps")
    if not isinstance(ts, int) or isinstance(ts, bool) or ts < 0:
        return "timesteps is not a non-negative integer"
    return _check_curve(result.get("curve", []))
