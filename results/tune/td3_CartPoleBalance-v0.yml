# td3 on lqr_gym/CartPoleBalance-v0, tuned by scripts/tune.py (2026-12-24T14:21:07+00:00, commit 8f4227c)
# study 'td3_CartPoleBalance-v0_20000_3seeds_100eps' in sqlite:///results/tune/studies.db: 30 trials (15 complete, 15 pruned), 20000 steps per trial, MedianPruner
# best trial #11: monte_carlo gap 2.512e+04 (mean over training seeds [100, 101, 102]: [22883.6396, 26194.8012, 26295.7654]) ((mean episode cost - J_ref) / J_ref, J_ref = 0.06571: the task reports no excess_cost over the tuning episodes)
lqr_gym/CartPoleBalance-v0:
  n_timesteps: 20000
  policy: BiasFreeMlpPolicy
  learning_rate: lin_0.0001628
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 64
  gamma: 0.9992866249760688
  noise_type: normal
  noise_std: 0.012785854423809034
  train_freq: 4
  gradient_steps: 4
  tau: 0.014075428011203605
  target_policy_noise: 0.02659
  target_noise_clip: 0.06647
  policy_kwargs: dict(net_arch=[32], rest_observation=[0.0, 0.0, 1.0, 0.0, 0.0])
