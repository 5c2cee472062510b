# ars on lqr_gym/TimeVaryingPendulum-v0, tuned by scripts/tune.py (2026-12-23T16:37:52+00:00, commit f579dd3)
# study 'ars_TimeVaryingPendulum-v0_300000_3seeds_100eps_observe_time' in sqlite:///results/tune/studies.db: 18 trials (13 complete, 4 pruned), 300000 steps per trial, MedianPruner; task kwargs {'observe_time': True} (rl-zoo3: --env-kwargs observe_time:True)
# best trial #16: exact gap 0.0302 (mean over training seeds [100, 101, 102]: [0.0333, 0.0437, 0.0135]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/TimeVaryingPendulum-v0:
  n_envs: 1
  n_timesteps: 300000
  policy: LinearPolicy
  n_delta: 8
  n_top: 4
  delta_std: lin_0.05
  learning_rate: lin_0.006603
  zero_policy: true
  n_eval_episodes: 4
