"""Cold start: numba, scipy.linalg and the agent stack are imported only when needed (issue #10, item 3).

Each check runs in a fresh interpreter (``sys.modules`` of this one is already full). No timing here:
``scripts/bench_cold_start.py`` measures the seconds; these tests pin down *what* is imported.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from lqr_gym import solvers
from lqr_gym.errors import InvalidArgumentError

SRC = str(Path(__file__).resolve().parents[1] / "src")


def _run(code: str, **env: str) -> dict[str, object]:
    """Run ``code`` in a fresh interpreter (this checkout's ``src`` first); it prints one JSON object."""
    full_env = {**os.environ, "PYTHONPATH": SRC, **env}
    if "LQR_GYM_KERNELS" not in env:
        full_env.pop("LQR_GYM_KERNELS", None)
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          env=full_env, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    out: dict[str, object] = json.loads(proc.stdout.strip().splitlines()[-1])
    return out


def test_lqr_gym_solve_imports_neither_numba_nor_the_ilqr_stack() -> None:
    out = _run("""
        import contextlib, io, json, sys
        from lqr_gym.cli import main
        text = io.StringIO()
        with contextlib.redirect_stdout(text):
            code = main(["solve", "lqr_gym/LinearPendulum-v0", "--json"])
        loaded = [m for m in ("numba", "lqr_gym.optimizers", "lqr_gym.agents.ilqr", "torch", "stable_baselines3")
                  if m in sys.modules]
        data = json.loads(text.getvalue())
        print(json.dumps({"code": code, "loaded": loaded, "J": data["J_star"], "K": data["K"]}))
    """)
    assert out["code"] == 0 and out["loaded"] == []
    # the same numbers as the compiled engine gives (this process; tolerance: the engines' rounding)
    import gymnasium as gym

    from lqr_gym.agents import LQRAgent

    env = gym.make("lqr_gym/LinearPendulum-v0")
    lqr = LQRAgent.from_env(env)
    np.testing.assert_allclose(out["K"], lqr.K[0], rtol=1e-12, atol=1e-15)
    assert out["J"] == pytest.approx(lqr.expected_cost(), rel=1e-12)


def test_the_default_engine_is_compiled_in_every_process() -> None:
    """Deterministic: the same inputs run on the same engine whatever the process did before (compare's workers
    reproduce a serial run bit for bit)."""
    code = """
        import json, sys
        import gymnasium as gym, lqr_gym
        from lqr_gym import solvers
        with solvers.default_engine("python"):
            env = gym.make("lqr_gym/LinearPendulum-v0")
        inside = "numba" in sys.modules
        env = gym.make("lqr_gym/LinearPendulum-v0")
        print(json.dumps({"inside": inside, "after": "numba" in sys.modules}))
    """
    assert _run(code) == {"inside": False, "after": True}
    # $LQR_GYM_KERNELS wins over the default and over default_engine(...)
    assert _run(code, LQR_GYM_KERNELS="compiled") == {"inside": True, "after": True}
    assert _run(code, LQR_GYM_KERNELS="python") == {"inside": False, "after": False}


def test_engine_arguments_are_validated(monkeypatch: pytest.MonkeyPatch) -> None:
    args = (np.eye(1)[None], np.eye(1)[None], np.zeros((1, 1)), np.eye(1)[None], np.zeros((1, 1, 1)),
            np.eye(1)[None], np.zeros((1, 1)), np.zeros((1, 1)), np.zeros(1), None, np.eye(1), np.zeros(1), 0.0)
    with pytest.raises(InvalidArgumentError, match="engine"):
        solvers.backward_pass(*args, engine="fast")  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError, match="engine"), solvers.default_engine("auto"):  # type: ignore[arg-type]
        pass
    monkeypatch.setenv("LQR_GYM_KERNELS", "numba")
    with pytest.raises(InvalidArgumentError, match="LQR_GYM_KERNELS"):
        solvers.backward_pass(*args)
    monkeypatch.delenv("LQR_GYM_KERNELS")
    a = solvers.backward_pass(*args, engine="python")
    b = solvers.backward_pass(*args, engine="compiled")
    np.testing.assert_allclose(a.Kt, b.Kt, rtol=1e-14)


def test_agents_are_imported_on_demand_and_load_still_finds_every_class(tmp_path: Path) -> None:
    import gymnasium as gym

    from lqr_gym.agents import ILQRAgent

    path = ILQRAgent.from_env(gym.make("lqr_gym/LinearPendulum-v0", horizon=20)).save(tmp_path / "a")
    out = _run(f"""
        import json, sys
        import lqr_gym.agents as agents
        lazy = "lqr_gym.agents.ilqr" not in sys.modules
        agent = agents.BaseAgent.load({str(path)!r})  # an ILQRAgent file, its module not imported yet
        names = sorted(agents.BaseAgent.registered())
        print(json.dumps({{"lazy": lazy, "cls": type(agent).__name__, "names": names,
                          "J": agent.expected_cost(), "dir": "ILQRAgent" in dir(agents)}}))
    """)
    assert out["lazy"] is True and out["cls"] == "ILQRAgent" and out["dir"] is True
    assert {"ILQRAgent", "DDPAgent", "LQRAgent", "TrackingLQRAgent", "ReplayAgent"} <= set(out["names"])  # type: ignore[arg-type]
    with pytest.raises(AttributeError):
        import lqr_gym.agents as agents

        _ = agents.NoSuchAgent  # type: ignore[attr-defined]


def test_importing_every_module_imports_no_numba() -> None:
    """numba is imported by a kernel's first call only: every kernel module decorates with lqr_gym._lazy.njit."""
    out = _run("""
        import json, pkgutil, importlib, sys
        import lqr_gym
        skipped = []
        for info in pkgutil.walk_packages(lqr_gym.__path__, "lqr_gym."):
            if info.name.startswith(("lqr_gym.rl", "lqr_gym.commands")):
                continue  # torch / SB3 / rich territory: not about numba, and slow to import
            importlib.import_module(info.name)
        print(json.dumps({"numba": "numba" in sys.modules,
                          "kernels": "lqr_gym.fast_ilqr" in sys.modules and "lqr_gym.riccati_kernel" in sys.modules}))
    """)
    assert out == {"numba": False, "kernels": True}


def test_materialised_kernels_rebind_their_importers() -> None:
    out = _run("""
        import json
        import numpy as np
        from lqr_gym import _lazy, fast_ilqr, optimizers
        from lqr_gym.dynamics import kernels
        before = type(fast_ilqr.sweep).__name__, type(optimizers.model_step).__name__
        from lqr_gym.dynamics.pendulum import PendulumModel
        x = PendulumModel().step(np.array([0.1, 0.0]), np.array([0.0]))  # first call of a dynamics kernel
        _lazy.materialise("lqr_gym.fast_ilqr")
        after = type(fast_ilqr.sweep).__name__, type(optimizers.model_step).__name__, type(kernels.step_many).__name__
        print(json.dumps({"before": before, "after": after, "x": x.tolist()}))
    """)
    assert out["before"] == ["LazyKernel", "LazyKernel"]
    assert all(name != "LazyKernel" for name in out["after"])  # type: ignore[union-attr]
    # the notes' discretisation (2.1.3) by hand: θ̈ = (g/l) sin θ with g/l = 10, ml² = 1, Δt = 0.05
    import math

    acc = 10.0 * math.sin(0.1)
    assert out["x"] == pytest.approx([0.1 + 0.5 * 0.05**2 * acc, 0.05 * acc], rel=1e-12)
