# ars on lqr_gym/AffinePendulum-v0, tuned by scripts/tune.py (2026-12-23T20:57:18+00:00, commit c22f01e)
# study 'ars_AffinePendulum-v0_300000_3seeds_100eps_local' in sqlite:///results/tune/studies.db: 11 trials (7 complete, 1 pruned), 300000 steps per trial, MedianPruner
# best trial #2: exact gap 0.06558 (mean over training seeds [100, 101, 102]: [0.0687, 0.0587, 0.0694]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/AffinePendulum-v0:
  n_envs: 1
  n_timesteps: 300000
  policy: LinearPolicy
  n_delta: 8
  n_top: 4
  delta_std: lin_0.1014
  learning_rate: lin_0.007191
  zero_policy: true
  n_eval_episodes: 2
  policy_kwargs: dict(with_bias=True)
