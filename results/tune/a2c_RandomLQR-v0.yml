# a2c on lqr_gym/RandomLQR-v0, tuned by scripts/tune.py (2026-12-24T01:38:11+00:00, commit 5e4ba52)
# study 'a2c_RandomLQR-v0_100000_3seeds_100eps' in sqlite:///results/tune/studies.db: 40 trials (22 complete, 18 pruned), 100000 steps per trial, MedianPruner
# best trial #24: exact gap 0.05057 (mean over training seeds [100, 101, 102]: [0.0515, 0.056, 0.0442]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/RandomLQR-v0:
  n_envs: 8
  n_timesteps: 100000
  policy: MlpPolicy
  n_steps: 128
  gamma: 0.9945783498700378
  gae_lambda: 0.9237632824448736
  ent_coef: 0.003485845707003876
  vf_coef: 0.4
  max_grad_norm: 0.9612115047057568
  learning_rate: lin_0.001275
  use_rms_prop: true
  normalize_advantage: true
  policy_kwargs: dict(net_arch=[64, 64], log_std_init=-2.129859049519903)
