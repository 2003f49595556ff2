"""End-to-end study on Ray (slow, 1-3 min): the tiny study on a two-node cluster of this
machine (in a network namespace with loopback alone, a token of the test's own), one trial
killed and retried from its checkpoint, to a report; then again, training nothing. (A local
instance started for a study: the sweep's test.)"""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from ray_env import home_ray_state, is_loopback, listening, loopback_host, ray_env

from exoped_rl.train.run_folder import list_checkpoints

# the test drives exoped-study in subprocesses: it needs the cluster extra, not its import here
if importlib.util.find_spec("ray") is None or importlib.util.find_spec("optuna") is None:
    pytest.skip("the cluster extra (ray[tune], optuna) is not installed", allow_module_level=True)

ROOT = Path(__file__).resolve().parents[2]
STUDY = [sys.executable, "-m", "exoped_rl.cli.study"]  # exoped-study from this checkout
SMOKE = str(ROOT / "configs" / "smoke.yaml")
#: two validations and checkpoints per run; the batched vec env (the default, cheaper than the
#: smoke config's dummy one)
FAST = ["train.eval_freq=512", "train.checkpoint_freq=512", "env.vec_env=batched"]


def write_study(tmp_path: Path, configs: list, seeds: list[int], steps: int = 1024) -> Path:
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


def study_cli(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    out = subprocess.run([*STUDY, *args], capture_output=True, text=True, cwd=ROOT, env=env)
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


def _checkpointed_pid(run: Path, before: int) -> int | None:
    """The train.py of the run's first attempt once the run folder holds a complete
    checkpoint of fewer than ``before`` steps (so that the run is surely still training when
    it is killed; a checkpoint being written is a ``step_<N>.tmp`` folder, not counted)."""
    node = run / "node.json"
    steps = [step for step, _ in list_checkpoints(run / "checkpoints")]
    if node.is_file() and steps and min(steps) < before:
        return json.loads(node.read_text())["attempts"][0]["pid"]
    return None


def run_killing_one(
    command: list[str],
    env: dict[str, str],
    study: Path,
    log: Path,
    *,
    kill: str,
    before: int,
    on_kill,
) -> tuple[int, Path, object]:
    """``command`` (an ``exoped-study run``; output to ``log``), SIGKILLing the train.py of
    the run folder matching the glob ``kill`` (in the ``study`` folder) once it has a
    checkpoint of fewer than ``before`` steps; the pid killed, its run folder, and what
    ``on_kill()`` returned right after the kill (while the other trials run)."""
    with log.open("w") as out:
        proc = subprocess.Popen(command, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT, env=env)
        killed = None
        try:
            while proc.poll() is None:
                for run in study.glob(kill) if killed is None else ():
                    pid = _checkpointed_pid(run, before)
                    if pid is not None:
                        os.kill(pid, signal.SIGKILL)
                        killed = pid, run, on_kill()
                        break
                try:
                    proc.wait(timeout=0.2)
                except subprocess.TimeoutExpired:
                    pass
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 0, log.read_text()[-4000:]
    assert killed is not None, f"no checkpoint of {kill} before {before} steps was seen"
    return killed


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


def _node_ips(run: Path) -> list[str]:
    return [a["node_ip"] for a in json.loads((run / "node.json").read_text())["attempts"]]


@pytest.mark.slow
# a hang guard only: beside two other busy test workers on 2 cores, Ray took 2.5 min to start
# the first trials and a 2,048-step trial 4.7 min
@pytest.mark.timeout(1800)
def test_the_tiny_study_on_two_nodes_with_a_killed_trial_then_again_trains_nothing(tmp_path):
    """The tiny study (2 configs x 1 seed x 1,024 steps) on a head and a worker started with
    ``exoped-study node`` from an empty home folder and a token the test made, in a network
    namespace with loopback alone: every address Ray reports and every socket its processes
    listen on is loopback; a worker or a study without the token is refused with one line.
    Trials run on both nodes; one trial's train.py killed after its first checkpoint is
    retried from it and counted once. Stopped, then run again with no address: nothing to
    train (no Ray started), the same folders, logs and statistics."""
    home_before = home_ray_state()
    env = ray_env(tmp_path / "ray")
    port = _free_port()
    temp_dir = Path("/tmp") / f"exoped-ray-{os.getpid()}-{port}"  # short: socket paths
    budget = 1024  # env steps; a_s0 checkpoints every 128 and is killed before 512
    configs = [
        {"name": "a", "config": SMOKE, "set": [*FAST, "train.checkpoint_freq=128"]},
        TWO_CONFIGS[1],
    ]
    path = write_study(tmp_path, configs, [0], steps=budget)
    study = tmp_path / "study"
    log = tmp_path / "first.log"
    address = f"127.0.0.1:{port}"
    common = ["--num-cpus=1", "--node-ip-address=127.0.0.1"]
    head = [
        "--head",
        f"--port={port}",
        f"--temp-dir={temp_dir}",
        "--include-dashboard=false",
        *common,
    ]
    with loopback_host(f"exoped-{os.getpid()}-{port}") as host:
        inside = [*host.prefix, *STUDY]
        try:
            started = []
            for args in (head, [f"--address={address}", *common]):
                out = subprocess.run(
                    [*inside, "node", *args], capture_output=True, text=True, env=env, cwd=ROOT
                )
                assert out.returncode == 0, out.stdout + out.stderr
                started.append(out.stdout + out.stderr)
            # without the cluster's token: one line naming the fix, no traceback, nothing joined
            no_token = {k: v for k, v in env.items() if k != "RAY_AUTH_TOKEN_PATH"}
            other = tmp_path / "other_token"
            other.write_text("0" * 64)
            refusals = [
                (["node", f"--address={address}", *common], no_token, "no token is here"),
                (
                    ["node", f"--address={address}", *common],
                    env | {"RAY_AUTH_TOKEN_PATH": str(other)},
                    "refused this machine's token",
                ),
                (["run", str(path), "--address", address], no_token, "no token is here"),
            ]
            for args, how, said in refusals:
                out = subprocess.run(
                    [*inside, *args], capture_output=True, text=True, env=how, cwd=ROOT
                )
                assert out.returncode == 1, out.stdout + out.stderr
                assert said in out.stderr and "RAY_AUTH_TOKEN_PATH" in out.stderr, out.stderr
                assert "Traceback" not in out.stderr, out.stderr
            assert not study.exists()  # the refused study trained nothing
            killed, killed_run, sockets_while_training = run_killing_one(
                [*inside, "run", str(path), "--address", address],
                env,
                study,
                log,
                kill="runs/a/*_s0_*",
                before=512,
                on_kill=host.listening,
            )
            sockets_after = host.listening()
            interfaces = host.interfaces()
        finally:
            _stop_cluster(temp_dir, port)
    # on loopback: the nodes' addresses as Ray reports them, and every listening socket
    for text in started:
        assert "Local node IP: 127.0.0.1" in text, text
    assert interfaces == ["lo"]
    for sockets in (sockets_while_training, sockets_after):
        names = {name for _, _, _, name in sockets}
        assert {"gcs_server", "raylet"} <= names, sockets
        assert all(is_loopback(ip) for ip, *_ in sockets), sockets
    ray_pids = {pid for *_, pid, _ in sockets_while_training + sockets_after}
    assert not ray_pids & {pid for *_, pid, _ in listening()}  # none in this machine's network

    assert "t: 2 trained, 0 finished before, 0 failed" in log.read_text()
    folders, logs = run_folders(study), sorted((study / "logs").iterdir())
    assert len(folders) == 2  # the killed trial resumed in its own folder, not a new one
    for folder, commands in folders.items():
        lines = commands.splitlines()
        assert all(is_loopback(ip) for ip in _node_ips(study / folder))
        if study / folder == killed_run:
            assert len(lines) == 2 and "--resume" in lines[1] and str(killed_run) in lines[1]
        else:
            assert len(lines) == 1, (folder, lines)
    status = json.loads((killed_run / "status.json").read_text())
    assert status["state"] == "complete" and status["num_timesteps"] >= budget
    attempts = json.loads((killed_run / "node.json").read_text())["attempts"]
    assert [a["returncode"] for a in attempts] == [-signal.SIGKILL, 0]
    assert attempts[0]["pid"] == killed
    assert not (study / "abandoned").exists()
    report = report_of(study)
    assert set(report["tasks"]) == {"a", "b"}
    for label in ("a", "b"):
        task = report["tasks"][label]["Exoped-v2"]
        assert set(task["statistics"]) == {"PPO", "gait_library"}
        assert len(task["runs"]) == 1  # the killed trial counted once
        assert task["statistics"]["PPO"]["episodes"] == 2  # 1 run x 2 test episodes
    rows = {r["name"]: r for r in report["trials"]}
    assert [r["state"] for r in rows.values()] == ["complete"] * 2
    # the two first attempts ran side by side, one on each node
    assert len({r["attempts"][0]["node_id"] for r in rows.values()}) == 2, rows
    assert rows["a_Exoped-v2_s0"]["commands"] == 2
    assert len(rows["a_Exoped-v2_s0"]["attempts"]) == 2
    results_md = (study / "report" / "results.md").read_text()
    assert "## Trials" in results_md and "| a_Exoped-v2_s0 | complete |" in results_md
    texts = {p: p.read_text() for p in logs}

    second = study_cli("run", str(path), "--num-cpus", "2", env=env)
    assert "t: 0 trained, 2 finished before, 0 failed" in second.stdout
    assert "Started a local Ray instance" not in second.stdout + second.stderr
    assert second.stdout.count("episodes of the last report") == 2  # none walked again
    assert run_folders(study) == folders  # no new folder, no further train.py line
    assert {p: p.read_text() for p in sorted((study / "logs").iterdir())} == texts
    again = report_of(study)
    for label in ("a", "b"):
        assert (
            again["tasks"][label]["Exoped-v2"]["statistics"]
            == report["tasks"][label]["Exoped-v2"]["statistics"]
        )
    # Ray never needed a home folder: nothing in the test's, the real one untouched
    assert not (Path(env["HOME"]) / ".ray").exists()
    assert home_ray_state() == home_before
