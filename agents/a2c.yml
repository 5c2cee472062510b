# A2C hyperparameters for lqr_gym tasks, in rl-zoo3's format.
default: &a2c-default
  n_envs: 8
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 8
  gamma: 0.99
  gae_lambda: 0.9
  ent_coef: 0.0
  vf_coef: 0.4
  max_grad_norm: 0.5
  learning_rate: !!float 7e-4
  use_rms_prop: True
  normalize_advantage: False
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"
