#!/usr/bin/env bash
# The Optuna studies behind the zoo's tuned entries (issue #9 §1), one line per study as it was run. Resumable:
# finished trials are kept in results/tune/studies.db and --n-trials is the study's total, so rerunning a line
# only runs the missing trials. Run a line once per process to share a study (give each its own
# --sampler-seed). Usage: scripts/tune_zoo.sh <study> [more...], e.g. scripts/tune_zoo.sh ars-balance
# (the studies are listed in STUDIES below; results/tune/README.md lists what each found).
set -eu
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
export OMP_NUM_THREADS=1 PYTHONPATH=${PYTHONPATH:-$PWD/src}
SEED=${SAMPLER_SEED:-1}
STUDIES="ppo ppo-3seeds a2c a2c-laplacian a2c-timevarying a2c-smooth a2c-randomlqr td3 td3-3seeds td3-laplacian td3-affine td3-balance td3-cartpole sac-smooth ars ars-delayed ars-smooth ars-timevarying ars-smooth-local ars-affine-local ars-balance ars-cartpole"
tune() { $PY scripts/tune.py --out-dir results/tune --no-progress --sampler-seed "$SEED" "$@"; }
linear=(--env LinearPendulum-v0 --n-evaluations 4 --eval-episodes 100 --seeds 100 101)
linear3=(--env LinearPendulum-v0 --n-evaluations 4 --eval-episodes 100 --seeds 100 101 102)
three=(--n-evaluations 4 --eval-episodes 100 --seeds 100 101 102 --timesteps 300000 --n-startup-trials 5)
pertask=(--n-evaluations 4 --eval-episodes 100 --seeds 100 101 102 --timesteps 100000 --n-trials 40 --n-startup-trials 6)
td3task=(--n-evaluations 4 --eval-episodes 100 --seeds 100 101 102 --timesteps 20000 --n-trials 30 --n-startup-trials 6)
balance=(--timesteps 200000 --n-evaluations 4 --eval-episodes 50 --seeds 100 101 --reference-agent ilqr)
for study in "$@"; do
  case $study in
    ppo) tune --algo ppo "${linear[@]}" --n-trials 30 --timesteps 100000 --n-startup-trials 6 ;;
    ppo-3seeds) tune --algo ppo "${linear3[@]}" --timesteps 100000 --n-trials 40 --n-startup-trials 5 ;;
    a2c) tune --algo a2c "${linear[@]}" --n-trials 30 --timesteps 100000 --n-startup-trials 6 ;;
    td3) tune --algo td3 "${linear[@]}" --n-trials 24 --timesteps 20000 --n-startup-trials 5 ;;
    td3-3seeds) tune --algo td3 "${linear3[@]}" --timesteps 20000 --n-trials 40 --n-startup-trials 5 ;;
    td3-laplacian) tune --algo td3 --env Laplacian-v0 --base task "${td3task[@]}" ;;  # the bias-free entry's policy kept
    td3-balance) tune --algo td3 --env PendulumBalance-v0 --base task "${td3task[@]}" --reference-agent ilqr ;;  # rest-shifted bias-free actor kept
    td3-cartpole) tune --algo td3 --env CartPoleBalance-v0 --base task "${td3task[@]}" --reference-agent ilqr ;;  # rest-shifted bias-free actor kept
    td3-affine) tune --algo td3 --env AffinePendulum-v0 --base default "${td3task[@]}" ;;  # no entry of its own: MlpPolicy
    sac-smooth) tune --algo sac --env SmoothPendulum-v0 --base task "${td3task[@]}" --n-trials 40 ;;  # the bias-free entry's policy kept; train_freq 1 is not in the space, so nothing is enqueued
    a2c-laplacian) tune --algo a2c --env Laplacian-v0 "${pertask[@]}" ;;
    a2c-timevarying) tune --algo a2c --env TimeVaryingPendulum-v0 --env-kwargs observe_time=True "${pertask[@]}" ;;
    a2c-smooth) tune --algo a2c --env SmoothPendulum-v0 "${pertask[@]}" ;;
    a2c-randomlqr) tune --algo a2c --env RandomLQR-v0 "${pertask[@]}" ;;
    ars) tune --algo ars "${linear[@]}" --n-trials 24 --timesteps 300000 --n-startup-trials 5 ;;
    ars-delayed) tune --algo ars --env DelayedPendulum-v0 "${three[@]}" --n-trials 24 ;;
    ars-smooth) tune --algo ars --env SmoothPendulum-v0 "${three[@]}" --n-trials 24 ;;
    ars-timevarying) tune --algo ars --env TimeVaryingPendulum-v0 --env-kwargs observe_time=True "${three[@]}" --n-trials 24 ;;
    ars-smooth-local) tune --algo ars --env SmoothPendulum-v0 --base default --space local "${three[@]}" --n-trials 40 ;;  # --base task until session 11, when the task had no entry of its own (the same centre)
    ars-affine-local) tune --algo ars --env AffinePendulum-v0 --base task --space local "${three[@]}" --n-trials 40 ;;
    ars-balance) tune --algo ars --env PendulumBalance-v0 "${balance[@]}" --n-trials 20 ;;
    ars-cartpole) tune --algo ars --env CartPoleBalance-v0 "${balance[@]}" --n-trials 20 ;;
    *) echo "unknown study '$study' (studies: $STUDIES)" >&2; exit 2 ;;
  esac
done
