# a2c on lqr_gym/TimeVaryingPendulum-v0, tuned by scripts/tune.py (2026-12-24T00:57:33+00:00, commit bb931fe)
# study 'a2c_TimeVaryingPendulum-v0_100000_3seeds_100eps_observe_time' in sqlite:///results/tune/studies.db: 40 trials (19 complete, 21 pruned), 100000 steps per trial, MedianPruner; task kwargs {'observe_time': True} (rl-zoo3: --env-kwargs observe_time:True)
# best trial #29: exact gap 0.1016 (mean over training seeds [100, 101, 102]: [0.16, 0.0588, 0.086]) (mean episode sum of excess_cost / J* over the tuning episodes)
lqr_gym/TimeVaryingPendulum-v0:
  n_envs: 8
  n_timesteps: 100000
  policy: MlpPolicy
  n_steps: 128
  gamma: 0.9982671857812067
  gae_lambda: 0.9516993643822099
  ent_coef: 6.328455839827738e-05
  vf_coef: 0.4
  max_grad_norm: 1.4091193671943278
  learning_rate: lin_0.0002666
  use_rms_prop: true
  normalize_advantage: true
  policy_kwargs: dict(net_arch=[64, 64], log_std_init=-2.0631621300362295)
