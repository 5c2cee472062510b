# sac on lqr_gym/LinearPendulum-v0, tuned by scripts/tune.py (2026-12-16T16:14:57+00:00, commit f937d85)
# study 'sac_LinearPendulum-v0_5000' in sqlite:///results/tune/studies.db: 14 trials (5 complete, 8 pruned), 5000 steps per trial, MedianPruner
# best trial #0: exact gap 6.359 (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/LinearPendulum-v0:
  n_timesteps: 5000
  policy: MlpPolicy
  learning_rate: 0.0004429649570464294
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.9960193129517008
  tau: 0.021668205508851162
  train_freq: 8
  gradient_steps: 2
  policy_kwargs: dict(net_arch=[64, 64])
  ent_coef: auto_0.0506
  target_entropy: -1.37
