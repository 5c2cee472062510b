"""The README's Python blocks paste and run as shown (imports included)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(encoding="utf-8"), flags=re.S)


def test_the_readme_has_python_blocks() -> None:
    assert len(BLOCKS) >= 2


def test_the_quickstart_block_is_the_quickstart_script() -> None:
    script = (ROOT / "scripts" / "quickstart.py").read_text(encoding="utf-8")
    assert any(block.strip() in script for block in BLOCKS if "evaluate_policy" in block)


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_block_runs(index: int, tmp_path: Path) -> None:
    script = tmp_path / f"block{index}.py"
    script.write_text(BLOCKS[index], encoding="utf-8")
    proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]


def _markdown_table(text: str, header: str) -> list[str]:
    """The rows of the markdown table whose header line starts with ``header`` (header and rule included)."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(header))
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append(line)
    return rows


def test_the_readme_gap_table_is_the_committed_one() -> None:
    """The README's best-RL table is copied from ``results/gap_table/gap_table.md`` (written by
    ``scripts/reproduce_gap_table.py``), row for row: a rerun that changes the table must update the README."""
    header = "| task | J* | best RL baseline |"
    readme = _markdown_table((ROOT / "README.md").read_text(encoding="utf-8"), header)
    committed = _markdown_table((ROOT / "results" / "gap_table" / "gap_table.md").read_text(encoding="utf-8"), header)
    assert len(committed) > 10
    assert readme == committed


@pytest.mark.parametrize("page", ["README.md", "docs/gap_table.md", "docs/theory.md", "docs/rl-zoo3.md",
                                  "results/tune/README.md"])
def test_relative_links_resolve(page: str) -> None:
    """Every relative markdown link of the page names a file or directory of the repository."""
    path = ROOT / page
    targets = re.findall(r"\]\(([^)\s]+)\)", path.read_text(encoding="utf-8"))
    relative = [t.split("#")[0] for t in targets if not t.startswith(("http://", "https://", "#", "mailto:"))]
    missing = [t for t in relative if t and not (path.parent / t).exists()]
    assert not missing, f"{page}: links to missing paths {missing}"


def test_the_gap_tables_record_the_last_training_run() -> None:
    """``scripts/reproduce_gap_table.py`` names the last invocation that trained, with its --jobs and tasks, and
    the committed table carries that line (from ``results/gap_table/last_run.json``)."""
    import json

    from conftest import load_script

    script = load_script("reproduce_gap_table")
    one = {"wall_time_s": 90.0, "jobs": 1, "tasks": ["A-v0", "B-v0"], "all_tasks": False}
    assert script._last_run_line(one).startswith("Run time of the last invocation that trained units: 1.5 min "
                                                 "wall, `--jobs 1`")
    assert "over A-v0, B-v0" in script._last_run_line(one)
    assert "over every task" in script._last_run_line({**one, "jobs": 2, "all_tasks": True})
    assert script._last_run_line({}) == "Run time of the last invocation: not recorded."
    last = json.loads((ROOT / "results" / "gap_table" / "last_run.json").read_text())
    assert script._last_run_line(last) in (ROOT / "results" / "gap_table" / "gap_table.md").read_text()
