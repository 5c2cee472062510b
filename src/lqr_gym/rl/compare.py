"""The comparison behind ``lqr-gym compare``: RL baselines beside the analytic optimum.

A comparison is a set of **units** — (task, agent, seed) — each scored on the same evaluation protocol
(:class:`~lqr_gym.rl.training.EvalProtocol`: SB3's ``evaluate_policy`` through
:func:`lqr_gym.evaluation.evaluate`, the same evaluation seed and hence the same initial states for every
agent). Analytic units (``lqr``: the exact finite-horizon optimum, ``lqr_stationary``: the DARE policy,
``ilqr``: iLQR where it exists) are cheap; RL units train one SB3 model with one seed.

The results directory::

    OUT/units/<task>/<agent>/seed<k>.json   one finished unit (the completion marker; analytic: <agent>.json)
    OUT/models/<task>/<agent>_seed<k>.zip   its SB3 model (``lqr-gym evaluate <task> --agent ...zip``)
    OUT/results.json, results.csv, results.md, learning_curves.png   the aggregate
    OUT/tensorboard/...                     SB3's TensorBoard logs (``--tensorboard``)

Every file is written to a temporary file in the same directory and moved into place with ``os.replace``,
so a crash never leaves a half-written result. A unit file records a hash of everything that determines
its numbers; a rerun skips every unit whose file exists with the same hash (resume) and redoes the rest.

Units run in-process (``jobs=1``), in a ``ProcessPoolExecutor`` with the ``spawn`` context (``jobs>1``; torch
single-threaded in every worker) or as Ray tasks (``ray_address``). Workers return the result and the model
bytes; only the driver writes, so a Ray cluster needs no shared filesystem.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import io
import json
import multiprocessing as mp
import os
import queue as queue_mod
import tempfile
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from lqr_gym.errors import InvalidArgumentError
from lqr_gym.rl.zoo import ALGORITHMS, ZooEntry, default_zoo_dir, load_zoo_entry

__all__ = [
    "ANALYTIC_AGENTS",
    "DEFAULT_EVAL_SEED",
    "CompareConfig",
    "UnitOutcome",
    "UnitSpec",
    "atomic_write_bytes",
    "atomic_write_text",
    "execute_unit",
    "plan_units",
    "resolve_task",
    "run_compare",
    "task_slug",
]

#: Seed of the evaluation episodes shared by every agent (distinct from every training seed).
DEFAULT_EVAL_SEED = 1_000_003

#: Analytic agents by name: (label, ``module:Class``, ``from_env`` keyword arguments).
ANALYTIC_AGENTS: dict[str, tuple[str, str, dict[str, Any]]] = {
    "lqr": ("LQR (exact optimum)", "lqr_gym.agents.lqr:LQRAgent", {}),
    "lqr_stationary": ("LQR (stationary, DARE)", "lqr_gym.agents.lqr:LQRAgent", {"infinite_horizon": True}),
    "tracking_lqr": ("tracking LQR", "lqr_gym.agents.tracking:TrackingLQRAgent", {}),
    "ilqr": ("iLQR", "lqr_gym.agents.ilqr:ILQRAgent", {}),
}

FORMAT_VERSION = 1


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _read_umask()


# --------------------------------------------------------------------------- atomic files
def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: a temporary file in the same directory, then ``os.replace``."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """:func:`atomic_write_bytes` for UTF-8 text."""
    atomic_write_bytes(path, text.encode("utf-8"))


# --------------------------------------------------------------------------- tasks
def resolve_task(name: str) -> str:
    """The registered Gymnasium id of ``name`` (``LinearPendulum-v0`` → ``lqr_gym/LinearPendulum-v0``).

    Raises
    ------
    InvalidArgumentError
        For an id that is not registered (catalogue ids whose module does not exist yet say so).
    """
    import gymnasium as gym

    import lqr_gym  # noqa: F401  (registers the tasks)
    from lqr_gym.envs.registration import TASKS

    for candidate in (name, f"lqr_gym/{name}"):
        if candidate in gym.registry:
            return candidate
    catalogue = {t.name: t for t in TASKS} | {t.id: t for t in TASKS}
    if name in catalogue:
        raise InvalidArgumentError(
            "env", f"task {catalogue[name].id} is in the catalogue but not implemented"
        )
    known = ", ".join(t.name for t in TASKS if t.id in gym.registry)
    raise InvalidArgumentError("env", f"unknown task {name!r}; registered lqr_gym tasks: {known}")


def task_slug(env_id: str) -> str:
    """A directory name for ``env_id`` (``lqr_gym/LinearPendulum-v0`` → ``LinearPendulum-v0``)."""
    if env_id.startswith("lqr_gym/"):
        return env_id.split("/", 1)[1]
    return env_id.replace("/", "__")


def _task_info(env_id: str) -> Any:
    from lqr_gym.envs.registration import TASKS

    for t in TASKS:
        if t.id == env_id:
            return t
    return None


def analytic_agents_for(env_id: str) -> list[str]:
    """The analytic agents tried on ``env_id``: LQR (exact and stationary) on exact tasks, iLQR elsewhere.

    An agent that cannot be built on the task (module missing, task not linear, not stabilisable) gives an
    ``unavailable`` unit, reported beside the table rather than failing the comparison.
    """
    info = _task_info(env_id)
    if info is None:
        return []
    if info.exact_optimum:
        names = ["lqr", "lqr_stationary"]
        if "Tracking" in info.name:
            names.append("tracking_lqr")
        return names
    names = ["lqr", "ilqr"]
    if "Tracking" in info.name:
        names.insert(1, "tracking_lqr")
    return names


# --------------------------------------------------------------------------- units
def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


@dataclass(frozen=True)
class UnitSpec:
    """One unit of work: an agent on a task (with a training seed for RL agents), scored on the protocol.

    Attributes
    ----------
    task
        Registered Gymnasium id.
    agent
        An RL algorithm of :data:`~lqr_gym.rl.zoo.ALGORITHMS` or an analytic agent of :data:`ANALYTIC_AGENTS`.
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
        """SHA-256 of :meth:`config` (what resume compares)."""
        return hashlib.sha256(_canonical(self.config()).encode()).hexdigest()[:16]


@dataclass
class UnitOutcome:
    """What a worker returns: the unit's result (JSON) and its files (relative path → bytes)."""

    result: dict[str, Any]
    files: dict[str, bytes] = field(default_factory=dict)


#: ``reporter(key, phase, done, total)``: progress of the unit ``key``.
UnitReporter = Callable[[str, str, int, int], None]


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


def _build_analytic(name: str, env: Any) -> Any:
    import importlib

    _, target, kwargs = ANALYTIC_AGENTS[name]
    module, cls_name = target.split(":")
    cls = getattr(importlib.import_module(module), cls_name)
    return cls.from_env(env, **kwargs)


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

    label = ANALYTIC_AGENTS[spec.agent][0]
    info = _task_info(spec.task)
    if spec.agent == "lqr" and (info is None or not info.exact_optimum):
        label = "LQR (of the linearisation)"
    env = gym.make(spec.task, **dict(spec.env_kwargs))
    start = time.perf_counter()
    try:
        agent = _build_analytic(spec.agent, env)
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
            "hyperparams": dict(spec.hyperparams),
            "zoo_source": spec.zoo_source,
            "model": spec.model_path,
        },
        {spec.model_path: buf.getvalue()},
    )


# --------------------------------------------------------------------------- configuration
@dataclass
class CompareConfig:
    """Everything ``lqr-gym compare`` takes (see ``lqr-gym compare --help``).

    Attributes
    ----------
    tasks
        Task ids (``LinearPendulum-v0`` or ``lqr_gym/LinearPendulum-v0``).
    algos
        RL algorithms (subset of :data:`~lqr_gym.rl.zoo.ALGORITHMS`); may be empty (analytic agents only).
    seeds
        Training seeds.
    timesteps
        Training budget overriding the zoo's ``n_timesteps`` (``None``: the zoo's).
    episodes
        Evaluation episodes per agent.
    out
        Results directory.
    jobs
        Worker processes (1: in-process).
    ray_address
        Run units as Ray tasks on this cluster (``"local"`` starts one; an already initialised Ray is used
        as it is).
    tensorboard
        TensorBoard log directory (``None``: no logs).
    env_kwargs, hyperparams
        Task keyword arguments; zoo overrides applied to every algorithm.
    zoo_dir
        Zoo directory (default: the repository's ``agents/``).
    eval_seed
        Seed of the evaluation episodes.
    evaluator
        ``"batched"`` (one native vector env, default) or ``"sb3"`` (SB3's ``evaluate_policy``, the reference).
    curve_points, curve_episodes
        Learning-curve points after ``t = 0`` and episodes per point.
    analytic
        Include the analytic agents (the reference needs them).
    task_algos
        Per-task algorithm lists replacing ``algos`` for those tasks (keys as given in ``tasks``).
    task_env_kwargs
        Per-task keyword arguments merged over ``env_kwargs`` (e.g. ``observe_time=True`` on a tracking
        task, so that a stationary learned policy can represent the time-varying optimum).
    resume
        Reuse finished units found in ``out`` (``False``: redo and overwrite them).
    """

    tasks: Sequence[str] = ("LinearPendulum-v0",)
    algos: Sequence[str] = ("ppo",)
    seeds: Sequence[int] = (0,)
    timesteps: int | None = None
    episodes: int = 500
    out: str | os.PathLike[str] = "results/compare"
    jobs: int = 1
    ray_address: str | None = None
    tensorboard: str | None = None
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    hyperparams: Mapping[str, Any] = field(default_factory=dict)
    zoo_dir: str | os.PathLike[str] | None = None
    eval_seed: int = DEFAULT_EVAL_SEED
    evaluator: str = "batched"
    curve_points: int = 10
    curve_episodes: int = 20
    analytic: bool = True
    task_algos: Mapping[str, Sequence[str]] = field(default_factory=dict)
    task_env_kwargs: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    resume: bool = True


def _check_out_dir(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out, prefix=".write-test.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise InvalidArgumentError("out", f"cannot write to {out}: {reason}") from None


def validate_config(config: CompareConfig) -> tuple[list[str], Path]:
    """Check ``config`` before any work starts; return the resolved task ids and the results directory.

    Raises
    ------
    InvalidArgumentError
        Unknown task or algorithm, non-positive timesteps / episodes / jobs, no seeds, duplicate seeds,
        an unwritable results directory.
    """
    if not config.tasks:
        raise InvalidArgumentError("env", "no task given")
    tasks = [resolve_task(t) for t in config.tasks]
    all_algos = list(config.algos) + [a for v in config.task_algos.values() for a in v]
    for algo in all_algos:
        if algo not in ALGORITHMS:
            raise InvalidArgumentError(
                "algos", f"unknown algorithm {algo!r}; choose from {', '.join(ALGORITHMS)}"
            )
    if config.timesteps is not None and (not isinstance(config.timesteps, int) or config.timesteps <= 0):
        raise InvalidArgumentError("timesteps", f"must be a positive integer, got {config.timesteps!r}")
    if config.episodes < 1:
        raise InvalidArgumentError("episodes", f"must be >= 1, got {config.episodes}")
    if config.jobs < 1:
        raise InvalidArgumentError("jobs", f"must be >= 1, got {config.jobs}")
    if all_algos and not config.seeds:
        raise InvalidArgumentError("seeds", "at least one seed is needed")
    if len(set(config.seeds)) != len(config.seeds):
        raise InvalidArgumentError("seeds", f"seeds must be distinct, got {list(config.seeds)}")
    if any(s < 0 for s in config.seeds):
        raise InvalidArgumentError("seeds", f"seeds must be >= 0, got {list(config.seeds)}")
    if config.curve_points < 1:
        raise InvalidArgumentError("curve_points", f"must be >= 1, got {config.curve_points}")
    if config.curve_episodes < 2:
        raise InvalidArgumentError("curve_episodes", f"must be >= 2, got {config.curve_episodes}")
    if config.episodes < 2:
        raise InvalidArgumentError("episodes", f"must be >= 2 for a confidence interval, got {config.episodes}")
    from lqr_gym.evaluation import EVALUATORS

    if config.evaluator not in EVALUATORS:
        raise InvalidArgumentError(
            "evaluator", f"must be one of {', '.join(EVALUATORS)}, got {config.evaluator!r}"
        )
    if config.tensorboard is not None:
        import importlib.util

        if importlib.util.find_spec("tensorboard") is None:
            raise InvalidArgumentError("tensorboard", "TensorBoard logs need `pip install tensorboard`")
    out = Path(config.out)
    _check_out_dir(out)
    return tasks, out


def plan_units(config: CompareConfig, tasks: Sequence[str], out: Path) -> list[UnitSpec]:
    """Every unit of ``config``: the analytic agents of each task, then (algorithm, seed) per task.

    Zoo entries are read here, so a missing entry or a bad hyperparameter fails before any training.
    """
    overrides = dict(config.hyperparams)
    if config.timesteps is not None:
        overrides["n_timesteps"] = config.timesteps
    tb_root = None if config.tensorboard is None else Path(config.tensorboard)
    units: list[UnitSpec] = []
    zoo_dir = config.zoo_dir if config.zoo_dir is not None else default_zoo_dir()
    for given, task in zip(config.tasks, tasks, strict=True):
        algos = config.task_algos.get(given, config.task_algos.get(task, config.algos))
        env_kwargs = {**config.env_kwargs,
                      **config.task_env_kwargs.get(given, config.task_env_kwargs.get(task, {}))}
        common: dict[str, Any] = {
            "env_kwargs": env_kwargs, "episodes": config.episodes, "eval_seed": config.eval_seed,
            "evaluator": config.evaluator,
        }
        if config.analytic:
            units.extend(UnitSpec(task, name, None, **common, curve_episodes=config.curve_episodes)
                         for name in analytic_agents_for(task))
        for algo in algos:
            entry = load_zoo_entry(algo, task, zoo_dir=zoo_dir, overrides=overrides)
            for seed in config.seeds:
                tb = None if tb_root is None else str(tb_root / task_slug(task))
                units.append(UnitSpec(
                    task, algo, int(seed), **common, hyperparams=dict(entry.hyperparams),
                    zoo_source=entry.source, curve_points=config.curve_points,
                    curve_episodes=config.curve_episodes, tensorboard=tb,
                ))
    return units


# --------------------------------------------------------------------------- the store
class ResultStore:
    """The results directory: finished units on disk, written atomically."""

    def __init__(self, root: Path) -> None:
        self.root = root

    def load(self, spec: UnitSpec) -> dict[str, Any] | None:
        """The finished result of ``spec`` if its file exists with the same config hash (else ``None``)."""
        path = self.root / spec.unit_path
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
            return None
        if not isinstance(data, dict) or data.get("config_hash") != spec.config_hash:
            return None
        model = data.get("model")
        if model is not None and not (self.root / model).is_file():
            return None
        return data

    def save(self, spec: UnitSpec, outcome: UnitOutcome) -> None:
        """Write the unit's files, then its result (the completion marker), each atomically."""
        for rel, blob in outcome.files.items():
            atomic_write_bytes(self.root / rel, blob)
        result = dict(outcome.result)
        result["finished_at"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        atomic_write_text(self.root / spec.unit_path, json.dumps(result, indent=1) + "\n")


# --------------------------------------------------------------------------- backends
def _worker_init() -> None:
    import torch

    torch.set_num_threads(1)


class _QueueReporter:
    """Picklable reporter for pool workers: puts progress messages on a manager queue."""

    def __init__(self, q: Any) -> None:
        self.q = q

    def __call__(self, key: str, phase: str, done: int, total: int) -> None:
        try:
            self.q.put_nowait((key, phase, done, total))
        except Exception:  # pragma: no cover - progress is best effort
            pass


def _pool_run(spec: UnitSpec, q: Any) -> UnitOutcome:
    return execute_unit(spec, _QueueReporter(q) if q is not None else None)


def _ray_run(spec: UnitSpec) -> UnitOutcome:
    _worker_init()
    return execute_unit(spec)


Done = Callable[[UnitSpec, UnitOutcome | BaseException], None]


def _run_serial(units: Sequence[UnitSpec], done: Done, reporter: UnitReporter | None) -> None:
    for spec in units:
        try:
            outcome = execute_unit(spec, reporter)
        except Exception as exc:
            done(spec, exc)
        else:
            done(spec, outcome)


def _run_pool(units: Sequence[UnitSpec], jobs: int, done: Done, reporter: UnitReporter | None) -> None:
    ctx = mp.get_context("spawn")
    manager = ctx.Manager() if reporter is not None else None
    q = manager.Queue() if manager is not None else None

    def drain() -> None:
        if q is None or reporter is None:
            return
        while True:
            try:
                msg = q.get_nowait()
            except (queue_mod.Empty, EOFError, OSError):
                return
            reporter(*msg)

    pool = cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_worker_init)
    try:
        futures = {pool.submit(_pool_run, spec, q): spec for spec in units}
        pending = set(futures)
        while pending:
            finished, pending = cf.wait(pending, timeout=0.25, return_when=cf.FIRST_COMPLETED)
            drain()
            for fut in finished:
                exc = fut.exception()
                done(futures[fut], exc if exc is not None else fut.result())
        drain()
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    else:
        pool.shutdown(wait=True)
    finally:
        if manager is not None:
            manager.shutdown()


def _run_ray(units: Sequence[UnitSpec], address: str | None, done: Done) -> None:
    try:
        import ray
    except ImportError:  # pragma: no cover - ray is in the dev extra
        raise InvalidArgumentError("ray_address", "the Ray backend needs `pip install ray`") from None
    started = False
    if not ray.is_initialized():
        if address in (None, "", "local"):
            ray.init(include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(_ray_run)
        refs = {remote.remote(spec): spec for spec in units}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                try:
                    outcome = ray.get(ref)
                except Exception as exc:
                    done(refs[ref], exc)
                else:
                    done(refs[ref], outcome)
    finally:
        if started:
            ray.shutdown()


# --------------------------------------------------------------------------- driver
@dataclass
class CompareRun:
    """What :func:`run_compare` returns."""

    config: CompareConfig
    out: Path
    units: list[UnitSpec]
    results: dict[str, dict[str, Any]]
    skipped: list[str]
    failed: dict[str, str]
    summary: Any  # lqr_gym.rl.results.Summary
    wall_time: float


def run_compare(
    config: CompareConfig,
    *,
    progress: bool = True,
    console: Any = None,
    print_table: bool = True,
) -> CompareRun:
    """Run (or resume) a comparison and write its results.

    Parameters
    ----------
    config
        The comparison.
    progress
        Show rich progress bars (training timesteps per unit, evaluation, units done).
    console
        A ``rich.console.Console`` (default: a new one on stderr for bars, stdout for the table).
    print_table
        Print the table(s) when done.

    Returns
    -------
    CompareRun
        Unit results by key (finished now or earlier), the keys skipped because they were already done,
        the units that failed (key → error) and the aggregate summary.

    Raises
    ------
    InvalidArgumentError
        For a bad configuration (before any work starts).
    """
    from rich.console import Console

    from lqr_gym.rl.results import summarize, write_outputs

    start = time.perf_counter()
    tasks, out = validate_config(config)
    units = plan_units(config, tasks, out)
    store = ResultStore(out)
    results: dict[str, dict[str, Any]] = {}
    skipped: list[str] = []
    for spec in units if config.resume else []:
        prev = store.load(spec)
        if prev is not None:
            results[spec.key] = prev
            skipped.append(spec.key)
    todo = [u for u in units if u.key not in results]
    # Longest first (better packing across workers); analytic units are quick.
    todo.sort(key=lambda u: -_cost_estimate(u))
    failed: dict[str, str] = {}
    err_console = Console(stderr=True) if console is None else console
    out_console = console
    if out_console is None:
        out_console = Console()
        if not out_console.is_terminal or out_console.width < 150:
            out_console = Console(width=max(out_console.width, 150))  # the table has 9 columns

    with _Progress(err_console, enabled=progress, n_units=len(units), n_done=len(skipped)) as bars:

        def done(spec: UnitSpec, outcome: UnitOutcome | BaseException) -> None:
            if isinstance(outcome, BaseException):
                failed[spec.key] = f"{type(outcome).__name__}: {outcome}"
                bars.finish(spec.key, failed=True)
                return
            store.save(spec, outcome)
            results[spec.key] = outcome.result
            bars.finish(spec.key)

        reporter = bars.report if progress else None
        if config.ray_address is not None:
            _run_ray(todo, config.ray_address, done)
        elif config.jobs > 1 and len(todo) > 1:
            _run_pool(todo, config.jobs, done, reporter)
        else:
            _run_serial(todo, done, reporter)

    summary = summarize(units, results)
    wall = time.perf_counter() - start
    write_outputs(out, config, summary, units, results, failed=failed, wall_time=wall)
    if print_table:
        from lqr_gym.rl.results import render_tables

        render_tables(summary, out_console)
        if skipped:
            out_console.print(f"resumed: {len(skipped)} finished unit(s) reused from {out}")
        for key, err in failed.items():
            out_console.print(f"[red]failed[/red] {key}: {err}")
        out_console.print(f"results: {out / 'results.json'}, {out / 'results.csv'}, "
                          f"{out / 'learning_curves.png'}")
    return CompareRun(config, out, units, results, skipped, failed, summary, wall)


def _cost_estimate(spec: UnitSpec) -> float:
    if spec.kind != "rl" or spec.hyperparams is None:
        return 0.0
    speed = {"sac": 40.0, "td3": 60.0, "ppo": 800.0, "a2c": 800.0, "ars": 3000.0}.get(spec.agent, 500.0)
    return float(spec.hyperparams["n_timesteps"]) / speed


class _Progress:
    """Rich progress bars: one per running unit (training steps, then evaluation) and one over all units."""

    def __init__(self, console: Any, *, enabled: bool, n_units: int, n_done: int) -> None:
        self.enabled = enabled
        self.console = console
        self.n_units = n_units
        self.n_done = n_done
        self._tasks: dict[str, Any] = {}

    def __enter__(self) -> _Progress:
        if self.enabled:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self.progress = Progress(
                TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                TimeElapsedColumn(), TimeRemainingColumn(), console=self.console, transient=False,
            )
            self.progress.start()
            self.overall = self.progress.add_task("units", total=self.n_units, completed=self.n_done)
        return self

    def __exit__(self, *exc: object) -> None:
        if self.enabled:
            self.progress.stop()

    def report(self, key: str, phase: str, done: int, total: int) -> None:
        """Update the bar of unit ``key``."""
        if not self.enabled:
            return
        label = f"{key} [{phase}]"
        if key not in self._tasks:
            self._tasks[key] = self.progress.add_task(label, total=total)
        task = self._tasks[key]
        self.progress.update(task, description=label, completed=done, total=total)

    def finish(self, key: str, failed: bool = False) -> None:
        """Mark unit ``key`` finished."""
        if not self.enabled:
            return
        if key in self._tasks:
            self.progress.remove_task(self._tasks.pop(key))
        self.progress.advance(self.overall)
        if failed:
            self.progress.console.print(f"[red]unit {key} failed[/red]")


def parse_seeds(text: str | int | Iterable[int]) -> list[int]:
    """``"3"`` → ``[0, 1, 2]``; ``"0,5,7"`` → ``[0, 5, 7]``; an int N → ``range(N)``.

    Raises
    ------
    InvalidArgumentError
        For a count < 1 or an unreadable list.
    """
    if isinstance(text, int):
        n = text
    elif isinstance(text, str):
        parts = [p.strip() for p in text.split(",") if p.strip()]
        try:
            values = [int(p) for p in parts]
        except ValueError:
            raise InvalidArgumentError(
                "seeds", f"expected a count or a comma list of ints, got {text!r}"
            ) from None
        if len(values) == 1 and "," not in text:
            n = values[0]
        else:
            return values
    else:
        return [int(s) for s in text]
    if n < 1:
        raise InvalidArgumentError("seeds", f"the number of seeds must be >= 1, got {n}")
    return list(range(n))
