"""Build the API reference (HTML, from the docstrings, with pdoc) into a directory; warnings are errors.

Usage::

    python scripts/build_docs.py [OUT_DIR]        # default: docs/build/api

Every module of ``lqr_gym`` is documented (found with :func:`pkgutil.walk_packages`, so a new module needs
no registration here), docstrings are read as numpy-style, and ``$...$`` math is rendered. Any warning
raised while importing a module or rendering a page — a docstring pdoc cannot parse, a module that fails
to import, a deprecated construct — fails the build with exit status 1. ``docs/theory.md`` (the equations
the docstrings cite) is copied beside the API pages and linked from every page's footer.
"""

from __future__ import annotations

import pkgutil
import shutil
import sys
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
THEORY = ROOT / "docs" / "theory.md"


def modules() -> list[str]:
    """``lqr_gym`` and every submodule, sorted."""
    import lqr_gym

    return ["lqr_gym", *sorted(m.name for m in pkgutil.walk_packages(lqr_gym.__path__, "lqr_gym."))]


def build(out: Path, names: list[str] | None = None) -> list[str]:
    """Render ``names`` (default: every lqr_gym module) into ``out``; return the modules documented.

    Raises
    ------
    Warning
        Any warning (turned into an exception) raised while rendering.
    RuntimeError
        From pdoc, when a module cannot be imported, including because it warned on import (the warning
        is the ``__cause__``).
    """
    import pdoc
    import pdoc.render

    out.mkdir(parents=True, exist_ok=True)
    names = modules() if names is None else names
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pdoc.render.configure(
            docformat="numpy", math=True, show_source=False, search=True,
            footer_text="lqr_gym · theory: theory.md",
        )
        pdoc.pdoc(*names, output_directory=out)
    if THEORY.is_file():
        shutil.copyfile(THEORY, out / "theory.md")
    return names


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else ROOT / "docs" / "build" / "api"
    try:
        names = build(out)
    except (Warning, RuntimeError) as exc:  # pdoc reports a failed import (e.g. a warning) as RuntimeError
        cause = exc.__cause__ if exc.__cause__ is not None else exc
        print(f"build_docs: {exc}: {type(cause).__name__}: {cause}", file=sys.stderr)
        return 1
    print(f"build_docs: {len(names)} modules documented in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
