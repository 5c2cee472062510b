# PPO hyperparameters for lqr_gym tasks, in rl-zoo3's format (read by `lqr-gym compare`, and by rl-zoo3:
#   python -m rl_zoo3.train --algo ppo --env lqr_gym/LinearPendulum-v0 --gym-packages lqr_gym \
#       --conf-file agents/ppo.yml
# The linear tasks are in RL units (issue #8): observations O(0.1-1), actions in [-1, 1], and the optimal actions
# are small (|u| ~ 0.02 on LinearPendulum-v0, gains ~0.1), so the initial exploration std is e^-3.15 ~ 0.04 (SB3's
# sigma = 1 buries the optimal actions in noise; the first trials with log_std_init in [-3, 0] all ended at exact
# gaps of 12-60).
#
# `default` = one shared recipe for every linear task, tuned on LinearPendulum-v0 by scripts/tune.py (session 5,
# 2026-12-16): study 'ppo_LinearPendulum-v0_100000_2seeds' in results/tune/studies.db, Optuna TPE +
# MedianPruner, objective = mean over training seeds 100 and 101 (not the gap table's 0-4) of the exact gap =
# mean episode sum of info["excess_cost"] / J* over 10 fixed episodes; 100,000 steps per trial, 24 trials
# (19 complete, 3 pruned, 2 interrupted when the study was stopped). Best trial #11: exact gap 0.0072 (0.57%,
# 0.86% on the two seeds), ~4,600 steps/s here. #11 was one of three configurations enqueued by hand from a
# check (a [64, 64] actor at lr 1e-3 reached 0.36x J* after 6e4 steps, seed 0; this adds the linear decay);
# TPE's own best, #17, reached 1.2% with lr 2e-4, n_steps 64, 10 epochs at a third of the speed.
# The change that mattered is the actor: session 2's recipe had a linear actor u = Wx (the optimum is linear),
# and with it every PPO variant stalled at 16-21x J* (results/tune/check_ppo_2e5_lin.jsonl,
# check_ppo_actor.jsonl): its gain drifted the wrong way while the episodes ended at the region's edge.
# results/tune/ppo_LinearPendulum-v0.{yml,json} hold the raw best trial. Validation on the other exact tasks:
# results/gap_table/gap_table.md. No VecNormalize (none of the top 6 trials used it).
default: &ppo-default
  n_envs: 8
  n_timesteps: 100000
  policy: 'MlpPolicy'
  n_steps: 256
  batch_size: 64
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 5
  learning_rate: lin_1e-3
  ent_coef: !!float 1e-8
  clip_range: 0.2
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-3.153)"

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
