# ars on lqr_gym/SmoothPendulum-v0, tuned by scripts/tune.py (2026-12-23T16:53:34+00:00, commit d496888)
# study 'ars_SmoothPendulum-v0_300000_3seeds_100eps' in sqlite:///results/tune/studies.db: 8 trials (5 complete, 1 pruned), 300000 steps per trial, MedianPruner
# best trial #2: exact gap 0.1126 (mean over training seeds [100, 101, 102]: [0.0851, 0.0652, 0.1875]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/SmoothPendulum-v0:
  n_envs: 1
  n_timesteps: 300000
  policy: LinearPolicy
  n_delta: 8
  n_top: 4
  delta_std: lin_0.05
  learning_rate: lin_0.006603
  zero_policy: true
  n_eval_episodes: 4
