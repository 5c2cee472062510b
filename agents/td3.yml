# TD3 hyperparameters for lqr_gym tasks, in rl-zoo3's format. RL units (issue #8): observations O(0.1-1), actions
# in [-1, 1], optimal actions ~0.02 on LinearPendulum-v0, hence exploration noise sigma ~0.03.
#
# Affordable on 2 cores (scripts/bench_offpolicy.py, results/bench_offpolicy.json, load ~7 on 2 cores): TD3 runs
# at 24 steps/s with 256x256 networks, ~60 with [64, 64] at one update per env step, ~220 at one update per 4
# env steps; this entry (train_freq 4, gradient_steps 2: 0.5 updates per env step) trained at ~400 steps/s.
#
# `default` = one shared recipe for every linear task, tuned on LinearPendulum-v0 by scripts/tune.py
# (scripts/tune_linear.sh; study 'td3_LinearPendulum-v0_5000' in results/tune/studies.db, Optuna TPE +
# MedianPruner, objective = exact gap = mean episode sum of info["excess_cost"] / J* over 10 fixed episodes):
# 5,000 steps per trial, 19 trials (13 complete, 6 pruned), 2026-12-16, commit 35cb599. Best trial #18: exact
# gap 2.14 (214%) at the end; its checkpoints read 5.9, 0.13, 0.33, 1.6 — TD3's score swings between
# evaluations, so one trial's final value is a noisy objective. (SB3's defaults with [64, 64] and noise 0.03,
# one update per env step: 5.5 on seed 0, results/tune/check_td3_default64.jsonl.) Raw best trial:
# results/tune/td3_LinearPendulum-v0.{yml,json}. Validation: results/gap_table/gap_table.md.
default: &td3-default
  n_timesteps: 5000
  policy: 'MlpPolicy'
  learning_rate: lin_0.002189
  buffer_size: 100000
  learning_starts: 100
  batch_size: 64
  gamma: 0.99977
  noise_type: 'normal'
  noise_std: 0.0296
  train_freq: 4
  gradient_steps: 2
  tau: 0.0253
  policy_kwargs: "dict(net_arch=[64, 64])"
