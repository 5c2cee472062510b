# ars on lqr_gym/DelayedPendulum-v0, tuned by scripts/tune.py (2026-12-23T16:38:26+00:00, commit 63e0138)
# study 'ars_DelayedPendulum-v0_300000_3seeds_100eps' in sqlite:///results/tune/studies.db: 18 trials (11 complete, 6 pruned), 300000 steps per trial, MedianPruner
# best trial #9: exact gap 0.01137 (mean over training seeds [100, 101, 102]: [0.0059, 0.0033, 0.0249]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/DelayedPendulum-v0:
  n_envs: 1
  n_timesteps: 300000
  policy: LinearPolicy
  n_delta: 8
  n_top: 4
  delta_std: lin_0.08
  learning_rate: lin_0.006603
  zero_policy: true
  n_eval_episodes: 4
