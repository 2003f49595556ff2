"""N envs in one batched tick: equal to N single envs, faults per env, Gymnasium and SB3 faces."""

from __future__ import annotations

import os
import pickle

import gymnasium as gym
import numpy as np
import pytest
from conftest import FIXED_TASK
from gymnasium.vector import AutoresetMode

import exoped_env  # noqa: F401  (registers the ids)
from exoped_env.envs.vector import ExopedVectorEnv

IDS = ("Exoped-v2", "ExopedObstacles-v2")
# falls come early with a high fall line, truncations with short episodes: both autoreset
KWARGS = {"fall_height": 0.985, "reset_noise_scale": 0.02}
EPISODE = 80


def _single_run(env_id: str, seed: int, actions: np.ndarray):
    """One env with next-step autoreset by hand, as Gymnasium's vector envs do it."""
    env = gym.make(env_id, max_episode_steps=EPISODE, **KWARGS)
    obs, _ = env.reset(seed=seed)
    observations, rewards, terminations, truncations, slips = [obs], [], [], [], []
    autoreset = False
    for action in actions:
        if autoreset:
            obs, _ = env.reset()
            reward, terminated, truncated, slip = 0.0, False, False, None
            autoreset = False
        else:
            obs, reward, terminated, truncated, info = env.step(action)
            autoreset = terminated or truncated
            slip = info["slip"]
        observations.append(obs)
        rewards.append(reward)
        terminations.append(terminated)
        truncations.append(truncated)
        slips.append(slip)
    return np.array(observations), np.array(rewards), terminations, truncations, slips


def _vector_run(env_id: str, seed: int, actions: np.ndarray, nthread: int):
    venv = gym.make_vec(
        env_id, num_envs=actions.shape[1], max_episode_steps=EPISODE, nthread=nthread, **KWARGS
    )
    assert isinstance(venv.unwrapped, ExopedVectorEnv)
    obs, _ = venv.reset(seed=seed)
    observations, rewards, terminations, truncations, slips = [obs], [], [], [], []
    for action in actions:
        obs, reward, terminated, truncated, info = venv.step(action)
        observations.append(obs)
        rewards.append(reward)
        terminations.append(terminated)
        truncations.append(truncated)
        slips.append(np.where(info["_slip"], info["slip"], np.nan))
    return (
        np.array(observations),
        np.array(rewards),
        np.array(terminations),
        np.array(truncations),
        np.array(slips),
    )


@pytest.mark.parametrize("env_id", IDS)
def test_a_batch_of_8_is_8_single_envs_bit_for_bit_through_autoresets(env_id):
    n, ticks, seed = 8, 300, 10
    actions = np.random.default_rng(1).uniform(-1.0, 1.0, (ticks, n, 3))
    runs = {t: _vector_run(env_id, seed, actions, nthread=t) for t in (1, 2)}
    for field_1, field_2 in zip(runs[1], runs[2], strict=True):  # threads change nothing
        np.testing.assert_array_equal(field_1, field_2)
    obs, rewards, terminations, truncations, slips = runs[2]
    assert terminations.sum() >= 3 and truncations.sum() >= 3  # both kinds of autoreset
    for i in range(n):
        s_obs, s_rewards, s_term, s_trunc, s_slip = _single_run(env_id, seed + i, actions[:, i])
        np.testing.assert_array_equal(obs[:, i], s_obs, err_msg=f"env {i}")
        np.testing.assert_array_equal(rewards[:, i], s_rewards, err_msg=f"env {i}")
        assert terminations[:, i].tolist() == s_term
        assert truncations[:, i].tolist() == s_trunc
        stepped = [k for k, s in enumerate(s_slip) if s is not None]
        np.testing.assert_array_equal(slips[stepped, i], [s_slip[k] for k in stepped])
        assert np.isnan(slips[[k for k in range(ticks) if s_slip[k] is None], i]).all()


def test_same_step_autoreset_reports_the_final_observation():
    # the fixed task: every episode starts the same, so the new first observations are known
    venv = ExopedVectorEnv(
        4, max_episode_steps=5, autoreset_mode=AutoresetMode.SAME_STEP, **FIXED_TASK
    )
    obs, _ = venv.reset(seed=0)
    first = obs.copy()
    for _ in range(5):
        obs, _, _, truncated, info = venv.step(np.zeros((4, 3)))
    assert truncated.all() and info["_final_obs"].all()
    np.testing.assert_array_equal(obs, first)  # the new episodes' first observations
    assert not np.array_equal(np.stack(info["final_obs"]), first)
    assert info["final_info"]["x_position"].shape == (4,)


def test_make_vec_passes_env_kwargs_and_the_registered_time_limit():
    venv = gym.make_vec("ExopedObstacles-v2", num_envs=3, n_obstacles=4, nthread=1)
    u = venv.unwrapped
    assert u.num_envs == 3 and u.max_episode_steps == 1000
    assert u.core.tasks["obstacles"].settings.n_obstacles == 4
    assert u.core.physics.nthread == 1
    # 25 base + 4 obstacle + 2 command + 2 pilot entries
    assert venv.observation_space.shape == (3, 33) and venv.action_space.shape == (3, 3)
    with pytest.raises(TypeError, match="not_an_argument"):
        gym.make_vec("Exoped-v2", num_envs=2, not_an_argument=1)
    with pytest.raises(ValueError, match="pilot_height"):
        gym.make_vec("Exoped-v2", num_envs=2, pilot_height=9.0)


def test_a_nan_action_names_its_row_and_steps_nothing():
    venv = ExopedVectorEnv(3)
    venv.reset(seed=0)
    before = venv.core.physics.qpos.copy(), venv.core.gait.time.copy()
    actions = np.zeros((3, 3))
    actions[1, 2] = np.nan
    with pytest.raises(ValueError, match="env 1"):
        venv.step(actions)
    np.testing.assert_array_equal(venv.core.physics.qpos, before[0])
    np.testing.assert_array_equal(venv.core.gait.time, before[1])


def test_a_fault_in_one_simulation_leaves_the_others_as_without_it():
    actions = np.random.default_rng(3).uniform(-1.0, 1.0, (30, 4, 3))
    runs = []
    for push in (False, True):
        venv = ExopedVectorEnv(4)
        venv.reset(seed=5)
        errors = []
        trace = []
        for k, action in enumerate(actions):
            if push and k == 10:  # an absurd push on env 2's torso
                venv.physics.xfrc_applied[2, venv.core.index.torso_body, 0] = 1e12
            obs, _, terminated, _, info = venv.step(action)
            trace.append(obs.copy())
            errors.append(info["physics_error"].copy())
        runs.append((np.array(trace), errors))
    (clean, clean_errors), (faulty, faulty_errors) = runs
    assert any(e[2] for e in faulty_errors) and not any(e[2] for e in clean_errors)
    assert not any(e[i] for e in faulty_errors for i in (0, 1, 3))
    np.testing.assert_array_equal(faulty[:, [0, 1, 3]], clean[:, [0, 1, 3]])


def _pickled_rollout(blob: bytes) -> np.ndarray:
    venv = pickle.loads(blob)
    return venv.step(np.full((venv.num_envs, 3), 0.3))[0]


def test_the_vector_env_pickles_and_runs_in_a_worker_process():
    import multiprocessing

    venv = ExopedVectorEnv(2)
    venv.reset(seed=0)
    venv.step(np.zeros((2, 3)))
    blob = pickle.dumps(venv)
    expected = venv.step(np.full((2, 3), 0.3))[0]
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        np.testing.assert_array_equal(pool.apply(_pickled_rollout, (blob,)), expected)


def test_render_gives_the_chosen_envs():
    os.environ.setdefault("MUJOCO_GL", "egl")
    venv = ExopedVectorEnv(3, render_mode="rgb_array", render_envs=(0, 2), width=64, height=48)
    venv.reset(seed=0)
    try:
        frames = venv.render()
    except Exception as error:  # no offscreen OpenGL here
        pytest.skip(f"offscreen OpenGL not available ({type(error).__name__}: {error})")
    assert len(frames) == 2 and frames[0].shape == (48, 64, 3)
    venv.close()


def test_sb3_ppo_learns_through_the_batched_vec_env_saves_loads_and_predicts(tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from exoped_rl.train.vec_env import ExopedVecEnv

    venv = VecNormalize(VecMonitor(ExopedVecEnv("Exoped-v2", 8, max_episode_steps=50)))
    venv.seed(0)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=128, n_epochs=2, seed=0, device="cpu")
    model.learn(2048)
    assert model.num_timesteps >= 2048
    model.save(tmp_path / "model")
    loaded = PPO.load(tmp_path / "model", device="cpu")
    obs = venv.reset()
    action, _ = loaded.predict(obs, deterministic=True)
    assert action.shape == (8, 3)
    obs, reward, done, infos = venv.step(action)
    assert obs.shape == (8, 29) and len(infos) == 8  # 25 base + 2 command + 2 pilot
    ends = [i for i in infos if "terminal_observation" in i]
    assert all("TimeLimit.truncated" in i for i in ends)


PATIENTS = {"pilot_height_range": (1.55, 1.95), "pilot_bmi_range": (18.5, 30.0)}


def test_patients_of_different_size_run_side_by_side_as_single_envs():
    actions = np.random.default_rng(7).uniform(-1.0, 1.0, (60, 4, 3))
    venv = ExopedVectorEnv(4, **PATIENTS)
    obs, _ = venv.reset(seed=20)
    trace = [obs]
    for a in actions:
        trace.append(venv.step(a)[0])
    heights = venv.core.pilot_height.copy()
    assert len(set(np.round(heights, 6))) == 4  # four different pilots
    for i in range(4):
        env = gym.make("Exoped-v2", **PATIENTS)
        single = [env.reset(seed=20 + i)[0]]
        single += [env.step(a)[0] for a in actions[:, i]]
        assert env.unwrapped.core.pilot_height[0] == heights[i]
        np.testing.assert_array_equal(np.array(trace)[:, i], single, err_msg=f"env {i}")


def test_a_patients_leg_lengths_reach_the_model_the_planner_and_the_ik():
    from exoped_env.core.kinematics import forward
    from exoped_env.model.index import ModelIndex

    venv = ExopedVectorEnv(3, **PATIENTS)
    venv.reset(seed=1)
    for _ in range(40):  # walking: bent knees
        venv.step(np.tile([0.3, 0.0, -0.5], (3, 1)))
    core = venv.core
    for i in range(3):
        model = core.physics.get_model(i)
        index = ModelIndex.from_model(model)
        assert index.thigh_length == pytest.approx(core.gait.thigh[i], abs=1e-12)
        assert index.shank_length == pytest.approx(core.gait.shank[i], abs=1e-12)
        data = core.physics.get_data(i)
        import mujoco

        mujoco.mj_kinematics(model, data)
        q = data.qpos[index.joint_qpos]
        pitch = data.qpos[index.root_qpos[2]]
        for leg, (hip, knee) in enumerate(((0, 1), (2, 3))):
            # hinges turn about -y: with the torso pitch, the leg's angles in the world
            ankle = forward(q[hip] + pitch, q[knee], core.gait.thigh[i], core.gait.shank[i])
            measured = data.site_xpos[index.ankle_sites[leg]] - data.site_xpos[index.hip_sites[leg]]
            assert ankle.x == pytest.approx(measured[0], abs=1e-3)
            assert ankle.y == pytest.approx(measured[2], abs=1e-3)


def test_a_patient_is_drawn_from_the_seed():
    a = ExopedVectorEnv(2, **PATIENTS)
    b = ExopedVectorEnv(2, **PATIENTS)
    a.reset(seed=3)
    b.reset(seed=3)
    np.testing.assert_array_equal(a.core.pilot_height, b.core.pilot_height)
    np.testing.assert_array_equal(a.core.pilot_mass, b.core.pilot_mass)
    b.reset(seed=4)
    assert not np.array_equal(a.core.pilot_height, b.core.pilot_height)
    bmi = a.core.pilot_mass / a.core.pilot_height**2
    assert ((bmi >= 18.5) & (bmi <= 30.0)).all()
    assert ((a.core.pilot_height >= 1.55) & (a.core.pilot_height <= 1.95)).all()
    # the defaults draw the same patients; a fixed pilot_height fixes one for every seed
    default = ExopedVectorEnv(2)
    default.reset(seed=3)
    np.testing.assert_array_equal(default.core.pilot_height, a.core.pilot_height)
    np.testing.assert_array_equal(default.core.pilot_mass, a.core.pilot_mass)
    fixed = ExopedVectorEnv(2, pilot_height=1.6)
    for seed in (3, 4):
        fixed.reset(seed=seed)
        np.testing.assert_array_equal(fixed.core.pilot_height, 1.6)
        np.testing.assert_allclose(fixed.core.pilot_mass, 75.0 * (1.6 / 1.75) ** 2, rtol=1e-12)
    with pytest.raises(ValueError, match="pilot_mass needs pilot_height"):
        ExopedVectorEnv(2, pilot_mass=70.0)
    with pytest.raises(ValueError, match="must keep the mass in"):
        ExopedVectorEnv(2, pilot_height_range=(1.4, 1.5), pilot_bmi_range=(15.0, 18.0))


def test_patient_models_differ_only_in_the_fields_set_model_copies():
    import mujoco.batch as mb

    from exoped_env.core.body import PilotParams
    from exoped_env.model.spec import build_model
    from exoped_env.sim.physics import PATIENT_FIELDS

    a = build_model(pilot=PilotParams(1.75, 75.0))
    b = build_model(pilot=PilotParams(1.55, 50.0))
    differ = set()
    for name in mb.MODEL_FIELDS:
        x, y = getattr(a, name, None), getattr(b, name, None)
        if isinstance(x, np.ndarray) and not np.array_equal(x, y):
            differ.add(name)
    assert differ and differ <= set(PATIENT_FIELDS)


COMMAND = {"speed_command_range": (0.1, 0.35), "speed_command_period": (0.5, 1.5)}


def test_commands_and_patients_run_side_by_side_as_single_envs():
    actions = np.random.default_rng(8).uniform(-0.3, 0.3, (120, 3, 3))  # no falls
    venv = ExopedVectorEnv(3, **PATIENTS, **COMMAND)
    obs, _ = venv.reset(seed=40)
    trace, commands = [obs], []
    for a in actions:
        obs, _, terminated, _, info = venv.step(a)
        assert not terminated.any()
        trace.append(obs)
        commands.append(info["speed_command"])
    commands = np.array(commands)
    assert all(len(set(commands[:, i])) >= 2 for i in range(3))  # resampled in the episode
    for i in range(3):
        env = gym.make("Exoped-v2", **PATIENTS, **COMMAND)
        single = [env.reset(seed=40 + i)[0]]
        single += [env.step(a)[0] for a in actions[:, i]]
        np.testing.assert_array_equal(np.array(trace)[:, i], single, err_msg=f"env {i}")


def test_the_command_is_in_the_observation_and_the_tracking_reward_peaks_there():
    from exoped_env.core.rewards import tracking

    env = gym.make("Exoped-v2", **COMMAND)
    obs, _ = env.reset(seed=2)
    s = env.unwrapped.observation_structure
    assert s["speed_command"].index == slice(25, 26) and obs.shape == (29,)
    assert env.observation_space.shape == (29,)  # the pilot's height and mass come last
    assert s["pilot_height"].index == slice(27, 28) and s["pilot_mass"].index == slice(28, 29)
    for _ in range(30):
        obs, reward, _, _, info = env.step(np.zeros(3))
    assert obs[s["speed_command"].index][0] == pytest.approx(info["speed_command"])
    assert obs[s["walking_speed"].index][0] == pytest.approx(info["walking_speed"])
    expected = tracking(np.array(info["walking_speed"]), np.array(info["speed_command"]), 0.1)
    assert info["reward_tracking"] == pytest.approx(float(expected))
    assert "reward_progress" not in info
    speeds = np.linspace(0.0, 0.5, 51)
    values = tracking(speeds, np.full(51, 0.2), 0.1)
    assert speeds[np.argmax(values)] == pytest.approx(0.2) and values.max() == pytest.approx(1.0)
