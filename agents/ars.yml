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
# step size of a few units, both decayed linearly so the last iterations refine. Candidates are scored on
# 4 episodes of 40 steps (env_kwargs: training env only; every score is on the 200-step task): one random
# initial state per candidate drowns the difference between candidates (episode costs are ~chi-square), and
# short episodes buy both the averaging and more iterations. (200-step single episodes: exact gaps of
# 3%, 20%, 6% over three seeds at 1e5 steps.)
lqr_gym/LinearPendulum-v0: &ars-pendulum
  <<: *ars-default
  n_timesteps: !!float 1.5e5
  env_kwargs: {horizon: 40}
  normalize: False
  n_delta: 8
  n_top: 4
  n_eval_episodes: 4
  delta_std: lin_2.0
  learning_rate: lin_2.0

# StochasticPendulum-v0: LinearPendulum plus process noise — the same recipe.
lqr_gym/StochasticPendulum-v0:
  <<: *ars-pendulum

# LinearTracking-v0 (observe_time=True): a linear policy in (θ, θ̇, t/T) cannot follow the reference's
# cosine — this row shows what the policy class costs.
lqr_gym/LinearTracking-v0:
  <<: *ars-pendulum
  n_timesteps: !!float 5e4
  env_kwargs: {}

# Laplacian-v0 (Dean et al. 2017): optimal gains are small (|K| ≈ 0.08) and returns are dominated by the
# process noise, so parameter noise and steps are small and many directions are averaged. A stationary
# policy cannot beat the DARE policy, which is already +5.9% over the finite-horizon J*.
lqr_gym/Laplacian-v0:
  <<: *ars-default
  n_timesteps: !!float 2.5e5
  normalize: False
  n_delta: 16
  n_top: 8
  delta_std: lin_0.02
  learning_rate: lin_0.005

# SmoothPendulum-v0: the gain on the stored command is sharp (±0.3 around 0.52 costs +300%, ±0.5
# destabilises) while the angle gains are flat, and one random initial state per candidate drowns the
# differences between candidates. Training on 40-step episodes (env_kwargs: training env only; every score
# is on the 200-step task) and averaging 8 of them per candidate gives both more iterations and less noise.
lqr_gym/SmoothPendulum-v0:
  <<: *ars-default
  n_timesteps: !!float 3e5
  env_kwargs: {horizon: 40}
  normalize: False
  n_delta: 8
  n_top: 4
  n_eval_episodes: 8
  delta_std: lin_1.0
  learning_rate: lin_1.0
