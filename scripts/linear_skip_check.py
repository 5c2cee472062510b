"""The paired check of PPO's linear-skip actor (``LinearSkipMlpPolicy``) against its exact-task entry as it is.

Arm ``False`` is PPO's exact-task zoo entry (SB3's ``MlpPolicy``, KeepBest), arm ``True`` the same entry with
``policy: LinearSkipMlpPolicy`` (``lqr_gym.rl.policies``: the Gaussian mean ``W_h f(o) + c W_o o + b``). Each run
is ``scripts/check_recipe.py``'s (10⁵ steps, 100 scoring episodes, the kept checkpoint's exact gap). The pairs
and the adoption rule were written before the runs (``results/tune/README.md``, Session 19): the ten exact tasks
other than LinearPendulum-v0 on seeds 100–102, whose ``False`` arm is ``results/tune/check_ppo_keepbest.jsonl``,
and LinearPendulum-v0 on the fresh seeds 103–105 (``check_ppo_default_fresh_seeds.jsonl``), since its seeds
100–102 chose ``c``. LinearQuadratic-v0 (``units='rl'``) is LinearPendulum-v0's system and is left out.

``--run`` trains the missing ``True`` runs (``--jobs`` at a time; resumable: a finished (task, seed) is skipped)
into ``results/tune/check_ppo_linear_skip.jsonl``; the summary is written to ``results/linear_skip_ppo.{md,json}``.

Usage::

    .venv/bin/python scripts/linear_skip_check.py [--run] [--jobs 2]
"""

from __future__ import annotations

import argparse
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from keep_best_check import exact_tasks
from paired_check import Line, Pairs, check_recipe, markdown, read_pairs, summarise, write

ROOT = Path(__file__).resolve().parents[1]
TUNE = ROOT / "results/tune"
SKIP = "LinearSkipMlpPolicy"
OUT = TUNE / "check_ppo_linear_skip.jsonl"
#: The control arm's runs (the entry as it is).
WITHOUT = (TUNE / "check_ppo_keepbest.jsonl", TUNE / "check_ppo_default_fresh_seeds.jsonl")
#: The task whose tuning seeds chose the scale, and its fresh seeds.
SELECTION_TASK, FRESH_SEEDS = "LinearPendulum-v0", (103, 104, 105)
TUNING_SEEDS = (100, 101, 102)
#: LinearPendulum-v0's system (the same runs), not a pair of its own.
SAME_SYSTEM = "LinearQuadratic-v0"
#: The rule's bound on the 95% interval's upper end of the mean log ratio.
CI_UPPER_BELOW = 0.2


def plan() -> list[tuple[str, dict[str, Any], int]]:
    """The rule's (task, env kwargs, seed) pairs, in the gap table's task order."""
    return [(task, kwargs, seed) for task, kwargs in exact_tasks() if task != SAME_SYSTEM
            for seed in (FRESH_SEEDS if task == SELECTION_TASK else TUNING_SEEDS)]


def with_skip(task: str) -> dict[str, Any]:
    """PPO's zoo entry for ``task`` (as ``check_recipe --hp`` takes it) with the linear-skip actor."""
    import lqr_gym  # noqa: F401
    from lqr_gym.rl.zoo import load_zoo_entry

    hp = dict(load_zoo_entry("ppo", f"lqr_gym/{task}").hyperparams)
    if hp.get("policy") != "MlpPolicy":
        raise SystemExit(f"{task}: PPO's entry is not SB3's MlpPolicy ({hp.get('policy')}); the check is stale")
    return {**hp, "policy": SKIP}


def arm(line: Line) -> bool | None:
    """``True`` for the linear-skip actor, ``False`` for the entry's MlpPolicy with KeepBest, else skipped."""
    if not line["hp"].get("callback"):
        return None
    policy = line["hp"].get("policy", "MlpPolicy")
    return True if policy == SKIP else False if policy == "MlpPolicy" else None


def pairs() -> Pairs:
    """The rule's pairs only (other seeds in the control files are left out)."""
    wanted = {(task, seed) for task, _, seed in plan()}
    found = read_pairs(*WITHOUT, *([OUT] if OUT.exists() else []), arm=arm)
    return {task: {seed: arms for seed, arms in seeds.items() if (task, seed) in wanted}
            for task, seeds in found.items() if task != SAME_SYSTEM}


def run(jobs: int) -> None:
    done = pairs()
    todo = [(t, k, s) for t, k, s in plan() if True not in done.get(t, {}).get(s, {})]
    lock = threading.Lock()
    print(f"{len(todo)} run(s) to train, {jobs} at a time", flush=True)

    def one(task: str, kwargs: dict[str, Any], seed: int) -> None:
        line = check_recipe("ppo", task, kwargs, seed, with_skip(task))
        with lock, OUT.open("a") as fh:
            fh.write(line["_text"])
        print(f"{task} seed {seed}: kept checkpoint {line['final_gap']:.4g} (at {line['selected_timesteps']:,} "
              f"steps), last iterate {line['last_iterate_gap']:.4g}", flush=True)

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        for future in [pool.submit(one, *item) for item in todo]:
            future.result()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", action="store_true", help="train the missing linear-skip runs first")
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time (one torch thread each)")
    args = ap.parse_args()
    if args.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {args.jobs}")
    if args.run:
        run(args.jobs)
    summary = summarise(pairs(), ci_upper_below=CI_UPPER_BELOW)
    text = markdown(summary, change=SKIP, script="scripts/linear_skip_check.py",
                    gap_note="PPO, each exact task's zoo entry (SB3's `MlpPolicy`, KeepBest, 10⁵ steps; without) and "
                             f"the same entry with `policy: {SKIP}` (`lqr_gym.rl.policies`, c = 1; with); seeds "
                             "100–102, LinearPendulum-v0 on 103–105; LinearQuadratic-v0 (LinearPendulum-v0's "
                             "system) left out; the gap table's env kwargs. Exact gap = mean episode sum of "
                             "`info[\"excess_cost\"]` / J* over 100 episodes of the kept checkpoint "
                             "(`scripts/check_recipe.py`). Rule (results/tune/README.md, Session 19): mean log "
                             "ratio below 0 and its 95% interval's upper end below +0.2.")
    write(summary, text, ROOT / "results/linear_skip_ppo")


if __name__ == "__main__":
    main()
