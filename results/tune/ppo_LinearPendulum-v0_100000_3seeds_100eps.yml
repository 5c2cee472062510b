# ppo on lqr_gym/LinearPendulum-v0, tuned by scripts/tune.py (2026-12-23T21:54:46+00:00, commit f65b790)
# study 'ppo_LinearPendulum-v0_100000_3seeds_100eps' in sqlite:///results/tune/studies.db: 20 trials (10 complete, 9 pruned), 100000 steps per trial, MedianPruner
# best trial #18: exact gap 1.308 (mean over training seeds [100, 101, 102]: [0.0652, 1.841, 2.0169]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/LinearPendulum-v0:
  n_envs: 8
  n_timesteps: 100000
  policy: MlpPolicy
  n_steps: 256
  batch_size: 256
  gamma: 0.9747327308653123
  gae_lambda: 0.9791524972422431
  n_epochs: 5
  learning_rate: lin_0.0009445
  ent_coef: 1.0214674521168612e-07
  clip_range: 0.2
  max_grad_norm: 0.5901263074666789
  policy_kwargs: dict(net_arch=[64, 64], log_std_init=-2.896884679987879)
