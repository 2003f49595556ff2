"""Tests of exoped_rl.evaluate.walk_tests and ``evaluate.py --protocol``: the 10MWT and 6MWT
numbers of a constant gait equal what a hand-logged single-env episode gives, falls and
unfinished walks are flagged, bad arguments name the parameter and its range, the command line
runs."""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import exoped_env  # noqa: F401
from exoped_env.envs.exoped import PILOT_HEIGHT_RANGE
from exoped_env.tasks.command import SpeedCommand
from exoped_rl.cli import evaluate as evaluate_cli
from exoped_rl.evaluate.walk_tests import (
    CLINICAL_REFERENCES,
    passing_time,
    run_protocol,
    six_minute_walk,
    ten_metre_walk,
)

ROOT = Path(__file__).resolve().parents[2]
HEIGHTS = (1.55, 1.95)  # m: the ends of the pilot range
BMI = 24.0  # kg/m^2
MARKS = (0.2, 0.6)  # m: a short timed section
DURATION = 4.0  # s: a short six-minute walk test


class FixedGait:
    """A constant action (action units) for a single observation or a batch."""

    label = "fixed"

    def __init__(self, action: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self.action = np.asarray(action, dtype=np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        shape = np.shape(observation)[:-1] + (3,)
        return np.broadcast_to(self.action, shape).copy(), state


def hand_log(
    height: float, seed: int, ticks: int, policy=None, **env_kwargs
) -> dict[str, np.ndarray]:
    """A single env of that patient, stepped by hand with ``policy`` (default the fixed gait):
    per tick the pelvis x, the hottest winding, the lowest torque limit, whether it fell."""
    kwargs = dict(
        pilot_height=height,
        pilot_mass=BMI * height * height,
        reset_noise_scale=0.0,
        speed_command_range=(SpeedCommand.speed_command_range[1],) * 2,
        stop_probability=0.0,
    )
    env = gym.make("Exoped-v2", max_episode_steps=ticks, **{**kwargs, **env_kwargs})
    policy = FixedGait() if policy is None else policy
    obs, info = env.reset(seed=seed)
    log = {"x0": info["x_position"], "x": [], "winding": [], "limit": [], "fallen": []}
    for _ in range(ticks):
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        log["x"].append(info["x_position"])
        log["winding"].append(info["winding_temperature"].max())
        log["limit"].append(info["torque_limit"].min())
        log["fallen"].append(info["fallen"])
        if terminated or truncated:
            break
    env.close()
    return {k: np.asarray(v) for k, v in log.items()}


# --- the numbers equal the hand-logged episode ------------------------------------------------


def test_six_minute_walk_of_a_constant_gait_equals_its_hand_logged_episodes():
    dt, ticks = 0.02, int(DURATION / 0.02)
    logs = [hand_log(h, seed=i, ticks=ticks) for i, h in enumerate(HEIGHTS)]
    hot = float(np.median(logs[0]["winding"]))  # a threshold some ticks are above
    results = six_minute_walk(
        "Exoped-v2", FixedGait(), HEIGHTS, (BMI,), duration=DURATION, split=1.0, hot_winding=hot
    )
    assert [(r.height, r.bmi) for r in results] == [(h, BMI) for h in HEIGHTS]
    for r, log in zip(results, logs, strict=True):
        x0, x = log["x0"], log["x"]
        assert len(x) == ticks and not log["fallen"].any()
        # the same arithmetic on the same (bit-identical) positions: exact
        assert r.distance == x[-1] - x0
        ends = [x0, x[49], x[99], x[149], x[199]]  # after 0, 1, 2, 3 and 4 s
        assert r.split_distances == tuple(b - a for a, b in zip(ends, ends[1:], strict=False))
        assert r.peak_winding == log["winding"].max()
        assert r.time_hot == dt * np.count_nonzero(log["winding"] > hot) > 0.0
        assert r.lowest_torque_limit == log["limit"].min()
        # the default: the top of the range
        assert r.speed_command == SpeedCommand.speed_command_range[1]
        assert not r.fell and math.isnan(r.fall_time)
    assert results[0].distance != results[1].distance  # two different patients


def test_ten_metre_walk_of_a_constant_gait_equals_its_hand_logged_episodes():
    dt, start, end = 0.02, *MARKS
    results = ten_metre_walk("Exoped-v2", FixedGait(), HEIGHTS, (BMI,), marks=MARKS, time_cap=20)
    for i, (r, height) in enumerate(zip(results, HEIGHTS, strict=True)):
        log = hand_log(height, seed=i, ticks=1000)
        walked = [float(x - log["x0"]) for x in log["x"]]

        def passing(mark: float, walked=walked) -> tuple[float, int]:
            k = next(k for k, d in enumerate(walked) if d >= mark)
            before = walked[k - 1] if k > 0 else 0.0
            return dt * (k + (mark - before) / (walked[k] - before)), k

        (t1, _), (t2, k2) = passing(start), passing(end)
        assert r.completed and not r.fell
        # the same interpolation on the same positions: exact
        assert (r.start_time, r.end_time) == (t1, t2)
        assert r.speed == (end - start) / (t2 - t1)
        assert 0.0 < r.speed < 1.0
        assert r.peak_winding == log["winding"][: k2 + 1].max()


def test_passing_time_interpolates_within_the_tick():
    x = np.array([0.1, 0.3, 0.5, 0.7])  # m after ticks 1..4 of 0.02 s, start at 0
    assert passing_time(0.0, x, 0.02, 0.4) == pytest.approx(0.02 * 2.5, abs=1e-15)
    assert passing_time(0.0, x, 0.02, 0.05) == pytest.approx(0.01, abs=1e-15)  # first tick
    assert math.isnan(passing_time(0.0, x, 0.02, 0.8))
    assert math.isnan(passing_time(0.0, np.array([0.1, np.nan]), 0.02, 0.2))  # ended


def test_an_unfinished_ten_metre_walk_has_no_speed():
    (r,) = ten_metre_walk("Exoped-v2", FixedGait(), (1.75,), marks=MARKS, time_cap=1.0)
    assert not r.completed and not r.fell
    assert math.isnan(r.speed) and math.isnan(r.end_time)


#: without the bars and the arms nothing holds the torso up: the pilot falls within 2 s
UNSUPPORTED = {"torso_support": False, "arm_support": 0.0}


def test_a_fall_is_flagged_and_ends_the_walk():
    log = hand_log(1.75, seed=0, ticks=600, **UNSUPPORTED)
    assert log["fallen"][-1] and len(log["x"]) < 100
    (six,) = six_minute_walk(
        "Exoped-v2", FixedGait(), (1.75,), env_kwargs=UNSUPPORTED, duration=4.0, split=1.0
    )
    assert six.fell and six.fall_time == 0.02 * len(log["x"])
    assert six.distance == log["x"][-1] - log["x0"]  # where it fell
    assert six.split_distances[2:] == (0.0, 0.0)  # the minutes after the fall walk nothing
    (ten,) = ten_metre_walk(
        "Exoped-v2", FixedGait(), (1.75,), env_kwargs=UNSUPPORTED, marks=MARKS, time_cap=4.0
    )
    assert ten.fell and not ten.completed and math.isnan(ten.speed)
    assert ten.fall_time == six.fall_time


PITCHED = {"max_pitch": 0.05}  # rad: a fall beyond this torso pitch


class TallFalls:
    """The fixed gait for short patients; for those over 1.9 m the longest, fastest step,
    which pitches the torso past ``PITCHED["max_pitch"]`` within a second or two."""

    label = "tall_falls"

    def __init__(self) -> None:
        structure = gym.make("Exoped-v2").unwrapped.observation_structure
        self.height_index = structure["pilot_height"].index.start

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        tall = np.asarray(observation)[..., self.height_index] > 1.9
        action = np.where(tall[..., None], [1.0, -1.0, -1.0], [0.0, 0.0, 0.0])
        return action.astype(np.float32), state


def test_a_fall_beside_a_walking_patient_leaves_the_walker_as_its_single_env():
    # env 1 falls and the vector env starts it over; env 0 must not notice
    ticks = 300  # 6 s
    logs = [
        hand_log(h, seed=i, ticks=ticks, policy=TallFalls(), **PITCHED)
        for i, h in enumerate(HEIGHTS)
    ]
    assert not logs[0]["fallen"].any() and logs[1]["fallen"][-1]
    walker, faller = six_minute_walk(
        "Exoped-v2", TallFalls(), HEIGHTS, (BMI,), env_kwargs=PITCHED, duration=6.0, split=3.0
    )
    assert not walker.fell and walker.distance == logs[0]["x"][-1] - logs[0]["x0"]
    assert walker.peak_winding == logs[0]["winding"].max()
    assert faller.fell and faller.fall_time == 0.02 * len(logs[1]["x"])
    assert faller.distance == logs[1]["x"][-1] - logs[1]["x0"]


# --- bad arguments ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: six_minute_walk("Exoped-v2", FixedGait(), (1.5,)),
            r"heights must be in \[1.55, 1.95\] m",
        ),
        (
            lambda: ten_metre_walk("Exoped-v2", FixedGait(), (2.0,)),
            r"heights must be in \[1.55, 1.95\] m",
        ),
        (
            lambda: six_minute_walk("Exoped-v2", FixedGait(), bmis=(35,)),
            r"bmis must be in \[18.5, 30\]",
        ),
        (lambda: six_minute_walk("Exoped-v2", FixedGait(), ()), "at least one"),
        (lambda: six_minute_walk("Exoped-v2", FixedGait(), duration=0), r"duration must be > 0 s"),
        (lambda: ten_metre_walk("Exoped-v2", FixedGait(), time_cap=-1), r"time_cap must be > 0 s"),
        (
            lambda: ten_metre_walk("Exoped-v2", FixedGait(), marks=(12, 2)),
            "marks must be 0 < start < end",
        ),
        (
            lambda: run_protocol("5mwt", "Exoped-v2", FixedGait()),
            "protocol must be one of 10mwt, 6mwt",
        ),
        (
            lambda: six_minute_walk(
                "Exoped-v2", FixedGait(), env_kwargs={"drive_limits": "peak_only"}
            ),
            "drive_limits must be 'full'",
        ),
        (
            lambda: six_minute_walk(
                "Exoped-v2",
                FixedGait(),
                env_kwargs={"speed_command_range": None},
                speed_command=0.2,
            ),
            "speed_command must be None",
        ),
    ],
)
def test_bad_arguments_name_the_parameter_and_its_range(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_the_height_range_is_the_envs():
    assert PILOT_HEIGHT_RANGE == (1.55, 1.95)  # the range the messages above quote


def test_each_protocol_has_clinical_references_with_a_source():
    for protocol in ("10mwt", "6mwt"):
        refs = [r for r in CLINICAL_REFERENCES if r.protocol == protocol]
        assert len(refs) == 2 and all("PMC7805715" in r.source or "Hong" in r.source for r in refs)


# --- the command line -------------------------------------------------------------------------


def _cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run(
        [sys.executable, "evaluate.py", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )


def test_the_command_line_runs_both_protocols(tmp_path, run_main):
    """evaluate.py's walk-test protocols as a process (6MWT, with plots), then through its
    ``main`` in this process (10MWT)."""
    common = ["constant", "--env", "Exoped-v2", "--heights", "1.55", "1.95", "--out"]
    six = _cli(*common, str(tmp_path / "six"), "--protocol", "6mwt", "--duration", "2")
    assert six.returncode == 0, six.stderr
    assert "wall-clock constant:" in six.stdout
    rows = list(csv.DictReader((tmp_path / "six" / "6mwt.csv").open()))
    assert [float(r["height"]) for r in rows] == [1.55, 1.95]
    assert float(rows[0]["distance"]) > 0 and "split_1_m" in rows[0]
    report = (tmp_path / "six" / "6mwt.md").read_text()
    assert "PMC7805715" in report and "98-109 m" in report and ">= 110 m" in report
    assert (tmp_path / "six" / "plots" / "6mwt_per_minute.png").is_file()
    ten = run_main(
        evaluate_cli.main,
        *common, str(tmp_path / "ten"), "--protocol", "10mwt", "--marks", "0.2", "0.4",
        "--time-cap", "5", "--no-plots",
    )  # fmt: skip
    assert ten.returncode == 0, ten.stderr
    assert (tmp_path / "ten" / "10mwt.csv").is_file() and not (tmp_path / "ten" / "plots").exists()
    assert "0.26-0.31 m/s" in (tmp_path / "ten" / "10mwt.md").read_text()


def test_the_command_line_refuses_bad_protocol_arguments(tmp_path, run_main):
    unknown = run_main(
        evaluate_cli.main, "constant", "--env", "Exoped-v2", "--protocol", "5mwt",
        "--out", tmp_path,
    )  # fmt: skip
    assert unknown.returncode == 2 and "--protocol: invalid choice" in unknown.stderr
    tall = run_main(
        evaluate_cli.main, "constant", "--env", "Exoped-v2", "--protocol", "6mwt",
        "--heights", "2.0", "--out", tmp_path,
    )  # fmt: skip
    assert tall.returncode == 1 and "heights must be in [1.55, 1.95] m" in tall.stderr
