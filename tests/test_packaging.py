"""The wheel ships the agent zoo: build it, install it in a fresh venv, run ``lqr-gym`` outside the checkout.

Issue #9 §6: ``pip install lqr_gym[rl]`` followed by ``lqr-gym train`` / ``compare`` must work without a checkout.
The fresh venv reuses the running interpreter's site-packages (torch, SB3, ...) through a ``.pth`` path line —
``venv --system-site-packages`` alone would expose the *base* interpreter's packages, not this venv's — and gets
the wheel with ``--no-deps``. A plain path line does not process the ``.pth`` files (such as an editable install
of lqr_gym) in that directory, and the venv's own site-packages comes first, so the ``lqr_gym`` imported is the
wheel's (asserted).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 240) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc


def test_wheel_ships_the_zoo_and_compare_runs_outside_the_checkout(tmp_path: Path) -> None:
    clean = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LQR_GYM_ZOO", "VIRTUAL_ENV")}
    wheels = tmp_path / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", str(ROOT), "-w",
          str(wheels)], cwd=tmp_path, env=clean)
    (wheel,) = wheels.glob("lqr_gym-*.whl")

    # every agents/*.yml is in the wheel, byte for byte
    with zipfile.ZipFile(wheel) as zf:
        packaged = {Path(n).name: zf.read(n) for n in zf.namelist() if n.startswith("lqr_gym/zoo/")}
    sources = {p.name: p.read_bytes() for p in (ROOT / "agents").glob("*.yml")}
    assert sources and packaged == sources

    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False, system_site_packages=True).create(env_dir)
    bindir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    py = bindir / "python"
    site = Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                     cwd=tmp_path, env=clean).stdout.strip())
    (site / "_parent_env.pth").write_text(sysconfig.get_paths()["purelib"] + "\n", encoding="utf-8")
    _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "--no-index", str(wheel)],
         cwd=tmp_path, env=clean)

    work = tmp_path / "elsewhere"
    work.mkdir()
    where = _run([str(py), "-c", "import lqr_gym, lqr_gym.rl.zoo as z; print(lqr_gym.__file__); "
                  "print(z.default_zoo_dir())"], cwd=work, env=clean).stdout.split()
    assert Path(where[0]).is_relative_to(site), where
    assert Path(where[1]) == site / "lqr_gym" / "zoo", where

    out = work / "out"
    _run([str(bindir / "lqr-gym"), "compare", "--env", "LinearPendulum-v0", "--algos", "ce,ars", "--timesteps",
          "200", "--episodes", "4", "--curve-points", "1", "--curve-episodes", "2", "--no-progress", "--out",
          str(out)], cwd=work, env=clean)
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    sources_used = {str(v) for v in _find(results, "zoo_source")}
    assert sources_used and all(s.startswith(str(site / "lqr_gym" / "zoo")) for s in sources_used), sources_used
    assert any(s.split(":")[0].endswith("ce.yml") for s in sources_used)

    model = work / "ars.zip"
    _run([str(bindir / "lqr-gym"), "train", "LinearPendulum-v0", "--algo", "ars", "--timesteps", "200",
          "--episodes", "2", "--no-progress", "--out", str(model)], cwd=work, env=clean)
    assert model.is_file()


def _find(obj: object, key: str) -> list[object]:
    """Every value of ``key`` anywhere in a JSON document."""
    found: list[object] = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k == key:
                found.append(v)
            found.extend(_find(v, key))
    elif isinstance(obj, list):
        for v in obj:
            found.extend(_find(v, key))
    return found
