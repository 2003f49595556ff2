"""Keep a study's finished runs in the repository: their small outputs, optionally committed.

    exoped-study keep STUDY.yaml --into docs/study3/runs [--commit]

A run folder holds checkpoints, TensorBoard logs and replay buffers; what a report needs of
it is much smaller (``KEPT``: the config and command, the selected model and its
normalisation, the validation curve, the status and the package versions). Each finished
run of the study's grid (``exoped_rl.studies.cluster.run.plan``) is copied into
``<into>/<env id>/<label>_s<seed>/``, the folder ``exoped-study heldout --runs`` reads, and
with ``commit`` committed on its own, so that a study stopped with a session resumes from
the repository on another machine. Runs kept before are copied again (the same files).
"""

from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from exoped_rl.studies.cluster.config import StudyConfig
from exoped_rl.studies.cluster.run import plan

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


def keep(run: Path, dest: Path, root: Path | None = None) -> Path:
    """Copy the files of ``KEPT`` that ``run`` has into ``dest``; paths under ``root`` in
    its ``command.txt`` are made relative to it (the checkout, not this machine's)."""
    for name in KEPT:
        if (run / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(run / name, dest / name)
    command = dest / "command.txt"
    if root is not None and command.is_file():
        command.write_text(command.read_text().replace(f"{root.resolve()}/", ""))
    return dest


def commit(path: Path, message: str, repository: Path) -> bool:
    """Commit ``path`` alone in ``repository``, holding a lock that every process of this
    user keeping runs shares (one git index); False (printed, not raised) if git refused."""
    lock_file = Path(tempfile.gettempdir()) / f"exoped-keep-{os.getuid()}.lock"
    with lock_file.open("w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        add = subprocess.run(["git", "add", str(path)], cwd=repository)
        done = (
            add.returncode == 0
            and subprocess.run(
                ["git", "commit", "-q", "-m", message, "--", str(path)], cwd=repository
            ).returncode
            == 0
        )
    if not done:
        print(f"could not commit {path}: commit it by hand", flush=True)
    return done


def keep_study(study: StudyConfig, into: Path, commit_each: bool = False) -> list[Path]:
    """Every finished run of ``study`` kept under ``into`` (see the module docstring); the
    folders written. ``commit_each`` commits each in the git repository of the working
    folder."""
    root = Path.cwd()
    written = []
    for planned in plan(study):
        if not planned.finished or planned.run_dir is None:
            continue
        p = planned.point
        dest = keep(planned.run_dir, into / p.env_id / f"{p.label}_s{p.seed}", root)
        written.append(dest)
        print(f"{p.name}: kept in {dest}", flush=True)
        if commit_each:
            commit(dest, f"{study.name}, {p.env_id}: {p.label} seed {p.seed} (model, curve)", root)
    return written
