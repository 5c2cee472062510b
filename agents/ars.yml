# ARS (sb3-contrib) with a linear policy for lqr_gym tasks, in rl-zoo3's format. rl-zoo3 trains ARS on one
# env (n_envs > 1 means asynchronous candidate evaluation there); `lqr-gym compare` uses one env too.
default: &ars-default
  n_envs: 1
  n_timesteps: !!float 2e5
  policy: 'LinearPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  n_delta: 8
  n_top: 4
  delta_std: 0.05
  learning_rate: 0.02
  zero_policy: True
