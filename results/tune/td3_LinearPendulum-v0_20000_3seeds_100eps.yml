# td3 on lqr_gym/LinearPendulum-v0, tuned by scripts/tune.py (2026-12-24T00:33:56+00:00, commit 4cb7573)
# study 'td3_LinearPendulum-v0_20000_3seeds_100eps' in sqlite:///results/tune/studies.db: 30 trials (18 complete, 9 pruned), 20000 steps per trial, MedianPruner
# best trial #17: exact gap 0.293 (mean over training seeds [100, 101, 102]: [0.0213, 0.5068, 0.3508]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/LinearPendulum-v0:
  n_timesteps: 20000
  policy: MlpPolicy
  learning_rate: 0.00287350844541683
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.9998497843938317
  noise_type: normal
  noise_std: 0.02287155678601335
  train_freq: 4
  gradient_steps: 4
  tau: 0.008481902736477217
  target_policy_noise: 0.05615
  target_noise_clip: 0.14036
  policy_kwargs: dict(net_arch=[64, 64])
