# ppo on lqr_gym/LinearPendulum-v0, tuned by scripts/tune.py (2026-12-16T21:59:52+00:00, commit a8d5135)
# study 'ppo_LinearPendulum-v0_100000_2seeds' in sqlite:///results/tune/studies.db: 24 trials (19 complete, 3 pruned), 100000 steps per trial, MedianPruner
# best trial #11: exact gap 0.007166 (mean over training seeds [100, 101]: [0.0057, 0.0086]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/LinearPendulum-v0:
  n_envs: 8
  n_timesteps: 100000
  policy: MlpPolicy
  n_steps: 256
  batch_size: 64
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 5
  learning_rate: lin_0.001
  ent_coef: 1.0e-08
  clip_range: 0.2
  max_grad_norm: 0.5
  policy_kwargs: dict(net_arch=[64, 64], log_std_init=-3.153)
