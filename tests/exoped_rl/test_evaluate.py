"""Tests of exoped_rl.evaluate.evaluation, exoped_rl.gaits.grid and the evaluate.py /
``exoped-gaits grid`` command lines: determinism, metrics, files, plots, bad input."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import exoped_env  # noqa: F401
from exoped_rl.agents.loading import EvaluationError, detect_algorithm
from exoped_rl.cli import evaluate as evaluate_cli
from exoped_rl.config import load_config
from exoped_rl.evaluate.episodes import METRICS, run_episode
from exoped_rl.evaluate.evaluation import evaluate, format_table
from exoped_rl.gaits.grid import grid_search, parse_values, policy_spec
from policies import make_baseline

ROOT = Path(__file__).resolve().parents[2]
SHORT = 40  # ticks per episode in these tests


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A tiny trained PPO run on Exoped-v2 (library call, a few seconds)."""
    from exoped_rl.train.training import train

    config = load_config(
        ROOT / "configs" / "smoke.yaml",
        ["total_timesteps=128", "train.checkpoint_freq=64", "train.eval_freq=64"],
    )
    return train(config, tmp_path_factory.mktemp("runs"), command=["test"]).run_dir


def _cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, capture_output=True, text=True, env=env, timeout=300
    )


# --- determinism and metrics ----------------------------------------------------------------


def test_same_policies_and_seeds_give_the_same_table(run_dir, tmp_path):
    specs = [str(run_dir), "experiment1", "constant:step_length=0.5,clearance=0.08,step_time=1"]
    first = evaluate(
        specs, "Exoped-v2", 2, tmp_path / "a", seed=5, max_episode_steps=SHORT, plots=False
    )
    second = evaluate(
        specs, "Exoped-v2", 2, tmp_path / "b", seed=5, max_episode_steps=SHORT, plots=False
    )
    assert first.table == second.table
    assert first.results["policies"] == second.results["policies"]
    assert (tmp_path / "a" / "summary.csv").read_text() == (
        tmp_path / "b" / "summary.csv"
    ).read_text()


def test_obstacle_episodes_follow_the_seeds(tmp_path):
    specs = ["obstacle_aware", "constant"]
    kwargs = dict(max_episode_steps=SHORT, plots=False)
    a = evaluate(specs, "ExopedObstacles-v2", 2, tmp_path / "a", seed=0, **kwargs)
    b = evaluate(specs, "ExopedObstacles-v2", 2, tmp_path / "b", seed=0, **kwargs)
    c = evaluate(specs, "ExopedObstacles-v2", 2, tmp_path / "c", seed=1, **kwargs)
    assert a.results["policies"] == b.results["policies"]
    # Seeds 1 and 2 vs 0 and 1: episode 1 of run a is episode 0 of run c.
    assert a.results["policies"][0]["episodes"][1] == c.results["policies"][0]["episodes"][0]
    assert a.results["policies"] != c.results["policies"]


def test_episode_metrics_by_hand():
    env = gym.make("Exoped-v2", max_episode_steps=SHORT)
    policy = make_baseline("constant", env)
    result, trace, frames = run_episode(env, policy, seed=0, record=True)
    assert frames == []
    # Replay by hand.
    obs, info = env.reset(seed=0)
    x0, total, energy = info["x_position"], 0.0, 0.0
    base = env.unwrapped
    from exoped_env.core.actuators import winding_resistance

    drive = base.drive
    kt, ratio = drive.motor.torque_constant, drive.gear_ratio
    torque_sq, peak, arm_work = np.zeros(4), 0.0, 0.0
    for k in range(SHORT):
        action, _ = policy.predict(obs, episode_start=np.array([k == 0]))
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        tick = base.last_tick
        # P = i (R(T) i + k_t r qd), the driver's current i = tau / (r eta k_t)
        current = tick.torque / (ratio * drive.gear_efficiency * kt)
        resistance = winding_resistance(tick.winding_temperature, drive)
        power = current * (resistance * current + kt * ratio * tick.joint_velocity)
        energy += np.maximum(power, 0.0).sum(axis=1).mean() * base.dt
        torque_sq += np.mean(tick.torque**2, axis=0)
        peak = max(peak, float(np.max(info["winding_temperature"])))
        arm_work += info["arm_work"]
    m = result.metrics
    assert set(m) == set(METRICS)
    assert m["return"] == pytest.approx(total)
    assert m["distance"] == pytest.approx(info["x_position"] - x0)
    assert m["mean_speed"] == pytest.approx(m["distance"] / (SHORT * base.dt))
    assert m["energy"] == pytest.approx(energy) and m["energy"] > 0
    assert m["length"] == SHORT and m["fell"] == 0.0 and m["trips"] == 0.0
    hips = np.sqrt(torque_sq[[0, 2]] / SHORT).max() / drive.continuous_torque
    assert m["hip_torque_ratio"] == pytest.approx(hips) and hips > 0.1
    assert m["peak_winding"] == pytest.approx(peak) and peak > 25.0
    assert m["arm_work"] == pytest.approx(arm_work / (info["stride"] + 1)) and arm_work < 0.0
    assert not result.terminated
    n_sub = SHORT * base.n_substeps
    assert trace.time.shape == (n_sub,) and trace.planned_position.shape == (n_sub, 6)
    assert trace.joint_reference.shape == trace.current.shape == (n_sub, 4)
    assert trace.params.shape == (SHORT, 3)
    np.testing.assert_allclose(trace.tick_time, np.arange(SHORT) * base.dt)


def test_table_formatting():
    policies = [
        {
            "label": "a",
            "summary": {m: {"mean": 1.0, "std": 0.5, "count": 1.0} for m in METRICS},
            "episodes": [{}, {}],
        }
    ]
    lines = format_table(policies).splitlines()
    assert lines[0].split()[:3] == ["policy", "return", "distance"]
    assert "1.0 ± 0.5" in lines[2] and "1/2" in lines[2]


# --- files and plots ------------------------------------------------------------------------


def test_evaluation_writes_tables_plots_and_report(run_dir, tmp_path):
    out = tmp_path / "eval"
    result = evaluate(
        [str(run_dir), "experiment1", "experiment2"], "Exoped-v2", 2, out, max_episode_steps=SHORT
    )
    data = json.loads((out / "results.json").read_text())
    assert data == json.loads(json.dumps(result.results))
    assert [p["kind"] for p in data["policies"]] == ["model", "baseline", "baseline"]
    assert data["policies"][0]["source"].endswith("best_model.zip")
    assert data["env_kwargs_source"].startswith("the training config")
    assert len((out / "summary.csv").read_text().splitlines()) == 1 + 3
    assert len((out / "episodes.csv").read_text().splitlines()) == 1 + 3 * 2
    plots = sorted(p.name for p in (out / "plots").glob("*.png"))
    assert {
        "gait_parameters.png",
        "joints_x.png",
        "joints_y.png",
        "joint_right_hip.png",
        "joint_right_knee.png",
        "joint_left_hip.png",
        "joint_left_knee.png",
    } <= set(plots)
    assert any(name.startswith("learning_curve_") for name in plots)
    report = (out / "report.md").read_text()
    assert "| policy | return |" in report and "plots/gait_parameters.png" in report


def test_which_final_and_interrupted_runs(run_dir, tmp_path):
    result = evaluate(
        [str(run_dir)],
        "Exoped-v2",
        1,
        tmp_path / "f",
        which="final",
        max_episode_steps=10,
        plots=False,
    )
    assert result.results["policies"][0]["source"].endswith("final_model.zip")
    partial = tmp_path / "partial"
    shutil.copytree(run_dir, partial)
    for name in ("best_model.zip", "final_model.zip"):
        (partial / name).unlink()
    result = evaluate(
        [str(partial)], "Exoped-v2", 1, tmp_path / "p", max_episode_steps=10, plots=False
    )
    source = result.results["policies"][0]["source"]
    assert "checkpoints/step_" in source and source.endswith("model.zip")
    assert "checkpoint of step" in result.results["policies"][0]["notes"][0]


def test_a_model_file_inside_a_run_finds_its_statistics_and_config(run_dir, tmp_path):
    model = run_dir / "final_model.zip"
    assert detect_algorithm(model) == "ppo"
    result = evaluate(
        [str(model)], "Exoped-v2", 1, tmp_path / "m", max_episode_steps=10, plots=False
    )
    assert result.results["policies"][0]["label"].endswith("(final)")


@pytest.mark.slow
def test_video_of_episode_zero(tmp_path):
    """Through the command line, which runs with MUJOCO_GL=egl (headless rendering)."""
    out = tmp_path / "video"
    done = _cli(
        "evaluate.py",
        "constant",
        "--env",
        "Exoped-v2",
        "--episodes",
        "1",
        "--max-episode-steps",
        "10",
        "--video",
        "--no-plots",
        "--out",
        str(out),
    )
    assert done.returncode == 0, done.stderr
    video = out / "videos" / "constant.mp4"
    assert video.is_file() and video.stat().st_size > 1000


# --- bad input ------------------------------------------------------------------------------


def test_missing_model_file(tmp_path):
    with pytest.raises(EvaluationError, match="model file .*nope.zip not found"):
        evaluate([str(tmp_path / "nope.zip")], "Exoped-v2", 1, tmp_path / "o")


def test_corrupt_model_file(tmp_path):
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"this is not a zip archive")
    with pytest.raises(EvaluationError, match="bad.zip is not a Stable-Baselines3 model file"):
        evaluate([str(bad)], "Exoped-v2", 1, tmp_path / "o")


def test_truncated_model_file(run_dir, tmp_path):
    bad = tmp_path / "truncated.zip"
    data = (run_dir / "final_model.zip").read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(EvaluationError, match="truncated.zip"):
        evaluate([str(bad)], "Exoped-v2", 1, tmp_path / "o")


def test_run_folder_of_another_env(run_dir, tmp_path):
    with pytest.raises(EvaluationError) as info:
        evaluate([str(run_dir)], "ExopedObstacles-v2", 1, tmp_path / "o")
    message = str(info.value)
    assert "was trained on Exoped-v2, not ExopedObstacles-v2" in message


def test_a_bare_model_with_the_wrong_observations(run_dir, tmp_path):
    bare = tmp_path / "bare.zip"
    shutil.copy(run_dir / "final_model.zip", bare)
    # Exoped-v2's default observations (29) are not ExopedObstacles-v2's (33)
    match = "expects observations of shape \\(29,\\), the env gives \\(33,\\)"
    with pytest.raises(EvaluationError, match=match):
        evaluate([str(bare)], "ExopedObstacles-v2", 1, tmp_path / "o")


def test_unknown_policy_and_bad_baselines(tmp_path):
    with pytest.raises(EvaluationError, match="'walker' is neither a run folder"):
        evaluate(["walker"], "Exoped-v2", 1, tmp_path / "o")
    with pytest.raises(EvaluationError, match="obstacle_aware needs an obstacle env"):
        evaluate(["obstacle_aware"], "Exoped-v2", 1, tmp_path / "o")
    with pytest.raises(EvaluationError, match="is not a run folder \\(no config.yaml\\)"):
        evaluate([str(tmp_path)], "Exoped-v2", 1, tmp_path / "o")


def test_missing_vecnormalize_statistics(run_dir, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    (copy / "best_model_vecnormalize.pkl").unlink()
    with pytest.raises(EvaluationError, match="best_model_vecnormalize.pkl is missing"):
        evaluate([str(copy)], "Exoped-v2", 1, tmp_path / "o")


@pytest.mark.slow
def test_cli_exit_codes_and_messages(run_dir, tmp_path, run_main):
    """evaluate.py as a process once; its refusals through its ``main`` in this process."""
    ok = _cli(
        "evaluate.py",
        str(run_dir),
        "constant",
        "--env",
        "Exoped-v2",
        "--episodes",
        "1",
        "--max-episode-steps",
        "10",
        "--out",
        str(tmp_path / "ok"),
        "--no-plots",
    )
    assert ok.returncode == 0, ok.stderr
    assert "constant" in ok.stdout and (tmp_path / "ok" / "results.json").is_file()
    for args, expected in (
        ([str(tmp_path / "missing.zip")], "not found"),
        ([str(run_dir), "--env", "ExopedObstacles-v2"], "was trained on Exoped-v2"),
        (["constant", "--set-env", "fall_penalt=1"], "has no argument 'fall_penalt'"),
    ):
        if "--env" not in args:
            args = [*args, "--env", "Exoped-v2"]
        bad = run_main(evaluate_cli.main, *args, "--out", tmp_path / "bad")
        assert bad.returncode == 1, bad.stderr
        assert bad.stderr.startswith("error: ") and expected in bad.stderr
        assert "Traceback" not in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    usage = run_main(evaluate_cli.main, "constant", "--out", tmp_path / "u")  # no --env
    assert usage.returncode == 2 and "--env" in usage.stderr


# --- grid search ----------------------------------------------------------------------------


def test_parse_grid_values():
    assert parse_values("0.2,0.4") == [0.2, 0.4]
    assert parse_values("0.2:0.8:4") == [0.2, 0.4, 0.6, 0.8]
    for bad in ("a,b", "0:1", "0:1:0", ""):
        with pytest.raises(ValueError):
            parse_values(bad)


def test_grid_search_picks_the_best_cell_and_matches_evaluation(tmp_path):
    result = grid_search(
        "Exoped-v2", [0.3, 0.7], [0.08], [1.0], episodes=1, max_episode_steps=SHORT
    )
    returns = [c["summary"]["return"]["mean"] for c in result.cells]
    assert result.best is result.cells[int(np.argmax(returns))]
    best = result.best
    assert best["policy"] == policy_spec(best["step_length"], 0.08, 1.0)
    again = evaluate(
        [best["policy"]], "Exoped-v2", 1, tmp_path / "e", max_episode_steps=SHORT, plots=False
    )
    assert again.results["policies"][0]["summary"] == best["summary"]


def test_grid_search_refuses_cells_outside_the_action_ranges():
    with pytest.raises(ValueError, match="grid cell .*step_time must be in the env's action"):
        grid_search("Exoped-v2", [0.5], [0.1], [9.0], max_episode_steps=5)


@pytest.mark.slow
def test_grid_search_cli_writes_the_best_gait(tmp_path):
    gaits = str(Path(sys.executable).with_name("exoped-gaits"))  # the installed command
    done = _cli(
        gaits,
        "grid",
        "--env",
        "Exoped-v2",
        "--step-length",
        "0.4,0.6",
        "--clearance",
        "0.1",
        "--step-time",
        "1.2",
        "--max-episode-steps",
        "20",
        "--workers",
        "2",
        "--out",
        str(tmp_path),
    )
    assert done.returncode == 0, done.stderr
    data = json.loads((tmp_path / "best_constant_Exoped-v2.json").read_text())
    assert len(data["cells"]) == 2 and data["best"]["policy"] in done.stdout
    assert data["best"] in data["cells"] and data["objective"] == "return"
    assert "git_commit" in data["versions"] or "python" in data["versions"]
    bad = _cli(gaits, "grid", "--step-length", "x", "--out", str(tmp_path))
    assert bad.returncode == 1 and "grid values" in bad.stderr
