# td3 on lqr_gym/LinearPendulum-v0, tuned by scripts/tune.py (2026-12-16T23:11:07+00:00, commit ddc2c99)
# study 'td3_LinearPendulum-v0_20000_2seeds_100eps' in sqlite:///results/tune/studies.db: 22 trials (14 complete, 6 pruned), 20000 steps per trial, MedianPruner
# best trial #12: exact gap 0.1933 (mean over training seeds [100, 101]: [0.2855, 0.101]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/LinearPendulum-v0:
  n_timesteps: 20000
  policy: MlpPolicy
  learning_rate: 0.0024684855082596443
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.9887503082830333
  noise_type: normal
  noise_std: 0.2252683395716354
  train_freq: 4
  gradient_steps: 1
  tau: 0.007501713953105319
  policy_kwargs: dict(net_arch=[64, 64])
  target_policy_noise: 0.01796
  target_noise_clip: 0.04491
