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
  exploration_std: 0.3      # sigma_u as a fraction of the action Box's half-width (RL units: ~2x the optimal action's std)
  rollout_length: 50        # excitation rollouts restart every 50 steps (an unstable open loop grows without bound)
  restart_fraction: 0.5     # ... and once the state is beyond half the observation Box, before it can exit the region
  fit_every: 500            # also fit + solve every 500 steps: the learning curve (10 points) is the CE policy of the
                            # first t samples (the data, hence the final fit, are the same; session 4)
# No env_kwargs here: the CE policy is solved for the training env's horizon and cost, which must be the task's.

# Noise-free tasks: least squares recovers (A, B[, c]) to machine precision from n + k (+1) transitions; the budget
# only has to cover a few rollouts.
lqr_gym/LinearPendulum-v0:
  <<: *ce-default
  n_timesteps: 500
  fit_every: 50
lqr_gym/AffinePendulum-v0:
  <<: *ce-default
  n_timesteps: 500
  fit_every: 50

# Time-varying dynamics: CE fits ONE stationary model (see the agent's docstring). Short rollouts fit the dynamics
# of the first steps (in physical units this was 2e-4 vs 79x J* for 50-step rollouts). In RL units the restart box
# already keeps rollouts short and the difference is small (2000 samples, 4 seeds, median exact gap: 2.5e-5 with
# 10-step rollouts at sigma_u = 0.2, 2.9e-5 at 50); results/ce_sample_efficiency.json: 4.6e-5 +- 0.5e-5 at 2000.
lqr_gym/TimeVaryingPendulum-v0:
  <<: *ce-default
  n_timesteps: 2000
  fit_every: 200
  rollout_length: 10

# Noisy, marginally unstable (Dean et al. / Recht), weak actuator (B ~ 0.18 I in RL units): no excitation setting
# leaves the region, so strong inputs and long rollouts excite the state best (RL units, 2000 samples, 4 seeds,
# median exact gap: 0.54% at sigma_u = 0.5 / 200-step rollouts, 1.0% at 0.3, 2.4% at 0.5 / 20-step rollouts).
# results/ce_sample_efficiency.json, 5 seeds: 0.38% +- 0.31% (mean +- std) at 5000 samples, 0.11% +- 0.04% at 10000.
lqr_gym/Laplacian-v0:
  <<: *ce-default
  n_timesteps: 5000
  exploration_std: 0.5
  rollout_length: 200
