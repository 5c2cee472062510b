#!/usr/bin/env bash
# Tune one shared recipe per algorithm on LinearPendulum-v0 (issue #9 §1). Resumable: rerun the same command,
# finished trials are kept in results/tune/studies.db. Usage: scripts/tune_linear.sh "ppo a2c ars" | "sac td3"
set -u
cd "$(dirname "$0")/.."
PY=${PY:-/work/main/.venv/bin/python}
export OMP_NUM_THREADS=1 PYTHONPATH=${PYTHONPATH:-$PWD/src}
for algo in $1; do
  case $algo in
    sac|td3) steps=5000; trials=${TRIALS:-12} ;;
    ppo|a2c) steps=50000; trials=${TRIALS:-12} ;;
    ars) steps=50000; trials=${TRIALS:-15} ;;
  esac
  $PY scripts/tune.py --algo "$algo" --env LinearPendulum-v0 --n-trials "$trials" --timesteps "$steps" \
      --n-evaluations 5 --eval-episodes 10 --n-startup-trials 4 --out-dir results/tune --no-progress
done
