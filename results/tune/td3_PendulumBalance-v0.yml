# td3 on lqr_gym/PendulumBalance-v0, tuned by scripts/tune.py (2026-12-24T14:06:22+00:00, commit 16b6e8b)
# study 'td3_PendulumBalance-v0_20000_3seeds_100eps' in sqlite:///results/tune/studies.db: 30 trials (20 complete, 10 pruned), 20000 steps per trial, MedianPruner
# best trial #15: monte_carlo gap 0.7804 (mean over training seeds [100, 101, 102]: [0.2005, 0.3383, 1.8025]) ((mean episode cost - J_ref) / J_ref, J_ref = 0.05057: the task reports no excess_cost over the tuning episodes)
lqr_gym/PendulumBalance-v0:
  n_timesteps: 20000
  policy: BiasFreeMlpPolicy
  learning_rate: 0.000905182460482161
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 128
  gamma: 0.999623300494927
  noise_type: normal
  noise_std: 0.11663661503399513
  train_freq: 8
  gradient_steps: 4
  tau: 0.016549840388049908
  target_policy_noise: 0.0641
  target_noise_clip: 0.16025
  policy_kwargs: dict(net_arch=[32], rest_observation=[1.0, 0.0, 0.0])
