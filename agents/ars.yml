# ARS (sb3-contrib) with a linear policy for lqr_gym tasks, in rl-zoo3's format. rl-zoo3 trains ARS on one
# env (n_envs > 1 means asynchronous candidate evaluation there); `lqr-gym compare` uses one env too.
# RL units (issue #8): observations O(0.1-1), actions in [-1, 1], optimal gains ~0.1 (LinearPendulum-v0:
# K ~ [-0.137, -0.057]), so parameter noise and steps are ~0.05 and ~0.01; raw observations (no VecNormalize).
#
# `first `default` (session 2) = one shared recipe for every linear task, from scripts/tune.py on LinearPendulum-v0 (scripts/tune_linear.sh;
# study 'ars_LinearPendulum-v0_50000' in results/tune/studies.db, Optuna TPE + MedianPruner, objective = exact gap
# = mean episode sum of info["excess_cost"] / J* over 10 fixed episodes): 50,000 steps per trial, 15 trials (7
# complete, 8 pruned), 2026-12-16, commit 35cb599. Best complete trial #9: exact gap 0.126 (12.6%); its
# intermediate scores were 3.0%, 2.7%, 1.4% at 20k-40k steps — with a constant step size the last iterate wanders.
# (A pruned trial, #10, ended at 5.6%: the first study's pruner could stop a trial at its last report; fixed.)
# Raw best trial: results/tune/ars_LinearPendulum-v0.{yml,json}.
# HAND EDIT after the study: parameter noise and step size decay linearly (lin_) and the budget is doubled to
# 1e5 steps, checked with scripts/check_recipe.py (results/tune/check_ars_lin100k.jsonl, 20 episodes per score):
# LinearPendulum-v0 exact gaps 2.8%, 8.6%, 2.2% (seeds 0-2; the constant-step recipe at 50k: 5.0-18.0% over 5
# seeds in the gap table's first run); SmoothPendulum-v0 18%, 53%, 2780% (one seed never finds the sharp gain on
# the stored command); Laplacian-v0 176% (seed 0: 4 directions are too few for its 9 gains and the steps too
# small; 8 directions / 8 episodes / 2e5 steps reached 343%, results/tune/check_ars_8x4_200k.jsonl — not solved).
# (session 2 `default`: n_timesteps 1e5, n_delta 4, n_top 1, delta_std lin_0.046, learning_rate lin_0.0133,
# zero_policy True, n_eval_episodes 4.)
# Session 3 (2026-12-16): the recipe above reached only ~15 ARS iterations in its 1e5 steps (2 x 4 directions x 4
# episodes x 200 steps = 6,400 steps per iteration). A sweep with scripts/check_recipe.py (3 seeds each, exact gap
# at 8-10 checkpoints; raw lines in results/tune/check_ars_sweep3.jsonl)
# compared, at 2e5 steps (final exact gap per seed 0, 1, 2):
#   8 directions / top 8 / 1 episode / constant steps 0.03, 0.02:    LinearPendulum 17.5%, 7.8%, 6.1%; Laplacian 12.1%, 11.1%, 19.9%
#   8 directions / top 4 / 2 episodes / linear decay lin_0.05, lin_0.02: LinearPendulum 1.9%, 5.6%, 0.2%;  Laplacian 22.6%, 12.9%, 12.5%
#   4 directions / top 2 / 1 episode / linear decay lin_0.046, lin_0.0133: LinearPendulum 0.8%, 6.4%, 6.7%; Laplacian 30.1%, 17.0%, 24.3%
# and at 5e5 steps 8/4/2/linear decay: Laplacian 7.4%, 8.7%, 7.5% (8/8/1, lin_0.03 both: 10.9%, 21.9%, 22.8%),
# SmoothPendulum 22.5%, 30.9% (seeds 0, 1; the sweep was stopped there). The best STATIONARY linear policy (the
# class ARS's LinearPolicy searches) is exactly +5.46% on Laplacian-v0 (scripts/linear_policy_floor.py), so
# 7-9% there is 2-3 points from its floor.
# Session 3's `default` was 8 directions, top 4, 2 episodes per candidate, linearly decaying noise and step, 5e5
# steps (~78 iterations); the gap table's ARS column of session 3 ran it (LinearPendulum-v0 4.4-16.9% over 5 seeds).
# Session 4 (2026-12-16): 4 episodes per candidate and 1e6 steps (the same ~78 iterations, each candidate scored on
# twice the episodes, so the update direction is less noisy): LinearPendulum-v0 1.3%, 0.03%, 6.1% (seeds 0-2,
# results/tune/check_ars_4eps_1e6.jsonl; their exact gaps at 5e5 steps were 9.9%, 8.2%, 13.9%: with the step
# decaying linearly to 0 the iterate settles only near the end). Hand-chosen, not re-tuned by Optuna;
# ~110-230 s per run here. In the gap table (results/gap_table/gap_table.md, 500 episodes): LinearPendulum-v0
# +5.7% (5 seeds, +0.04% to +10.1%), within 20% on 8 of the 11 exact tasks.
# (session 4 `default`: n_timesteps 1e6, n_delta 8, n_top 4, delta_std lin_0.05, learning_rate lin_0.02,
# n_eval_episodes 4.)
# Session 6 (2026-12-23): `default` is the best trial of a multi-seed Optuna study, 'ars_LinearPendulum-v0_
# 300000_2seeds_100eps' in results/tune/studies.db (scripts/tune_zoo.sh ars): 3e5 steps per trial, training
# seeds 100 and 101 (the table uses 0-4), exact gap over 100 episodes, TPE + median pruner, noise and step
# constant or decayed linearly; 24 trials (16 complete, 8 pruned), 2 processes. Best trial #12: exact gap
# 0.0206 (+2.7% and +1.4%). Its first trial, enqueued by hand, was the session-4 recipe at this budget: 0.062
# (+8.9%, +3.6%). Same directions, top and episodes; 2.5x the noise and a third of the step, so a third of
# the budget suffices (~95 iterations). ~2,900 steps/s here while a second job ran. Raw best trial:
# results/tune/ars_LinearPendulum-v0.{yml,json} (session 2's study: ars_LinearPendulum-v0_50000.{yml,json}).
# Session 12 (2026-12-24): COMMON RANDOM NUMBERS on every exact task (the vec_env_wrapper below; a
# candidate count of 2 * n_delta, checked when the entry is read). sb3-contrib's ARS scores theta + nu*delta and
# theta - nu*delta on different start states, so near the optimum the antithetic difference is mostly
# start-to-start noise; lqr_gym.rl.common_starts.CommonStarts re-seeds the training env before each candidate
# so that all candidates of an iteration see the same starts (new ones each iteration). The task, its start
# distribution and every score are unchanged; rl-zoo3 applies the same key. Paired check before the table ran
# (each task's previous entry with and without, tuning seeds 100-102, 100 episodes;
# results/tune/check_ars_crn_pairs.jsonl, summarised by scripts/ars_common_starts.py ->
# results/ars_common_starts.md): lower with it in 21 of 24 (task, seed) pairs over 8 tasks; the gap x0.15
# (geometric mean; median x0.53). Seed means without -> with: LinearPendulum 2.6% -> 1.0%, Laplacian 8.6% ->
# 6.3% (its stationary floor is 5.46%), StochasticPendulum 3.6% -> 2.1%, AffinePendulum 6.6% -> 4.2%,
# TimeVarying 3.0% -> 0.06%, Delayed 1.1% -> 0.36%, RandomLQR 11.9% -> 0.00% (< 5e-5 on all three seeds);
# SmoothPendulum (fresh seeds 103-105) 4.2% -> 3.7% (two of three within 0.2 points).
# Rule written before the pairs ran: adopt on every exact task if the mean log ratio is below 0.
# `ars-recipe` is the recipe without the wrapper: the nonlinear tasks' entries (end of this file) build on it
# and keep their unwrapped recipes, which were not checked with common starts.
default: &ars-default
  <<: &ars-recipe
    n_envs: 1
    n_timesteps: !!float 3e5
    policy: 'LinearPolicy'
    n_delta: 8
    n_top: 4
    delta_std: lin_0.1272
    learning_rate: lin_0.006603
    zero_policy: True
    n_eval_episodes: 4
  vec_env_wrapper:
    - lqr_gym.rl.common_starts.CommonStarts:
        candidates_per_iteration: 16

# Session 3's recipe (5e5 steps, 2 episodes per candidate, noise lin_0.05, step lin_0.02) is kept for
# CartPoleBalance-v0 and PendulumSwingUp-v0 at the end of this file, pinned there: a linear policy in the
# observation cannot swing up, and on the cart-pole local search from zero is trapped (below).

# Session 17: KEEPBEST on every exact task (callback, lqr_gym.rl.training): the checkpoint with the lowest mean
# excess cost on 20 held-out selection episodes, scored every tenth of the budget and at the end, instead of the
# last iterate (up to 11 x 20 x 200 = 44,000 selection steps beside the budget; ARS's callback runs between its
# candidates' episodes and scores the mean policy). Paired check under a rule written before its runs
# (results/tune/README.md, Session 17; scripts/keep_best_check.py --algo ars -> results/keep_best_ars.md; tuning
# seeds 100-102, one run per seed gives both arms): the gap x 0.93 (mean log ratio -0.068 [-0.137, -0.000]),
# lower in 10 of 33 pairs, higher in 2, the last iterate kept in most others (ARS's iterate mostly improves to
# the end): e.g. StochasticPendulum 1.96% -> 1.70%, Laplacian 6.15% -> 6.00%, TimeVarying 0.13% -> 0.10%;
# BrokenMotor 1.82% -> 1.93%. Adopted on all eleven; `default` itself has no callback (PendulumTracking-v0 and
# CartPoleSwingUp-v0, outside the table, still use it as it was), `ars-exact` is the default with it.
# LinearPendulum-v0: the task the recipe was tuned on (the same entry).
lqr_gym/LinearPendulum-v0: &ars-exact
  <<: *ars-default
  callback: &ars-keep-best
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 30000
        n_eval_episodes: 20

# The exact tasks the default serves as it is.
lqr_gym/LinearQuadratic-v0:
  <<: *ars-exact

lqr_gym/StochasticPendulum-v0:
  <<: *ars-exact

lqr_gym/LinearTracking-v0:
  <<: *ars-exact

lqr_gym/BrokenMotorPendulums-v0:
  <<: *ars-exact

# Laplacian-v0 and RandomLQR-v0 (9 and 8 gains; LinearPendulum-v0 has 2): session 4's recipe (1e6 steps, noise
# lin_0.05, step lin_0.02), kept per task because the session-6 default's 3e5 steps are too few for them. This
# was noticed in the gap table (Laplacian +9.8% -> +66.1%, RandomLQR +7.1% -> +23.5%, seed means; commit
# 221443c) and then checked on the tuning seeds 100, 101, which the table never uses, with 100 episodes
# (results/tune/check_ars_multigain_{new3e5,old1e6}.jsonl): Laplacian 67%, 84% with the default against 9.4%
# and 8.7% with this recipe; RandomLQR 14.6%, 20.1% with the default against 14.6%, 11.5% with this recipe
# (session 7; weak evidence: two seeds, one a tie; its gap-table seeds are +1.0% to +10.1%). BrokenMotorPendulums-v0 (8
# gains, but two decoupled copies of LinearPendulum-v0) improved with the default (+9.6% -> +2.1%).
lqr_gym/Laplacian-v0: &ars-session4
  <<: *ars-default
  n_timesteps: !!float 1e6
  callback:
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 100000
        n_eval_episodes: 20
  delta_std: lin_0.05
  learning_rate: lin_0.02

lqr_gym/RandomLQR-v0:
  <<: *ars-session4

# AffinePendulum-v0: the optimum is affine (u = Kx + k, k != 0: the offset c of (2.3.1)), and sb3-contrib's
# LinearPolicy has no bias by default (with_bias=False): the best bias-free linear policy is +164.7% there
# against +1.96% with a bias (scripts/linear_policy_floor.py; the default recipe's 3 seeds: +167% to +1056%).
# Its noise, step, directions and episodes per candidate come from a local study (session 8, 2026-12-23;
# scripts/tune_zoo.sh ars-affine-local: tune.py --base task --space local, noise and step within x/3..3x of this
# entry's previous values with their linear decay, 4/8/16 directions with the top half, 2/4/8 episodes; seeds
# 100-102, 3e5 steps, exact gap over 100 episodes, TPE + median pruner). 11 trials (7 complete, 1 pruned,
# 3 interrupted: stopped for time). Trial #0 was the previous entry (the default with a bias), enqueued: 0.104
# (seeds +10.1%, +10.1%, +11.0%). Best #2: 0.0656 (+6.9%, +5.9%, +6.9%); the next best #8 and #3 read 0.079 and
# 0.080. Adopted in session 9 before the table's seeds ran. Raw record: results/tune/ars_AffinePendulum-v0_local.{yml,json}.
lqr_gym/AffinePendulum-v0:
  <<: *ars-default
  callback: *ars-keep-best
  n_delta: 8
  n_top: 4
  delta_std: lin_0.1014
  learning_rate: lin_0.007191
  n_eval_episodes: 2
  policy_kwargs: "dict(with_bias=True)"

# TimeVaryingPendulum-v0 and DelayedPendulum-v0 (session 7, 2026-12-23): per-task Optuna studies with THREE
# tuning seeds (100, 101, 102; the gap table uses 0-2), 3e5 steps per trial, exact gap over 100 episodes, TPE +
# median pruner, the default's search space (scripts/tune_zoo.sh ars-timevarying / ars-delayed; TimeVarying with
# the gap table's observe_time=True, tune.py --env-kwargs). Trial #0 of each was the default, enqueued: 0.0757
# (TimeVarying) and 0.0485 (Delayed). After 4-5 random trials (all 12x-200x J*: the space is wide), the default
# with noise 0.2 / 0.08 / step 0.012 / 0.0035 / 16 directions, then noise 0.05, were enqueued by hand. Noise
# 0.08 and 0.05 beat 0.1272 on both tasks; nothing TPE sampled came close. Raw records:
# results/tune/ars_TimeVaryingPendulum-v0_observe_time.{yml,json}, results/tune/ars_DelayedPendulum-v0.{yml,json}.
# TimeVarying: 18 trials (13 complete, 4 pruned, 1 interrupted); best #16 (noise lin_0.05): 0.0302
#   (seeds +3.3%, +4.4%, +1.4%); noise lin_0.08 (#12) read 0.0322.
lqr_gym/TimeVaryingPendulum-v0:
  <<: *ars-default
  callback: *ars-keep-best
  delta_std: lin_0.05

# Delayed: best #9 (noise lin_0.08): 0.0114 (seeds +0.6%, +0.3%, +2.5%); noise lin_0.05 (#13) read 0.0357.
lqr_gym/DelayedPendulum-v0:
  <<: *ars-default
  callback: *ars-keep-best
  delta_std: lin_0.08

# SmoothPendulum-v0 (session 7): the same protocol (scripts/tune_zoo.sh ars-smooth), 8 trials, stopped for
# time after 6 finished (5 complete, 1 pruned, 2 interrupted). Its optimum is ~6x sharper than LinearPendulum-
# v0's along the stiffest gain direction (scripts/gain_sensitivity.py), and the noise was enqueued by hand
# in decreasing steps: lin_0.1272 (the default) 0.430, lin_0.08 0.230, lin_0.05 0.113 (best, #2: seeds
# +8.5%, +6.5%, +18.7%), lin_0.03 18.7 (2 of 3 seeds never left the zero policy's cost), lin_0.02 pruned (28x).
# The one sampled (random start-up) trial that completed: 24x. Raw record: results/tune/ars_SmoothPendulum-v0.{yml,json}.
# NOT ADOPTED: in the gap table (seeds 0-2) lin_0.05 read +10.0%, +13.8% and +2,858% (seed 0 never left the
# zero policy's cost, 28.9x J*, in 3e5 steps; seeds 1 and 2 left it only after 6e4-9e4 steps), mean +962%
# against the default's +57% (+43.6% to +67.5%). The zero policy sits on a plateau that small noise crosses
# late or never, as lin_0.03 showed on 2 of 3 tuning seeds. So SmoothPendulum-v0 keeps the default; choosing
# that after seeing the table's seeds is a selection on them (over all 6 seeds: the default ~41-68% on each,
# lin_0.05 6.5-18.7% on 5 and a failure on 1).
# Session 11 (2026-12-24): the local study resumed (scripts/tune_zoo.sh ars-smooth-local, 'ars_SmoothPendulum-v0_
# 300000_3seeds_100eps_local': tune.py --space local around the default, seeds 100-102, 3e5 steps, 100 episodes;
# two processes), 33 trials (13 complete, 14 pruned, 6 failed/interrupted). Three trials were enqueued by hand:
# noise lin_0.05 with 16 directions / 2 episodes per candidate (#3), 16 / 4 (#4) and 8 / 2 (#5), on the idea that
# more directions per iteration leave the zero policy's plateau sooner: #3 0.167 (+21.0%, +13.1%, +16.0%; the
# default, #0, 0.430), #4 0.443 (one seed left the plateau late: +111%), #5 0.233. TPE then found #3's shape
# with a smaller step: #15 (noise lin_0.0635, step lin_0.0047) 0.068 (+5.8%, +4.8%, +9.7%), #26 0.070, #20
# 0.077, and the best, #22 (noise lin_0.0592, step lin_0.0039) 0.045 (+4.6%, +5.8%, +3.3%). Less noise than
# that risks the plateau: #30 (0.048) left two of three seeds there (6.6x, 29x J*).
# Three adoptions, each checked on fresh seeds 103-105 before its table run:
#   #3: +15.8%, +7.2%, +15.2%; gap table +20.1% (+17.4%, +23.8%, +19.1%). #15 had finished before that run
#       and was missed.
#   #15: rule fixed before its check: adopt if it beats #3 on the same fresh seeds. +12.3%, +5.6%, +8.6%
#       (mean 0.088 against 0.127): gap table +11.4% (+13.5%, +11.5%, +9.2%).
#   #22 (this entry; found after #15's table run, the study continued): rule fixed before its check: adopt if
#       it beats #15 there with no seed on the plateau. +4.8%, +4.9%, +2.9% (mean 0.042): adopted.
# (results/tune/check_ars_smooth_trial{3,15,22}_fresh_seeds.jsonl.) Longer variants of #3 on the tuning seeds
# (results/tune/check_ars_smooth_16dir_{4,8}eps_6e5.jsonl): 6e5 steps with 4 episodes +8.3%, +15.9%, +13.1%;
# with 8 episodes two of three seeds stayed on or near the plateau (28x, 23x J*).
# Raw record: results/tune/ars_SmoothPendulum-v0_local.{yml,json}.
lqr_gym/SmoothPendulum-v0:
  <<: *ars-default
  callback: *ars-keep-best
  n_delta: 16
  n_top: 8
  delta_std: lin_0.05921
  learning_rate: lin_0.003898
  n_eval_episodes: 2
  vec_env_wrapper:
    - lqr_gym.rl.common_starts.CommonStarts:
        candidates_per_iteration: 32

# PendulumBalance-v0 (session 6, 2026-12-23): Optuna study 'ars_PendulumBalance-v0_200000_2seeds_50eps' in
# results/tune/studies.db (scripts/tune_zoo.sh ars-balance): 2e5 steps per trial, training seeds 100 and 101,
# Monte Carlo gap over 50 episodes against iLQR's mean cost on the same episodes (tune.py --reference-agent
# ilqr, J_ref = 0.0512), the search space in units of the 10 N·m action bound. 20 trials (13 complete, 7
# pruned); the best, #2, is the enqueued hand guess (noise lin_2, step lin_1): +9.1% and +7.4% over iLQR
# (mean 0.082). The next best were 0.28 and 0.48; 8 of the 20 never stabilised (> 1e4 x J_ref). The old
# entry (the linear tasks' noise 0.05 / step 0.02) moved the ~20 N·m/rad gain too slowly: +8.1e5%.
# Raw best trial: results/tune/ars_PendulumBalance-v0.{yml,json}. NOT reliable across seeds: the gap
# table's seeds 0-2 never balance (mean cost 1,160-1,440, i.e. ~2e4 x iLQR; the old entry's ~500-1,000), and
# a rerun of seeds 100 and 0 (results/tune/check_ars_balance_seeds.jsonl) reproduced +9.1% and failed on 0:
# the recipe balances on 2 of 5 seeds.
lqr_gym/PendulumBalance-v0:
  <<: *ars-recipe
  n_timesteps: 200000
  n_delta: 8
  n_top: 4
  delta_std: lin_2
  learning_rate: lin_1
  n_eval_episodes: 2

# CartPoleBalance-v0: session 3's recipe, not tuned. The session-6 study (same protocol as PendulumBalance-v0,
# 'ars_CartPoleBalance-v0_200000_2seeds_50eps', stopped after 11 trials) found no stabilising recipe: best
# 1.4e4 x J_ref. scripts/balance_gain_barrier.py shows why: 5-30% of the LQR gain pushes the cart off the
# track (every episode exits, 6-8x the zero policy's cost) before 50% catches the pole, so local search
# from the zero policy is pushed back to zero.
lqr_gym/CartPoleBalance-v0:
  <<: *ars-recipe
  n_timesteps: !!float 5e5
  delta_std: lin_0.05
  learning_rate: lin_0.02
  n_eval_episodes: 2

lqr_gym/PendulumSwingUp-v0:
  <<: *ars-recipe
  n_timesteps: !!float 5e5
  delta_std: lin_0.05
  learning_rate: lin_0.02
  n_eval_episodes: 2
