"""Re-key the gap table's unit files written by the format-1 ``compare`` (before the store split) as format 2.

Format 1 and format 2 store the same numbers for the same configuration; format 2 changed how the
configuration hash is computed (canonical JSON, the format version inside the hash) and added a content digest
(:func:`lqr_gym.rl.store.content_digest`), which format-1 files lack, so ``compare`` refuses to reuse them and
would retrain every unit. This script is the explicit, one-time migration: a format-1 unit is rewritten as
format 2 **only if its stored configuration equals, key for key, the configuration the current planner gives
that unit** (``UnitSpec.config()``); anything else is left alone and will be recomputed. A migrated file
records ``migrated_from = {"format_version": 1, "config_hash": <old>}``, so the provenance stays visible.

The digest written here vouches for the file from now on; it cannot vouch for what a format-1 file held before
(format 1 had no digest). Run it once on a results directory you trust (the committed ``results/gap_table``).

Usage::

    .venv/bin/python scripts/migrate_units.py [--out results/gap_table] [--dry-run]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from lqr_gym.rl.compare import FORMAT_VERSION, ResultStore, plan_units, validate_config
from lqr_gym.rl.store import atomic_write_text, content_digest
from lqr_gym.rl.units import check_unit_result
from reproduce_gap_table import GROUPS, _config


def main(argv: list[str] | None = None) -> int:
    """Migrate the format-1 units of every task the gap table plans; print what was done."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="results/gap_table")
    ap.add_argument("--episodes", type=int, default=500)
    ap.add_argument("--dry-run", action="store_true")
    args = ap.parse_args(argv)
    args.quick, args.jobs = False, 1
    root = Path(args.out)
    counts = {"migrated": 0, "current": 0, "missing": 0, "config differs": 0, "other format": 0}
    for group in GROUPS:
        for task, n in group:
            cfg = _config([(task, n)], args)
            resolved, out = validate_config(cfg)
            for spec in plan_units(cfg, resolved, out):
                path = root / spec.unit_path
                if not path.exists():
                    counts["missing"] += 1
                    continue
                data = json.loads(path.read_text(encoding="utf-8"))
                if data.get("format_version") == FORMAT_VERSION:
                    counts["current"] += 1
                    continue
                if data.get("format_version") != 1:
                    counts["other format"] += 1
                    continue
                if data.get("config") != spec.config():
                    counts["config differs"] += 1
                    continue
                old_hash = data["config_hash"]
                data.update(format_version=FORMAT_VERSION, config_hash=spec.config_hash,
                            migrated_from={"format_version": 1, "config_hash": old_hash})
                data.pop("content_digest", None)
                data["content_digest"] = content_digest(data)
                if not args.dry_run:
                    atomic_write_text(path, json.dumps(data, indent=1) + "\n")
                    if ResultStore(root, check=check_unit_result).load(spec.unit_path, spec.config_hash) is None:
                        raise SystemExit(f"{path}: migrated file is not accepted by ResultStore.load")
                counts["migrated"] += 1
    print(", ".join(f"{k}: {v}" for k, v in counts.items()) + (" (dry run)" if args.dry_run else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
