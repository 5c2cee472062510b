#!/usr/bin/env bash
# SAC's target entropy per task (issue #9 §1): the zoo's SAC recipe with its one task-scale knob, the target
# entropy per action dimension, swept over a grid on the tuning seeds 100-102 (not the gap table's 0-4), 20,000
# steps, exact gap on 100 episodes at 4 checkpoints (scripts/check_recipe.py). One JSON line per (value, seed) in
# results/tune/check_sac_te_<task>.jsonl; resumable: a value whose 3 seeds are there is skipped.
# Usage: scripts/sweep_sac_entropy.sh DelayedPendulum-v0 [TimeVaryingPendulum-v0 ...]
set -eu
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
export OMP_NUM_THREADS=1 PYTHONPATH=${PYTHONPATH:-$PWD/src}
VALUES=${VALUES:-"-3 -5 -2 -4"}
for task in "$@"; do
  case $task in
    TimeVaryingPendulum-v0) kw=(--env-kwargs observe_time=True); m=1 ;;
    RandomLQR-v0|BrokenMotorPendulums-v0) kw=(); m=2 ;;
    Laplacian-v0) kw=(); m=3 ;;
    *) kw=(); m=1 ;;
  esac
  out=results/tune/check_sac_te_${task}.jsonl
  touch "$out"
  for v in $VALUES; do
    te=$(python3 -c "print(float($v) * $m)")
    if [ "$(grep -c "\"target_entropy\": $te," "$out" || true)" -ge 3 ]; then continue; fi
    hp="{\"n_timesteps\": 20000, \"learning_rate\": 0.001, \"buffer_size\": 100000, \"learning_starts\": 100, \
\"batch_size\": 256, \"gamma\": 0.99, \"tau\": 0.005, \"train_freq\": 1, \"gradient_steps\": 1, \
\"target_entropy\": $te, \"policy_kwargs\": \"dict(net_arch=[64, 64])\"}"
    $PY scripts/check_recipe.py --algo sac --env "$task" "${kw[@]}" --hp "$hp" --seeds 100 101 102 \
      --eval-episodes 100 >> "$out"
  done
done
