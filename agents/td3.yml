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
lqr_gym/LinearPendulum-v0: &td3-bias-free
  <<: *td3-default
  policy: 'BiasFreeMlpPolicy'

lqr_gym/LinearQuadratic-v0:
  <<: *td3-bias-free

lqr_gym/Laplacian-v0:
  <<: *td3-bias-free

lqr_gym/StochasticPendulum-v0:
  <<: *td3-bias-free

lqr_gym/SmoothPendulum-v0:
  <<: *td3-bias-free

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
