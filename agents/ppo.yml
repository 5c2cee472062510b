# PPO hyperparameters for lqr_gym tasks, in rl-zoo3's format (read by `lqr-gym compare`, and by rl-zoo3:
#   python -m rl_zoo3.train --algo ppo --env lqr_gym/LinearPendulum-v0 --gym-packages lqr_gym \
#       --conf-file agents/ppo.yml
# The linear tasks are in RL units (issue #8): observations O(0.1-1), actions in [-1, 1], and the optimal actions
# are small (|u| ~ 0.02 on LinearPendulum-v0, gains ~0.1), so the recipe is a linear actor u = Wx (the optimum is
# linear) with an MLP critic and an initial exploration std of e^-3.2 ~ 0.04 (SB3's sigma = 1 buries the
# optimal actions in noise; the first trials with log_std_init in [-3, 0] all ended at exact gaps of 12-60).
#
# `default` = one shared recipe for every linear task, tuned on LinearPendulum-v0 by scripts/tune.py
# (scripts/tune_linear.sh; study 'ppo_LinearPendulum-v0_50000' in results/tune/studies.db, Optuna TPE +
# MedianPruner, objective = exact gap = mean episode sum of info["excess_cost"] / J* over 10 fixed episodes):
# 50,000 steps per trial, 12 trials (10 complete, 2 pruned), 2026-12-16, commit 35cb599. Best trial #7: exact
# gap 1.74 (174%) at the end of its budget (0.17 at 30k steps, then worse: a constant rate this high drifts).
# results/tune/ppo_LinearPendulum-v0.{yml,json} hold the raw best trial. Validation on the other exact tasks:
# results/gap_table/gap_table.md. No VecNormalize (the tuner preferred none) and no horizon curricula.
default: &ppo-default
  n_envs: 8
  n_timesteps: 50000
  policy: 'MlpPolicy'
  n_steps: 256
  batch_size: 64
  gamma: 0.985
  gae_lambda: 0.914
  n_epochs: 5
  learning_rate: !!float 7.49e-3
  ent_coef: !!float 5.4e-5
  clip_range: 0.2
  max_grad_norm: 1.93
  policy_kwargs: "dict(net_arch=dict(pi=[], vf=[64, 64]), log_std_init=-3.153)"

# LinearPendulum-v0: the task the recipe was tuned on (the same entry).
lqr_gym/LinearPendulum-v0:
  <<: *ppo-default

# Nonlinear tasks (not retuned yet for issue #9; they come after the linear ones).
# PendulumSwingUp-v0: rl-zoo3's tuned Pendulum-v1 recipe (same physics family, |u| <= 3, T = 100).
lqr_gym/PendulumSwingUp-v0:
  n_envs: 4
  n_timesteps: !!float 6e4
  policy: 'MlpPolicy'
  n_steps: 1024
  gae_lambda: 0.95
  gamma: 0.9
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: !!float 1e-3
  clip_range: 0.2
  use_sde: True
  sde_sample_freq: 4
