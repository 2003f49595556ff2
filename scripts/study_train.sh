#!/usr/bin/env bash
# Train the learning study's runs of one task (docs/learning_protocol.md): PPO, seeds 0-4.
#   bash scripts/study_train.sh configs/ppo_exoped.yaml results/study/runs
# Run one task per core; the runs of a task go one after the other.
set -euo pipefail
config=${1:?training config}
out=${2:-results/study/runs}
for seed in 0 1 2 3 4; do
    python train.py --config "$config" --set seed="$seed" --out "$out" --no-progress
done
