"""Every script in examples/ runs as shown (tiny training budgets) and prints what its docstring promises."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


def _run(script: Path) -> str:
    env = dict(os.environ, LQR_GYM_EXAMPLE_STEPS="2048", OMP_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    proc = subprocess.run([sys.executable, str(script)], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def test_there_are_examples() -> None:
    assert {p.stem for p in EXAMPLES} >= {"sb3_gap", "rl_zoo3_train_and_score", "mpc_swingup", "tracking"}


@pytest.mark.slow
@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(script: Path) -> None:
    out = _run(script)
    if script.stem == "sb3_gap":
        exact = float(re.search(r"exact gap\s+([-+0-9.e]+)%", out).group(1))  # type: ignore[union-attr]
        mc = float(re.search(r"MC gap\s+([-+0-9.e]+)%", out).group(1))  # type: ignore[union-attr]
        assert exact >= -1e-9  # an optimal advantage sum cannot be negative
        assert abs(exact - mc) <= 0.5 * max(abs(mc), 1.0)  # the two estimators of the same gap agree roughly
    elif script.stem == "tracking":
        costs = dict(re.findall(r"^(replay|tracking LQR)\s+mean cost\s+([0-9.e+]+)", out, flags=re.M))
        assert float(costs["tracking LQR"]) < float(costs["replay"]) / 10
    elif script.stem == "mpc_swingup":
        costs = re.findall(r"friction:\s+([0-9.e+]+)", out)
        assert len(costs) == 2 and float(costs[1]) < float(costs[0])
    elif script.stem == "rl_zoo3_train_and_score":
        assert "optimum J*" in out and "T=200" in out  # scored on the registered 200-step task
