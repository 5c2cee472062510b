# a2c on lqr_gym/LinearPendulum-v0, tuned by scripts/tune.py (2026-12-16T15:32:14+00:00, commit 35cb599)
# study 'a2c_LinearPendulum-v0_50000' in sqlite:///results/tune/studies.db: 12 trials (7 complete, 5 pruned), 50000 steps per trial, MedianPruner
# best trial #1: exact gap 4.253 (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/LinearPendulum-v0:
  n_envs: 8
  n_timesteps: 50000
  policy: MlpPolicy
  normalize: dict(norm_obs=False, norm_reward=True)
  n_steps: 32
  gamma: 0.9917230424428077
  gae_lambda: 0.9918285210848842
  ent_coef: 4.705159350400544e-05
  vf_coef: 0.4
  max_grad_norm: 1.3487877946870868
  learning_rate: lin_0.00137
  use_rms_prop: true
  normalize_advantage: false
  policy_kwargs: dict(net_arch=[128, 128], log_std_init=-5.759098113482921)
