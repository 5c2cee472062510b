# a2c on lqr_gym/SmoothPendulum-v0, tuned by scripts/tune.py (2026-12-24T01:20:24+00:00, commit 5544693)
# study 'a2c_SmoothPendulum-v0_100000_3seeds_100eps' in sqlite:///results/tune/studies.db: 40 trials (20 complete, 20 pruned), 100000 steps per trial, MedianPruner
# best trial #36: exact gap 0.1782 (mean over training seeds [100, 101, 102]: [0.1691, 0.3014, 0.0641]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/SmoothPendulum-v0:
  n_envs: 8
  n_timesteps: 100000
  policy: MlpPolicy
  n_steps: 128
  gamma: 0.9996033831793719
  gae_lambda: 0.9423978349859323
  ent_coef: 0.00023278403720968863
  vf_coef: 0.4
  max_grad_norm: 1.6894252079494838
  learning_rate: lin_0.0005445
  use_rms_prop: true
  normalize_advantage: true
  policy_kwargs: dict(net_arch=[128, 128], log_std_init=-2.1972758009705387)
