# SAC hyperparameters for lqr_gym tasks, in rl-zoo3's format. SAC runs at ~40 steps/s on this machine's
# cores: budgets are small.
default: &sac-default
  n_timesteps: 20000
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-3
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.99
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[64, 64])"
