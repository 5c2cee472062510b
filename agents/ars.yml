# ARS (sb3-contrib) with a linear policy for lqr_gym tasks, in rl-zoo3's format. rl-zoo3 trains ARS on one
# env (n_envs > 1 means asynchronous candidate evaluation there); `lqr-gym compare` uses one env too.
# RL units (issue #8): observations O(0.1-1), actions in [-1, 1], optimal gains ~0.1 (LinearPendulum-v0:
# K ~ [-0.137, -0.057]), so parameter noise and steps are ~0.05 and ~0.01; raw observations (no VecNormalize).
#
# `default` = one shared recipe for every linear task, from scripts/tune.py on LinearPendulum-v0 (scripts/tune_linear.sh;
# study 'ars_LinearPendulum-v0_50000' in results/tune/studies.db, Optuna TPE + MedianPruner, objective = exact gap
# = mean episode sum of info["excess_cost"] / J* over 10 fixed episodes): 50,000 steps per trial, 15 trials (7
# complete, 8 pruned), 2026-12-16, commit 35cb599. Best complete trial #9: exact gap 0.126 (12.6%); its
# intermediate scores were 3.0%, 2.7%, 1.4% at 20k-40k steps — with a constant step size the last iterate wanders.
# (A pruned trial, #10, ended at 5.6%: the first study's pruner could stop a trial at its last report; fixed.)
# Raw best trial: results/tune/ars_LinearPendulum-v0.{yml,json}.
# HAND EDIT after the study: parameter noise and step size decay linearly (lin_) and the budget is doubled to
# 1e5 steps, checked with scripts/check_recipe.py (results/tune/check_ars_lin100k.jsonl, 20 episodes per score):
# LinearPendulum-v0 exact gaps 2.8%, 8.6%, 2.2% (seeds 0-2; the constant-step recipe at 50k: 5.0-18.0% over 5
# seeds in the gap table's first run); SmoothPendulum-v0 18%, 53%, 2780% (one seed never finds the sharp gain on
# the stored command); Laplacian-v0 176% (seed 0: 4 directions are too few for its 9 gains and the steps too
# small; 8 directions / 8 episodes / 2e5 steps reached 343%, results/tune/check_ars_8x4_200k.jsonl — not solved).
default: &ars-default
  n_envs: 1
  n_timesteps: !!float 1e5
  policy: 'LinearPolicy'
  n_delta: 4
  n_top: 1
  delta_std: lin_0.046
  learning_rate: lin_0.0133
  zero_policy: True
  n_eval_episodes: 4

# LinearPendulum-v0: the task the recipe was tuned on (the same entry).
lqr_gym/LinearPendulum-v0:
  <<: *ars-default
