"""Paired recipe checks: the same seeds trained with two arms of one recipe, and the pre-stated adoption rule.

A check runs ``scripts/check_recipe.py`` for each (task, seed) with arm ``False`` (the zoo entry as it is) and
arm ``True`` (one change), one JSON line per run. :func:`read_pairs` groups the lines by task, seed and arm,
:func:`summarise` computes per task the paired gaps and over all pairs the mean of log(gap True / gap False)
with a 95% t-interval, the sign test and the rule "mean log ratio below 0", and :func:`markdown` writes the
table. Used by ``scripts/ars_common_starts.py`` (session 12) and ``scripts/bias_free_check.py`` (session 13).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]

#: check_recipe.py rounds gaps to 4 decimals; a gap printed as 0 is taken as half that resolution in the ratio.
RESOLUTION = 1e-4

Pairs = dict[str, dict[int, dict[bool, float]]]
Line = dict[str, Any]


def check_recipe(algo: str, task: str, env_kwargs: dict[str, Any], seed: int, hp: dict[str, Any]) -> Line:
    """One ``scripts/check_recipe.py`` run (one torch thread, 4 checkpoints, 100 scoring episodes) of the recipe
    ``hp`` on ``task`` with ``env_kwargs``: its JSON line, parsed, with the raw text under ``"_text"``."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT / "src")}
    cmd = [sys.executable, str(ROOT / "scripts/check_recipe.py"), "--algo", algo, "--env", task,
           "--seeds", str(seed), "--points", "4", "--eval-episodes", "100", "--hp", json.dumps(hp)]
    if env_kwargs:
        cmd += ["--env-kwargs", json.dumps(env_kwargs)]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True).stdout
    return {**json.loads(out), "_text": out}


def final_gap(line: Line) -> float:
    """The run's final exact gap (``check_recipe.py``'s ``final_gap``)."""
    return float(line["final_gap"])


def read_pairs(*paths: Path, arm: Callable[[Line], bool | None],
               value: Callable[[Line], float | None] = final_gap) -> Pairs:
    """task → seed → {arm: gap}; lines whose ``arm`` or ``value`` is ``None`` are skipped, and a repeated
    (task, seed, arm) keeps the last line read."""
    out: Pairs = defaultdict(lambda: defaultdict(dict))
    for path in paths:
        for text in path.read_text().splitlines():
            if not text.strip():
                continue
            line = json.loads(text)
            side, gap = arm(line), value(line)
            if side is None or gap is None:
                continue
            out[line["env"].removeprefix("lqr_gym/")][int(line["seed"])][side] = float(gap)
    return out


def summarise(pairs: Pairs, *, ci_upper_below: float | None = None,
              min_pairs_better: int | None = None, by_mean: bool = False) -> dict[str, Any]:
    """Per task and overall: the paired gaps, their means and the mean log ratio with a 95% t-interval.

    The rule is "mean log ratio below 0"; with ``ci_upper_below`` also "the interval's upper end below it" (a
    worse tail on some pairs is not bought for a better mean), and with ``min_pairs_better`` also "lower in at
    least that many pairs". With ``by_mean`` it is instead "the mean over all pairs with the change below the
    mean without" (the arithmetic means of the paired values; the study-adoption rules on fresh seeds)."""
    tasks: list[dict[str, Any]] = []
    all_logs: list[float] = []
    for task, seeds in pairs.items():
        done = {s: arms for s, arms in sorted(seeds.items()) if True in arms and False in arms}
        if not done:
            continue
        logs = [math.log(max(arms[True], RESOLUTION / 2) / max(arms[False], RESOLUTION / 2))
                for arms in done.values()]
        all_logs += logs
        tasks.append({
            "task": task, "seeds": list(done),
            "with": [done[s][True] for s in done], "without": [done[s][False] for s in done],
            "mean_with": float(np.mean([done[s][True] for s in done])),
            "mean_without": float(np.mean([done[s][False] for s in done])),
            "mean_log_ratio": float(np.mean(logs)),
        })
    n = len(all_logs)
    mean = float(np.mean(all_logs)) if n else math.nan
    half = float(stats.t.ppf(0.975, n - 1) * np.std(all_logs, ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    better = sum(x < 0 for x in all_logs)
    sign_p = float(stats.binomtest(better, n).pvalue) if n else math.nan
    met = bool(n and mean < 0)
    rule = "mean below 0"
    if by_mean:
        with_, without = ([v for t in tasks for v in t[arm]] for arm in ("with", "without"))
        met = bool(n and np.mean(with_) < np.mean(without))
        rule = "mean with the change below the mean without, over all pairs"
    if ci_upper_below is not None:
        met = met and bool(n > 1 and mean + half < ci_upper_below)
        rule += f" and its 95% interval's upper end below {ci_upper_below:+g}"
    if min_pairs_better is not None:
        met = met and better >= min_pairs_better
        rule += f" and lower in at least {min_pairs_better} of the {n} pairs"
    return {"tasks": tasks, "n_pairs": n, "mean_log_ratio": mean, "ci95": [mean - half, mean + half],
            "geometric_mean_ratio": math.exp(mean) if n else math.nan,
            "median_ratio": float(math.exp(np.median(all_logs))) if n else math.nan,
            "pairs_better": better, "sign_test_p": sign_p, "rule": rule, "rule_met": met}


def _ratio(r: float) -> str:
    """A ratio to two decimals, or to two significant digits below 0.01 (a 1,000-fold drop is not "0.00")."""
    return f"{r:.2g}" if 0 < r < 0.01 else f"{r:.2f}"


def _percent(value: float) -> str:
    return f"{value:+.2%}"


def markdown(summary: dict[str, Any], *, change: str, script: str, gap_note: str, quantity: str = "exact gap",
             as_text: Callable[[float], str] = _percent) -> str:
    """The summary as a markdown table and paragraph (``change`` names arm ``True``; ``quantity`` names the
    paired value, printed by ``as_text``)."""
    rows = [f"| task | seeds | {quantity} without (per seed) | with {change} | mean without → with | ratio |",
            "|---|---|---|---|---:|---:|"]
    for t in summary["tasks"]:
        fmt = ", ".join
        rows.append(
            f"| {t['task']} | {fmt(map(str, t['seeds']))} | {fmt(as_text(g) for g in t['without'])} | "
            f"{fmt(as_text(g) for g in t['with'])} | {as_text(t['mean_without'])} → {as_text(t['mean_with'])} | "
            f"×{_ratio(math.exp(t['mean_log_ratio']))} |"
        )
    lo, hi = summary["ci95"]
    rows += ["", f"Over all {summary['n_pairs']} pairs: mean log({quantity} with / without) = "
             f"{summary['mean_log_ratio']:.3f} [95% CI {lo:.3f}, {hi:.3f}], i.e. the {quantity} × "
             f"{_ratio(summary['geometric_mean_ratio'])} (geometric mean; median ×{_ratio(summary['median_ratio'])}); "
             f"lower with {change} in {summary['pairs_better']} of {summary['n_pairs']} pairs (two-sided sign "
             f"test p = {summary['sign_test_p']:.2g}). Rule ({summary.get('rule', 'mean below 0')}): "
             f"{'met' if summary['rule_met'] else 'not met'}. A gap printed as 0 (check_recipe.py rounds to 1e-4) "
             f"enters the ratio as {RESOLUTION / 2:g}.",
             "", f"{gap_note} Generated by `{script}`."]
    return "\n".join(rows) + "\n"


def write(summary: dict[str, Any], text: str, out: Path) -> None:
    """``out``.json (the summary) and ``out``.md (``text``), and ``text`` on stdout."""
    out.with_suffix(".json").write_text(json.dumps(summary, indent=2) + "\n")
    out.with_suffix(".md").write_text(text)
    print(text, end="")
