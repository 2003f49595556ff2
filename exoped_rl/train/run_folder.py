"""The run folder of a training run: its files, its name, its checkpoints and status.

``<out>/<env id>_<algo>_s<seed>_<YYYYmmdd-HHMMSS>/``; the files are listed in
``exoped_rl.train.training``. JSON files are written to a temporary name and renamed into
place, so a reader never sees half a file.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import os
import re
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from exoped_rl.config.schema import Config

VECNORMALIZE_SUFFIX = "_vecnormalize.pkl"
_CHECKPOINT = re.compile(r"step_(\d+)")


def _inside(name: str) -> property:
    """A property: ``root / name``."""
    return property(lambda self: self.root / name, doc=f"``<run folder>/{name}``")


@dataclasses.dataclass(frozen=True)
class RunPaths:
    """The files of one run folder."""

    root: Path

    config = _inside("config.yaml")
    command = _inside("command.txt")
    versions = _inside("versions.json")
    status = _inside("status.json")
    final_model = _inside("final_model.zip")
    best_model = _inside("best_model.zip")
    best = _inside("best.json")
    checkpoints = _inside("checkpoints")
    eval = _inside("eval")
    tensorboard = _inside("tb")


def vecnormalize_path(model_path: Path) -> Path:
    """Where the VecNormalize statistics of a model file live: beside it."""
    return model_path.with_name(model_path.stem + VECNORMALIZE_SUFFIX)


def run_name(config: Config, now: dt.datetime) -> str:
    """``<env id>_<algo>_s<seed>_<YYYYmmdd-HHMMSS>``."""
    return f"{config.env.id}_{config.algo}_s{config.seed}_{now:%Y%m%d-%H%M%S}"


def create_run_dir(out: Path, config: Config, now: dt.datetime | None = None) -> RunPaths:
    """Make a new, empty run folder under ``out`` (a suffix avoids name clashes)."""
    now = dt.datetime.now() if now is None else now
    base = out / run_name(config, now)
    root, i = base, 1
    while True:
        try:
            root.mkdir(parents=True)
            break
        except FileExistsError:
            i += 1
            root = base.with_name(f"{base.name}_{i}")
    return RunPaths(root)


def list_checkpoints(folder: Path) -> list[tuple[int, Path]]:
    """Complete checkpoints ``(step, folder)`` in ``folder``, oldest first."""
    if not folder.is_dir():
        return []
    found = []
    for path in folder.iterdir():
        match = _CHECKPOINT.fullmatch(path.name)
        if match and path.is_dir() and (path / "model.zip").is_file():
            found.append((int(match.group(1)), path))
    return sorted(found)


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` as JSON through a temporary file renamed into place."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, path)


def best_reward(paths: RunPaths) -> float | None:
    """The mean return of the run's best evaluation so far (None: none yet)."""
    return json.loads(paths.best.read_text())["mean_reward"] if paths.best.is_file() else None


def write_status(paths: RunPaths, state: str, steps: int, total: int) -> None:
    """``status.json``: state (running | complete | interrupted), steps, best return."""
    write_json(
        paths.status,
        {
            "state": state,
            "num_timesteps": steps,
            "total_timesteps": total,
            "best_mean_reward": best_reward(paths),
            "updated": dt.datetime.now().isoformat(timespec="seconds"),
        },
    )


def append_command(paths: RunPaths, command: Sequence[str] | None) -> None:
    """Add the command line of this invocation (default ``sys.argv``) to ``command.txt``."""
    line = shlex.join(command if command is not None else sys.argv)
    with paths.command.open("a") as f:
        f.write(line + "\n")
