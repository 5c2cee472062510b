"""Reinforcement-learning baselines on lqr_gym tasks and their comparison with the analytic optimum.

Nothing here is imported by ``import lqr_gym`` (it needs the ``rl`` extra: stable-baselines3, sb3-contrib,
torch, rich, matplotlib, pyyaml). The pieces:

* :mod:`lqr_gym.rl.zoo` — the agent zoo: per-algorithm, per-task hyperparameters in rl-zoo3's YAML format
  (top-level ``agents/<algo>.yml``), read into SB3 constructor arguments.
* :mod:`lqr_gym.rl.training` — build, train, save and load one SB3 model; the learning-curve callback that
  scores the policy periodically on the evaluation protocol of :mod:`lqr_gym.evaluation`.
* :mod:`lqr_gym.rl.compare` — the comparison: (task, agent, seed) units, their runner (serial, process pool,
  Ray), resume and atomic writes.
* :mod:`lqr_gym.rl.results` — aggregation across seeds, the gap, JSON/CSV/markdown and the rich table.
* :mod:`lqr_gym.rl.plots` — learning curves with ``J*`` drawn in.
"""

from __future__ import annotations

__all__: list[str] = []
