"""Tests of exoped_rl.train.training, train.py and the main job: train, resume and evaluate every
algorithm through the command lines; interruptions; bad input."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from stable_baselines3.common.callbacks import BaseCallback

import train as train_cli
from exoped_rl.cli import evaluate as evaluate_cli
from exoped_rl.cli import job as job_cli
from exoped_rl.config import load_config
from exoped_rl.config.validation import ConfigError
from exoped_rl.train.run_folder import list_checkpoints
from exoped_rl.train.training import TrainingError, TrainingInterrupted, resume, train

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "configs" / "smoke.yaml"
#: Extra overrides making configs/smoke.yaml (PPO) a tiny run of each algorithm.
ALGORITHMS = {
    "ppo": [],
    "sac": [
        "algo=sac",
        "hyperparams={buffer_size: 1000, learning_starts: 64, batch_size: 32}",
        "normalize.reward=false",
    ],
    "td3": [
        "algo=td3",
        "hyperparams={buffer_size: 1000, learning_starts: 64, batch_size: 32, "
        "action_noise: {kind: normal, sigma: 0.1}}",
        "normalize.reward=false",
    ],
}
RUN_NAME = re.compile(r"Exoped-v2_(ppo|sac|td3|tqc|crossq)_s0_\d{8}-\d{6}(_\d+)?")


def _cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run(
        [sys.executable, *args], cwd=ROOT, capture_output=True, text=True, env=env, timeout=300
    )


def _sets(overrides: list[str]) -> list[str]:
    return [arg for item in overrides for arg in ("--set", item)]


def _status(run: Path) -> dict:
    return json.loads((run / "status.json").read_text())


# --- every algorithm through the command lines ----------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_train_resume_evaluate_through_the_command_lines(algo, tmp_path, run_main):
    """train.py, train.py --resume and evaluate.py through their ``main`` in this process
    (the scripts as processes: the SIGTERM and main-job tests here, the wheel's test)."""
    out = tmp_path / "runs"
    done = run_main(train_cli.main, "--config", SMOKE, *_sets(ALGORITHMS[algo]), "--out", out)
    assert done.returncode == 0, done.stderr
    run = Path(done.stdout.strip().splitlines()[-1])
    assert run.parent == out and RUN_NAME.fullmatch(run.name) and algo in run.name
    # The run folder: resolved config, command, versions, models, statistics, logs.
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["algo"] == algo and config["total_timesteps"] == 256
    assert "fall_penalty" in config["env"]["kwargs"]  # every env kwarg spelled out
    assert "train.py --config" in (run / "command.txt").read_text()
    versions = json.loads((run / "versions.json").read_text())
    assert {"python", "torch", "stable_baselines3", "gymnasium", "mujoco"} <= set(versions)
    for name in ("final_model.zip", "best_model.zip", "best.json"):
        assert (run / name).is_file(), name
    for name in ("final_model_vecnormalize.pkl", "best_model_vecnormalize.pkl"):
        assert (run / name).is_file(), name
    assert list((run / "tb").rglob("events.out.tfevents.*"))
    assert (run / "eval" / "evaluations.npz").is_file()
    assert [s for s, _ in list_checkpoints(run / "checkpoints")] == [128, 256]
    if algo != "ppo":
        assert (run / "checkpoints" / f"step_{256:012d}" / "replay_buffer.pkl").is_file()
    assert _status(run)["state"] == "complete"

    resumed = run_main(train_cli.main, "--resume", run, "--set", "total_timesteps=384")
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming" in resumed.stdout and "from step 256" in resumed.stdout
    assert _status(run) | {"updated": None} == {
        "state": "complete",
        "num_timesteps": 384,
        "total_timesteps": 384,
        "best_mean_reward": _status(run)["best_mean_reward"],
        "updated": None,
    }
    assert len((run / "command.txt").read_text().splitlines()) == 2
    assert yaml.safe_load((run / "config.yaml").read_text())["total_timesteps"] == 384
    assert list_checkpoints(run / "checkpoints")[-1][0] == 384

    report = tmp_path / "eval"
    evaluated = run_main(
        evaluate_cli.main,
        run,
        "constant",
        "--env",
        "Exoped-v2",
        "--episodes",
        "1",
        "--max-episode-steps",
        "20",
        "--no-plots",
        "--out",
        report,
    )
    assert evaluated.returncode == 0, evaluated.stderr
    results = json.loads((report / "results.json").read_text())
    assert [p["kind"] for p in results["policies"]] == ["model", "baseline"]
    assert run.name in evaluated.stdout


# --- interruptions --------------------------------------------------------------------------


class _InterruptAt(BaseCallback):
    """Raise KeyboardInterrupt (as Ctrl-C would) once training reaches ``step``."""

    def __init__(self, step: int) -> None:
        super().__init__()
        self.step = step

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.step:
            raise KeyboardInterrupt
        return True


def test_an_interrupted_run_loses_at_most_one_checkpoint_interval(tmp_path):
    config = load_config(SMOKE, ["total_timesteps=512", "train.keep_checkpoints=10"])
    interval = config.train.checkpoint_freq
    with pytest.raises(TrainingInterrupted) as info:
        train(config, tmp_path, command=["test"], callbacks=[_InterruptAt(300)])
    run, stopped = info.value.run_dir, info.value.num_timesteps
    assert info.value.reason == "interrupted" and stopped >= 300
    assert "python train.py --resume" in str(info.value)
    assert _status(run)["state"] == "interrupted"
    steps = [s for s, _ in list_checkpoints(run / "checkpoints")]
    assert steps[-1] == stopped  # the checkpoint written on the interruption
    assert not (run / "final_model.zip").exists()
    # A hard kill (no chance to write that checkpoint) still leaves the periodic ones.
    shutil.rmtree(list_checkpoints(run / "checkpoints")[-1][1])
    newest = list_checkpoints(run / "checkpoints")[-1][0]
    assert stopped - newest <= interval
    assert not list((run / "checkpoints").glob("*.tmp"))
    result = resume(run, command=["test", "resume"])
    assert result.num_timesteps == 512
    assert _status(run)["state"] == "complete" and (run / "final_model.zip").is_file()


def test_resume_falls_back_from_a_damaged_checkpoint(tmp_path, capsys):
    config = load_config(SMOKE, ["train.eval_freq=0"])
    run = train(config, tmp_path, command=["test"]).run_dir
    (older, _), (newest, folder) = list_checkpoints(run / "checkpoints")
    (folder / "model.zip").write_bytes(b"damaged")
    result = resume(run, ["total_timesteps=384"], command=["test", "resume"])
    out = capsys.readouterr()
    assert f"cannot load {folder}" in out.err and "trying an older checkpoint" in out.err
    assert f"from step {older}" in out.out
    assert result.num_timesteps == 384


@pytest.mark.slow
def test_sigterm_saves_a_checkpoint_and_exits_130(tmp_path):
    """With subprocess envs: their workers must not keep the trainer from exiting."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.Popen(
        [
            sys.executable,
            "train.py",
            "--config",
            str(SMOKE),
            "--set",
            "total_timesteps=1000000",
            "--set",
            "train.eval_freq=0",
            "--set",
            "env.vec_env=subproc",
            "--out",
            str(tmp_path),
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        for _ in range(600):  # wait (up to 2 min) for the first periodic checkpoint
            if list(tmp_path.glob("*/checkpoints/step_*[0-9]")):
                break
            try:
                proc.wait(timeout=0.2)
            except subprocess.TimeoutExpired:
                continue
            pytest.fail(f"train.py ended early: {proc.stderr.read()}")
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "checkpoint saved; continue with: python train.py --resume" in stderr
    (run,) = tmp_path.iterdir()
    status = _status(run)
    assert status["state"] == "interrupted"
    assert list_checkpoints(run / "checkpoints")[-1][0] == status["num_timesteps"]


# --- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "overrides, expected",
    [
        (["hyperparams.n_step=64"], "hyperparams.n_step: unknown key (did you mean 'n_steps'?)"),
        (["hyperparams.gamma=2"], "hyperparams.gamma must be in (0, 1], got 2.0"),
        (["env.n_envs=two"], "env.n_envs must be an integer, got 'two'"),
        (["env.kwargs.fall_penalt=1"], "env.kwargs.fall_penalt: Exoped-v2 has no argument"),
        (["env.kwargs.fall_penalty=-1"], "env.kwargs: fall_penalty must be in"),
    ],
)
def test_bad_configs_fail_before_training_naming_the_key(tmp_path, capsys, overrides, expected):
    code = train_cli.main(["--config", str(SMOKE), *_sets(overrides), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 1
    assert err.startswith("error: ") and expected in err and len(err.strip().splitlines()) == 1
    assert not any(tmp_path.iterdir()), "no run folder for a bad config"


def test_command_line_usage_errors_exit_2(capsys):
    for argv in ([], ["--config", "a.yaml", "--resume", "b"], ["--resume", "r", "--out", "o"]):
        with pytest.raises(SystemExit) as info:
            train_cli.main(argv)
        assert info.value.code == 2
    capsys.readouterr()


def test_missing_config_file(tmp_path, capsys):
    assert train_cli.main(["--config", str(tmp_path / "none.yaml")]) == 1
    assert "config file" in capsys.readouterr().err


def test_resume_refuses_non_runs_and_frozen_changes(tmp_path, capsys):
    assert train_cli.main(["--resume", str(tmp_path)]) == 1
    assert "is not a run folder (no config.yaml)" in capsys.readouterr().err
    assert train_cli.main(["--resume", str(tmp_path / "nope")]) == 1
    assert "not found" in capsys.readouterr().err
    config = load_config(SMOKE, ["total_timesteps=64", "train.eval_freq=0"])
    run = train(config, tmp_path / "runs", command=["test"]).run_dir
    assert train_cli.main(["--resume", str(run), "--set", "hyperparams.gamma=0.9"]) == 1
    err = capsys.readouterr().err
    assert "cannot change hyperparams.gamma when resuming" in err
    shutil.rmtree(run / "checkpoints")
    with pytest.raises(TrainingError, match="has no checkpoint to resume from"):
        resume(run)
    with pytest.raises(ConfigError):
        resume(run, ["hyperparams.gamma=bad"])


# --- the main job ---------------------------------------------------------------------------


@pytest.mark.slow
def test_main_job_trains_then_reports(tmp_path, run_main):
    job = tmp_path / "job.yaml"
    job.write_text(
        yaml.safe_dump(
            {
                "train": {"config": str(SMOKE), "overrides": {"total_timesteps": 128}},
                "evaluate": {"policies": ["experiment1"], "episodes": 1, "max_episode_steps": 20},
                "out": str(tmp_path / "main"),
            }
        )
    )
    done = _cli(str(Path(sys.executable).with_name("exoped-job")), "--config", str(job))
    assert done.returncode == 0, done.stderr
    report = tmp_path / "main" / "report"
    assert (report / "report.md").is_file() and (report / "plots" / "gait_parameters.png").is_file()
    labels = [p["label"] for p in json.loads((report / "results.json").read_text())["policies"]]
    assert labels[1] == "experiment1" and labels[0].startswith("Exoped-v2_ppo_s0_")
    assert (tmp_path / "main" / "runs").is_dir()
    bad = run_main(job_cli.main, "--config", job, "--set", "seed=-3")
    assert bad.returncode == 1 and "seed must be in" in bad.stderr


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ppo_exoped_residual.yaml", "ppo_obstacles.yaml"])
def test_shipped_batched_configs_train_with_evaluation(tmp_path, name):
    """The shipped configs' own path: the batched VecEnv (with a residual wrapper for the
    residual config), VecNormalize, and the evaluation callback synced through them."""
    config = load_config(
        ROOT / "configs" / name,
        [
            "total_timesteps=4096",
            "env.n_envs=4",
            "env.max_episode_steps=50",
            "hyperparams.n_steps=512",
            "train.eval_freq=2048",
            "train.eval_episodes=1",
            "train.checkpoint_freq=2048",
            "train.progress_bar=false",
        ],
    )
    result = train(config, tmp_path, command=["test"])
    assert result.num_timesteps >= 4096
    assert (result.run_dir / "best_model.zip").is_file()


@pytest.mark.parametrize("vec_env", ["batched", "dummy"])
def test_validation_episodes_are_one_per_seed_like_the_held_out_evaluation(vec_env):
    """Validation env i starts its episode as a single env reset with eval_seed + i: the
    validation set samples patients and commands as the test episodes do."""
    import gymnasium as gym
    import numpy as np
    from stable_baselines3.common.vec_env import VecNormalize

    from exoped_rl.train.training import make_eval_env

    config = load_config(
        SMOKE, ["train.eval_episodes=3", "train.eval_seed=1000", f"env.vec_env={vec_env}"]
    )
    venv = make_eval_env(config)
    try:
        assert venv.num_envs == 3
        first = venv.reset()
        raw = venv.get_original_obs() if isinstance(venv, VecNormalize) else first
        for i in range(3):
            single = gym.make(config.env.id, **config.env.kwargs)
            expected, _ = single.reset(seed=1000 + i)
            single.close()
            np.testing.assert_array_equal(raw[i], expected)
        assert not np.array_equal(raw[0], raw[1])
    finally:
        venv.close()
