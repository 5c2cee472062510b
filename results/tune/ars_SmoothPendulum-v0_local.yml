# ars on lqr_gym/SmoothPendulum-v0, tuned by scripts/tune.py (2026-12-24T03:36:29+00:00, commit 3325adb)
# study 'ars_SmoothPendulum-v0_300000_3seeds_100eps_local' in sqlite:///results/tune/studies.db: 20 trials (7 complete, 9 pruned), 300000 steps per trial, MedianPruner
# best trial #15: exact gap 0.06768 (mean over training seeds [100, 101, 102]: [0.0583, 0.0477, 0.097]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/SmoothPendulum-v0:
  n_envs: 1
  n_timesteps: 300000
  policy: LinearPolicy
  n_delta: 16
  n_top: 8
  delta_std: lin_0.06353
  learning_rate: lin_0.004691
  zero_policy: true
  n_eval_episodes: 2
