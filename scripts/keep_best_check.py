"""The paired check of ``KeepBest`` (the best checkpoint on held-out episodes) against the last iterate.

For each task and seed, ``scripts/check_recipe.py`` trains the task's zoo entry with ``callback: KeepBest(eval_freq
= budget / 10, n_eval_episodes)`` added. Selection only reads the policy, so one run trains the same iterates as
the entry without it, and check_recipe reports both arms: ``last_iterate_gap`` (without) and ``final_gap`` (with,
the kept checkpoint), each on the same 100 scoring episodes. ``--run`` appends the missing (task, seed) runs to
``results/tune/check_<algo>_keepbest.jsonl`` (resumable: finished pairs are skipped); the summary is written to
``results/keep_best_<algo>.{md,json}``: per task the gap of each seed with either arm, and the mean over all pairs
of log(gap kept / gap last), the adoption rule written before the runs (``results/tune/README.md``, Session 16).

Usage::

    .venv/bin/python scripts/keep_best_check.py --algo td3 [--run] [--tasks LinearPendulum-v0 ...]
        [--seeds 100 101 102] [--episodes 20]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from paired_check import Pairs, check_recipe, markdown, summarise, write

ROOT = Path(__file__).resolve().parents[1]
TUNE = ROOT / "results/tune"
KEEP_BEST = "lqr_gym.rl.training.KeepBest"


def exact_tasks() -> list[tuple[str, dict[str, Any]]]:
    """The gap table's exact tasks, in its order, with its env kwargs."""
    from lqr_gym.rl.tasks import has_exact_optimum
    from reproduce_gap_table import GROUPS, TASK_ENV_KWARGS

    return [(t, TASK_ENV_KWARGS.get(t, {})) for group in GROUPS for t, _ in group
            if has_exact_optimum(f"lqr_gym/{t}")]


def with_keep_best(algo: str, task: str, episodes: int) -> dict[str, Any]:
    """The task's zoo entry (as ``check_recipe --hp`` takes it) with KeepBest every tenth of its budget."""
    import lqr_gym  # noqa: F401
    from lqr_gym.rl.zoo import load_zoo_entry

    hp = dict(load_zoo_entry(algo, f"lqr_gym/{task}").hyperparams)
    hp["callback"] = [{KEEP_BEST: {"eval_freq": max(int(hp["n_timesteps"]) // 10, 1), "n_eval_episodes": episodes}}]
    return hp


def read_pairs(path: Path, value: Callable[[float], float] = float) -> Pairs:
    """task → seed → {True: ``value`` of the kept checkpoint's gap, False: of the last iterate's}, both from each
    line of a ``scripts/check_recipe.py`` run with KeepBest; the last line wins."""
    out: Pairs = defaultdict(lambda: defaultdict(dict))
    if path.exists():
        for text in path.read_text().splitlines():
            if text.strip():
                line = json.loads(text)
                arms = out[line["env"].removeprefix("lqr_gym/")][int(line["seed"])]
                arms[True], arms[False] = value(line["final_gap"]), value(line["last_iterate_gap"])
    return out


def run(algo: str, tasks: list[tuple[str, dict[str, Any]]], seeds: list[int], episodes: int, path: Path) -> None:
    done = read_pairs(path)
    for task, kwargs in tasks:
        for seed in seeds:
            if seed in done.get(task, {}):
                continue
            line = check_recipe(algo, task, kwargs, seed, with_keep_best(algo, task, episodes))
            with path.open("a") as fh:
                fh.write(line["_text"])
            print(f"{task} seed {seed}: last iterate {line['last_iterate_gap']:.4g}, kept checkpoint "
                  f"{line['final_gap']:.4g} (at {line['selected_timesteps']:,} steps)", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--algo", required=True, choices=["ppo", "a2c", "sac", "td3", "ars"])
    ap.add_argument("--run", action="store_true", help="train the missing (task, seed) runs first")
    ap.add_argument("--tasks", nargs="+", default=None, help="default: every exact task of the gap table")
    ap.add_argument("--seeds", nargs="+", type=int, default=[100, 101, 102])
    ap.add_argument("--episodes", type=int, default=20, help="selection episodes per score")
    args = ap.parse_args()
    tasks = exact_tasks()
    if args.tasks:
        unknown = sorted(set(args.tasks) - {t for t, _ in tasks})
        if unknown:
            ap.error(f"not exact tasks of the gap table: {', '.join(unknown)}")
        tasks = [(t, k) for t, k in tasks if t in args.tasks]
    path = TUNE / f"check_{args.algo}_keepbest.jsonl"
    if args.run:
        run(args.algo, tasks, args.seeds, args.episodes, path)
    summary = summarise(read_pairs(path))
    text = markdown(summary, change="KeepBest", script="scripts/keep_best_check.py",
                    gap_note=f"{args.algo.upper()}, each exact task's zoo entry; without = its last iterate, with = "
                             f"the checkpoint KeepBest kept (`callback: KeepBest(eval_freq = budget / 10, "
                             f"n_eval_episodes = {args.episodes})`, selection episodes of their own seed), from the "
                             "same run; tuning seeds 100–102, the gap table's env kwargs. Exact gap = mean episode "
                             "sum of `info[\"excess_cost\"]` / J* over 100 episodes (`scripts/check_recipe.py`).")
    write(summary, text, ROOT / f"results/keep_best_{args.algo}")


if __name__ == "__main__":
    main()
