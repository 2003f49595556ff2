#!/usr/bin/env bash
# Create .venv and install exoped with the tested versions (constraints.txt).
# Idempotent: re-installs only when pyproject.toml or constraints.txt changed.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
VENV="${EXOPED_VENV:-.venv}"
stamp="$VENV/.exoped-installed"
want="$(cat pyproject.toml constraints.txt | sha256sum | cut -d' ' -f1)"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    exit 0
fi
[ -x "$VENV/bin/python" ] || "$PYTHON" -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet --upgrade pip
# The CPU build of torch first and pinned: an unpinned torch pulls a CUDA build of several GB.
"$VENV/bin/python" -m pip install --quiet torch==2.13.0 -c constraints.txt
# The envs need numpy, Gymnasium and MuJoCo alone; the extras add training, plots, the study's
# statistics, RL Baselines3 Zoo, Ray Tune and Optuna (cluster) and the test tools (pyproject.toml).
"$VENV/bin/python" -m pip install --quiet -e ".[train,plots,study,zoo,cluster,dev]" -c constraints.txt
echo "$want" > "$stamp"
