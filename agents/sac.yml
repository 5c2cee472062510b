# SAC hyperparameters for lqr_gym tasks, in rl-zoo3's format. RL units (issue #8): observations O(0.1-1), actions
# in [-1, 1], optimal actions ~0.02 on LinearPendulum-v0.
#
# Affordable on 2 cores (scripts/bench_offpolicy.py, results/bench_offpolicy.json, load ~6-7 on 2 cores): SAC
# runs at 40 steps/s with rl-zoo3's 256x256 networks, 83 with [64, 64] (train_freq 1 / gradient_steps 1; 4/4 is
# no faster) and ~210-230 with one update per 4 env steps (train_freq 8 / gradient_steps 2, or 4 envs with
# gradient_steps 1).
#
# `default` = SB3's SAC with rl-zoo3's Pendulum-v1 learning rate (1e-3) and a [64, 64] network, one update per
# env step, 5,000 steps. It was NOT found by the tuner: scripts/tune.py's study 'sac_LinearPendulum-v0_5000'
# (results/tune/studies.db; 5,000 steps per trial, 14 trials (5 complete, 8 pruned, 1 interrupted), train_freq 4/8 with 0.25-1
# updates per env step, [32] or [64, 64] networks, tuned target entropy; 2026-12-16, commit 35cb599) found no
# trial better than an exact gap of 6.36 (636%) on LinearPendulum-v0 — every trial's score swung by 10-1000x
# between its checkpoints. This entry, checked with scripts/check_recipe.py (results/tune/check_sac_default64.jsonl):
# exact gap 0.68 and 1.27 on two seeds after 5,000 steps (122 steps/s). Validation on the other exact tasks:
# results/gap_table/gap_table.md.
# Session 4 (2026-12-16): SB3's automatic entropy targets -dim(A), which keeps the policy's std near 0.1-0.2 in
# RL units, several times the optimal actions (|u*| ~ 0.02-0.05 on LinearPendulum-v0); the critic then learns the
# Q-function of a very noisy policy, and in the 20k-step check above SAC collapsed after ~10k steps. A lower target
# entropy (-3 per action dimension) fixed it (scripts/check_recipe.py, 20,000 steps, exact gap on 20 episodes at
# 2.5k-step checkpoints; raw lines in results/tune/check_sac_target_entropy.jsonl and check_offpolicy_noise.jsonl):
#   LinearPendulum-v0, target -3: final 2.8%, 15.7% (seeds 0, 1; at 5k steps 32%, 10%; at 10k 4.5%, 20%)
#                      target -5: final 3.4%, 5.0%  (seeds 0, 1; noisier in between: up to 87% at 15k)
#                      target -1 (SB3's default, check_sac_20k.jsonl): 1,028%, 1,091%
#   AffinePendulum-v0, target -3: 16.5% (seed 0);  Laplacian-v0 (m = 3), target -9: 72% (seed 0; 295% at 2.5k)
# Tanh instead of ReLU networks was worse (11x J* at 20k; check_offpolicy_tanh.jsonl).
# `default` is now that recipe: target entropy -3 per action dimension (the tasks with m > 1 have their own
# entries below: rl-zoo3's target_entropy is one number), 20,000 steps (~110-190 steps/s here with a second job
# on the other core: ~2-3 min per run). Hand-chosen from these 6 runs, not re-tuned by Optuna. In the gap table
# (results/gap_table/gap_table.md, 500 episodes): LinearPendulum-v0 +15.6% (5 seeds, +5.4% to +31.3%), within
# 20% on 4 of the 11 exact tasks; Laplacian-v0 +77.5%.
default: &sac-default
  n_timesteps: 20000
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-3
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  target_entropy: -3.0
  policy_kwargs: "dict(net_arch=[64, 64])"

# Session 17: KEEPBEST on every exact task (callback, lqr_gym.rl.training): the checkpoint with the lowest mean
# excess cost on 20 held-out selection episodes, scored every tenth of the budget and at the end, instead of the
# last iterate (up to 11 x 20 x 200 = 44,000 selection steps beside the budget). Paired check under a rule written
# before its runs (results/tune/README.md, Session 16; scripts/keep_best_check.py --algo sac ->
# results/keep_best_sac.md; tuning seeds 100-102, one run per seed gives both arms): lower in 19 of 33 pairs, the
# gap x 0.79 (geometric mean; mean log ratio -0.24 [-0.42, -0.05]); e.g. LinearPendulum 4.7% -> 2.4%, Stochastic
# 10.4% -> 5.5%, TimeVarying 15.1% -> 11.3%. Adopted on all eleven (the anchor is defined on StochasticPendulum-v0's).
# The default itself is unchanged: the nonlinear tasks below use their own entries.

# m = 3: -3 per action dimension. Session 15: the bias-free actor (below), under a rule written before its runs
# (results/tune/README.md, Session 15, decided per task; scripts/bias_free_check.py --checks sac3 ->
# results/bias_free_sac_3.md; tuning seeds 100-102, 20k steps, 100 episodes): 104%, 107%, 92.9% -> 53.8%,
# 44.0%, 66.1% (mean log ratio -0.63).
# Session 19: 8e4 steps (KeepBest every 8e3, a tenth) instead of 2e4, under a rule written before its runs
# (results/tune/README.md, Session 19; scripts/bias_free_check.py --checks sac-laplacian-budget ->
# results/budget_sac_laplacian.md; seeds 100-105, 100 episodes): every table unit was still falling at 2e4 steps;
# 53.8%, 41.0%, 61.8%, 40.3%, 58.1%, 42.5% -> 26.6%, 45.6%, 31.0%, 28.5%, 33.9%, 26.3% (the gap x 0.64, lower in 5
# of 6; seed 101's 4e4 checkpoint read 1,012%: the constant rate is not stable over the longer run everywhere).
lqr_gym/Laplacian-v0:
  <<: *sac-default
  n_timesteps: 80000
  target_entropy: -9.0
  policy: 'BiasFreeMlpPolicy'
  callback:
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 8000
        n_eval_episodes: 20

# StochasticPendulum-v0, session 15: the bias-free actor under the same rule: 9.3%, 20.3%, 23.4% -> 2.1%, 25.2%,
# 4.0% (mean log ratio -1.02). The optimum u* = K_t x is unchanged by the process noise (certainty equivalence).
lqr_gym/StochasticPendulum-v0:
  <<: *sac-default
  policy: 'BiasFreeMlpPolicy'
  callback: &sac-keep-best
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 2000
        n_eval_episodes: 20

# m = 2.

# Session 13 (2026-12-24): BIAS-FREE ACTOR (policy 'BiasFreeMlpPolicy', lqr_gym.rl.policies: no bias in the
# actor's mean path, so pi(0) = 0; rl-zoo3 needs `--gym-packages lqr_gym lqr_gym.rl.policies`) on RandomLQR-v0,
# LinearPendulum-v0 (and LinearQuadratic-v0 with units='rl', the same training) and DelayedPendulum-v0, the
# entries' recipes otherwise. Paired check under a rule written before the runs (results/tune/README.md, Session
# 13; scripts/bias_free_check.py -> results/bias_free_sac.md; tuning seeds 100-102, 20k steps, 100 episodes):
# lower in 9 of 9 pairs, the gap x 0.16 (geometric mean); seed means MlpPolicy -> bias-free: RandomLQR 33.5% ->
# 4.2%, LinearPendulum 142% -> 4.7%, Delayed 57.1% -> 10.1%. The other exact tasks were not checked (SAC costs
# ~10x TD3 per run here) and keep MlpPolicy; tests/test_policies.py checks these entries against the optimum.
lqr_gym/RandomLQR-v0:
  <<: *sac-default
  target_entropy: -6.0
  policy: 'BiasFreeMlpPolicy'
  callback: *sac-keep-best

lqr_gym/LinearPendulum-v0: &sac-bias-free
  <<: *sac-default
  policy: 'BiasFreeMlpPolicy'
  callback: *sac-keep-best

lqr_gym/LinearQuadratic-v0:
  <<: *sac-bias-free

lqr_gym/DelayedPendulum-v0:
  <<: *sac-bias-free

# Session 14 (2026-12-24): the bias-free actor on BrokenMotorPendulums-v0 and SmoothPendulum-v0, under a second
# rule written before its runs (results/tune/README.md, Session 13; scripts/bias_free_check.py --checks sac2 ->
# results/bias_free_sac_2.md; tuning seeds 100-102): mean log ratio -1.01 over the 6 pairs, rule met for both
# tasks together. BrokenMotor 154.9% -> 13.9% (seed means); SmoothPendulum stays on the exit plateau
# with either actor (1542% -> 1778%): adopted there by the rule, not because it helps.
# m = 2.
lqr_gym/BrokenMotorPendulums-v0:
  <<: *sac-bias-free
  target_entropy: -6.0

# SmoothPendulum-v0, session 20: SAC's first study on this task (scripts/tune_zoo.sh sac-smooth; the wide SAC
# space with the bias-free actor kept, 2e4 steps, tuning seeds 100-102, 100 episodes; 14 trials, 10 complete, 2
# pruned, 2 interrupted when stopped for time; results/tune/sac_SmoothPendulum-v0.{yml,json}). Best, #1: exact gap
# 0.861 (1.27, 0.32, 0.99), against ~17.6 for the entry before (every earlier SAC run there stayed at 17-18x J*).
# Adopted under a rule written before the study ran (results/tune/README.md, Session 20; scripts/bias_free_check.py
# --checks sac-smooth-study -> results/study_sac_smooth.md; fresh seeds 103-105, both arms with KeepBest): mean exact
# gap 17.3 -> 7.43 (seeds 17.4, 17.2, 17.4 -> 1.07, 1.29, 19.9: one seed in three stays on the plateau). Slower
# than the default here (~65-80 steps/s beside a second job, against ~130). The trial's values to full precision,
# as checked; KeepBest kept.
# Session 22: 8e4 steps (KeepBest every 8e3) instead of 2e4, under a rule written before its runs
# (results/tune/README.md, Session 22; scripts/bias_free_check.py --checks sac-smooth-budget ->
# results/budget_sac_smooth.md; seeds 100-105, 100 episodes): every run that left the plateau was still falling at
# 2e4; 1.12, 0.30, 0.99, 1.07, 1.29, 19.9 -> 0.082, 0.189, 0.168, 0.173, 0.251, 17.4 x J* (lower in 6 of 6).
# Seed 105 stays on the exit plateau with either budget. ~50-59 steps/s two runs at a time on session
# 22's (slow) machine, ~25 min per run.
# Session 24: the rate decaying linearly to 0 (lin_1.5328679059088937e-4) at 8e4 steps did not meet its rule
# (results/tune/README.md, Session 24; scripts/bias_free_check.py --checks sac-smooth-decay ->
# results/decay_sac_smooth.md; seeds 100-105): 0.082, 0.189, 0.168, 0.173, 0.251, 17.4 -> 0.799, 0.649, 0.250,
# 0.770, 0.543, 0.278 (the gap x 1.40, lower on 1 of 6: only seed 105, which the decay took off the exit
# plateau). The constant rate stays.
lqr_gym/SmoothPendulum-v0:
  <<: *sac-bias-free
  n_timesteps: 80000
  callback:
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 8000
        n_eval_episodes: 20
  learning_rate: !!float 1.5328679059088937e-4
  learning_starts: 1000
  batch_size: 128
  gamma: 0.9833954671752481
  tau: 0.010821864859717728
  train_freq: 8
  gradient_steps: 8
  target_entropy: -3.05
  ent_coef: 'auto_0.1068'

# TimeVaryingPendulum-v0 (the gap table trains it with observe_time=True): twice the default's budget. Session 12's
# check (scripts/check_recipe.py, results/tune/check_sac_budget_4e4.jsonl; tuning seeds 100-102, 100 episodes,
# one 40k-step run per seed scored every 5k steps), under a rule written before the runs (adopt 40k if its seed
# mean is below the same runs' 20k checkpoint): exact gap 0.609 -> 0.199, 0.107 -> 0.090, 0.227 -> 0.163 (mean
# 0.314 -> 0.151). The same check on DelayedPendulum-v0 did not meet the rule (0.571 -> 0.617), so it keeps 20k.
# Hand-chosen budget, not tuned by Optuna; ~70 steps/s here (~10 min per seed).
lqr_gym/TimeVaryingPendulum-v0:
  <<: *sac-default
  n_timesteps: 40000
  callback:
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 4000
        n_eval_episodes: 20

# AffinePendulum-v0 and LinearTracking-v0 (session 17): the default with KeepBest.
lqr_gym/AffinePendulum-v0:
  <<: *sac-default
  callback: *sac-keep-best

lqr_gym/LinearTracking-v0:
  <<: *sac-default
  callback: *sac-keep-best

# Nonlinear tasks: session 3's default (SB3's target entropy -dim(A), 5,000 steps), untuned for them. Their
# actions are physical torques and forces with optimal values across the whole Box, where SB3's target fits.
# CartPoleBalance-v0, session 15: the rest-shifted bias-free actor at the cart-pole's upright rest (0, 0, 1, 0, 0),
# under a rule written before its runs (results/tune/README.md, Session 15; check_sac_cartpole_rest.jsonl ->
# results/rest_shifted_sac_cartpole.md; tuning seeds 100-102, 5k steps, 100 episodes): J/J_iLQR 2.05e4, 1.70e5,
# 1.71e5 -> 1.73e4, 3.10e4, 5.68e4 (mean log ratio -0.99). Adopted by the rule; no seed balances with either actor.
# The anchor is session 3's recipe with this actor; PendulumSwingUp-v0 below sets SB3's MlpPolicy back.
lqr_gym/CartPoleBalance-v0: &sac-session3
  n_timesteps: 5000
  policy: 'BiasFreeMlpPolicy'
  learning_rate: !!float 1e-3
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[64, 64], rest_observation=[0.0, 0.0, 1.0, 0.0, 0.0])"

# PendulumBalance-v0, session 15: the REST-SHIFTED BIAS-FREE ACTOR (policy_kwargs rest_observation: the actor is
# the bias-free network of o - o*, o* = (1, 0, 0) the upright at rest, so pi(o*) = 0; lqr_gym.rl.policies), session
# 3's recipe otherwise. Paired check under a rule written before the runs (results/tune/README.md, Session 15;
# check_sac_balance_rest.jsonl; tuning seeds 100-102, 5k steps, 100 episodes, Monte Carlo gap over iLQR's
# 0.063): MlpPolicy 2.9e6%, 2.0e4%, 2.4e4% -> shifted +13.8%, -13.3%, 4.1e4% (mean log cost ratio -5.0).
# Session 16: KEEPBEST (callback, lqr_gym.rl.training): the checkpoint with the lowest mean cost on 10 held-out
# selection episodes, scored every 500 steps and at the end, instead of the last iterate (22,000 selection steps
# beside the 5e3-step budget). Paired check under a rule written before its runs (results/tune/README.md, Session
# 16; check_sac_balance_keepbest.jsonl; seeds 100-105): J/J_iLQR 1.14, 0.87, 409, 1.11, 4.51, 296 -> 1.13, 0.87,
# 152, 1.11, 4.39, 218 (mean log ratio -0.22; results/keep_best_sac_balance.md). Two seeds in six never balance.
lqr_gym/PendulumBalance-v0:
  <<: *sac-session3
  policy: 'BiasFreeMlpPolicy'
  policy_kwargs: "dict(net_arch=[64, 64], rest_observation=[1.0, 0.0, 0.0])"
  callback:
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 500
        n_eval_episodes: 10

# PendulumSwingUp-v0 (session 5): SB3's SAC ([64, 64], target entropy -1) trained from *exploring starts*:
# x0_std = 2 rad around hanging in the training env only (env_kwargs shape training; every score is taken on
# the benchmark's start). From the benchmark start alone SAC never learned to pump (+350% over iLQR after 20k
# steps, check_swingup_sac_fixedstart.jsonl), nor with the time observed (SAC +328%, TD3 +213%,
# check_swingup_observe_time.jsonl); with exploring starts it stayed at +218% to +374% for 40k steps and
# reached +16.9% over iLQR at 50k (seed 0, 20 episodes; check_swingup_exploring_starts{,_50k}.jsonl).
# 80,000 steps (~140 steps/s here: ~10 min per seed) for margin. Hand-chosen from these 5 runs, not tuned.
# Outcome: +7.9%, +5.5%, +272% over iLQR in the gap table (seeds 0-2); +134%, +41% on seeds 3, 4
# (check_swingup_sac_80k_seeds34.jsonl). Unreliable: 2 of 5 seeds within 10%.
# Session 17: KEEPBEST (the checkpoint with the lowest mean cost on 10 held-out selection episodes from the task's
# own start, scored every 8,000 steps and at the end; 11,000 selection steps beside the budget). Paired check
# under a rule written before its runs (results/tune/README.md, Session 17; check_sac_swingup_keepbest.jsonl ->
# results/keep_best_sac_swingup.md; seeds 100-105, 100 episodes, one run per seed gives both arms): J/J_iLQR
# 1.688, 1.082, 1.023, 3.014, 1.469, 2.890 -> 1.683, 1.061, 1.023, 3.014, 1.462, 2.340 (mean log ratio -0.040
# [-0.128, +0.049]). Adopted by the rule; still 2 of 6 seeds within 10%: a seed that never swings up well has no
# good checkpoint to keep.
lqr_gym/PendulumSwingUp-v0:
  <<: *sac-session3
  policy: 'MlpPolicy'
  policy_kwargs: "dict(net_arch=[64, 64])"
  n_timesteps: 80000
  env_kwargs:
    x0_std: 2.0
  callback:
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 8000
        n_eval_episodes: 10
