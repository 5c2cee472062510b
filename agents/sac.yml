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
default: &sac-default
  n_timesteps: 5000
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-3
  buffer_size: 100000
  learning_starts: 100
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[64, 64])"
