# sac on lqr_gym/SmoothPendulum-v0, tuned by scripts/tune.py (2026-12-25T03:39:44+00:00, commit 3483b59)
# study 'sac_SmoothPendulum-v0_20000_3seeds_100eps' in sqlite:///results/tune/studies.db: 14 trials (10 complete, 2 pruned), 20000 steps per trial, MedianPruner
# best trial #1: exact gap 0.8612 (mean over training seeds [100, 101, 102]: [1.2706, 0.3198, 0.9932]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/SmoothPendulum-v0:
  n_timesteps: 20000
  policy: BiasFreeMlpPolicy
  learning_rate: 0.00015328679059088937
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 128
  gamma: 0.9833954671752481
  tau: 0.010821864859717728
  train_freq: 8
  gradient_steps: 8
  target_entropy: -3.05
  policy_kwargs: dict(net_arch=[64, 64])
  ent_coef: auto_0.1068
