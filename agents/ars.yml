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

# LinearPendulum-v0: a linear policy u = Wx on raw observations (the optimum is linear, W* ≈ [-21.8, -6.7]);
# no normalisation (the running statistics of the unstable early episodes are useless); parameter noise and
# step size of a few units, both decayed linearly so the last iterations refine.
lqr_gym/LinearPendulum-v0: &ars-pendulum
  <<: *ars-default
  n_timesteps: !!float 1e5
  normalize: False
  n_delta: 4
  n_top: 2
  delta_std: lin_2.0
  learning_rate: lin_2.0
