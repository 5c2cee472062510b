"""Summarise the paired check of ARS with and without common random numbers (``CommonStarts``).

Reads ``results/tune/check_ars_crn_pairs.jsonl``, ``check_ars_smooth_crn.jsonl`` and the earlier runs they pair with
(``scripts/check_recipe.py --algo ars [--common-starts]``, one line per (task, seed, arm), each task's zoo entry
as it was before the check) and writes
``results/ars_common_starts.{md,json}``: per task the exact gap of each seed with and without, and the mean of
log(gap with / gap without) over all pairs, which is the adoption rule written before the runs
(``results/tune/README.md``, Session 12).

Usage::

    .venv/bin/python scripts/ars_common_starts.py [--pairs FILE] [--out results/ars_common_starts]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from paired_check import RESOLUTION, Line, Pairs, markdown, write
from paired_check import read_pairs as _read_pairs
from paired_check import summarise as summarise

ROOT = Path(__file__).resolve().parents[1]
__all__ = ["RESOLUTION", "read_pairs", "summarise"]


def _common_starts(line: Line) -> bool:
    return bool(line.get("common_starts", False))


def read_pairs(*paths: Path) -> Pairs:
    """task → seed → {common_starts: final exact gap}; a repeated (task, seed, arm) keeps the last line."""
    return _read_pairs(*paths, arm=_common_starts)


def _markdown(summary: dict[str, Any]) -> str:
    return markdown(summary, change="CommonStarts", script="scripts/ars_common_starts.py",
                    gap_note="Exact gap = mean episode sum of `info[\"excess_cost\"]` / J* over 100 episodes of the "
                             "final policy (`scripts/check_recipe.py`).")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pairs", type=Path, nargs="+",
                    default=[ROOT / f"results/tune/{name}.jsonl" for name in (
                        "check_ars_multigain_old1e6", "check_ars_smooth_trial22_fresh_seeds", "check_ars_smooth_crn",
                        "check_ars_crn_pairs")],
                    help="JSONL files, read in order (a later line replaces an earlier one of the same task, seed "
                         "and arm). The default adds session 7's runs of the Laplacian-v0 / RandomLQR-v0 entry "
                         "without CommonStarts on seeds 100 and 101 (check_recipe.py is deterministic on a machine: "
                         "its RandomLQR-v0 lines are reproduced exactly by this session's), and SmoothPendulum-v0's "
                         "entry on fresh seeds 103-105 without (session 11) and with (this session)")
    ap.add_argument("--out", type=Path, default=ROOT / "results/ars_common_starts")
    args = ap.parse_args()
    summary = summarise(read_pairs(*args.pairs))
    write(summary, _markdown(summary), args.out)


if __name__ == "__main__":
    main()
