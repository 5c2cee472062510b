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

# The exact tasks, session 16 (2026-12-24): KEEPBEST (callback, lqr_gym.rl.training): the checkpoint with the
# lowest mean excess cost on 20 held-out selection episodes, scored every tenth of the budget and at the end,
# instead of the last iterate (up to 11 x 20 x 200 = 44,000 selection steps beside the budget). Paired check under
# a rule written before its runs (results/tune/README.md, Session 16; scripts/keep_best_check.py --algo a2c ->
# results/keep_best_a2c.md; tuning seeds 100-102, one run per seed gives both arms): lower in 26 of 33 pairs, the
# gap x 0.57 (mean log ratio -0.55 [-0.75, -0.36]; sign test p = 0.001); e.g. LinearPendulum 13.4% -> 3.8%,
# Delayed 12.8% -> 3.6%, Affine 10.4% -> 5.4%. Adopted in every exact task's entry (the default itself is unchanged:
# the nonlinear tasks use it and were not checked).
lqr_gym/LinearPendulum-v0: &a2c-exact
  <<: *a2c-default
  callback: &a2c-keep-best-1e5
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 10000
        n_eval_episodes: 20
lqr_gym/Laplacian-v0: *a2c-exact
lqr_gym/StochasticPendulum-v0: *a2c-exact
lqr_gym/LinearTracking-v0: *a2c-exact
lqr_gym/AffinePendulum-v0: *a2c-exact
lqr_gym/DelayedPendulum-v0: *a2c-exact
lqr_gym/BrokenMotorPendulums-v0: *a2c-exact
lqr_gym/LinearQuadratic-v0: *a2c-exact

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
  callback: *a2c-keep-best-1e5  # session 16, above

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
  callback: &a2c-keep-best-4e5  # session 16, above: a tenth of the 4e5-step budget
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 40000
        n_eval_episodes: 20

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
  callback: *a2c-keep-best-4e5
