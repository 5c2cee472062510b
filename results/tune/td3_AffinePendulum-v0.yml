# td3 on lqr_gym/AffinePendulum-v0, tuned by scripts/tune.py (2026-12-24T12:04:12+00:00, commit 953428d)
# study 'td3_AffinePendulum-v0_20000_3seeds_100eps' in sqlite:///results/tune/studies.db: 18 trials (15 complete, 2 pruned), 20000 steps per trial, MedianPruner
# best trial #16: exact gap 0.1457 (mean over training seeds [100, 101, 102]: [0.115, 0.2668, 0.0554]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/AffinePendulum-v0:
  n_timesteps: 20000
  policy: MlpPolicy
  learning_rate: 0.0012790976591702111
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.9998403104209527
  noise_type: normal
  noise_std: 0.022709187457895023
  train_freq: 4
  gradient_steps: 4
  tau: 0.008123677428684152
  target_policy_noise: 0.00741
  target_noise_clip: 0.01853
  policy_kwargs: dict(net_arch=[64, 64])
