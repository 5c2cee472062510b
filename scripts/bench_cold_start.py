"""Cold start of ``lqr-gym solve lqr_gym/LinearPendulum-v0`` against ``python -c "import gymnasium"``.

Run: ``.venv/bin/python scripts/bench_cold_start.py`` (about a minute; ``--no-compile`` skips the first-ever
compile measurement). Prints a table and writes ``results/bench_cold_start.json``.

Every timing is a fresh process (wall clock, ``subprocess.run``), the commands interleaved so that the machine's
load is shared fairly between them; the statistic is the median of ``--repeat`` runs. Measured, in one run:

- ``baseline``: ``python -c "import gymnasium"`` — the floor any Gymnasium package starts from;
- ``solve``: ``lqr-gym solve lqr_gym/LinearPendulum-v0`` as installed (its solves run on the Python engine,
  :func:`lqr_gym.solvers.default_engine`: milliseconds of work, and numba is never imported);
- ``solve (compiled)``: the same with ``LQR_GYM_KERNELS=compiled`` — numba imported and the cached kernels
  loaded (the disk cache is warmed first);
- ``first-ever compile``: ``LQR_GYM_KERNELS=compiled lqr-gym solve`` with an empty ``NUMBA_CACHE_DIR`` (a temp
  directory): compiling the backward pass and DARE kernels; and ``ILQRAgent.from_env`` on the swing-up with an
  empty cache: compiling the iLQR kernels (dynamics, backward pass, line search).

Target (issue #10): ``solve`` ≤ 1 s with a warm cache. The load average is printed beside the numbers: on a
shared 2-core machine a load of 4–6 roughly doubles every wall-clock time, the ratio to the baseline less so.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parents[1] / "results" / "bench_cold_start.json"
ENV_ID = "lqr_gym/LinearPendulum-v0"
TARGET_S = 1.0


def _cli() -> list[str]:
    """The installed ``lqr-gym`` console script next to this interpreter, else ``python -m lqr_gym.cli``."""
    script = Path(sys.executable).with_name("lqr-gym")
    return [str(script)] if script.exists() else [sys.executable, "-m", "lqr_gym.cli"]


def _timed(cmd: list[str], env: dict[str, str] | None = None) -> float:
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False, timeout=900)
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()[-2000:]}")
    return elapsed


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "LQR_GYM_KERNELS"}
    env.update(extra)
    return env


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=7, help="fresh processes per command (median is kept)")
    parser.add_argument("--no-compile", action="store_true", help="skip the first-ever compile measurement")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)

    solve = [*_cli(), "solve", ENV_ID]
    commands: dict[str, tuple[list[str], dict[str, str]]] = {
        "baseline: python -c 'import gymnasium'": ([sys.executable, "-c", "import gymnasium"], _env()),
        f"lqr-gym solve {ENV_ID}": (solve, _env()),
        f"lqr-gym solve {ENV_ID} (LQR_GYM_KERNELS=compiled)": (solve, _env(LQR_GYM_KERNELS="compiled")),
    }
    # warm every cache first: the disk cache of the compiled kernels, the OS page cache, __pycache__
    for cmd, env in commands.values():
        _timed(cmd, env)
    load_before = os.getloadavg()
    times: dict[str, list[float]] = {name: [] for name in commands}
    for _ in range(args.repeat):
        for name, (cmd, env) in commands.items():
            times[name].append(_timed(cmd, env))
    load_after = os.getloadavg()
    medians = {name: statistics.median(ts) for name, ts in times.items()}
    base_name = next(iter(commands))
    base = medians[base_name]

    compile_rows: dict[str, float] = {}
    if not args.no_compile:
        with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
            compile_rows["first-ever compile: lqr-gym solve (LQR_GYM_KERNELS=compiled), empty cache"] = _timed(
                solve, _env(LQR_GYM_KERNELS="compiled", NUMBA_CACHE_DIR=cache))
            code = ("import gymnasium as gym, lqr_gym; from lqr_gym.agents import ILQRAgent; "
                    "ILQRAgent.from_env(gym.make('lqr_gym/PendulumSwingUp-v0'))")
            ilqr_cache = _env(NUMBA_CACHE_DIR=os.path.join(cache, "ilqr"))
            compile_rows["first-ever compile: ILQRAgent.from_env(PendulumSwingUp-v0), empty cache"] = _timed(
                [sys.executable, "-c", code], ilqr_cache)
            compile_rows["ILQRAgent.from_env(PendulumSwingUp-v0), the same cache now warm"] = _timed(
                [sys.executable, "-c", code], ilqr_cache)

    print(f"cold start, {args.repeat} fresh processes each, interleaved; median [min, max]")
    print(f"{'command':<72} {'median':>8} {'range':>17} {'/ baseline':>10}")
    for name, ts in times.items():
        print(f"{name:<72} {medians[name]:>7.3f}s [{min(ts):.3f}, {max(ts):.3f}]s {medians[name] / base:>9.2f}x")
    for name, t in compile_rows.items():
        print(f"{name:<72} {t:>7.2f}s")
    solve_name = f"lqr-gym solve {ENV_ID}"
    met = medians[solve_name] <= TARGET_S
    print(f"target: {solve_name} <= {TARGET_S:.1f} s with a warm cache -> {'met' if met else 'NOT met'} "
          f"({medians[solve_name]:.3f} s, {medians[solve_name] / base:.2f}x the gymnasium import)")
    print(f"load average (1, 5, 15 min) before {tuple(round(x, 2) for x in load_before)}, after "
          f"{tuple(round(x, 2) for x in load_after)}, on {os.cpu_count()} shared CPUs")
    out: dict[str, Any] = {
        "meta": {"python": platform.python_version(), "machine": platform.machine(), "cpu_count": os.cpu_count(),
                 "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "repeat": args.repeat,
                 "load_average_before": load_before, "load_average_after": load_after},
        "runs_s": times, "median_s": medians, "ratio_to_baseline": {n: m / base for n, m in medians.items()},
        "first_compile_s": compile_rows, "target_s": TARGET_S, "met": met,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
