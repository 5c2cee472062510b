"""The documentation a released package has: the API reference builds without warnings, the theory page
covers every equation the docstrings cite, and the packaging metadata is present."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import load_script

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "lqr_gym"
THEORY = ROOT / "docs" / "theory.md"
BUILD = ROOT / "scripts" / "build_docs.py"
CITATION = re.compile(r"\((2\.\d+\.\d+)\)")
SECTION = re.compile(r"§ ?(2\.\d+)\b")


def _sources() -> list[Path]:
    return sorted(SRC.rglob("*.py"))


def _cited(pattern: re.Pattern[str]) -> set[str]:
    found: set[str] = set()
    for path in _sources():
        found.update(pattern.findall(path.read_text(encoding="utf-8")))
    return found


def test_the_sources_cite_equations() -> None:
    # guards the two tests below against a regex that silently matches nothing
    assert len(_cited(CITATION)) >= 20 and len(_cited(SECTION)) >= 5


def test_every_cited_equation_is_explained_on_the_theory_page() -> None:
    text = THEORY.read_text(encoding="utf-8")
    missing = sorted(n for n in _cited(CITATION) if f"({n})" not in text)
    assert not missing, f"cited in src/ but not on docs/theory.md: {missing}"
    # each number is introduced with its meaning: in a bold lead-in "**(2.x.y) ...**", a bold range
    # "**(2.x.a)–(2.x.b) ...**", or as the tag of a displayed equation "\text{(2.x.y)}"
    lead_ins = set(re.findall(r"\*\*\((2\.\d+\.\d+)\)", text))
    ranges = re.findall(r"\*\*\((2\.\d+\.\d+)\)–\((2\.\d+\.\d+)\)", text)
    tagged = set(re.findall(r"\\text\{\((2\.\d+\.\d+)\)\}", text))
    unexplained = sorted(n for n in _cited(CITATION)
                         if n not in lead_ins | tagged and not _inside_range(n, ranges))
    assert not unexplained, f"mentioned but never introduced with their meaning: {unexplained}"


def _inside_range(number: str, ranges: list[tuple[str, str]]) -> bool:
    sec, eq = number.rsplit(".", 1)
    for lo, hi in ranges:
        lo_sec, lo_eq = lo.rsplit(".", 1)
        hi_sec, hi_eq = hi.rsplit(".", 1)
        if sec == lo_sec == hi_sec and int(lo_eq) <= int(eq) <= int(hi_eq):
            return True
    return False


def test_every_cited_section_has_a_heading() -> None:
    headings = set(re.findall(r"^## §(2\.\d+)\b", THEORY.read_text(encoding="utf-8"), flags=re.M))
    missing = sorted(_cited(SECTION) - headings)
    assert not missing, f"sections cited in src/ without a heading on docs/theory.md: {missing}"


# --------------------------------------------------------------------------- the API reference
@pytest.mark.slow
def test_api_reference_builds_without_warnings(tmp_path: Path) -> None:
    """The same command as `make docs`, in a fresh interpreter (so import-time warnings are seen too)."""
    out = tmp_path / "api"
    proc = subprocess.run([sys.executable, "-W", "error", str(BUILD), str(out)], capture_output=True, text=True,
                          timeout=600, check=False, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == "", proc.stderr
    build_docs = load_script("build_docs")
    for name in build_docs.modules():  # type: ignore[attr-defined]
        page = out / (name.replace(".", "/") + ".html")
        assert page.is_file(), f"no page for {name}"
    problems = (out / "lqr_gym" / "problems.html").read_text(encoding="utf-8")
    assert "LQProblem" in problems and "Parameters" in problems  # numpy docstrings rendered as sections
    assert (out / "theory.md").read_text(encoding="utf-8") == THEORY.read_text(encoding="utf-8")


def test_a_warning_fails_the_build(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "noisy_module_for_docs.py").write_text(
        '"""A module that warns on import."""\nimport warnings\nwarnings.warn("deprecated thing", UserWarning)\n'
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    build_docs = load_script("build_docs")
    with pytest.raises((UserWarning, RuntimeError)) as info:
        build_docs.build(tmp_path / "out", ["noisy_module_for_docs"])  # type: ignore[attr-defined]
    chain = [info.value, info.value.__cause__]
    assert any(isinstance(e, UserWarning) and "deprecated thing" in str(e) for e in chain), chain


# --------------------------------------------------------------------------- packaging
def test_packaging_metadata() -> None:
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert meta["license"] == "MIT"
    licence = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert licence.startswith("MIT License") and "Permission is hereby granted, free of charge" in licence
    classifiers = meta["classifiers"]
    assert any(c.startswith("Programming Language :: Python :: 3") for c in classifiers)
    assert not any(c.startswith("License ::") for c in classifiers)  # PEP 639: the license expression says it
    assert {"Documentation", "Changelog"} <= set(meta["urls"])
    assert any(dep.startswith("pdoc") for dep in meta["optional-dependencies"]["dev"])
    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert "## [Unreleased]" in changelog and f"## [{meta['version']}]" in changelog
