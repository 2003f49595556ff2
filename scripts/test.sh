#!/usr/bin/env bash
# Set up (if needed) and run the whole test suite, slow end-to-end tests included.
# Extra arguments go to pytest, e.g. `bash scripts/test.sh -m "not slow"`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export MUJOCO_GL="${MUJOCO_GL:-egl}"
# three pytest-xdist workers on two cores: the Ray, pip and subprocess tests spend much of
# their time waiting on other processes, which a third worker fills (loadgroup keeps a
# module's shared fixture on one worker); EXOPED_TEST_WORKERS=0 runs in this one process
exec .venv/bin/python -m pytest -n "${EXOPED_TEST_WORKERS:-3}" --dist loadgroup "$@"
