"""One Tune trial: a ``train.py`` run in a subprocess, watched, resumed, and recorded.

The trial launches the training command line (``TRAIN_COMMAND``) in a subprocess, so a kill
of that process is a failure Tune sees and retries. It finds its run folder by the env id and
seed of the ``config.yaml`` train.py writes first, records its node into ``node.json`` there,
reports each validation evaluation (``eval/curve.csv``) as it is written, and the final
numbers from ``status.json`` at the end. Called again (Tune's retry, or a study started
again), it continues the run folder with ``train.py --resume``; a finished run (state
``complete`` at the study's budget) is reported as it is, without training.

The subprocess is pinned to ``threads`` cores of its node, claimed through lock files so
that trials on one host (one node or several) get distinct cores: MuJoCo's batch takes as
many threads as the process has cores, torch takes ``train.torch_threads``.
"""

from __future__ import annotations

import contextlib
import csv
import datetime as dt
import fcntl
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, NamedTuple

__all__ = [
    "TRAIN_COMMAND",
    "RunState",
    "TrialFailed",
    "find_run",
    "read_json",
    "run_state",
    "run_trial",
]

#: The training command line (``train.py``'s main, as the installed ``exoped-train`` runs it).
TRAIN_COMMAND = (sys.executable, "-m", "exoped_rl.cli.train")
NODE_FILE = "node.json"
_POLL = 1.0  # s between looks at a running train.py
_CORE_LOCKS = Path(tempfile.gettempdir()) / f"exoped-cores-{os.getuid()}"


class TrialFailed(RuntimeError):
    """train.py ended with an error; Tune retries the trial (``retries`` times)."""


class RunState(NamedTuple):
    """What a run folder says of itself."""

    path: Path
    state: str  # running | complete | interrupted | new (no status yet)
    num_timesteps: int
    total_timesteps: int
    has_checkpoint: bool


# ---------------------------------------------------------------------------------- Ray
def node_record() -> dict[str, Any]:
    """Where this process runs: Ray's node id and address, the host name."""
    import ray

    node_id = ray.get_runtime_context().get_node_id() if ray.is_initialized() else None
    return {
        "node_id": node_id,
        "node_ip": ray.util.get_node_ip_address(),
        "hostname": socket.gethostname(),
    }


# ------------------------------------------------------------------------------ run folders
def read_json(path: Path) -> Any:
    """A JSON file's content (None: missing, or not complete JSON yet)."""
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def _identity(run_dir: Path) -> tuple[str, int] | None:
    """The (env id, seed) of a run folder's ``config.yaml`` (None: not a run folder yet)."""
    import yaml

    try:
        data = yaml.safe_load((run_dir / "config.yaml").read_text())
        return str(data["env"]["id"]), int(data["seed"])
    except (FileNotFoundError, yaml.YAMLError, KeyError, TypeError, ValueError):
        return None


def find_run(parent: Path, env_id: str, seed: int, exclude: set[Path] = frozenset()) -> Path | None:
    """The run folder of ``env_id`` and ``seed`` under ``parent`` (the newest, if several)."""
    if not parent.is_dir():
        return None
    found = [
        d
        for d in sorted(parent.iterdir())
        if d.is_dir() and d not in exclude and _identity(d) == (env_id, seed)
    ]
    return found[-1] if found else None


def run_state(run_dir: Path) -> RunState:
    """The state of a run folder (``status.json`` and its checkpoints)."""
    from exoped_rl.train.run_folder import RunPaths, list_checkpoints

    paths = RunPaths(run_dir)
    status = read_json(paths.status) or {}
    return RunState(
        run_dir,
        status.get("state", "new"),
        int(status.get("num_timesteps", 0)),
        int(status.get("total_timesteps", 0)),
        bool(list_checkpoints(paths.checkpoints)),
    )


def is_finished(state: RunState, total_timesteps: int) -> bool:
    """Complete at (at least) the budget: a time limit may have ended it sooner."""
    return state.state == "complete" and state.total_timesteps >= total_timesteps


def _record_node(run_dir: Path, attempt: dict[str, Any]) -> None:
    """Add (or update, by its start) this attempt in the run folder's ``node.json``."""
    from exoped_rl.train.run_folder import write_json

    path = run_dir / NODE_FILE
    data = read_json(path) or {"attempts": []}
    attempts = [a for a in data["attempts"] if a.get("started") != attempt["started"]]
    data["attempts"] = [*attempts, attempt]
    data.update({k: attempt[k] for k in ("node_id", "node_ip", "hostname")})
    write_json(path, data)


def _set_aside(run_dir: Path, folder: Path) -> Path:
    """Move a run folder that cannot be resumed (no checkpoint) out of the runs."""
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / run_dir.name
    i = 1
    while target.exists():
        i += 1
        target = folder / f"{run_dir.name}_{i}"
    shutil.move(str(run_dir), target)
    return target


# --------------------------------------------------------------------------------- cores
@contextlib.contextmanager
def claimed_cores(n: int) -> Iterator[list[int]]:
    """``n`` cores of this process's set, each held by a lock file while in use, so that
    the trials on one host run on distinct cores; shared cores make up any shortfall."""
    cores = sorted(os.sched_getaffinity(0))
    _CORE_LOCKS.mkdir(parents=True, exist_ok=True)
    held: list[tuple[int, Any]] = []
    try:
        for core in cores:
            if len(held) == n:
                break
            f = (_CORE_LOCKS / f"cpu{core}.lock").open("w")
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                f.close()
                continue
            held.append((core, f))
        chosen = [c for c, _ in held]
        chosen += [c for c in cores if c not in chosen][: max(0, min(n, len(cores)) - len(chosen))]
        yield sorted(chosen)
    finally:
        for _, f in held:
            f.close()


def _dies_with_parent() -> Callable[[], None]:
    """A ``preexec_fn``: SIGTERM to the child (train.py checkpoints, then exits) if the
    thread that started it dies, as when Ray ends a trial's worker."""
    import ctypes

    prctl = ctypes.CDLL(None, use_errno=True).prctl  # looked up before the fork

    def setup() -> None:
        prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG

    return setup


# --------------------------------------------------------------------------------- trial
def _curve_rows(run_dir: Path) -> list[tuple[int, float]]:
    """(step, mean validation return) of each evaluation so far."""
    path = run_dir / "eval" / "curve.csv"
    try:
        with path.open() as f:
            return [(int(r["step"]), float(r["mean_return"])) for r in csv.DictReader(f)]
    except (FileNotFoundError, KeyError, ValueError):
        return []


def _tail(path: Path, lines: int = 20) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except FileNotFoundError:
        return ""


def run_trial(
    *,
    name: str,
    parent: Path,
    env_id: str,
    seed: int,
    train_args: Sequence[str],
    total_timesteps: int,
    threads: int,
    logs: Path,
    set_aside: Path,
    report: Callable[[dict[str, Any]], None],
) -> dict[str, Any]:
    """Train (or continue, or only report) the run of ``env_id`` and ``seed`` under
    ``parent``: ``train_args`` are train.py's arguments for a new run (``--config ... --set
    ...``); a run folder with a checkpoint is resumed to ``total_timesteps`` instead.
    ``report`` gets each validation evaluation and then the final metrics, also returned.

    Raises:
        TrialFailed: train.py exited with an error (its log's last lines in the message).
    """
    run_dir = find_run(parent, env_id, seed)
    if run_dir is not None:
        state = run_state(run_dir)
        if is_finished(state, total_timesteps):
            final = _final(run_dir, resumed=False, trained=False)
            report(final)
            return final
        if not state.has_checkpoint:  # died before its first checkpoint: start afresh
            _set_aside(run_dir, set_aside)
            run_dir = None
    if run_dir is None:
        command = [*TRAIN_COMMAND, *train_args, "--out", str(parent)]
    else:
        command = [
            *TRAIN_COMMAND,
            "--resume",
            str(run_dir),
            "--set",
            f"total_timesteps={total_timesteps}",
        ]
    parent.mkdir(parents=True, exist_ok=True)
    logs.mkdir(parents=True, exist_ok=True)
    before = set(parent.iterdir())
    started = dt.datetime.now().isoformat(timespec="milliseconds")
    log = logs / f"{name}.log"
    with claimed_cores(threads) as cores, log.open("a") as out:
        out.write(f"# {started} {' '.join(command)}\n")
        out.flush()
        env = {**os.environ, **{k: str(len(cores)) for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}}
        proc = subprocess.Popen(
            command,
            stdout=out,
            stderr=subprocess.STDOUT,
            env=env,
            preexec_fn=_dies_with_parent(),
        )
        with contextlib.suppress(ProcessLookupError):  # it may have failed at once
            os.sched_setaffinity(proc.pid, cores)  # before it builds its envs; children inherit
        attempt = {
            **node_record(),
            "pid": proc.pid,
            "cores": cores,
            "command": command,
            "started": started,
            "log": str(log),
        }
        reported = max((s for s, _ in _curve_rows(run_dir)), default=-1) if run_dir else -1
        best, recorded = None, False
        try:
            while True:
                try:
                    code = proc.wait(timeout=_POLL)
                except subprocess.TimeoutExpired:
                    code = None
                if run_dir is None:
                    run_dir = find_run(parent, env_id, seed, exclude=before)
                if run_dir is not None and not recorded:
                    recorded = True
                    _record_node(run_dir, attempt)
                for step, value in _curve_rows(run_dir) if run_dir is not None else ():
                    best = value if best is None else max(best, value)
                    if step > reported:
                        reported = step
                        report(
                            {
                                "timesteps": step,
                                "validation_return": value,
                                "best_validation_return": best,
                            }
                        )
                if code is not None:
                    break
        finally:
            if proc.poll() is None:  # the trial was stopped: let train.py checkpoint
                proc.terminate()
                with contextlib.suppress(subprocess.TimeoutExpired):
                    proc.wait(timeout=60)
            if run_dir is not None:
                attempt["returncode"] = proc.returncode
                attempt["ended"] = dt.datetime.now().isoformat(timespec="milliseconds")
                _record_node(run_dir, attempt)
    if code != 0:
        raise TrialFailed(f"{name}: train.py exited with {code}; its log {log}:\n{_tail(log)}")
    if run_dir is None:
        raise TrialFailed(f"{name}: train.py ended but no run folder of it is in {parent}")
    final = _final(run_dir, resumed=command[len(TRAIN_COMMAND)] == "--resume", trained=True)
    report(final)
    return final


def _final(run_dir: Path, resumed: bool, trained: bool) -> dict[str, Any]:
    state = run_state(run_dir)
    status = read_json(run_dir / "status.json") or {}
    curve = _curve_rows(run_dir)
    best = status.get("best_mean_reward")
    return {
        "timesteps": state.num_timesteps,
        "validation_return": curve[-1][1] if curve else float("nan"),
        "best_validation_return": float("nan") if best is None else float(best),
        "state": state.state,
        "run_dir": str(run_dir),
        "resumed": resumed,
        "trained": trained,
    }
