"""Why local search from the zero policy fails on CartPoleBalance-v0 but not on PendulumBalance-v0.

ARS (and any learner that starts from a small policy and improves it by small steps) sees the cost along the
path from the zero policy to a stabilising one. This script measures that path where it matters: the
LQR law of the task's linearisation (the gains ``K_t`` of the Riccati recursion, notes (2.2.9); nearly
constant until the last steps) scaled by ``s ∈ [0, 1]``, ``u_t = s · K_t obs``, rolled out in the env from the
same starts for every ``s``. On the cart-pole an under-strength gain pushes the cart without
catching the pole: the cart leaves the track's speed limit and the episode ends with the exit penalty, far
*worse* than doing nothing — a barrier between the zero policy and the stabilising gains. On the pendulum an
under-strength gain costs more than none too (the pole still falls, later and harder), but no episode ends
early, so the barrier is far lower (``results/balance_gain_barrier.md`` has both).

Writes ``results/balance_gain_barrier.json`` and ``.md``. Usage::

    PYTHONPATH=src .venv/bin/python scripts/balance_gain_barrier.py [--episodes 50]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import lqr_gym  # noqa: F401  (registers the tasks)
from lqr_gym.agents.registry import get_agent
from lqr_gym.evaluation import evaluate

TASKS = ("lqr_gym/PendulumBalance-v0", "lqr_gym/CartPoleBalance-v0")
SCALES = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0)
SEED = 4_000_037


class ScaledPolicy:
    """``u = clip(s · agent(obs))``: an SB3 ``PolicyPredictor`` wrapping an lqr_gym agent (its time index too)."""

    def __init__(self, agent: Any, scale: float, bound: np.ndarray) -> None:
        self.agent, self.scale, self.bound = agent, float(scale), bound

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        action, state = self.agent.predict(observation, state=state, episode_start=episode_start,
                                           deterministic=deterministic)
        return np.clip(self.scale * action, -self.bound, self.bound), state


def scaled_law_costs(env_id: str, scale: float, episodes: int) -> dict[str, Any]:
    """Mean cost, exit fraction and mean episode length of ``scale`` × the LQR law on ``episodes`` episodes.

    Scored by :func:`lqr_gym.evaluation.evaluate` (the gap table's evaluator; episode ``i`` seeded
    ``SEED + i``), which passes the agent its time index, so step ``t`` uses ``K_t``. An exit is an episode the
    task terminates (``terminated=True``, which both evaluators record).
    """
    env = gym.make(env_id)
    agent = get_agent("lqr").build(env)  # the cart's position has no cost: no stabilising DARE solution there
    bound = np.asarray(env.action_space.high)  # type: ignore[attr-defined]
    env.close()
    result = evaluate(ScaledPolicy(agent, scale, bound), env_id, n_episodes=episodes, seed=SEED)
    assert result.terminated is not None  # set by evaluate's batched and sb3 paths alike
    return {"scale": scale, "mean_cost": float(result.mean_cost), "exit_fraction": float(np.mean(result.terminated)),
            "mean_length": float(np.mean(result.lengths))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--out", default="results/balance_gain_barrier")
    args = ap.parse_args()
    if args.episodes < 1:
        ap.error(f"--episodes must be a positive integer, got {args.episodes}")
    rows = {task: [scaled_law_costs(task, s, args.episodes) for s in SCALES] for task in TASKS}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"episodes": args.episodes, "seed": SEED, "rows": rows},
                                                   indent=1) + "\n", encoding="utf-8")
    lines = ["| gain scale s (u = s·K_t·obs) | " + " | ".join(f"{t.split('/')[-1]}: mean cost (exits)" for t in TASKS)
             + " |", "|---:|" + "---:|" * len(TASKS)]
    for i, s in enumerate(SCALES):
        cells = [f"{rows[t][i]['mean_cost']:.4g} ({rows[t][i]['exit_fraction']:.0%})" for t in TASKS]
        lines.append(f"| {s:g} | " + " | ".join(cells) + " |")
    lines.append(f"\n{args.episodes} episodes per cell, the same starts for every s (seed {SEED}); "
                 "`scripts/balance_gain_barrier.py`.")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
