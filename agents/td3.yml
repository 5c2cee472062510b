# TD3 hyperparameters for lqr_gym tasks, in rl-zoo3's format. RL units (issue #8): observations O(0.1-1), actions
# in [-1, 1], optimal actions ~0.02 on LinearPendulum-v0.
#
# Affordable on 2 cores (scripts/bench_offpolicy.py, results/bench_offpolicy.json, load ~7 on 2 cores): TD3 runs
# at 24 steps/s with 256x256 networks, ~60 with [64, 64] at one update per env step, ~220 at one update per 4
# env steps; this entry (train_freq 4, gradient_steps 1: 0.25 updates per env step) trained at ~525 steps/s.
#
# `default` = one shared recipe for every task, tuned on LinearPendulum-v0 by scripts/tune.py (session 5,
# 2026-12-16): study 'td3_LinearPendulum-v0_20000_2seeds_100eps' in results/tune/studies.db, Optuna TPE +
# MedianPruner, objective = mean over training seeds 100 and 101 (not the gap table's 0-4) of the exact gap =
# mean episode sum of info["excess_cost"] / J* over 100 fixed episodes; 20,000 steps per trial, 22 trials (14
# complete, 6 pruned, 2 interrupted when the study was stopped for time). Best trial #12: 0.193 (28.6% and
# 10.1% on the two seeds); next best 0.58, 0.98. The change that mattered is the new search dimension, SB3's
# target-policy smoothing noise (default 0.2, clip 0.5, ~10x the optimal actions: the critic's targets average
# Q over actions far from the policy's). Enqueued pair, same settings otherwise: noise 0.02 -> 0.58, noise 0.2
# -> 12.1 (trials #0, #1); the previous default at 20k steps -> 12.7 (#2). The top 5 trials have target
# noises of 0.016-0.022 (clip 2.5x; the 6th 0.05), while their exploration noise ranges 0.03-0.23.
# The previous default (session 2: 5,000 steps, one seed, 10 episodes; best trial 2.14) read +150% to +4,100%
# (seed means) on the exact tasks. Raw best trial: results/tune/td3_LinearPendulum-v0.{yml,json}.
# Validation: results/gap_table/gap_table.md.
default: &td3-default
  n_timesteps: 20000
  policy: 'MlpPolicy'
  learning_rate: !!float 2.468e-3
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.98875
  noise_type: 'normal'
  noise_std: 0.2253
  train_freq: 4
  gradient_steps: 1
  tau: 0.0075
  target_policy_noise: 0.01796
  target_noise_clip: 0.04491
  policy_kwargs: "dict(net_arch=[64, 64])"

# Session 13 (2026-12-24): BIAS-FREE ACTOR on the exact tasks whose observation is the state and whose optimum
# vanishes at the origin (u* = K_t x): policy 'BiasFreeMlpPolicy' (lqr_gym.rl.policies; rl-zoo3 needs
# `--gym-packages lqr_gym lqr_gym.rl.policies`), the default's recipe otherwise. SB3's actor has a bias in every
# layer, and scripts/gap_anatomy.py found TD3's closed loops resting at false equilibria where the learned
# torque at rest balances gravity; without biases pi(0) = 0 exactly and the ReLU network is positively
# homogeneous (linear policies are in the class). Paired check under a rule written before the runs
# (results/tune/README.md, Session 13; scripts/bias_free_check.py -> results/bias_free_td3.md): the default
# with MlpPolicy and with BiasFreeMlpPolicy on fresh seeds 103-105, 100 episodes, 7 tasks (LinearQuadratic-v0
# with units='rl' is LinearPendulum-v0's training and follows it). Result: lower in 19 of 21 pairs, the gap x 0.05
# (geometric mean; median x 0.04; sign test p = 0.0002); seed means MlpPolicy -> bias-free: LinearPendulum 102% ->
# 2.0%, Laplacian 259% -> 237% (no better), Stochastic 144% -> 2.7%, Smooth 436% -> 23%, Delayed 786% -> 16%,
# BrokenMotor 638% -> 21%, RandomLQR 1210% -> 3.6%. Adopted on all eight, before the table's seeds ran.
# Not on AffinePendulum-v0 (pi*(0) != 0), TimeVaryingPendulum-v0 (observes the time) or LinearTracking-v0
# (observes the reference); tests/test_policies.py checks every entry below against the task's optimum.
#
# Session 16: KEEPBEST on every exact task (callback, lqr_gym.rl.training): the checkpoint with the lowest mean
# excess cost on 20 held-out selection episodes, scored every tenth of the budget and at the end, instead of the
# last iterate (up to 11 x 20 x 200 = 44,000 selection steps beside the budget). Paired check under a rule written
# before its runs (results/tune/README.md, Session 16; scripts/keep_best_check.py --algo td3 ->
# results/keep_best_td3.md; tuning seeds 100-102, one run per seed gives both arms): lower in 19 of 33 pairs, the
# gap x 0.67 (geometric mean; mean log ratio -0.40 [-0.64, -0.16]); e.g. Smooth 45.7% -> 9.5%, Affine 69.0% ->
# 35.7%, BrokenMotor 28.8% -> 19.8%, Stochastic 7.8% -> 4.6%. Adopted on all eleven.
lqr_gym/LinearPendulum-v0: &td3-bias-free
  <<: *td3-default
  policy: 'BiasFreeMlpPolicy'
  callback: &td3-keep-best
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 2000
        n_eval_episodes: 20

lqr_gym/LinearQuadratic-v0:
  <<: *td3-bias-free

# Laplacian-v0, session 14 (2026-12-24): Optuna study 'td3_Laplacian-v0_20000_3seeds_100eps'
# (scripts/tune_zoo.sh td3-laplacian; results/tune/studies.db, record results/tune/td3_Laplacian-v0.{yml,json}):
# the wide TD3 space around the bias-free entry (its policy kept), 20k steps per seed, tuning seeds 100-102,
# 100 episodes, MedianPruner; 23 trials (16 complete, 6 pruned, 1 interrupted), stopped for time. The entry,
# enqueued as #0, read 2.38 (2.17, 2.98, 1.99); best #19 0.532 (0.406, 0.724, 0.465). Rule written before the
# study (results/tune/README.md, Session 14): fresh seeds 103-105, #19 0.555, 0.504, 0.362 (mean 0.474) against
# the entry's 2.36, 3.15, 1.59 (mean 2.37; check_td3_biasfree.jsonl): met, adopted before the table's seeds ran
# (check_td3_laplacian_trial19_fresh_seeds.jsonl). One update per env step (8/8): ~220-240 steps/s here, about
# half the default's speed. The trial's values as recorded, with twice its budget: a second rule (written before
# its runs; check_td3_laplacian_budget_4e4.jsonl, tuning seeds 100-102, one 40k-step run per seed scored every
# 5k steps) adopted 40k if its seed mean beat the same runs' 20k checkpoint: 0.402, 0.730, 0.460 (mean 0.531)
# at 20k -> 0.435, 0.572, 0.363 (mean 0.457) at 40k. Met.
# Session 19: 8e4 steps (KeepBest every 8e3) under a third budget rule (results/tune/README.md, Session 19;
# scripts/bias_free_check.py --checks td3-laplacian-budget -> results/budget_td3_laplacian.md; seeds 100-105, 100
# episodes): 34.2%, 56.9%, 36.3%, 38.1%, 43.1%, 31.6% at 4e4 -> 32.0%, 37.0%, 33.3%, 34.3%, 25.5%, 26.4% at 8e4
# (the gap x 0.79, lower in 6 of 6). Met.
# Session 24: 2e5 steps (KeepBest every 2e4) under a fourth budget rule, written before its runs
# (results/tune/README.md, Session 23; scripts/bias_free_check.py --checks td3-laplacian-2e5-budget ->
# results/budget_td3_laplacian_2e5.md; seeds 100-105, 100 episodes): 32.0%, 37.0%, 33.3%, 34.3%, 25.5%, 26.4% at
# 8e4 -> 23.1%, 19.9%, 26.6%, 20.1%, 21.1%, 23.0% at 2e5 (the gap x 0.71, lower in 6 of 6). Met. Three of the six
# kept their last checkpoint (still budget-bound). ~96-121 steps/s on session 23's (slow) machine, two at a time.
lqr_gym/Laplacian-v0:
  <<: *td3-bias-free
  n_timesteps: 200000
  learning_rate: !!float 2.774911960671475e-4
  gamma: 0.9998054435009684
  noise_std: 0.26077276180936293
  train_freq: 8
  gradient_steps: 8
  tau: 0.008093119538506315
  target_policy_noise: 0.06753
  target_noise_clip: 0.16882
  callback:  # a tenth of its 2e5-step budget
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 20000
        n_eval_episodes: 20

lqr_gym/StochasticPendulum-v0:
  <<: *td3-bias-free

# SmoothPendulum-v0, session 22: 8e4 steps (KeepBest every 8e3) with the rate decaying linearly to 0
# (lin_2.468e-3) instead of 2e4 at the constant 2.468e-3, under a rule written before its runs
# (results/tune/README.md, Session 22; scripts/bias_free_check.py --checks td3-smooth-decay ->
# results/decay_td3_smooth.md; seeds 100-105, 100 episodes): 2.9%, 6.8%, 18.8%, 7.3%, 19.6%, 21.9% -> 6.0%, 4.0%,
# 17.0%, 6.6%, 14.0%, 7.7% (the gap x 0.79, lower in 5 of 6). Session 21's 8e4 steps at the constant rate
# (results/budget_td3_smooth.md) was lower on only 4 of 6 (seed 105 came apart: 28.9%) and is not adopted,
# though its mean over the six seeds (8.4%) is below the decaying rate's (9.2%): the decay buys the seed
# that came apart back at a small cost on the others. ~340-365 steps/s on session 22's (slow) machine.
lqr_gym/SmoothPendulum-v0:
  <<: *td3-bias-free
  n_timesteps: 80000
  learning_rate: 'lin_2.468e-3'
  callback:
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 8000
        n_eval_episodes: 20

lqr_gym/DelayedPendulum-v0:
  <<: *td3-bias-free

lqr_gym/BrokenMotorPendulums-v0:
  <<: *td3-bias-free

lqr_gym/RandomLQR-v0:
  <<: *td3-bias-free

# Session 14 (2026-12-24): GAIN-SCHEDULED ACTOR on TimeVaryingPendulum-v0, which the gap table trains with
# observe_time=True (observation (x, t/T)): policy 'GainScheduledMlpPolicy' (lqr_gym.rl.policies:
# tanh(G(tau) x), the gain G an MLP of tau = t/T alone, so the action is linear in the state at every step and
# zero at rest, the class of the optimum K_t x; rl-zoo3 needs `--gym-packages lqr_gym lqr_gym.rl.policies`), the
# default's recipe otherwise. Paired check under a rule written before the runs (results/tune/README.md,
# Session 14; scripts/bias_free_check.py --checks td3-gain -> results/gain_scheduled_td3.md; fresh seeds
# 103-105, 20k steps, 100 episodes): MlpPolicy 179%, 2823%, 84% -> gain-scheduled 0.03%, 3.15%, 0.43% (seed
# means 1029% -> 1.2%). Adopted before the table's seeds ran; tests/test_gain_scheduled_policy.py checks the
# entry against the task's optimum.
lqr_gym/TimeVaryingPendulum-v0:
  <<: *td3-default
  policy: 'GainScheduledMlpPolicy'
  callback: *td3-keep-best

# AffinePendulum-v0, session 14: OFFSET ACTOR, policy 'OffsetMlpPolicy' (lqr_gym.rl.policies: tanh(f(x) + b), the
# bias-free network plus one learned output offset, the class of the affine optimum K x + k), the default's recipe
# otherwise. Two candidates, each under a rule written before its runs (results/tune/README.md, Session 14), on
# fresh seeds 103-105 (100 episodes) against the default (MlpPolicy) 0.158, 0.231, 2.07 (mean 0.820;
# check_td3_affine_default_fresh_seeds.jsonl): the offset actor 1.31, 0.302, 0.068 (mean 0.559, mean log ratio
# -0.34, lower in 1 of 3 pairs; results/offset_td3.md) and the best trial of the Optuna study
# 'td3_AffinePendulum-v0_20000_3seeds_100eps' (td3-affine: 18 trials, 15 complete, 2 pruned, 1 interrupted;
# the default enqueued as #0 read 0.908; best #16 0.146 on the tuning seeds) 1.70, 0.083, 0.667 (mean 0.817).
# Both met their rules; the one with the lower fresh-seed mean, the offset actor, was adopted before the table's
# seeds ran. All three are one bad seed in three apart: weak evidence either way.
# Session 21: 8e4 steps (KeepBest every 8e3, a tenth) instead of 2e4, under a rule written before its runs
# (results/tune/README.md, Session 21; scripts/bias_free_check.py --checks td3-affine-budget ->
# results/budget_td3_affine.md; seeds 100-105, 100 episodes): the table's seed 2 was still falling at 2e4 and kept
# its last checkpoint; 34.7%, 61.4%, 11.2%, 13.0%, 30.2%, 5.3% -> 3.1%, 4.9%, 3.0%, 81.1%, 5.0%, 2.8% (the gap
# x 0.32, lower in 5 of 6; seed 103's best checkpoint was its first, at 8e3: the constant rate 2.47e-3 is not
# stable on every seed over the longer run). ~290-350 steps/s on session 21's (slow) machine.
# Session 23: the same rate decaying linearly to 0 (lin_2.468e-3), under a rule written before its runs
# (scripts/bias_free_check.py --checks td3-affine-decay -> results/decay_td3_affine.md): 2.6%, 28.0%, 7.2%, 15.6%,
# 2.5%, 4.5% (x 1.10, lower in 3 of 6; it kept seed 103 from coming apart and cost on three others). Not met:
# the constant rate stays.
lqr_gym/AffinePendulum-v0:
  <<: *td3-default
  n_timesteps: 80000
  policy: 'OffsetMlpPolicy'
  callback:
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 8000
        n_eval_episodes: 20

# LinearTracking-v0: the default (MlpPolicy; the task observes its reference) with KeepBest (session 16, above).
lqr_gym/LinearTracking-v0:
  <<: *td3-default
  callback: *td3-keep-best

# PendulumBalance-v0, session 15: REST-SHIFTED BIAS-FREE ACTOR and a per-task Optuna recipe. The task observes
# (cos th, sin th, thdot), so the upright rest is o* = (1, 0, 0), not 0; policy_kwargs rest_observation makes the
# actor the bias-free network of o - o* (lqr_gym.rl.policies.Shift), so pi(o*) = 0. The default (MlpPolicy) rests
# 0.3-0.4 rad from upright (x600-1,300 iLQR's cost; results/tune/README.md, Session 15). Study
# 'td3_PendulumBalance-v0_20000_3seeds_100eps' in results/tune/studies.db (scripts/tune_zoo.sh td3-balance: TD3's
# wide space, 2e4 steps, tuning seeds 100-102, 100 episodes, Monte Carlo gap over iLQR's cost on the same episodes,
# J_ref = 0.0506; the default's recipe with this actor enqueued as #0, 1290): 30 trials (20 complete, 10 pruned),
# best #15: 0.78 (+20.0%, +33.8%, +180%). Fresh seeds 103-105 under a rule written before the study (mean log cost
# ratio below 0; scripts/bias_free_check.py --checks td3-balance -> results/rest_shifted_td3.md): J/J_iLQR
# 2.00, 14.4, 3.1e4 against the default's 573, 2907, 123 (mean log ratio -1.82): adopted. Not reliable: one fresh
# seed in three never balances, and seed 104 read 0.14 over iLQR at 1.5e4 steps before its last 5e3.
# Session 16: KEEPBEST (callback, lqr_gym.rl.training): the checkpoint with the lowest mean cost on 10 held-out
# selection episodes, scored every 2,000 steps and at the end (22,000 selection steps beside the 2e4-step budget).
# Paired check under a rule written before its runs (results/tune/README.md, Session 16;
# check_td3_balance_keepbest.jsonl; seeds 100-105): J/J_iLQR 0.96, 1.08, 2.25, 2.00, 14.4, 3.1e4 -> 0.98, 1.07,
# 1.88, 1.00, 0.84, 5588 (mean log ratio -0.90; results/keep_best_td3_balance.md). One seed in six never balances.
lqr_gym/PendulumBalance-v0:
  n_timesteps: 20000
  policy: 'BiasFreeMlpPolicy'
  learning_rate: !!float 9.05182460482161e-4
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 128
  gamma: 0.999623300494927
  noise_type: 'normal'
  noise_std: 0.11663661503399513
  train_freq: 8
  gradient_steps: 4
  tau: 0.016549840388049908
  target_policy_noise: 0.0641
  target_noise_clip: 0.16025
  policy_kwargs: "dict(net_arch=[32], rest_observation=[1.0, 0.0, 0.0])"
  callback:
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 2000
        n_eval_episodes: 10

# CartPoleBalance-v0, session 15: the same rest-shifted bias-free actor at the cart-pole's upright rest,
# o* = (x_c, xdot_c, cos th, sin th, thdot) = (0, 0, 1, 0, 0), and the best trial of the Optuna study
# 'td3_CartPoleBalance-v0_20000_3seeds_100eps' (scripts/tune_zoo.sh td3-cartpole; PendulumBalance's protocol, J_ref =
# 0.0657): 30 trials (15 complete, 15 pruned), NONE balanced; the best, #11, 2.5e4 x iLQR's cost (the zero policy's
# is ~2.9e4 x; the base entry, #0, 7.9e4 x). Fresh seeds 103-105 under the rule written before the study (mean
# log cost ratio below 0; scripts/bias_free_check.py --checks td3-cartpole -> results/rest_shifted_td3_cartpole.md):
# J/J_iLQR 9.9e4, 2.4e4, 1.9e4 against the default's 2.1e5, 1.1e4, 8.9e4 (mean log ratio -0.51): adopted by the
# rule. It leaves the track less often than the default; it does not balance.
lqr_gym/CartPoleBalance-v0:
  n_timesteps: 20000
  policy: 'BiasFreeMlpPolicy'
  learning_rate: lin_0.0001628
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 64
  gamma: 0.9992866249760688
  noise_type: 'normal'
  noise_std: 0.012785854423809034
  train_freq: 4
  gradient_steps: 4
  tau: 0.014075428011203605
  target_policy_noise: 0.02659
  target_noise_clip: 0.06647
  policy_kwargs: "dict(net_arch=[32], rest_observation=[0.0, 0.0, 1.0, 0.0, 0.0])"
