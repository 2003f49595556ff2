"""Study 3's training runs (docs/learning_protocol.md): the chosen setup of each task, training
seeds 0-4, two runs side by side, each stopped by its config's wall-clock limit.

    python scripts/study3_runs.py --env Exoped-v2 --setup ppo_stride [--commit]
    python scripts/study3_runs.py --env ExopedObstacles-v2 --setup sac_stride_residual
    python scripts/study3_runs.py --env ExopedWalkTest-v1 --setup tqc_stride_residual \
        --variant distance --set env.kwargs.heat_weight=0 ...   # config changes, named

Each finished run's small outputs (config, selected model and its normalisation, curve,
status, versions) are copied into docs/study3/runs/<env id>/<setup>_s<seed>/, the folder the
study's report reads, and with ``--commit`` committed at once, so that a study stopped with
the session resumes from the repository on another machine: a seed whose copy is there is
skipped. A run that did not finish is started again from its beginning (its wall-clock
budget would not survive a resume).
"""

from __future__ import annotations

import argparse
import fcntl
import json
import shutil
import subprocess
from pathlib import Path

from study3_pilot import ROOT, _command, _finished, run_lanes

SEEDS = (0, 1, 2, 3, 4)
#: what is kept of a run: enough to evaluate its selected model and plot its curve
KEPT = (
    "config.yaml",
    "command.txt",
    "versions.json",
    "status.json",
    "best.json",
    "best_model.zip",
    "best_model_vecnormalize.pkl",
    "eval/curve.csv",
    "eval/evaluations.npz",
)


def keep(run: Path, dest: Path) -> Path:
    """Copy the files of ``KEPT`` that ``run`` has into ``dest``."""
    for name in KEPT:
        if (run / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(run / name, dest / name)
    command = dest / "command.txt"
    if command.is_file():  # paths relative to the checkout, not this machine's
        command.write_text(command.read_text().replace(f"{ROOT}/", ""))
    return dest


def commit(path: Path, message: str) -> None:
    """Commit ``path`` alone, holding a lock that the lanes of every task share (one git
    index); a failure is printed, not raised: the run is kept, the lane goes on."""
    lock_file = ROOT / "results" / "study3" / "git.lock"
    lock_file.parent.mkdir(parents=True, exist_ok=True)
    with lock_file.open("w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        add = subprocess.run(["git", "add", str(path)], cwd=ROOT)
        done = (
            add.returncode == 0
            and (
                subprocess.run(["git", "commit", "-q", "-m", message, "--", str(path)], cwd=ROOT)
            ).returncode
            == 0
        )
    if not done:
        print(f"could not commit {path}: commit it by hand", flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", required=True)
    parser.add_argument("--setup", required=True, help="a config of configs/study3/")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "study3" / "runs")
    parser.add_argument("--lanes", type=int, default=2)
    parser.add_argument("--commit", action="store_true", help="git-commit each kept run")
    parser.add_argument("--variant", help="a name for --set changes: <setup>_<variant>_s<seed>")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    if args.set and not args.variant:
        parser.error("--set needs --variant (the runs' folders must differ from the setup's)")
    name = f"{args.setup}_{args.variant}" if args.variant else args.setup
    kept = ROOT / "docs" / "study3" / "runs" / args.env
    queue = [s for s in SEEDS if not _finished(kept / f"{name}_s{s}", flat=True)]

    def train(seed: int) -> None:
        folder = args.out / args.env / f"{name}_s{seed}"
        if folder.exists():
            shutil.rmtree(folder)  # an unfinished run starts again
        folder.mkdir(parents=True)
        cmd = _command(args.setup, args.env, folder) + ["--set", f"seed={seed}"]
        for change in args.set:
            cmd += ["--set", change]
        print(f"start seed {seed}", flush=True)
        with (folder / "train.log").open("w") as log:
            code = subprocess.call(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
        runs = [p.parent for p in folder.glob("*/status.json")]
        state = json.loads((runs[0] / "status.json").read_text())["state"] if runs else None
        print(f"done seed {seed}: exit {code}, {state}", flush=True)
        if state != "complete":
            return
        dest = keep(runs[0], kept / f"{name}_s{seed}")
        if args.commit:
            commit(dest, f"Study 3, {args.env}: {name} seed {seed} (model, curve)")

    run_lanes(queue, train, args.lanes)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
