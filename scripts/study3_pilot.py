"""Study 3's pilot (docs/learning_protocol.md): every setup of configs/study3/ on one task,
training seed 0, two runs side by side, each stopped by its config's wall-clock limit.

    python scripts/study3_pilot.py --env Exoped-v2 [--out results/study3/pilot] [--lanes 2]
    python scripts/study3_pilot.py --env ExopedObstacles-v2
    python scripts/study3_pilot.py --env ExopedWalkTest-v1 \
        --setups ppo_stride_residual tqc_stride_residual

A setup whose folder already holds a finished run (status complete), or whose curve and
status are committed in docs/study3/pilot/<env id>/<setup>/, is skipped, so the pilot
resumes where it stopped, on this machine or another. ``TASKS`` holds what another task
changes in the configs (its env kwargs file, a residual's base).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SETUPS = (  # the order they start in (two at a time)
    "ppo_stride",
    "sac_stride_residual",
    "ppo_stride_residual",
    "ppo_tick_residual",
    "tqc_stride_residual",
    "crossq_stride_residual",
)


def _finished(folder: Path, flat: bool = False) -> bool:
    """Whether ``folder`` holds a run (or, ``flat``, a run's copied status) that completed."""
    for status in folder.glob("status.json" if flat else "*/status.json"):
        if json.loads(status.read_text()).get("state") == "complete":
            return True
    return False


#: what a task changes in the setups' configs (written for Exoped-v2): its env kwargs file,
#: a residual's base, and settings the task's length asks for; a value may depend on the
#: learner (a mapping from the setup's first word, its ``algo``)
TASKS: dict[str, dict[str, str | dict[str, str]]] = {
    "Exoped-v2": {},
    "ExopedObstacles-v2": {
        "env.kwargs_file": "../env/exoped_obstacles.yaml",
        "env.residual.base": "obstacle_aware",
    },
    # six minutes are about 400 strides: gamma 0.99 looks about 100 strides (two winding time
    # constants) ahead; five validation walk tests, a few times in 900 s (in strides)
    "ExopedWalkTest-v1": {
        "env.kwargs_file": "../env/exoped_walk_test.yaml",
        "env.residual.base": "fastest_gait",
        "hyperparams.gamma": "0.99",
        "train.eval_episodes": "5",
        "train.eval_freq": {"ppo": "3072", "tqc": "1000"},
    },
}


def _command(setup: str, env_id: str, out: Path) -> list[str]:
    cmd = [sys.executable, str(ROOT / "train.py"), "--config", f"configs/study3/{setup}.yaml"]
    cmd += ["--out", str(out), "--no-progress", "--set", f"env.id={env_id}"]
    algo = setup.split("_")[0]
    for key, value in TASKS[env_id].items():
        if key.startswith("env.residual.") and "residual" not in setup:
            continue
        cmd += ["--set", f"{key}={value[algo] if isinstance(value, dict) else value}"]
    return cmd


def run_lanes(queue: list[Any], work: Callable[[Any], None], lanes: int) -> None:
    """Run ``work(item)`` for every item of ``queue``, in order, ``lanes`` at a time."""
    lock = threading.Lock()

    def lane() -> None:
        while True:
            with lock:
                if not queue:
                    return
                item = queue.pop(0)
            work(item)

    threads = [threading.Thread(target=lane) for _ in range(lanes)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", required=True)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "study3" / "pilot")
    parser.add_argument("--lanes", type=int, default=2)
    parser.add_argument("--setups", nargs="+", default=SETUPS, choices=SETUPS)
    args = parser.parse_args()
    committed = ROOT / "docs" / "study3" / "pilot" / args.env  # finished runs' curves
    queue = [
        s
        for s in args.setups
        if not _finished(args.out / args.env / s) and not _finished(committed / s, flat=True)
    ]

    def train(setup: str) -> None:
        folder = args.out / args.env / setup
        folder.mkdir(parents=True, exist_ok=True)
        print(f"start {setup}", flush=True)
        with (folder / "train.log").open("w") as log:
            code = subprocess.call(
                _command(setup, args.env, folder), cwd=ROOT, stdout=log, stderr=subprocess.STDOUT
            )
        print(f"done {setup}: exit {code}", flush=True)

    run_lanes(queue, train, args.lanes)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
