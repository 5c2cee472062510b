"""Do SB3's default learners run on every exact task? (issue 8, "Done when").

Trains, on every task with an exact optimum, stable-baselines3's PPO (20k steps), SAC and TD3 (5k steps each)
with **rl-zoo3's own Pendulum-v1 hyperparameters** — read at run time from the installed ``rl_zoo3`` package,
so nothing here is tuned — and checks two things:

* no NaN or inf anywhere: SB3's ``VecCheckNan`` wraps the training env and raises on a NaN/inf observation,
  reward or action, and every network parameter must be finite at the end;
* the cost falls during training: the deterministic policy is scored on the same 32 initial states before
  training, and after 1/4, 1/2, 3/4 and all of the budget.

The only departure from the zoo entries: TD3's ``learning_starts`` (10,000 in the zoo) is capped at 1,000,
because with a 5,000-step budget TD3 would otherwise never take a gradient step; SAC's zoo entry leaves it at
SB3's default (100). ``LinearQuadratic-v0`` (the user's own units by default) runs with ``units="rl"``.

Scores are the mean episode cost ``J`` over the 32 episodes and, where the task reports it, the mean episode
sum of ``info["excess_cost"]`` (the exact gap estimator: ``J^π − J*``, unbiased for any policy) divided by J*.

Results: ``results/default_learners/<task>__<algo>.json`` per unit (the run resumes: finished units are
skipped), and ``results/default_learners/summary.{json,md}``. Wall time on this 2-core machine: about an
hour (SAC and TD3 with their zoo networks dominate).

Usage::

    .venv/bin/python scripts/check_default_learners.py [--out results/default_learners] [--tasks ...]
        [--algos ppo sac td3] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym
import numpy as np
import torch
import yaml
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import VecCheckNan

import lqr_gym  # noqa: F401  (registers the tasks)
from lqr_gym.envs.registration import TASKS

BUDGETS = {"ppo": 20_000, "sac": 5_000, "td3": 5_000}
ALGOS = {"ppo": PPO, "sac": SAC, "td3": TD3}
N_EVAL = 32
EVAL_SEED = 20_261_216
TD3_LEARNING_STARTS_CAP = 1_000


def exact_tasks() -> list[str]:
    return [t.id if t.id.startswith("lqr_gym/") else f"lqr_gym/{t.id}" for t in TASKS if t.exact_optimum]


OBSERVE_TIME = False
"""``--observe-time``: append t/T to the observation (lets a stationary network represent a time-varying optimum)."""


def env_kwargs_for(env_id: str) -> dict[str, Any]:
    kw: dict[str, Any] = {"units": "rl"} if env_id.endswith("LinearQuadratic-v0") else {}
    if OBSERVE_TIME:
        kw["observe_time"] = True
    return kw


def zoo_hyperparameters(algo: str) -> dict[str, Any]:
    """rl-zoo3's Pendulum-v1 entry for ``algo``, read from the installed package (nothing edited)."""
    import rl_zoo3

    path = Path(rl_zoo3.__file__).parent / "hyperparams" / f"{algo}.yml"
    with open(path) as fh:
        entry = dict(yaml.safe_load(fh)["Pendulum-v1"])
    return entry


def model_from_zoo(algo: str, env: Any, seed: int) -> tuple[Any, dict[str, Any]]:
    """Build the SB3 model from the zoo entry the way rl-zoo3's ExpManager would (policy_kwargs, noise)."""
    hp = zoo_hyperparameters(algo)
    used = dict(hp)
    hp.pop("n_timesteps", None)
    hp.pop("n_envs", None)
    policy = hp.pop("policy")
    if "policy_kwargs" in hp:  # e.g. "dict(net_arch=[400, 300])": a literal dict call, parsed without eval
        text = hp.pop("policy_kwargs").strip()
        assert text.startswith("dict(") and text.endswith(")"), text
        import ast

        call = ast.parse(text, mode="eval").body
        assert isinstance(call, ast.Call)
        hp["policy_kwargs"] = {kw.arg: ast.literal_eval(kw.value) for kw in call.keywords}
    noise_type = hp.pop("noise_type", None)
    noise_std = hp.pop("noise_std", None)
    if noise_type == "normal":
        m = env.action_space.shape[0]
        hp["action_noise"] = NormalActionNoise(np.zeros(m), noise_std * np.ones(m))
    if algo == "td3" and hp.get("learning_starts", 100) > TD3_LEARNING_STARTS_CAP:
        hp["learning_starts"] = TD3_LEARNING_STARTS_CAP
        used["learning_starts (capped)"] = TD3_LEARNING_STARTS_CAP
    model = ALGOS[algo](policy, env, seed=seed, verbose=0, device="cpu", **hp)
    return model, used


def score(model: Any, env_id: str) -> dict[str, float]:
    """Mean cost (and exact gap, where reported) of the deterministic policy on N_EVAL fixed initial states."""
    venv = gym.make_vec(env_id, num_envs=N_EVAL, vectorization_mode="vector_entry_point", **env_kwargs_for(env_id))
    obs, _ = venv.reset(seed=EVAL_SEED)
    cost = np.zeros(N_EVAL)
    excess = np.zeros(N_EVAL)
    has_excess = False
    live = np.ones(N_EVAL, dtype=bool)
    while live.any():
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = venv.step(action)
        cost[live] -= reward[live]
        if "excess_cost" in info:
            has_excess = True
            excess[live] += np.asarray(info["excess_cost"])[live]
        live &= ~(terminated | truncated)
    j_star = getattr(venv.unwrapped, "optimal_cost", None)
    if j_star is None:
        j_star = venv.get_attr("optimal_cost")[0] if hasattr(venv, "get_attr") else None
    venv.close()
    out = {"J": float(cost.mean()), "finite": bool(np.isfinite(cost).all())}
    if has_excess and j_star:
        out["exact_gap"] = float(excess.mean() / j_star)
        out["J_star"] = float(j_star)
    return out


class Checkpoints(BaseCallback):
    def __init__(self, env_id: str, every: int, points: list[dict[str, Any]]) -> None:
        super().__init__()
        self.env_id, self.every, self.points, self.next = env_id, every, points, every

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next:
            self.points.append({"timesteps": int(self.num_timesteps), **score(self.model, self.env_id)})
            self.next += self.every
        return True


def run_unit(env_id: str, algo: str, budget: int, seed: int) -> dict[str, Any]:
    torch.set_num_threads(1)
    hp = zoo_hyperparameters(algo)
    n_envs = int(hp.get("n_envs", 1))
    env = VecCheckNan(make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs_for(env_id)),
                      raise_exception=True)
    model, used = model_from_zoo(algo, env, seed)
    points: list[dict[str, Any]] = [{"timesteps": 0, **score(model, env_id)}]
    t0 = time.perf_counter()
    error = None
    try:
        model.learn(budget, callback=Checkpoints(env_id, budget // 4, points))
    except Exception as exc:  # a crash is a result here (the point is to see whether it happens)
        error = f"{type(exc).__name__}: {exc}"
    wall = time.perf_counter() - t0
    params_finite = all(bool(torch.isfinite(p).all()) for p in model.policy.parameters())
    first, last = points[0], points[-1]
    key = "exact_gap" if "exact_gap" in first else "J"
    return {
        "task": env_id, "algo": algo, "budget": budget, "seed": seed, "hyperparameters": used,
        "env_kwargs": env_kwargs_for(env_id), "checkpoints": points, "error": error,
        "params_finite": params_finite, "wall_s": wall, "steps_per_s": budget / wall if wall else None,
        "no_nan_inf": error is None and params_finite and all(p["finite"] for p in points),
        "cost_fell": bool(last[key] < first[key]), "score_key": key,
    }


def fmt(x: float | None) -> str:
    if x is None or not math.isfinite(x):
        return str(x)
    return f"{x:.3g}" if abs(x) < 1e4 else f"{x:.2e}"


def compact_table(results: list[dict[str, Any]]) -> str:
    """One row per task (and observe_time variant), one column per algorithm: exact gap before → after."""
    rows: dict[str, dict[str, str]] = {}
    for r in results:
        name = r["task"].split("/")[-1] + (" (observe_time)" if r["env_kwargs"].get("observe_time") else "")
        a, b = r["checkpoints"][0], r["checkpoints"][-1]
        key = r["score_key"]
        cell = f"{fmt(a[key])} → {fmt(b[key])}" + ("" if r["cost_fell"] else " ✗") + ("" if r["no_nan_inf"] else " NaN")
        rows.setdefault(name, {})[r["algo"]] = cell
    algos = [a for a in BUDGETS if any(a in v for v in rows.values())]
    head = "| task | " + " | ".join(f"{a.upper()} ({BUDGETS[a]:,} steps)" for a in algos) + " |"
    lines = [head, "|---|" + "---:|" * len(algos)]
    lines += [f"| {t} | " + " | ".join(v.get(a, "—") for a in algos) + " |" for t, v in rows.items()]
    return "\n".join(lines) + "\n"


def summarize(results: list[dict[str, Any]], out: Path) -> None:
    lines = [
        "| task | algo | steps | exact gap before → after (J^π/J* − 1) | J before → after | NaN/inf "
        "| cost fell | steps/s |",
        "|---|---|---:|---|---|:---:|:---:|---:|",
    ]
    for r in results:
        a, b = r["checkpoints"][0], r["checkpoints"][-1]
        gap = f"{fmt(a.get('exact_gap'))} → {fmt(b.get('exact_gap'))}" if "exact_gap" in a else "—"
        lines.append(
            f"| {r['task'].split('/')[-1]}{' (observe_time)' if r['env_kwargs'].get('observe_time') else ''} "
            f"| {r['algo'].upper()} | {r['budget']:,} | {gap} | {fmt(a['J'])} → "
            f"{fmt(b['J'])} | {'none' if r['no_nan_inf'] else 'YES: ' + str(r['error'])} | "
            f"{'yes' if r['cost_fell'] else '**no**'} | {fmt(r['steps_per_s'])} |"
        )
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    (out / "summary_compact.md").write_text(compact_table(results))
    (out / "summary.json").write_text(json.dumps(results, indent=1))
    print("\n".join(lines))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, default=Path("results/default_learners"))
    p.add_argument("--tasks", nargs="*", default=None)
    p.add_argument("--algos", nargs="*", default=list(BUDGETS))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="tiny budgets (smoke test; results not comparable)")
    p.add_argument("--summarize", action="store_true", help="only rewrite summary.{json,md} from the unit files")
    p.add_argument("--observe-time", action="store_true", help="observe t/T too (results get an _observe_time suffix)")
    args = p.parse_args(argv)
    global OBSERVE_TIME
    OBSERVE_TIME = args.observe_time
    args.out.mkdir(parents=True, exist_ok=True)
    if args.summarize:
        summarize(all_results(args.out), args.out)
        return 0
    tasks = args.tasks or exact_tasks()
    results = []
    for env_id in tasks:
        env_id = env_id if env_id.startswith("lqr_gym/") else f"lqr_gym/{env_id}"
        for algo in args.algos:
            budget = 400 if args.quick else BUDGETS[algo]
            suffix = ("_quick" if args.quick else "") + ("_observe_time" if args.observe_time else "")
            path = args.out / f"{env_id.split('/')[-1]}__{algo}{suffix}.json"
            if path.exists():
                results.append(json.loads(path.read_text()))
                continue
            print(f"[{time.strftime('%H:%M:%S')}] {env_id} {algo} {budget} steps", flush=True)
            res = run_unit(env_id, algo, budget, args.seed)
            tmp = path.with_suffix(".tmp")
            tmp.write_text(json.dumps(res, indent=1))
            tmp.replace(path)
            results.append(res)
    summarize(all_results(args.out), args.out)
    return 0


def all_results(out: Path) -> list[dict[str, Any]]:
    """Every unit file in ``out`` (all invocations), in catalogue order, then algorithm, plain before observe_time."""
    order = {t: i for i, t in enumerate(exact_tasks())}
    algos = {a: i for i, a in enumerate(BUDGETS)}
    units = [json.loads(p.read_text()) for p in sorted(out.glob("*__*.json")) if "_quick" not in p.name]
    return sorted(units, key=lambda r: (order.get(r["task"], 99), bool(r["env_kwargs"].get("observe_time")),
                                        algos.get(r["algo"], 9)))


if __name__ == "__main__":
    sys.exit(main())
