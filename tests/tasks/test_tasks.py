"""The tasks' inputs: patients, commands and start states per seed; baselines across them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import exoped_env  # noqa: F401
from exoped_env.envs.exoped import PILOT_HEIGHT_RANGE
from exoped_env.envs.vector import ExopedVectorEnv
from exoped_env.tasks.command import SpeedCommand
from policies import make_baseline

IDS = ["Exoped-v2", "ExopedObstacles-v2"]


def _episode_inputs(env: gym.Env, seed: int) -> dict[str, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    core = env.unwrapped.core
    return {
        "patient": np.array([core.pilot_height[0], core.pilot_mass[0]]),
        "command": core.tasks["command"].speed_command.copy(),
        "start": np.concatenate([core.physics.qpos[0], core.physics.qvel[0]]),
        "obs": obs,
    }


@pytest.mark.parametrize("env_id", IDS)
def test_seeds_decide_patient_command_and_start_state_in_single_and_batched_envs(env_id):
    env = gym.make(env_id)
    a, b, again = (_episode_inputs(env, s) for s in (1, 2, 1))
    for key in ("patient", "command", "start"):
        assert not np.array_equal(a[key], b[key]), f"seeds 1 and 2 gave the same {key}"
        np.testing.assert_array_equal(a[key], again[key], err_msg=key)
    low, high = PILOT_HEIGHT_RANGE
    assert low <= a["patient"][0] <= high
    venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=[2, 1, 2])
    core = venv.unwrapped.core
    np.testing.assert_array_equal(obs[1], a["obs"])
    np.testing.assert_array_equal(obs[0], b["obs"])
    np.testing.assert_array_equal(obs[0], obs[2])
    np.testing.assert_array_equal(core.pilot_height[[1, 0]], [a["patient"][0], b["patient"][0]])
    commands = core.tasks["command"].speed_command
    np.testing.assert_array_equal(commands[[1, 0]], [a["command"][0], b["command"][0]])
    np.testing.assert_array_equal(
        np.concatenate([core.physics.qpos[1], core.physics.qvel[1]]), a["start"]
    )
    venv.close()
    env.close()


def test_default_start_noise_stays_within_its_scale():
    noisy = gym.make("Exoped-v2", pilot_height=1.75)
    still = gym.make("Exoped-v2", pilot_height=1.75, reset_noise_scale=0.0)
    noisy.reset(seed=3)
    still.reset(seed=3)
    index = noisy.unwrapped.index
    q_noisy = noisy.unwrapped.core.physics.qpos[0, index.joint_qpos]
    q_still = still.unwrapped.core.physics.qpos[0, index.joint_qpos]
    assert 0 < np.abs(q_noisy - q_still).max() <= 0.01
    assert 0 < np.abs(noisy.unwrapped.core.physics.qvel[0]).max() <= 0.01


def test_the_default_patients_legs_reach_model_planner_and_ik_alike():
    import mujoco

    venv = ExopedVectorEnv(3)  # the default task: a patient per episode
    venv.reset(seed=11)
    for _ in range(70):  # into the first stride: bent knees, feet apart
        venv.step(np.zeros((3, 3)))
    core = venv.core
    assert len(set(np.round(core.pilot_height, 6))) == 3
    planned = core.gait.joint_angles()  # (3, 4): IK of the planned hip and ankles
    position = core.last_tick.planned_position[:, -1]  # (3, 6): the planner's x, y
    for i in range(3):
        model = core.physics.get_model(i)
        data = mujoco.MjData(model)
        index = core.index
        data.qpos[index.joint_qpos] = planned[i]  # the model posed at the planned angles
        mujoco.mj_kinematics(model, data)
        for leg in range(2):
            # the planner's ankle relative to its hip = the model's ankle site relative to
            # its hip site, within 1 mm: model, planner and IK share the patient's legs
            ankle = position[i, 2 + 2 * leg : 4 + 2 * leg] - position[i, 0:2]
            site = data.site_xpos[index.ankle_sites[leg]] - data.site_xpos[index.hip_sites[leg]]
            assert ankle[0] == pytest.approx(site[0], abs=1e-3), (i, leg)
            assert ankle[1] == pytest.approx(site[2], abs=1e-3), (i, leg)
    venv.close()


def test_the_command_is_where_the_docstring_puts_it_and_tracking_peaks_there():
    env = gym.make("Exoped-v2")
    obs, _ = env.reset(seed=0)
    core = env.unwrapped.core
    assert env.observation_space.shape == (29,)
    assert obs[25] == pytest.approx(core.tasks["command"].speed_command[0])  # index 25, scale 1 m/s
    assert obs[27] == pytest.approx(core.pilot_height[0])  # index 27, scale 1 m
    assert obs[28] == pytest.approx(core.pilot_mass[0] / 100.0)  # index 28, scale 100 kg
    s = env.unwrapped.observation_structure
    assert s["speed_command"].index == slice(25, 26)
    assert s["pilot_height"].index == slice(27, 28)
    low, high = SpeedCommand.speed_command_range
    command = core.tasks["command"].speed_command[0]
    assert command == 0.0 or low <= command <= high


#: Measured: on the obstacle course no baseline yet crosses every obstacle for both extreme
#: patients at both extreme commands (the blind gaits stall at a box; obstacle_aware lands the
#: tall pilot's foot a few cm short of its plan, onto a box, and the drives push it back).
OBSTACLE_COURSE_UNSOLVED = "no baseline yet walks the obstacle course for every extreme"


@pytest.mark.slow
@pytest.mark.parametrize(
    "env_id",
    [
        "Exoped-v2",
        pytest.param(
            "ExopedObstacles-v2",
            marks=pytest.mark.xfail(reason=OBSTACLE_COURSE_UNSOLVED, strict=True),
        ),
    ],
)
@pytest.mark.parametrize(
    "name", ["gait_library", "scaling", "obstacle_aware", "experiment1", "experiment2"]
)
def test_each_baseline_walks_extreme_patients_at_extreme_commands(env_id, name):
    if name == "obstacle_aware" and env_id == "Exoped-v2":
        pytest.skip("obstacle_aware needs obstacles")
    low, high = PILOT_HEIGHT_RANGE
    for height in (low, high):
        for speed in SpeedCommand.speed_command_range:
            env = gym.make(
                env_id,
                pilot_height=height,
                speed_command_range=(speed, speed),
                stop_probability=0.0,
            )
            policy = make_baseline(name, env)
            obs, _ = env.reset(seed=0)
            for k in range(1000):
                action, _ = policy.predict(obs, episode_start=np.array([k == 0]))
                obs, _, terminated, truncated, info = env.step(action)
                assert not terminated, f"{name} fell at tick {k} ({height} m, {speed} m/s)"
                if truncated:
                    break
            # walked: half the distance the command asks for (the paper's schedules ignore the
            # command: half a metre)
            need = 0.5 if name.startswith("experiment") else 0.5 * speed * 20.0
            assert info["x_position"] > need, f"{name}: {height} m, {speed} m/s"
            env.close()
