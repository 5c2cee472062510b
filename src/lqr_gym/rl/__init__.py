"""Reinforcement-learning baselines on lqr_gym tasks and their comparison with the analytic optimum.

Nothing here is imported by ``import lqr_gym`` (it needs the ``rl`` extra: stable-baselines3, sb3-contrib,
torch, rich, matplotlib, pyyaml). The pieces:

* :mod:`lqr_gym.rl.zoo` — the agent zoo: per-algorithm, per-task hyperparameters in rl-zoo3's YAML format
  (top-level ``agents/<algo>.yml``), read into SB3 constructor arguments.
* :mod:`lqr_gym.rl.training` — build, train, save and load one SB3 model; the learning-curve callback that
  scores the policy periodically on the evaluation protocol of :mod:`lqr_gym.evaluation`.
* :mod:`lqr_gym.rl.compare` — the comparison's orchestration, :func:`~lqr_gym.rl.compare.run_compare`, over
  one module per concept (each imports only the ones listed before it):

  - :mod:`lqr_gym.rl.store` — atomic writes, the verified unit store (content digests), the ``--out`` lock;
  - :mod:`lqr_gym.rl.tasks` — task lookup, the analytic agents tried per task (:mod:`lqr_gym.agents.registry`);
  - :mod:`lqr_gym.rl.progress` — progress bars;
  - :mod:`lqr_gym.rl.units` — (task, agent, seed) units, their hash, :func:`~lqr_gym.rl.units.execute_unit`;
  - :mod:`lqr_gym.rl.config` — :class:`~lqr_gym.rl.config.CompareConfig`, up-front validation, the plan;
  - :mod:`lqr_gym.rl.backends` — serial, process pool (workers die with the driver), Ray;
  - :mod:`lqr_gym.rl.plots` — learning curves with ``J*`` drawn in, sample-efficiency curves (gap vs steps);
  - :mod:`lqr_gym.rl.results` — aggregation across seeds, the gap, JSON/CSV/markdown and the rich table.

  A new RL algorithm for ``compare``: its ``module:Class`` in :data:`lqr_gym.rl.zoo.ALGORITHMS` and an
  ``agents/<algo>.yml``; a new analytic agent: one entry in :data:`lqr_gym.agents.registry.NAMED_AGENTS`.
"""

from __future__ import annotations

__all__: list[str] = []
