"""Build hook: ship the top-level agent zoo (``agents/*.yml``) inside the wheel as ``lqr_gym/zoo/*.yml``.

All metadata lives in pyproject.toml; this file only extends ``build_py``. ``agents/`` stays the one place
people read and edit the zoo: every build copies it, so the packaged copy cannot drift from it (there is no
second copy in the repository). ``lqr_gym.rl.zoo.default_zoo_dir`` uses the checkout's ``agents/`` when it
exists and this packaged copy otherwise (an installed wheel). The sdist carries ``agents/`` (MANIFEST.in), so
a wheel built from it has the zoo too.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent


class build_py_with_zoo(build_py):
    """``build_py`` + copy ``agents/*.yml`` to ``<build_lib>/lqr_gym/zoo/``."""

    def run(self) -> None:
        super().run()
        source = ROOT / "agents"
        files = sorted(source.glob("*.yml"))
        if not files:
            raise RuntimeError(f"no agent zoo in {source}: the wheel would ship without hyperparameters")
        target = Path(self.build_lib) / "lqr_gym" / "zoo"
        target.mkdir(parents=True, exist_ok=True)
        for path in files:
            shutil.copyfile(path, target / path.name)


setup(cmdclass={"build_py": build_py_with_zoo})
