# PPO hyperparameters for lqr_gym tasks, in rl-zoo3's format (read by `lqr-gym compare`, and by rl-zoo3:
#   python -m rl_zoo3.train --algo ppo --env lqr_gym/LinearPendulum-v0 --gym-packages lqr_gym \
#       --conf-file agents/ppo.yml
# Budgets assume ~800 PPO steps/s on one core.
default: &ppo-default
  n_envs: 8
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 256
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"

# LinearPendulum-v0: x0 ~ N(0, 0.002²), optimal torques ~0.005 N·m. Exploration noise must be on that scale
# (log_std_init -5 → σ ≈ 0.007); observations normalised (their scale is 1e-3); reward normalised.
lqr_gym/LinearPendulum-v0: &ppo-pendulum
  <<: *ppo-default
  n_envs: 8
  n_timesteps: !!float 1e5
  n_steps: 200
  batch_size: 400
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-5.0)"
