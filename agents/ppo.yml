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

# LinearPendulum-v0: upright is unstable (eigenvalue 1.164 per step), so the long episodes of an untrained
# policy diverge by ~1e10 and teach nothing: PPO trains on 20-step episodes (env_kwargs, training env only;
# every score is on the 200-step task) where the state stays in the linear, unclipped regime. The optimal
# policy is linear: a linear actor (net_arch pi=[]) on normalised observations with a large step size;
# exploration noise on the scale of the optimal torques (log_std_init -5 → σ ≈ 0.007 N·m).
lqr_gym/LinearPendulum-v0: &ppo-pendulum
  <<: *ppo-default
  n_envs: 8
  n_timesteps: !!float 1e5
  env_kwargs: {horizon: 20}
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 100
  batch_size: 200
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: lin_5e-3
  policy_kwargs: "dict(net_arch=dict(pi=[], vf=[64, 64]), log_std_init=-5.0)"

# StochasticPendulum-v0 and SmoothPendulum-v0: the same unstable pendulum (process noise; cost on control
# changes with the last command in the state): the LinearPendulum recipe.
lqr_gym/StochasticPendulum-v0:
  <<: *ppo-pendulum

lqr_gym/SmoothPendulum-v0:
  <<: *ppo-pendulum

# Laplacian-v0: noise-driven, mildly unstable (|λ| ≈ 1.024); states and optimal torques are O(0.1–1).
lqr_gym/Laplacian-v0:
  <<: *ppo-default
  n_timesteps: !!float 5e4
  n_steps: 200
  batch_size: 400
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.0)"

# LinearTracking-v0 (compare it with observe_time=True: the optimum is time-varying): an MLP actor.
lqr_gym/LinearTracking-v0:
  <<: *ppo-default
  n_timesteps: !!float 6e4
  n_steps: 200
  batch_size: 400
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-3.0)"

# PendulumSwingUp-v0: rl-zoo3's tuned Pendulum-v1 recipe (same physics family, |u| <= 3, T = 100).
lqr_gym/PendulumSwingUp-v0:
  n_envs: 4
  n_timesteps: !!float 6e4
  policy: 'MlpPolicy'
  n_steps: 1024
  gae_lambda: 0.95
  gamma: 0.9
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: !!float 1e-3
  clip_range: 0.2
  use_sde: True
  sde_sample_freq: 4
