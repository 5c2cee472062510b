"""Compare a clean (partial) rerun of the gap table with the committed table: time and reproducibility.

The committed table (``results/gap_table``) was trained in resumable pieces across sessions, most of them beside
other jobs, so its recorded unit times overstate a clean rerun. This reads the units a rerun into another
``--out`` directory finished (``scripts/reproduce_gap_table.py --out results/gap_table_timing --jobs 2``, with
nothing else running) and, for every unit both directories hold:

* whether the rerun reproduced the committed result (the mean episode cost: bit for bit, or to a relative
  10⁻¹²);
* the training + evaluation time each recorded, summed per algorithm, and their ratio.

It then projects the full table's clean time: the rerun's own unit times, plus the committed units it has not
reached, each scaled by its algorithm's ratio (the overall ratio where an algorithm has no rerun unit yet).
Wall time with ``--jobs 2`` is taken as half the summed unit time, as ``gap_table.md`` does; the rerun's
actual wall time so far is printed beside it: the time at least one of its units was running (the union of the
units' spans, :func:`busy_seconds`), which leaves out the pauses of a rerun resumed in pieces; when those differ by
more than a minute, the span from its first unit's start to its last one's end is printed too.

Usage::

    .venv/bin/python scripts/timing_rerun.py [--table results/gap_table] [--rerun results/gap_table_timing]
        [--out <rerun>/timing] [--baseline <a clean rerun on another machine>]
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def read_units(directory: Path) -> dict[str, dict[str, Any]]:
    """``task/agent/seedN`` → the unit's result, for every unit JSON under ``directory/units``."""
    out = {}
    for path in sorted((directory / "units").glob("*/*/*.json")):
        out["/".join(path.with_suffix("").parts[-3:])] = json.loads(path.read_text())
    return out


def unit_time(result: dict[str, Any]) -> float:
    return float(result.get("train_wall_time_s") or 0.0) + float(result.get("eval_wall_time_s") or 0.0)


def busy_seconds(spans: list[tuple[datetime.datetime, datetime.datetime]]) -> float:
    """The length of the union of the ``(start, end)`` spans: the time at least one unit was running. Unlike
    the first start to the last end, it leaves out pauses between the resumed pieces of a rerun."""
    total, reach = 0.0, None
    for begin, end in sorted(spans):
        if reach is None or begin > reach:
            total += (end - begin).total_seconds()
            reach = end
        elif end > reach:
            total += (end - reach).total_seconds()
            reach = end
    return total


def same_config(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two results of one key are the same work: equal ``config_hash`` (what determines a unit's numbers;
    :class:`lqr_gym.rl.units.UnitSpec`), or either has none."""
    return a.get("config_hash") is None or b.get("config_hash") is None or a["config_hash"] == b["config_hash"]


def summarise(table: dict[str, dict[str, Any]], rerun: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Compare the units both hold with the same configuration (a unit whose configuration changed between the
    two is a different piece of work: listed, not compared) and project the table's full time at the rerun's
    speed: the compared units' rerun times plus every other table unit's recorded time over its algorithm's
    ratio."""
    both = sorted(set(table) & set(rerun))
    common = [key for key in both if same_config(table[key], rerun[key])]
    by_algo: dict[str, list[float]] = defaultdict(lambda: [0.0, 0.0, 0.0])  # recorded, rerun, units
    identical = [key for key in common if table[key].get("mean_cost") == rerun[key].get("mean_cost")]
    close = [key for key in common if key not in identical
             and math.isclose(float(table[key]["mean_cost"]), float(rerun[key]["mean_cost"]), rel_tol=1e-12)]
    for key in common:
        algo = str(table[key]["agent"])
        by_algo[algo][0] += unit_time(table[key])
        by_algo[algo][1] += unit_time(rerun[key])
        by_algo[algo][2] += 1
    recorded = sum(v[0] for v in by_algo.values())
    measured = sum(v[1] for v in by_algo.values())
    overall = recorded / measured if measured else float("nan")
    ratios = {a: v[0] / v[1] for a, v in by_algo.items() if v[1] > 0}
    remaining = [key for key in table if key not in common]
    projected_rest = sum(unit_time(table[k]) / ratios.get(str(table[k]["agent"]), overall) for k in remaining)
    projected = sum(unit_time(rerun[k]) for k in common) + projected_rest
    spans = [(finished - datetime.timedelta(seconds=unit_time(r)), finished) for r in rerun.values()
             if r.get("finished_at")
             for finished in [datetime.datetime.fromisoformat(str(r["finished_at"]).replace("Z", "+00:00"))]]
    return {
        "units_compared": len(common),
        "config_changed": [k for k in both if k not in common],
        "identical_mean_cost": len(identical),
        "within_1e-12": close,
        "different": [k for k in common if k not in identical and k not in close],
        "largest_relative_difference": max((abs(float(rerun[k]["mean_cost"]) / float(table[k]["mean_cost"]) - 1.0)
                                            for k in common), default=0.0),
        "per_algorithm": {a: {"units": int(v[2]), "recorded_s": v[0], "rerun_s": v[1],
                              "ratio": v[0] / v[1] if v[1] else None} for a, v in sorted(by_algo.items())},
        "recorded_s": recorded, "rerun_s": measured, "ratio": overall,
        "units_remaining": len(remaining),
        "table_total_s": sum(unit_time(r) for r in table.values()),
        "projected_total_s": projected,
        "rerun_wall_s": busy_seconds(spans) if spans else None,
        "rerun_span_s": (max(e for _, e in spans) - min(b for b, _ in spans)).total_seconds() if spans else None,
    }


def platform(result: dict[str, Any]) -> str | None:
    """The OS and kernel a unit was trained on (its ``environment`` block; ``None`` where not recorded)."""
    environment = result.get("environment")
    return str(environment["platform"]) if isinstance(environment, dict) and environment.get("platform") else None


def machine_projection(table: dict[str, dict[str, Any]], baseline: dict[str, dict[str, Any]],
                       probe: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The table's full time on two machines, from a clean ``baseline`` rerun on one and a partial ``probe`` rerun
    on the other.

    Each algorithm's slowdown is its probe units' time over the same units' baseline time (same configuration).
    Every unit of ``table`` is then timed on the probe's machine by the first that applies: its probe time; its
    baseline time × its algorithm's slowdown; its recorded time, as it is if it was recorded on the probe's
    machine (the same ``environment.platform`` as the probe's units) and × the slowdown otherwise (a unit whose
    configuration changed after the baseline ran). On the baseline's machine: its baseline time, else its
    recorded time (÷ the slowdown if recorded on the probe's machine).
    """
    platforms = {platform(r) for r in probe.values()} - {None}
    per_algorithm = summarise(baseline, probe)["per_algorithm"]  # "recorded" = baseline, "rerun" = probe
    slowdown = {a: v["rerun_s"] / v["recorded_s"] for a, v in per_algorithm.items() if v["recorded_s"] > 0}
    here = there = 0.0
    sources: dict[str, int] = defaultdict(int)
    for key, result in table.items():
        factor = slowdown.get(str(result["agent"]), 1.0)
        in_base = key in baseline and same_config(result, baseline[key])
        if key in probe and same_config(result, probe[key]):
            here += unit_time(probe[key])
            sources["probe"] += 1
        elif in_base:
            here += unit_time(baseline[key]) * factor
            sources["baseline × slowdown"] += 1
        elif platform(result) in platforms:
            here += unit_time(result)
            sources["recorded on the probe's machine"] += 1
        else:
            here += unit_time(result) * factor
            sources["recorded × slowdown"] += 1
        if in_base:
            there += unit_time(baseline[key])
        else:
            there += unit_time(result) / factor if platform(result) in platforms else unit_time(result)
    return {"slowdown": dict(sorted(slowdown.items())), "probe_machine_s": here, "baseline_machine_s": there,
            "units_by_source": dict(sources)}


def machine_markdown(m: dict[str, Any], baseline_dir: str, probe_dir: str) -> str:
    slow = ", ".join(f"{a.upper()} ×{v:.2f}" for a, v in m["slowdown"].items())
    how = ", ".join(f"{n} from {src}" for src, n in m["units_by_source"].items())
    return (f"\nTwo machines (`--baseline {baseline_dir}`, the clean rerun of one; `{probe_dir}`, a probe on the "
            f"other): the probe's units take {slow} their baseline time. The full table: ≈ "
            f"{m['probe_machine_s'] / 120:.0f} min of wall time with `--jobs 2` on the probe's machine "
            f"({m['probe_machine_s'] / 60:.0f} core-minutes; {how}), ≈ {m['baseline_machine_s'] / 120:.0f} min on "
            f"the baseline's ({m['baseline_machine_s'] / 60:.0f} core-minutes: its clean units, and the recorded "
            "time of units whose configuration changed since). Estimates, not a measured full rerun.\n")


def markdown(s: dict[str, Any], rerun_dir: str, table_dir: str = "results/gap_table") -> str:
    rows = [f"| algorithm | units | recorded (`{table_dir}`) | clean rerun | ratio |", "|---|---:|---:|---:|---:|"]
    for a, v in s["per_algorithm"].items():
        ratio = f"×{v['ratio']:.2f}" if v["ratio"] else "—"
        rows.append(f"| {a.upper()} | {v['units']} | {v['recorded_s'] / 60:.1f} min | {v['rerun_s'] / 60:.1f} min "
                    f"| {ratio} |")
    wall = "" if s["rerun_wall_s"] is None else f" in {s['rerun_wall_s'] / 60:.1f} min of wall time"
    span = s.get("rerun_span_s")
    if span is not None and span > s["rerun_wall_s"] + 60:  # resumed in pieces: say what the pauses were
        wall += (f" (the time at least one unit was running; from its first unit's start to its last one's end "
                 f"{span / 60:.1f} min, pauses between its resumed pieces included)")
    rows += [
        "",
        f"The clean rerun (`{rerun_dir}`, `--jobs 2`, nothing else running) finished {s['units_compared']} units"
        f"{wall}. {s['identical_mean_cost']} of {s['units_compared']} reproduce the committed mean episode cost "
        f"bit for bit, {len(s['within_1e-12'])} more to a relative 10⁻¹² "
        f"({', '.join(s['within_1e-12']) or 'none'}), {len(s['different'])} differ"
        f"{'' if not s['different'] else ' (' + ', '.join(s['different']) + ')'}; the largest relative difference "
        f"is {s['largest_relative_difference']:.1e}. "
        f"Their recorded time sums to {s['recorded_s'] / 60:.1f} core-minutes against {s['rerun_s'] / 60:.1f} in "
        f"the rerun (×{s['ratio']:.2f}).",
    ]
    changed = s.get("config_changed") or []
    if changed:
        rows[-1] += (f" {len(changed)} more units are in both with a different configuration (different work, not "
                     f"compared; the table's are projected): {', '.join(changed)}.")
    rows += [
        "",
        f"Projected clean full table: {s['projected_total_s'] / 60:.0f} core-minutes, i.e. ≈ "
        f"{s['projected_total_s'] / 120:.0f} min of wall time with `--jobs 2` (the committed table's recorded sum: "
        f"{s['table_total_s'] / 60:.0f} core-minutes; {s['units_remaining']} of its units not yet rerun, scaled by "
        "their algorithm's ratio). Generated by `scripts/timing_rerun.py`; the times depend on this machine.",
    ]
    return "\n".join(rows) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--table", default="results/gap_table")
    ap.add_argument("--rerun", default="results/gap_table_timing")
    ap.add_argument("--out", default=None, help="output stem (default: <rerun>/timing → timing.md, timing.json)")
    ap.add_argument("--baseline", default=None,
                    help="a clean rerun on another machine: project the table on both (machine_projection)")
    args = ap.parse_args()
    table, rerun = read_units(ROOT / args.table), read_units(ROOT / args.rerun)
    summary = summarise(table, rerun)
    text = markdown(summary, args.rerun, args.table)
    if args.baseline:
        summary["machines"] = machine_projection(table, read_units(ROOT / args.baseline), rerun)
        text += machine_markdown(summary["machines"], args.baseline, args.rerun)
    out = ROOT / (args.out or f"{args.rerun}/timing")
    out.with_suffix(".json").write_text(json.dumps(summary, indent=2) + "\n")
    out.with_suffix(".md").write_text(text)
    print(text, end="")


if __name__ == "__main__":
    main()
