# ppo on lqr_gym/LinearPendulum-v0, tuned by scripts/tune.py (2026-12-16T15:29:06+00:00, commit 35cb599)
# study 'ppo_LinearPendulum-v0_50000' in sqlite:///results/tune/studies.db: 13 trials (10 complete, 2 pruned), 50000 steps per trial, MedianPruner
# best trial #7: exact gap 1.744 (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/LinearPendulum-v0:
  n_envs: 8
  n_timesteps: 50000
  policy: MlpPolicy
  n_steps: 256
  batch_size: 64
  gamma: 0.984954824869531
  gae_lambda: 0.9141810951367648
  n_epochs: 5
  learning_rate: 0.007491208474150047
  ent_coef: 5.435845431249446e-05
  clip_range: 0.2
  policy_kwargs: dict(net_arch=dict(pi=[], vf=[64, 64]), log_std_init=-3.153061375810403)
  max_grad_norm: 1.9304877713557074
