# a2c on lqr_gym/LinearPendulum-v0, tuned by scripts/tune.py (2026-12-16T22:49:14+00:00, commit aae35b4)
# study 'a2c_LinearPendulum-v0_100000_2seeds_100eps' in sqlite:///results/tune/studies.db: 30 trials (19 complete, 11 pruned), 100000 steps per trial, MedianPruner
# best trial #16: exact gap 0.06014 (mean over training seeds [100, 101]: [0.0686, 0.0517]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/LinearPendulum-v0:
  n_envs: 8
  n_timesteps: 100000
  policy: MlpPolicy
  n_steps: 128
  gamma: 0.9987298583606532
  gae_lambda: 0.9524410631477079
  ent_coef: 0.004177977740302459
  vf_coef: 0.4
  max_grad_norm: 0.4258873528811202
  learning_rate: lin_0.001891
  use_rms_prop: true
  normalize_advantage: true
  policy_kwargs: dict(net_arch=[64, 64], log_std_init=-2.0390717648155725)
