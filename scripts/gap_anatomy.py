"""Where each trained baseline's exact gap comes from: typical episodes, exits, or errors that last to the end.

The gap table reports one number per (task, algorithm): the mean over seeds of the mean episode excess cost
/ J*. For the deep-RL learners that mean hides *how* they fail, which is what a user needs in order to fix
it. This script re-evaluates every trained model of the table (``results/gap_table/models``) on the table's
own episodes (500 from seed 1,000,003, batched evaluator; the gap it finds is checked against the table's)
and splits each episode by its fate:

* **exit**: the state left the divergence region (``terminated=True``, the exit penalty J*_τ in the cost);
* the others ran to the horizon ``T``; for them it measures *when* the excess was paid, through the
  evaluator's ``step_callback``: the share paid at ``t >= T/2``. An error in the transient (a wrong action
  from a large start) is paid early, a closed loop that rests at the wrong state (an offset, or a false
  equilibrium ``π(x) = −(gravity's torque)`` of a policy too weak near rest) keeps paying to the end, and so
  does a stationary noise-driven error on a stochastic task.

It reports the exits' fraction and share of the total excess, the second half's share, and the *median*
episode's gap (the typical episode, which the mean's tail can dwarf). On the regulation tasks
(``c = gx = gu = gf = 0``, so the optimal action at rest is zero, notes (2.2.11)) it also reports the gap of
the same model with its action at rest subtracted, ``π₀(o) = π(o) − π(o_rest)`` (state coordinates of ``o``
zeroed, ``t/T`` kept): a diagnostic of whether the learner's offset at rest is the problem; ``π₀`` uses the
task's knowledge that ``π*(0) = 0`` and is not a baseline.

It needs the trained models, which ``scripts/reproduce_gap_table.py`` leaves in ``results/gap_table/models``
and which are not committed (35 MB); a unit whose model is not on disk is skipped with a message. Each row
records the unit's ``content_digest``, so a stale row can be told from a current one.

Writes ``results/gap_anatomy.{json,md,png}``; ``--update`` recomputes only the chosen tasks and algorithms and
keeps the other rows of the existing JSON (a fresh checkout holds only the models of the units it retrained).
Usage::

    OMP_NUM_THREADS=1 PYTHONPATH=src .venv/bin/python scripts/gap_anatomy.py [--tasks ...] [--algos ...]
        [--episodes 500] [--update]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import scipy.stats

sys.path.insert(0, str(Path(__file__).resolve().parent))

import lqr_gym  # noqa: F401  (registers the tasks)
from lqr_gym.agents import LQRAgent
from lqr_gym.errors import InvalidArgumentError
from lqr_gym.evaluation import EvaluationResult, StepRecord, evaluate_batched
from lqr_gym.rl.sb3_io import load_sb3_model
from lqr_gym.solvers import stationary_lqr
from reproduce_gap_table import ALGOS, GROUPS, TASK_ENV_KWARGS

ROOT = Path(__file__).resolve().parent.parent
TABLE = ROOT / "results" / "gap_table"
EVAL_SEED = 1_000_003  # the gap table's evaluation episodes
EXACT_TASKS = [(t, s) for group in GROUPS[:-1] for t, s in group]


def is_regulation(problem: Any) -> bool:
    """True when the optimal action at the zero state is zero at every step: no affine or linear terms."""
    return not problem.is_affine


class LastStates:
    """A predictor that passes through to ``model`` and keeps the observation batches it is shown, to read
    each episode's last state (batched evaluator, one batch: sub-env ``j`` is episode ``j``)."""

    def __init__(self, model: Any, n: int) -> None:
        self.model = model
        self.n = n
        self.batches: list[np.ndarray] = []

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[Any, Any]:
        self.batches.append(np.array(observation, dtype=np.float64)[:, : self.n])
        return self.model.predict(observation, state=state, episode_start=episode_start, deterministic=True)

    def last(self, lengths: np.ndarray) -> np.ndarray:
        """``(N,)``: sup norm of each episode's last observed state (the one its last action answered)."""
        obs = np.stack(self.batches)  # (steps, N, n)
        return np.max(np.abs(obs[np.asarray(lengths) - 1, np.arange(len(lengths))]), axis=1)


def gain_at_rest(model: Any, obs_dim: int, n: int, eps: float = 0.01) -> np.ndarray:
    """``(m, n)``: the policy's Jacobian in the state at ``o_rest = 0``, by central differences."""
    cols = []
    for i in range(n):
        e = np.zeros((1, obs_dim))
        e[0, i] = eps
        plus, minus = model.predict(e, deterministic=True)[0], model.predict(-e, deterministic=True)[0]
        cols.append((np.asarray(plus, dtype=np.float64) - np.asarray(minus, dtype=np.float64))[0] / (2 * eps))
    return np.stack(cols, axis=1)


class ZeroAction:
    """The policy that does nothing, ``a = 0``: the reference a learner that has learned nothing scores."""

    def __init__(self, m: int) -> None:
        self.m = m

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        return np.zeros((len(observation), self.m), dtype=np.float32), state


class ZeroOffset:
    """``π₀(o) = π(o) − π(o_rest)``: ``model`` with its action at rest removed (``o_rest``: state zeroed)."""

    def __init__(self, model: Any, n: int) -> None:
        self.model = model
        self.n = n

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        rest = obs.copy()
        rest[..., : self.n] = 0.0
        action, _ = self.model.predict(obs, deterministic=True)
        offset, _ = self.model.predict(rest, deterministic=True)
        return np.asarray(action) - np.asarray(offset), state


def _evaluate(agent: Any, task: str, episodes: int, step_callback: Any = None) -> EvaluationResult:
    return evaluate_batched(agent, f"lqr_gym/{task}", env_kwargs=TASK_ENV_KWARGS.get(task, {}),
                            n_episodes=episodes, seed=EVAL_SEED, step_callback=step_callback)


class LateExcess:
    """A ``step_callback``: each episode's excess cost paid at steps ``t >= start`` (the second half)."""

    def __init__(self, episodes: int, start: int) -> None:
        self.start = start
        self.excess = np.zeros(episodes)

    def __call__(self, rec: StepRecord) -> None:
        if rec.t >= self.start:
            self.excess[rec.episodes] += np.asarray(rec.infos["excess_cost"], dtype=np.float64)[rec.mask]


def start_observations(task: str, episodes: int) -> np.ndarray:
    """``(episodes, obs_dim)``: each evaluation episode's first observation (RL units)."""
    env = gym.make(f"lqr_gym/{task}", **TASK_ENV_KWARGS.get(task, {}))
    starts = np.stack([np.asarray(env.reset(seed=EVAL_SEED + i)[0], dtype=np.float64) for i in range(episodes)])
    env.close()
    return starts


def worst_episodes(excess: np.ndarray) -> np.ndarray:
    """Indices of the worst 5% of the episodes (at least one), by excess cost."""
    return np.argsort(excess)[-max(1, len(excess) // 20):]


def action_projection(model: Any, starts: np.ndarray, K_star: np.ndarray) -> np.ndarray:
    """``(N,)``: each start's first action projected on the optimal stationary action ``K* x₀``,
    ``⟨π(o₀), K*x₀⟩ / ‖K*x₀‖²`` (1 = the optimum's action, < 1 too weak, < 0 the wrong sign)."""
    optimal = starts[:, : K_star.shape[1]] @ K_star.T
    action = np.asarray(model.predict(starts, deterministic=True)[0], dtype=np.float64).reshape(optimal.shape)
    return np.sum(action * optimal, axis=1) / np.maximum(np.sum(optimal * optimal, axis=1), 1e-300)


def anatomy(res: EvaluationResult, late: np.ndarray, j_star: float, sizes: np.ndarray | None = None,
            last: np.ndarray | None = None) -> dict[str, Any]:
    """The split of one evaluation's excess cost by episode fate and time (see the module docstring); with
    ``sizes`` (:func:`start_sizes`) also how the worst episodes' starts compare with all starts, with
    ``last`` (:meth:`LastStates.last`) the median last state of the episodes that stayed in the region."""
    assert res.excess_costs is not None and res.terminated is not None
    excess = res.excess_costs
    exit_ = np.asarray(res.terminated, dtype=bool)
    extra: dict[str, Any] = {}
    if last is not None:
        extra["final_state"] = float(np.median(last[~exit_])) if not exit_.all() else None
    if sizes is not None:
        worst = worst_episodes(excess)
        extra |= {"start_size_spearman": float(scipy.stats.spearmanr(excess, sizes).statistic),
                 "worst5_start_size": float(np.median(sizes[worst])), "start_size": float(np.median(sizes))}
    total = float(excess.sum())
    exit_excess, late_excess = float(excess[exit_].sum()), float(late[~exit_].sum())

    def share(x: float) -> float:
        return x / total if total > 0 else 0.0

    return {"gap": float(excess.mean() / j_star), "median_gap": float(np.median(excess) / j_star),
            "exit_fraction": float(exit_.mean()), "exit_share": share(exit_excess),
            "late_share": share(late_excess), "total_excess": total,
            "exit_excess": exit_excess, "late_excess": late_excess,
            # for the figure: 4 significant digits are plenty (the gaps above are computed at full precision)
            "excess_sorted": [float(f"{x:.4g}") for x in np.sort(excess / j_star)[::-1]], **extra}


def run_task(task: str, n_seeds: int, episodes: int, algos: list[str]) -> list[dict[str, Any]]:
    """Every trained model of ``task`` in the table: one row per (algorithm, seed)."""
    env = gym.make(f"lqr_gym/{task}", **TASK_ENV_KWARGS.get(task, {}))
    u: Any = env.unwrapped
    problem, j_star = u.problem, float(u.optimal_cost)
    regulation = is_regulation(problem)
    late = LateExcess(episodes, problem.horizon // 2)
    m, obs_dim = int(problem.m), int(u.observation_space.shape[0])
    res = _evaluate(ZeroAction(m), task, episodes, late)
    starts = start_observations(task, episodes)
    sizes = np.linalg.norm(starts[:, : problem.n], axis=1)
    rows = [{"task": task, "algo": "zero", "seed": None, "J_star": j_star,
             **anatomy(res, late.excess, j_star, sizes)}]
    optimum = LastStates(LQRAgent.from_env(env), problem.n)
    late = LateExcess(episodes, problem.horizon // 2)
    res = _evaluate(optimum, task, episodes, late)
    rows.append({"task": task, "algo": "lqr", "seed": None, "J_star": j_star,
                 **anatomy(res, late.excess, j_star, sizes, optimum.last(res.lengths))})
    K_star = None
    if regulation and problem.time_invariant:
        try:
            K_star = np.asarray(stationary_lqr(problem).K)
        except InvalidArgumentError:  # not stabilisable from every state: no stationary gain to compare with
            K_star = None
    for algo in algos:
        for seed in range(n_seeds):
            unit = TABLE / "units" / task / algo / f"seed{seed}.json"
            record = json.loads(unit.read_text()) if unit.exists() else {}
            if record.get("status") != "ok" or not record.get("model"):
                continue
            if not (TABLE / record["model"]).exists():
                print(f"{task} {algo} seed {seed}: skipped, {TABLE / record['model']} is not on disk (the models "
                      "are not committed: run on the machine that trained the table)", flush=True)
                continue
            model = load_sb3_model(TABLE / record["model"], env=env, algo=algo)
            late = LateExcess(episodes, problem.horizon // 2)
            rec = LastStates(model, problem.n)
            res = _evaluate(rec, task, episodes, late)
            row: dict[str, Any] = {"task": task, "algo": algo, "seed": seed, "J_star": j_star,
                                   **anatomy(res, late.excess, j_star, sizes, rec.last(res.lengths))}
            table_excess = record.get("excess_costs")
            row["table_gap"] = float(np.mean(table_excess)) / j_star if table_excess else None
            row["unit_digest"] = record.get("content_digest")
            if regulation:
                zero = _evaluate(ZeroOffset(model, problem.n), task, episodes).excess_gap(j_star)
                row["zero_offset_gap"] = None if zero is None else zero.value
                row["action_at_rest"] = float(np.max(np.abs(model.predict(
                    np.zeros((1, obs_dim)), deterministic=True)[0])))
            if K_star is not None:
                K_hat = gain_at_rest(model, obs_dim, problem.n)
                row["gain_at_rest"] = K_hat.tolist()
                # projection on the optimal stationary gain: 1 = its gain, < 0 = the wrong sign
                row["gain_projection"] = float(np.sum(K_hat * K_star) / np.sum(K_star * K_star))
                # the same far from rest: the first action at the starts of this model's worst 5% of episodes
                assert res.excess_costs is not None
                worst = worst_episodes(res.excess_costs)
                row["worst5_action_projection"] = float(np.median(action_projection(model, starts[worst], K_star)))
            rows.append(row)
            print(f"{task} {algo} seed {seed}: gap {_pct(row['gap'])} (median episode {_pct(row['median_gap'])}"
                  f"), exits {row['exit_fraction']:.0%} ({row['exit_share']:.0%} of it), second half "
                  f"{row['late_share']:.0%} of it"
                  + (f", at zero offset {_pct(row['zero_offset_gap'])}" if regulation else ""), flush=True)
    env.close()
    return rows


def _pct(x: float | None) -> str:
    if x is None:
        return "—"
    return f"{100 * x:+.1f}%" if abs(x) < 100 else f"{100 * x:+.1e}%"


def _seeds(rows: list[dict[str, Any]], key: str, fmt: str) -> str:
    vals = [r.get(key) for r in rows]
    return "—" if all(v is None for v in vals) else ", ".join("—" if v is None else fmt.format(v) for v in vals)


def _mean(rows: list[dict[str, Any]], key: str) -> float | None:
    vals = [r[key] for r in rows if r.get(key) is not None]
    return float(np.mean(vals)) if vals else None


def markdown(rows: list[dict[str, Any]], episodes: int) -> str:
    lines = [
        "# Anatomy of the gap: typical episodes, exits, and wrong resting states",
        "",
        f"`scripts/gap_anatomy.py` on the gap table's trained models ({episodes} evaluation episodes from seed "
        f"{EVAL_SEED:,}, the table's; exact gap = episode excess cost / J*). Means over the table's seeds; a "
        "share is of the table's gap (the excess pooled over seeds). "
        "*median episode*: the median episode's gap (the typical episode). *exits*: episodes that left the "
        "divergence region, and their share of the gap. *second half*: the share of the gap paid at steps "
        "t ≥ T/2 by the episodes that ran to the horizon (near 0 for an error in the transient, ~½ for a "
        "closed loop that rests at the wrong state or a stationary noise-driven error). *zero offset*: "
        "the same model with its action at rest subtracted (regulation tasks only; a diagnostic, not a "
        "baseline). *(zero action)*: the policy a = 0, what a learner that learned nothing scores. *worst 5%*: the "
        "median size |x₀| (RL units) of the starts of each seed's worst 5% of episodes, beside that of all starts. "
        "*last state*: per seed, the median sup norm (RL units) of the last state of the episodes that stayed in "
        "the region (the optimum's row: where it ends). *gain at rest*: per seed, the policy's Jacobian at rest "
        "(central differences, step 0.01) projected on the optimal stationary gain K* (DARE), "
        "⟨K̂, K*⟩/‖K*‖²: 1 = K*, < 0 = the wrong sign (time-invariant regulation tasks). *first action at "
        "the worst 5%'s starts*: per seed, the median over the starts of its worst 5% of episodes of the first "
        "action projected on the optimal stationary one, ⟨π(o₀), K*x₀⟩/‖K*x₀‖² (the same tasks): the gain far "
        "from rest, where a saturating actor reads < 1.",
        "",
        "| task | algorithm | gap (table) | median episode | exits (share of gap) | second half's share of gap "
        "| worst 5%'s median \\|x₀\\| (all: median) | last state, median (seeds) | gain at rest (seeds) "
        "| first action at the worst 5%'s starts (seeds) | gap at zero offset |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for task in dict.fromkeys(r["task"] for r in rows):
        for algo in [*ALGOS, "zero", "lqr"]:
            rs = [r for r in rows if r["task"] == task and r["algo"] == algo]
            if not rs:
                continue
            # shares of the table's gap (the seeds' mean): pooled over seeds, which all have the same episodes
            total = sum(r["total_excess"] for r in rs)
            ef = _mean(rs, "exit_fraction")
            es, ls = (sum(r[k] for r in rs) / total if total > 0 else 0.0 for k in ("exit_excess", "late_excess"))
            name = {"zero": "(zero action)", "lqr": "(optimum)"}.get(algo, f"{algo.upper()} ×{len(rs)}")
            lines.append(f"| {task} | {name} | {_pct(_mean(rs, 'gap'))} | "
                         f"{_pct(_mean(rs, 'median_gap'))} | {ef:.1%} ({es:.0%}) | {ls:.0%} | "
                         f"{_mean(rs, 'worst5_start_size'):.2f} ({_mean(rs, 'start_size'):.2f}) | "
                         f"{_seeds(rs, 'final_state', '{:.2g}')} | {_seeds(rs, 'gain_projection', '{:+.2f}')} | "
                         f"{_seeds(rs, 'worst5_action_projection', '{:+.2f}')} | "
                         f"{_pct(_mean(rs, 'zero_offset_gap'))} |")
    return "\n".join(lines) + "\n"


def plot(rows: list[dict[str, Any]], tasks: list[str], path: Path) -> None:
    """Per task: every model's episode gaps sorted from worst to best (log scale), one colour per algorithm."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(tasks), figsize=(6 * len(tasks), 4.4), squeeze=False)
    colours = plt.get_cmap("tab10")
    for ax, task in zip(axes[0], tasks, strict=True):
        for i, algo in enumerate(ALGOS):
            rs = [r for r in rows if r["task"] == task and r["algo"] == algo]
            for k, r in enumerate(rs):
                y = np.maximum(np.asarray(r["excess_sorted"]), 1e-5)
                x = (np.arange(y.size) + 0.5) / y.size
                ax.plot(x, y, color=colours(i), lw=1.0, alpha=0.8, label=algo.upper() if k == 0 else None)
        for r in (r for r in rows if r["task"] == task and r["algo"] == "zero"):
            y = np.maximum(np.asarray(r["excess_sorted"]), 1e-5)
            ax.plot((np.arange(y.size) + 0.5) / y.size, y, color="black", lw=1.2, ls="-.", label="zero action")
        ax.axhline(0.05, color="grey", ls=":", lw=1, label="5% of J*")
        ax.axhline(0.20, color="grey", ls="--", lw=1, label="20% of J*")
        ax.set_yscale("log")
        ax.set_xlabel("fraction of episodes (worst first)")
        ax.set_ylabel("episode excess cost / J*")
        ax.set_title(f"{task}: each seed's episodes, worst first")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def updated_rows(previous: dict[str, Any], new: list[dict[str, Any]], episodes: int) -> list[dict[str, Any]]:
    """``previous`` (an earlier run's JSON) with every row of ``new`` put in place of the row of its (task,
    algorithm, seed), in the table's task order. A unit whose model was not on disk keeps its old row (which the
    row's ``unit_digest`` then tells is stale).

    Raises
    ------
    InvalidArgumentError
        Naming ``episodes``, when ``previous`` was computed on another number of episodes (its rows would not
        be comparable with the new ones).
    """
    if previous.get("episodes") != episodes:
        raise InvalidArgumentError("episodes", f"{episodes} differs from the {previous.get('episodes')} of the "
                                               "rows being updated")
    replaced = {(r["task"], r["algo"], r["seed"]) for r in new}
    kept = [r for r in previous["rows"] if (r["task"], r["algo"], r["seed"]) not in replaced]
    order = {task: i for i, (task, _) in enumerate(EXACT_TASKS)}
    return sorted([*kept, *new], key=lambda r: order[r["task"]])  # stable: within a task, kept rows first


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tasks", nargs="*", default=None, help="default: every exact task of the table")
    parser.add_argument("--algos", nargs="*", default=ALGOS, choices=ALGOS)
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--plot-tasks", nargs="*", default=["LinearPendulum-v0", "Laplacian-v0"])
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "gap_anatomy")
    parser.add_argument("--update", action="store_true",
                        help="replace only the chosen tasks' rows of the chosen algorithms (and their zero-action "
                             "and optimum rows) in the existing <out>.json, keeping every other row: for a "
                             "checkout that holds only the retrained units' models")
    args = parser.parse_args(argv)
    chosen = [(t, s) for t, s in EXACT_TASKS if args.tasks is None or t in args.tasks]
    rows = [row for task, n_seeds in chosen for row in run_task(task, n_seeds, args.episodes, args.algos)]
    if args.update:
        rows = updated_rows(json.loads(args.out.with_suffix(".json").read_text()), rows, args.episodes)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(
        {"episodes": args.episodes, "eval_seed": EVAL_SEED, "rows": rows}) + "\n")
    md = markdown(rows, args.episodes)
    args.out.with_suffix(".md").write_text(md)
    plot_tasks = [t for t in args.plot_tasks if any(r["task"] == t for r in rows)]
    if plot_tasks:
        plot(rows, plot_tasks, args.out.with_suffix(".png"))
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
