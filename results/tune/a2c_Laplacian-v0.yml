# a2c on lqr_gym/Laplacian-v0, tuned by scripts/tune.py (2026-12-24T00:57:00+00:00, commit bb931fe)
# study 'a2c_Laplacian-v0_100000_3seeds_100eps' in sqlite:///results/tune/studies.db: 40 trials (21 complete, 19 pruned), 100000 steps per trial, MedianPruner
# best trial #16: exact gap 5.88 (mean over training seeds [100, 101, 102]: [0.8826, 9.0692, 7.6891]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/Laplacian-v0:
  n_envs: 8
  n_timesteps: 100000
  policy: MlpPolicy
  n_steps: 128
  gamma: 0.9915322783303099
  gae_lambda: 0.9924702603621565
  ent_coef: 1.7477569274159905e-07
  vf_coef: 0.4
  max_grad_norm: 1.3704178357944854
  learning_rate: lin_0.002495
  use_rms_prop: true
  normalize_advantage: true
  policy_kwargs: dict(net_arch=[64, 64], log_std_init=-2.665232853866983)
