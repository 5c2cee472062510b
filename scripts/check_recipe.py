"""Train one zoo-format recipe for a few seeds and print the exact gap at checkpoints (a quick recipe check).

Usage::

    PYTHONPATH=src .venv/bin/python scripts/check_recipe.py --algo sac --env LinearPendulum-v0 \\
        --hp '{"n_timesteps": 5000, "learning_rate": 0.001, "policy_kwargs": "dict(net_arch=[64, 64])"}' --seeds 0 1
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CallbackList

import lqr_gym  # noqa: F401
from lqr_gym.commands.compare import parse_env_kwargs
from lqr_gym.rl.common_starts import CommonStarts
from lqr_gym.rl.provenance import environment_info
from lqr_gym.rl.training import NormalizedPolicy, keep_best_callback, make_training_env, single_threaded_torch
from lqr_gym.rl.zoo import ZooEntry, algorithm_class, ars_candidates, model_kwargs
from tune import gap_estimate, optimal_cost


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--algo", required=True)
    ap.add_argument("--env", required=True)
    ap.add_argument("--hp", required=True, help="JSON: the entry (rl-zoo3 keys), n_timesteps included")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--points", type=int, default=4)
    ap.add_argument("--eval-episodes", type=int, default=20)
    ap.add_argument("--env-kwargs", nargs="+", default=[], metavar="KEY=VALUE",
                    help="the task's keyword arguments, as in tune.py and `lqr-gym compare` (e.g. "
                         "observe_time=True; Python literals, or one JSON object)")
    ap.add_argument("--reference-cost", type=float, default=None,
                    help="J_ref of a task without an exact optimum (e.g. its iLQR cost in the gap table): the "
                         "gap is then the Monte Carlo (mean episode cost - J_ref) / J_ref")
    ap.add_argument("--common-starts", action="store_true",
                    help="ARS only: score every candidate of an iteration on the same start states "
                         "(lqr_gym.rl.common_starts.CommonStarts, common random numbers)")
    args = ap.parse_args()
    if args.common_starts and args.algo != "ars":
        ap.error("--common-starts is for --algo ars")
    import gymnasium as gym

    env_id = args.env if "/" in args.env else f"lqr_gym/{args.env}"
    try:
        env_kwargs = parse_env_kwargs(args.env_kwargs)
    except ValueError as exc:
        ap.error(str(exc))
    hp = json.loads(args.hp)
    probe = gym.make(env_id, **env_kwargs)
    j_star = optimal_cost(probe) if args.reference_cost is None else args.reference_cost
    probe.close()
    # The training env is the task's plus the entry's own env_kwargs (training only), as in `lqr-gym compare`.
    train_kwargs = {**env_kwargs, **(hp.get("env_kwargs") or {})}
    entry = ZooEntry(args.algo, env_id, {"policy": "MlpPolicy", **hp,
                                         **({"env_kwargs": train_kwargs} if train_kwargs else {})}, "check_recipe")
    budget = entry.n_timesteps

    class Points(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next = budget // args.points
            self.gaps: list[float] = []
            self.last_iterate_gap: float | None = None

        def _gap(self) -> float:
            return float(gap_estimate(NormalizedPolicy.from_model(self.model), env_id, env_kwargs,
                                      args.eval_episodes, j_star)[0])

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next and self.next < budget:
                self.next += budget // args.points
                self.gaps.append(self._gap())
            return True

        def _on_training_end(self) -> None:
            # With KeepBest (after this callback in the list, so not yet restored): the last iterate's gap, the
            # run's arm without selection. Selection only reads the policy, so both arms train the same iterates.
            if keep_best is not None:
                self.last_iterate_gap = self._gap()

    for seed in args.seeds:
        with single_threaded_torch():
            from stable_baselines3.common.utils import set_random_seed

            set_random_seed(seed)
            env = make_training_env(env_id, env_kwargs=entry.train_env_kwargs, n_envs=entry.n_envs, seed=seed,
                                    normalize_kwargs=entry.normalize_kwargs(), wrapper=entry.vec_env_wrapper())
            if args.common_starts:
                env = CommonStarts(env, ars_candidates(hp), seed=seed)
            model = algorithm_class(args.algo)(entry.policy, env, seed=seed, verbose=0,
                                               **model_kwargs(entry, int(np.prod(env.action_space.shape))))
            keep_best = keep_best_callback(entry, env_id, env_kwargs)
            cb = Points()
            t0 = time.perf_counter()
            model.learn(total_timesteps=budget, callback=cb if keep_best is None else CallbackList([cb, keep_best]))
            wall = time.perf_counter() - t0
            final = gap_estimate(NormalizedPolicy.from_model(model), env_id, env_kwargs, args.eval_episodes, j_star)
        selection: dict[str, Any] = {}
        if keep_best is not None:
            assert cb.last_iterate_gap is not None  # set when training ended
            selection = {"selected_timesteps": keep_best.best_timesteps,
                         "selection_env_steps": keep_best.selection_steps,
                         "last_iterate_gap": round(cb.last_iterate_gap, 4)}
        print(json.dumps({"algo": args.algo, "env": env_id, "env_kwargs": env_kwargs,
                          "observation_shape": list(model.observation_space.shape), "seed": seed, "hp": hp,
                          **({"common_starts": True} if args.common_starts else {}),
                          "gaps_at_checkpoints": [round(g, 4) for g in cb.gaps], "final_gap": round(final[0], 4),
                          **selection,
                          "steps_per_s": round(budget / wall, 1), "environment": environment_info()}), flush=True)


if __name__ == "__main__":
    main()
