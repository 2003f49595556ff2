#!/usr/bin/env bash
# The study's lanes after the budget amendment (docs/learning_protocol.md): seed 0 resumed to
# 1M steps, then seeds 1-4 at 1M steps; run from a checkout of 87b7a0e (the code the runs used).
#   bash scripts/study_lanes.sh CONFIG RUN_OF_SEED_0
set -euo pipefail
config=$1; run0=$2; out=results/study/runs
python train.py --resume "$run0" --set total_timesteps=1000000 --no-progress
for seed in 1 2 3 4; do
    python train.py --config "$config" --set seed="$seed" --set total_timesteps=1000000 --out "$out" --no-progress
done
