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

# TimeVaryingPendulum-v0 (session 10, 2026-12-24): a per-task Optuna study, scripts/tune_zoo.sh a2c-timevarying
# (study 'a2c_TimeVaryingPendulum-v0_100000_3seeds_100eps_observe_time': the gap table's observe_time=True,
# tuning seeds 100-102, 100,000 steps, exact gap over 100 episodes, TPE + median pruner, the default's space),
# 40 trials (19 complete, 21 pruned). Trial #1 was the default, enqueued: 1.57 (seeds 1.57, 2.97, 0.18). Best
# #29: 0.102 (0.160, 0.059, 0.086), with four more trials at 0.18-0.21 in the same region (a 7x smaller,
# decaying rate, almost no entropy bonus, a looser gradient clip). Checked on fresh seeds 103-105 BEFORE the
# gap table's seeds ran: #29 0.045, 0.053, 0.067 against the default's 1.80, 0.72, 0.56
# (results/tune/check_a2c_timevarying_{trial29,default}_fresh_seeds.jsonl). It is not a better default: on the
# other exact tasks, same fresh seeds, it was better on LinearPendulum-v0 and StochasticPendulum-v0 and worse on
# six (results/tune/check_a2c_cross_task_fresh_seeds.jsonl). Raw record:
# results/tune/a2c_TimeVaryingPendulum-v0_observe_time.{yml,json}. rl-zoo3: --env-kwargs observe_time:True.
lqr_gym/TimeVaryingPendulum-v0:  # the trial's values as recorded (what the fresh-seed check ran)
  <<: *a2c-default
  gamma: 0.9982671857812067
  gae_lambda: 0.9516993643822099
  ent_coef: !!float 6.328455839827738e-05
  max_grad_norm: 1.4091193671943278
  learning_rate: lin_0.0002666
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.0631621300362295)"

# SmoothPendulum-v0 (session 10): the same protocol, scripts/tune_zoo.sh a2c-smooth (two processes, sampler seeds
# 1 and 2), 40 trials (20 complete, 20 pruned). Trial #1 was the default, enqueued: 11.7 (seeds 0.24, 17.3, 17.5:
# two of three stay on the exit plateau). Best #36: 0.178 (0.169, 0.301, 0.064); #24, in the same region
# ([128, 128] networks, a decaying rate ~5.5e-4, entropy bonus ~2.3e-4, gamma ~0.9997), 0.262. Checked on fresh
# seeds 103-105 BEFORE the gap table's seeds ran: #36 0.165, 0.180, 0.068 (#24 0.371, 0.480, 0.475) against the
# default's 0.138, 17.99, 17.36 (results/tune/check_a2c_smooth_trial{36,24}_fresh_seeds.jsonl,
# check_a2c_cross_task_fresh_seeds.jsonl). Raw record: results/tune/a2c_SmoothPendulum-v0.{yml,json}.
# Session 11 (2026-12-24): the budget, 4e5 steps instead of the study's 1e5 (the rate still decays linearly to 0
# over the run). Checked on seeds 100-105 (tuning and fresh; the table uses 0-2), 100 episodes
# (results/tune/check_a2c_smooth_budget.jsonl): 4e5 steps 0.068, 0.050, 0.056, 0.041, 0.054, 0.083 (mean 0.059;
# at 1e5 the same seeds read 0.169, 0.301, 0.064, 0.165, 0.180, 0.068, mean 0.158: trial #36 and its check);
# 1e6 steps 0.054, 0.064, 0.039, 0.072, 0.052, 0.060 (mean 0.057): no better than 4e5 at 2.5x the cost.
# Seeds 106-108 at 4e5: 0.055, 0.058, 0.054 (nine-seed mean 0.058). Two variants, not adopted
# (results/tune/check_a2c_smooth_variants.jsonl): 16 envs and 8e5 steps (the same number of updates on twice
# the samples) read a nine-seed mean of 0.053 (0.033 to 0.091), no clear gain at twice the cost; gae_lambda
# 0.99 left seeds 100 and 101 on the exit plateau (16x J*; stopped there). ~9,500 steps/s here.
lqr_gym/SmoothPendulum-v0:  # the trial's values as recorded (what the fresh-seed check ran)
  <<: *a2c-default
  n_timesteps: !!float 4e5
  gamma: 0.9996033831793719
  gae_lambda: 0.9423978349859323
  ent_coef: 0.00023278403720968863
  max_grad_norm: 1.6894252079494838
  learning_rate: lin_0.0005445
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-2.1972758009705387)"

# RandomLQR-v0 (session 11, 2026-12-24): the default with 4e5 steps. Its 40-trial study (session 10,
# scripts/tune_zoo.sh a2c-randomlqr) found nothing better than the default on fresh seeds at 1e5 steps (0.057
# against 0.061), so the budget was checked instead, on seeds 100-105 (tuning and fresh; the table uses 0-2),
# 100 episodes (results/tune/check_a2c_randomlqr_budget.jsonl): 4e5 steps 0.054, 0.041, 0.039, 0.030, 0.026,
# 0.061 (mean 0.042; at 1e5 the same seeds read 0.077, 0.256, 0.051, 0.035, 0.036, 0.114, mean 0.095: the
# study's trial #1 and the default's fresh-seed check). 1e6 steps was worse: 0.083, 0.068, 0.110, 0.082, 0.030,
# 0.042 (mean 0.069).
lqr_gym/RandomLQR-v0:
  <<: *a2c-default
  n_timesteps: !!float 4e5
