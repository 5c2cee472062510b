# td3 on lqr_gym/Laplacian-v0, tuned by scripts/tune.py (2026-12-24T12:04:08+00:00, commit 953428d)
# study 'td3_Laplacian-v0_20000_3seeds_100eps' in sqlite:///results/tune/studies.db: 23 trials (16 complete, 6 pruned), 20000 steps per trial, MedianPruner
# best trial #19: exact gap 0.5318 (mean over training seeds [100, 101, 102]: [0.4059, 0.7244, 0.4652]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/Laplacian-v0:
  n_timesteps: 20000
  policy: BiasFreeMlpPolicy
  learning_rate: 0.0002774911960671475
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.9998054435009684
  noise_type: normal
  noise_std: 0.26077276180936293
  train_freq: 8
  gradient_steps: 8
  tau: 0.008093119538506315
  target_policy_noise: 0.06753
  target_noise_clip: 0.16882
  policy_kwargs: dict(net_arch=[64, 64])
