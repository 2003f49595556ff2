#!/usr/bin/env bash
# The main job: set up (if needed), reproduce the paper's planner figures, then train the
# default config (configs/main.yaml: CMA-ES over the gait library on Exoped-v2, short budget),
# evaluate it against the baselines and write the report with its plots to results/main/report/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export MUJOCO_GL="${MUJOCO_GL:-egl}"
.venv/bin/exoped-paper --out results/paper_figures --simulate
.venv/bin/exoped-job --config configs/main.yaml "$@"
