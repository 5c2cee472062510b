# ars on lqr_gym/CartPoleBalance-v0, tuned by scripts/tune.py (2026-12-23T13:29:13+00:00, commit 466f5bf)
# study 'ars_CartPoleBalance-v0_200000_2seeds_50eps' in sqlite:///results/tune/studies.db: 11 trials (6 complete, 4 pruned), 200000 steps per trial, MedianPruner
# best trial #2: monte_carlo gap 1.426e+04 (mean over training seeds [100, 101]: [9991.7098, 18524.7118]) ((mean episode cost - J_ref) / J_ref, J_ref = 0.07034: the task reports no excess_cost over the tuning episodes)
lqr_gym/CartPoleBalance-v0:
  n_envs: 1
  n_timesteps: 200000
  policy: LinearPolicy
  n_delta: 8
  n_top: 4
  delta_std: lin_2
  learning_rate: lin_1
  zero_policy: true
  n_eval_episodes: 2
