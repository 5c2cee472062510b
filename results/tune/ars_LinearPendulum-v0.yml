# ars on lqr_gym/LinearPendulum-v0, tuned by scripts/tune.py (2026-12-23T13:48:43+00:00, commit 466f5bf)
# study 'ars_LinearPendulum-v0_300000_2seeds_100eps' in sqlite:///results/tune/studies.db: 24 trials (16 complete, 8 pruned), 300000 steps per trial, MedianPruner
# best trial #12: exact gap 0.02057 (mean over training seeds [100, 101]: [0.0268, 0.0144]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/LinearPendulum-v0:
  n_envs: 1
  n_timesteps: 300000
  policy: LinearPolicy
  n_delta: 8
  n_top: 4
  delta_std: lin_0.1272
  learning_rate: lin_0.006603
  zero_policy: true
  n_eval_episodes: 4
