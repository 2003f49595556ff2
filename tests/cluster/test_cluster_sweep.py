"""A tiny sweep (Optuna's TPE, ASHA) on a local Ray instance writes a best config that
train.py accepts (slow); the instance listens on loopback alone."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
import yaml
from ray_env import home_ray_state, is_loopback, ray_env

# the test drives exoped-study in subprocesses: it needs the cluster extra, not its import here
if importlib.util.find_spec("ray") is None or importlib.util.find_spec("optuna") is None:
    pytest.skip("the cluster extra (ray[tune], optuna) is not installed", allow_module_level=True)

ROOT = Path(__file__).resolve().parents[2]


def _listening_below(proc: subprocess.Popen) -> list[tuple[str, int, str]]:
    """The listening sockets of ``proc``'s descendants (the local Ray instance it started)."""
    out = []
    try:
        children = psutil.Process(proc.pid).children(recursive=True)
    except psutil.Error:
        return out
    for child in children:
        try:
            name = child.name()
            out += [
                (c.laddr.ip, c.laddr.port, name)
                for c in child.net_connections("inet")
                if c.status == psutil.CONN_LISTEN
            ]
        except psutil.Error:
            pass
    return out


@pytest.mark.slow
@pytest.mark.timeout(1800)  # a hang guard only
def test_a_tiny_sweep_writes_a_best_config_that_train_py_accepts(tmp_path):
    home_before = home_ray_state()
    env = ray_env(tmp_path / "ray")
    sweep = {
        "name": "s",
        "out": str(tmp_path / "sweep"),
        "config": str(ROOT / "configs" / "smoke.yaml"),
        "set": ["train.checkpoint_freq=512", "env.vec_env=batched"],
        "budget": {"total_timesteps": 512},
        "validation": {"seed": 1_000_000, "episodes": 1},
        "space": {
            "hyperparams.learning_rate": {"loguniform": [1.0e-5, 1.0e-3]},
            "hyperparams.n_epochs": {"randint": [1, 3]},
        },
        "trials": 4,
        "search": {"seed": 0},
        "scheduler": {"grace_period": 128, "reduction_factor": 2},
        "resources": {"cpus": 1},
    }
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(sweep))
    # the sockets of the local instance, looked at while it runs
    with (tmp_path / "tune.log").open("w+") as log:
        proc = subprocess.Popen(
            [sys.executable, "-m", "exoped_rl.cli.study", "tune", str(path), "--num-cpus", "2"],
            stdout=log,
            stderr=subprocess.STDOUT,
            cwd=ROOT,
            env=env,
        )
        sockets: set[tuple[str, int, str]] = set()
        while proc.poll() is None:
            sockets.update(_listening_below(proc))
            time.sleep(0.5)
        log.seek(0)
        text = log.read()
    assert proc.returncode == 0, text[-6000:]
    assert "Started a local Ray instance" in text  # no address given
    assert {"gcs_server", "raylet"} <= {name for *_, name in sockets}, sockets
    assert all(is_loopback(ip) for ip, *_ in sockets), sockets
    out = tmp_path / "sweep"
    best = json.loads((out / "best.json").read_text())
    assert best["trials"] == 4 and best["errors"] == 0
    # every trial evaluated on the validation seeds alone
    trials = sorted((out / "trials").glob("*/*/config.yaml"))
    assert len(trials) == 4
    for config in trials:
        train = yaml.safe_load(config.read_text())["train"]
        assert (train["eval_seed"], train["eval_episodes"]) == (1_000_000, 1)
        attempts = json.loads((config.parent / "node.json").read_text())["attempts"]
        assert all(is_loopback(a["node_ip"]) for a in attempts), attempts
    # the best config: the sweep's values in the smoke config, accepted by train.py
    written = yaml.safe_load((out / "best.yaml").read_text())
    for key, value in best["params"].items():
        section, name = key.split(".")
        assert written[section][name] == value
    assert 1e-5 <= best["params"]["hyperparams.learning_rate"] <= 1e-3
    assert written["train"]["checkpoint_freq"] == 512  # the sweep's set is kept
    assert written["total_timesteps"] == 256  # the config's budget, not the sweep's
    trained = subprocess.run(
        [sys.executable, "train.py", "--config", str(out / "best.yaml"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert trained.returncode == 0, trained.stdout[-2000:] + trained.stderr[-2000:]
    run = Path(trained.stdout.strip().splitlines()[-1])
    assert json.loads((run / "status.json").read_text())["state"] == "complete"
    # the instance used the test's token: nothing in the test's home folder, the real one untouched
    assert not (Path(env["HOME"]) / ".ray").exists()
    assert home_ray_state() == home_before
