# PPO hyperparameters for lqr_gym tasks, in rl-zoo3's format (read by `lqr-gym compare`, and by rl-zoo3:
#   python -m rl_zoo3.train --algo ppo --env lqr_gym/LinearPendulum-v0 --gym-packages lqr_gym \
#       --conf-file agents/ppo.yml
# The linear tasks are in RL units (issue #8): observations O(0.1-1), actions in [-1, 1], and the optimal actions
# are small (|u| ~ 0.02 on LinearPendulum-v0, gains ~0.1), so the initial exploration std is e^-3.15 ~ 0.04 (SB3's
# sigma = 1 buries the optimal actions in noise; the first trials with log_std_init in [-3, 0] all ended at exact
# gaps of 12-60).
#
# `default` = one shared recipe for every linear task, tuned on LinearPendulum-v0 by scripts/tune.py (session 5,
# 2026-12-16) in two Optuna studies (results/tune/studies.db; TPE + MedianPruner; 100,000 steps per trial;
# objective = mean over training seeds 100 and 101 — not the gap table's 0-4 — of the exact gap = mean episode
# sum of info["excess_cost"] / J*):
# 1. 'ppo_LinearPendulum-v0_100000_2seeds', 10 episodes per estimate: 24 trials (19 complete, 3 pruned, 2
#    interrupted). Best #11: 0.0072 (0.57%, 0.86%). Too few episodes: this recipe's policies leave the region
#    from a few percent of the starts (episode costs ~25x J*), which 10 episodes rarely draw; in the gap table
#    (500 episodes) its first run read +24% to +281% on seeds 0-4.
# 2. 'ppo_LinearPendulum-v0_100000_2seeds_100eps', 100 episodes per estimate: 30 trials (10 complete, 20
#    pruned), the first four enqueued from study 1's best. Best #0 = study 1's #11 again: 0.88 (10.8% and
#    165% on the two seeds); TPE found nothing better (next: 0.89, 1.02, 1.10). So PPO is unreliable here:
#    one seed in two converges. results/tune/ppo_LinearPendulum-v0.{yml,json} hold study 2's best trial.
# #11 was one of three configurations enqueued by hand from a check (a [64, 64] actor at lr 1e-3 reached 0.36x
# J* after 6e4 steps on seed 0); the study added the linear decay. ~4,600 steps/s here.
# The change that mattered is the actor: session 2's recipe had a linear actor u = Wx (the optimum is linear),
# and with it every PPO variant stalled at 16-26x J* (results/tune/check_ppo_2e5_lin.jsonl,
# check_ppo_actor.jsonl): it learned ~50x slower in action space than an MLP actor at the same rate, while the
# episodes ended at the region's edge after ~13 steps. 3x the budget does not help the MLP actor either
# (check_ppo_mlp_3e5.jsonl: 0.33x J* at 5e4 steps, 2-6x after; 100 episodes per point).
# Validation on the other exact tasks: results/gap_table/gap_table.md. No VecNormalize (none of the top 6
# trials used it; observation normalisation made it worse, check_ppo_mlp_normobs.jsonl: 13.6x).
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

# The exact tasks, session 16 (2026-12-24): the default with KEEPBEST (callback, lqr_gym.rl.training): the
# checkpoint with the lowest mean excess cost on 20 held-out selection episodes, scored every 1e4 steps and at the
# end, instead of the last iterate (up to 11 x 20 x 200 = 44,000 selection steps beside the 1e5-step budget).
# Paired check under a rule written before its runs (results/tune/README.md, Session 16;
# scripts/keep_best_check.py --algo ppo -> results/keep_best_ppo.md; tuning seeds 100-102, one run per seed gives
# both arms): met by a hair, mean log ratio -0.045 [-0.22, +0.13], lower in 13 of 33 pairs, the gap x 0.96: within
# noise. PPO's last iterates are not what separates it from J* (its gap is exits from the largest starts, which
# 20 selection episodes rarely draw: LinearPendulum's kept checkpoints read 111.7% and 294% against the last
# iterates' 107.9% and 279%). Adopted as the rule says; LinearPendulum-v0 is the task the default was tuned on.
lqr_gym/LinearPendulum-v0: &ppo-exact
  <<: *ppo-default
  callback:
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 10000
        n_eval_episodes: 20
lqr_gym/Laplacian-v0: *ppo-exact
lqr_gym/StochasticPendulum-v0: *ppo-exact
lqr_gym/SmoothPendulum-v0: *ppo-exact
lqr_gym/LinearTracking-v0: *ppo-exact
lqr_gym/AffinePendulum-v0: *ppo-exact
lqr_gym/TimeVaryingPendulum-v0: *ppo-exact
lqr_gym/DelayedPendulum-v0: *ppo-exact
lqr_gym/BrokenMotorPendulums-v0: *ppo-exact
lqr_gym/RandomLQR-v0: *ppo-exact
lqr_gym/LinearQuadratic-v0: *ppo-exact

# Nonlinear tasks.
# PendulumSwingUp-v0: rl-zoo3's tuned Pendulum-v1 recipe (same physics family, |u| <= 3, T = 100); not retuned.
lqr_gym/PendulumSwingUp-v0: &ppo-pendulum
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

# PendulumBalance-v0 (session 16, 2026-12-24): the same rl-zoo3 Pendulum-v1 recipe at 3e5 steps. The default
# (the linear tasks' recipe: sigma = e^-3.15 ~ 0.04 on a +-10 N.m torque Box) falls on every seed, with SB3's
# MlpPolicy or the rest-shifted bias-free actor (results/rest_shifted_ppo.md). Paired check under a rule written
# before its runs (results/tune/README.md, Session 16; check_ppo_balance_zoo_pendulum.jsonl; seeds 100-105, 100
# episodes, J over iLQR's 0.063): J / J_iLQR 2.2e4-2.8e4 (default) -> 1.43, 3.2e4, 1.12, 2.4e4, 0.86, 0.83 (mean
# log ratio -6.7; results/pendulum_recipe_ppo_balance.md). Not reliable: two seeds in six balanced (2.2 and 0.87
# at earlier checkpoints) and fell again before the end; the rate is constant. ~3,500 steps/s here.
# Then KEEPBEST (callback, lqr_gym.rl.training): the checkpoint with the lowest mean cost on 10 held-out selection
# episodes, scored every 3e4 steps and at the end (22,000 selection steps beside the 3e5-step budget). Paired
# check under a rule written before its runs (check_ppo_balance_keepbest.jsonl; the same seeds): J/J_iLQR 1.43,
# 3.2e4, 1.12, 2.4e4, 0.86, 0.83 -> 0.88, 0.98, 1.08, 1.11, 0.86, 0.83: every seed balances (mean log ratio
# -3.48; results/keep_best_ppo_balance.md).
lqr_gym/PendulumBalance-v0:
  <<: *ppo-pendulum
  n_timesteps: !!float 3e5
  callback:
    - lqr_gym.rl.training.KeepBest:
        eval_freq: 30000
        n_eval_episodes: 10
