# A2C hyperparameters for lqr_gym tasks, in rl-zoo3's format (RL units, issue #8: observations O(0.1-1), actions
# in [-1, 1], optimal actions ~0.02, hence the small initial exploration std e^-5.8 ~ 0.003).
#
# `default` = one shared recipe for every linear task, tuned on LinearPendulum-v0 by scripts/tune.py
# (scripts/tune_linear.sh; study 'a2c_LinearPendulum-v0_50000' in results/tune/studies.db, Optuna TPE +
# MedianPruner, objective = exact gap = mean episode sum of info["excess_cost"] / J* over 10 fixed episodes):
# 50,000 steps per trial, 12 trials (7 complete, 5 pruned), 2026-12-16, commit 35cb599. Best trial #1: exact
# gap 4.25 (425%) at the end (1.23 at 20k steps). A2C is not one of the issue's 20% targets; this is the
# recipe as tuned, not a good one. Raw best trial: results/tune/a2c_LinearPendulum-v0.{yml,json}.
default: &a2c-default
  n_envs: 8
  n_timesteps: 50000
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=False, norm_reward=True)"
  n_steps: 32
  gamma: 0.9917
  gae_lambda: 0.9918
  ent_coef: !!float 4.7e-5
  vf_coef: 0.4
  max_grad_norm: 1.349
  learning_rate: lin_0.00137
  use_rms_prop: True
  normalize_advantage: False
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-5.759)"
