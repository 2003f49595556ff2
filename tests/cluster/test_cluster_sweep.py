"""A tiny sweep (Optuna's TPE, ASHA) writes a best config that train.py accepts (slow)."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

# the test drives exoped-study in subprocesses: it needs the cluster extra, not its import here
if importlib.util.find_spec("ray") is None or importlib.util.find_spec("optuna") is None:
    pytest.skip("the cluster extra (ray[tune], optuna) is not installed", allow_module_level=True)

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_tiny_sweep_writes_a_best_config_that_train_py_accepts(tmp_path):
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
    tuned = subprocess.run(
        [sys.executable, "-m", "exoped_rl.cli.study", "tune", str(path), "--num-cpus", "2"],
        capture_output=True,
        text=True,
        timeout=420,
        cwd=ROOT,
    )
    assert tuned.returncode == 0, tuned.stdout[-3000:] + tuned.stderr[-3000:]
    assert "Started a local Ray instance" in tuned.stdout + tuned.stderr  # no address given
    out = tmp_path / "sweep"
    best = json.loads((out / "best.json").read_text())
    assert best["trials"] == 4 and best["errors"] == 0
    # every trial evaluated on the validation seeds alone
    trials = sorted((out / "trials").glob("*/*/config.yaml"))
    assert len(trials) == 4
    for config in trials:
        train = yaml.safe_load(config.read_text())["train"]
        assert (train["eval_seed"], train["eval_episodes"]) == (1_000_000, 1)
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
        timeout=300,
        cwd=ROOT,
    )
    assert trained.returncode == 0, trained.stdout[-2000:] + trained.stderr[-2000:]
    run = Path(trained.stdout.strip().splitlines()[-1])
    assert json.loads((run / "status.json").read_text())["state"] == "complete"
