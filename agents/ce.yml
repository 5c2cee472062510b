# Certainty-equivalent ("nominal") control, lqr_gym's model-based baseline (lqr_gym.agents.CertaintyEquivalentModel,
# `lqr-gym compare --algos ce`): Gaussian excitation -> least-squares (A, B[, c]) -> LQR of the estimate with the
# task's known cost. Not an rl-zoo3 algorithm (rl-zoo3 cannot run this entry); the format is rl-zoo3's so the
# comparison reads it like every other. n_timesteps is the excitation budget (env steps), the only budget the
# agent has. Budgets are from scripts/ce_sample_efficiency.py (results/ce_sample_efficiency.json): the exact gap
# of the CE policy over 5 seeds at each budget.
default: &ce-default
  n_envs: 1
  n_timesteps: 5000
  policy: 'LinearPolicy'
  exploration_std: 0.5      # sigma_u as a fraction of the action Box's half-width, draws clipped to the Box
  rollout_length: 50        # excitation rollouts restart every 50 steps (an unstable open loop grows without bound)
# No env_kwargs here: the CE policy is solved for the training env's horizon and cost, which must be the task's.

# Noise-free tasks: least squares recovers (A, B[, c]) to machine precision from n + k (+1) transitions; the budget
# only has to cover a few rollouts.
lqr_gym/LinearPendulum-v0:
  <<: *ce-default
  n_timesteps: 500
lqr_gym/AffinePendulum-v0:
  <<: *ce-default
  n_timesteps: 500

# Time-varying dynamics: CE fits ONE stationary model (see the agent's docstring). Short rollouts fit the dynamics
# of the first steps, which here gives a much better policy than the long-rollout average (measured: median exact
# gap 2e-4 with 10-step rollouts vs 79x J* with 50-step rollouts at 2000 samples, 5 seeds).
lqr_gym/TimeVaryingPendulum-v0:
  <<: *ce-default
  n_timesteps: 2000
  rollout_length: 10

# Noisy, marginally unstable (Dean et al. / Recht): long rollouts excite the state more than the inputs do
# (measured at 2000 samples, 5 seeds: median exact gap 1.1% with 50-step rollouts, 0.37% with 200-step ones).
# 5000 samples: exact gap 0.13% ± 0.04% (mean ± std, 5 seeds).
lqr_gym/Laplacian-v0:
  <<: *ce-default
  n_timesteps: 5000
  rollout_length: 200
