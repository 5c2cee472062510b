# ars on lqr_gym/PendulumBalance-v0, tuned by scripts/tune.py (2026-12-23T13:28:46+00:00, commit 466f5bf)
# study 'ars_PendulumBalance-v0_200000_2seeds_50eps' in sqlite:///results/tune/studies.db: 20 trials (13 complete, 7 pruned), 200000 steps per trial, MedianPruner
# best trial #2: monte_carlo gap 0.08229 (mean over training seeds [100, 101]: [0.0908, 0.0738]) ((mean episode cost - J_ref) / J_ref, J_ref = 0.05121: the task reports no excess_cost over the tuning episodes)
lqr_gym/PendulumBalance-v0:
  n_envs: 1
  n_timesteps: 200000
  policy: LinearPolicy
  n_delta: 8
  n_top: 4
  delta_std: lin_2
  learning_rate: lin_1
  zero_policy: true
  n_eval_episodes: 2
