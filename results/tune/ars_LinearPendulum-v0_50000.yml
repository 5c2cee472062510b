# ars on lqr_gym/LinearPendulum-v0, tuned by scripts/tune.py (2026-12-16T15:34:54+00:00, commit 35cb599)
# study 'ars_LinearPendulum-v0_50000' in sqlite:///results/tune/studies.db: 15 trials (7 complete, 8 pruned), 50000 steps per trial, MedianPruner
# best trial #9: exact gap 0.1255 (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/LinearPendulum-v0:
  n_envs: 1
  n_timesteps: 50000
  policy: LinearPolicy
  n_delta: 4
  n_top: 1
  delta_std: 0.04596777601993689
  learning_rate: 0.013315601365957882
  zero_policy: true
  n_eval_episodes: 4
