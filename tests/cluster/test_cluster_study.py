"""End-to-end studies on Ray: a tiny grid to its report and again, a trial killed and
retried from its checkpoint, a two-node cluster on this machine (each slow: 1-3 min)."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("ray.tune")
pytest.importorskip("optuna")

ROOT = Path(__file__).resolve().parents[2]
SMOKE = str(ROOT / "configs" / "smoke.yaml")
FAST = ["train.eval_freq=1024", "train.checkpoint_freq=1024"]


def write_study(tmp_path: Path, configs: list, seeds: list[int], steps: int = 2048) -> Path:
    data = {
        "name": "t",
        "out": str(tmp_path / "study"),
        "configs": configs,
        "envs": ["Exoped-v2"],
        "seeds": seeds,
        "budget": {"total_timesteps": steps},
        "validation": {"seed": 1_000_000, "episodes": 1},
        "test": {"seed": 2_000_000, "episodes": 2, "max_episode_steps": 100},
        "baselines": ["gait_library"],
        "resources": {"cpus": 1, "threads": 1},
        "retries": 2,
    }
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


TWO_CONFIGS = [
    {"name": "a", "config": SMOKE, "set": FAST},
    {"name": "b", "config": SMOKE, "set": [*FAST, "hyperparams.learning_rate=1.0e-4"]},
]


def study_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    out = subprocess.run(
        [sys.executable, "-m", "exoped_rl.cli.study", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=ROOT,
    )
    assert out.returncode == 0, (
        f"exoped-study {args[0]} failed:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    )
    return out


def run_folders(study: Path) -> dict[str, str]:
    """Each run folder and its command log."""
    return {
        str(d.relative_to(study)): (d / "command.txt").read_text()
        for d in sorted((study / "runs").glob("*/*"))
    }


def report_of(study: Path) -> dict:
    return json.loads((study / "report" / "study.json").read_text())


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_tiny_study_runs_to_a_report_and_again_trains_nothing(tmp_path):
    path = write_study(tmp_path, TWO_CONFIGS, [0, 1])
    study = tmp_path / "study"
    first = study_cli("run", str(path), "--num-cpus", "2")
    assert "t: 4 trained, 0 finished before, 0 failed" in first.stdout
    folders, logs = run_folders(study), sorted((study / "logs").iterdir())
    assert len(folders) == 4 and all(len(c.splitlines()) == 1 for c in folders.values())
    report = report_of(study)
    assert set(report["tasks"]) == {"a", "b"}
    for label in ("a", "b"):
        task = report["tasks"][label]["Exoped-v2"]
        assert len(task["runs"]) == 2
        assert set(task["statistics"]) == {"PPO", "gait_library"}
        assert task["statistics"]["PPO"]["episodes"] == 4  # 2 runs x 2 test episodes
    assert [r["state"] for r in report["trials"]] == ["complete"] * 4
    assert "## Trials" in (study / "report" / "results.md").read_text()
    texts = {p: p.read_text() for p in logs}

    second = study_cli("run", str(path), "--num-cpus", "2")
    assert "t: 0 trained, 4 finished before, 0 failed" in second.stdout
    assert "Started a local Ray instance" not in second.stdout + second.stderr
    assert run_folders(study) == folders  # no new folder, no train.py --resume line
    assert {p: p.read_text() for p in sorted((study / "logs").iterdir())} == texts
    again = report_of(study)
    for label in ("a", "b"):
        assert (
            again["tasks"][label]["Exoped-v2"]["statistics"]
            == (report["tasks"][label]["Exoped-v2"]["statistics"])
        )


def _checkpointed_pid(study: Path, before: int) -> int | None:
    """The train.py of the first attempt once its run folder holds a checkpoint of fewer than
    ``before`` steps (so that the run is surely still training when it is killed)."""
    for run in (study / "runs").glob("*/*"):
        node = run / "node.json"
        steps = [
            int(c.parent.name.removeprefix("step_"))
            for c in (run / "checkpoints").glob("step_*/model.zip")
        ]
        if node.is_file() and steps and min(steps) < before:
            return json.loads(node.read_text())["attempts"][0]["pid"]
    return None


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_killed_trial_is_retried_from_its_checkpoint_and_counted_once(tmp_path):
    config = {"name": "a", "config": SMOKE, "set": ["train.checkpoint_freq=256"]}
    budget = 8192  # env steps; killed at a checkpoint before 1/4 of them, well inside the run
    path = write_study(tmp_path, [config], [0], steps=budget)
    study = tmp_path / "study"
    proc = subprocess.Popen(
        [sys.executable, "-m", "exoped_rl.cli.study", "run", str(path), "--num-cpus", "1"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    killed = None
    try:
        while proc.poll() is None:
            if killed is None:
                killed = _checkpointed_pid(study, before=budget // 4)
                if killed is not None:
                    os.kill(killed, signal.SIGKILL)
            try:
                proc.wait(timeout=0.2)
            except subprocess.TimeoutExpired:
                pass
        output = proc.stdout.read()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, output[-4000:]
    assert killed is not None
    (run,) = (study / "runs" / "a").iterdir()  # the same folder, resumed
    commands = (run / "command.txt").read_text().splitlines()
    assert len(commands) == 2 and "--resume" in commands[1] and str(run) in commands[1]
    status = json.loads((run / "status.json").read_text())
    assert status["state"] == "complete" and status["num_timesteps"] >= budget
    attempts = json.loads((run / "node.json").read_text())["attempts"]
    assert [a["returncode"] for a in attempts] == [-signal.SIGKILL, 0]
    assert attempts[0]["pid"] == killed
    assert not (study / "abandoned").exists()
    report = report_of(study)
    task = report["tasks"]["a"]["Exoped-v2"]
    assert len(task["runs"]) == 1 and task["statistics"]["PPO"]["episodes"] == 2
    (row,) = report["trials"]
    assert row["commands"] == 2 and len(row["attempts"]) == 2


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop_cluster(temp_dir: Path, port: int) -> None:
    """End the processes of the cluster this test started, by id: those naming its temp
    folder or its head's port, and their children (``ray stop`` would also end the Ray
    instances of other tests running beside this one)."""
    import psutil

    mine = {}
    for p in psutil.process_iter(["cmdline"]):
        args = p.info["cmdline"] or []
        if p.pid != os.getpid() and any(
            str(temp_dir) in a or (a.startswith("--address=") and a.endswith(f":{port}"))
            for a in args
        ):
            mine[p.pid] = p
            try:
                mine.update({c.pid: c for c in p.children(recursive=True)})
            except psutil.Error:
                pass
    for p in mine.values():
        try:
            p.terminate()
        except psutil.Error:
            pass
    _, alive = psutil.wait_procs(list(mine.values()), timeout=15)
    for p in alive:
        try:
            p.kill()
        except psutil.Error:
            pass


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_two_node_cluster_on_this_machine_runs_trials_on_both_nodes(tmp_path):
    ray = str(Path(sys.executable).parent / "ray")
    port = _free_port()
    temp_dir = Path("/tmp") / f"exoped-ray-{os.getpid()}-{port}"  # short: socket paths
    common = ["--num-cpus=1", "--node-ip-address=127.0.0.1", "--disable-usage-stats"]
    head = [
        ray,
        "start",
        "--head",
        f"--port={port}",
        f"--temp-dir={temp_dir}",
        "--include-dashboard=false",
        f"--dashboard-port={_free_port()}",
        f"--ray-client-server-port={_free_port()}",
        *common,
    ]
    worker = [ray, "start", f"--address=127.0.0.1:{port}", *common]
    try:
        for command in (head, worker):
            started = subprocess.run(command, capture_output=True, text=True, timeout=120)
            assert started.returncode == 0, started.stdout + started.stderr
        path = write_study(tmp_path, TWO_CONFIGS, [0, 1])
        study_cli("run", str(path), "--address", f"127.0.0.1:{port}")
    finally:
        _stop_cluster(temp_dir, port)
    rows = report_of(tmp_path / "study")["trials"]
    assert [r["state"] for r in rows] == ["complete"] * 4
    assert len({r["node_id"] for r in rows}) == 2, rows
    assert (
        "| a_Exoped-v2_s0 | complete |"
        in (tmp_path / "study" / "report" / "results.md").read_text()
    )
