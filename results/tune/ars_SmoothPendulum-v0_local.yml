# ars on lqr_gym/SmoothPendulum-v0, tuned by scripts/tune.py (2026-12-24T04:12:19+00:00, commit 6d389e7)
# study 'ars_SmoothPendulum-v0_300000_3seeds_100eps_local' in sqlite:///results/tune/studies.db: 33 trials (13 complete, 14 pruned), 300000 steps per trial, MedianPruner
# best trial #22: exact gap 0.04528 (mean over training seeds [100, 101, 102]: [0.0457, 0.0576, 0.0325]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/SmoothPendulum-v0:
  n_envs: 1
  n_timesteps: 300000
  policy: LinearPolicy
  n_delta: 16
  n_top: 8
  delta_std: lin_0.05921
  learning_rate: lin_0.003898
  zero_policy: true
  n_eval_episodes: 2
