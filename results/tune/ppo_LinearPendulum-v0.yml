# ppo on lqr_gym/LinearPendulum-v0, tuned by scripts/tune.py (2026-12-16T22:26:48+00:00, commit f0227c5)
# study 'ppo_LinearPendulum-v0_100000_2seeds_100eps' in sqlite:///results/tune/studies.db: 30 trials (10 complete, 20 pruned), 100000 steps per trial, MedianPruner
# best trial #0: exact gap 0.8813 (mean over training seeds [100, 101]: [0.1084, 1.6543]) (mean episode sum of excess_cost / J* over the tuning episodes)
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
