# td3 on lqr_gym/LinearPendulum-v0, tuned by scripts/tune.py (2026-12-16T15:37:14+00:00, commit 35cb599)
# study 'td3_LinearPendulum-v0_5000' in sqlite:///results/tune/studies.db: 19 trials (13 complete, 6 pruned), 5000 steps per trial, MedianPruner
# best trial #18: exact gap 2.14 (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/LinearPendulum-v0:
  n_timesteps: 5000
  policy: MlpPolicy
  learning_rate: lin_0.002189
  buffer_size: 100000
  learning_starts: 100
  batch_size: 64
  gamma: 0.9997734682072392
  noise_type: normal
  noise_std: 0.029595424329610185
  train_freq: 4
  gradient_steps: 2
  policy_kwargs: dict(net_arch=[64, 64])
  tau: 0.02526273073771407
