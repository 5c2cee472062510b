# A2C hyperparameters for lqr_gym tasks, in rl-zoo3's format (RL units, issue #8: observations O(0.1-1), actions
# in [-1, 1], optimal actions ~0.02, hence the small initial exploration std e^-5.8 ~ 0.003).
#
# `default` = one shared recipe for every task, tuned on LinearPendulum-v0 by scripts/tune.py (session 5,
# 2026-12-16): study 'a2c_LinearPendulum-v0_100000_2seeds_100eps' in results/tune/studies.db, Optuna TPE +
# MedianPruner, objective = mean over training seeds 100 and 101 (not the gap table's 0-4) of the exact gap =
# mean episode sum of info["excess_cost"] / J* over 100 fixed episodes; 100,000 steps per trial, 30 trials (19
# complete, 11 pruned; the first three enqueued: the previous default, 35.8, and two with the PPO default's
# shared settings, 1.51 and 49.9). Best trial #16: exact gap 0.060 (6.9% and 5.2% on the two seeds), ~7,400
# steps/s here; next best 0.18, 0.22. vf_coef and RMSprop are the previous default's (not sampled). A2C is
# not one of the issue's 20% targets. Raw best trial: results/tune/a2c_LinearPendulum-v0.{yml,json}.
# The previous default (session 2: 50,000 steps, one seed per trial, 10 episodes; best trial 4.25) read +1,192%
# to +7.2e4% (seed means) on the exact tasks of the gap table. Validation: results/gap_table/gap_table.md.
default: &a2c-default
  n_envs: 8
  n_timesteps: 100000
  policy: 'MlpPolicy'
  n_steps: 128
  gamma: 0.99873
  gae_lambda: 0.9524
  ent_coef: 0.004178
  vf_coef: 0.4
  max_grad_norm: 0.4259
  learning_rate: lin_0.001891
  use_rms_prop: True
  normalize_advantage: True
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.039)"
