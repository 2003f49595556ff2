"""ExopedWalkTest-v1: API conformance, the observed clock, the test's end, its baselines."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import exoped_env  # noqa: F401  (registers the ids)
from exoped_env import WALK_TEST_MAX_EPISODE_STEPS
from exoped_env.core.actions import step_length_scale
from exoped_env.core.drive_data import DriveParams
from exoped_env.envs.exoped import ExopedWalkTestEnv
from exoped_env.envs.vector import ExopedWalkTestVectorEnv
from exoped_env.sim.tick import CONTROL_DT
from exoped_env.tasks.walk_test import WalkTestSettings
from policies import make_baseline
from policies.base import GaitContext
from policies.libraries import (
    DISTANCE_FILE,
    PACING_SLOW_ABOVE,
    PACING_SPEED_UP_BELOW,
    SPEED_MATCHED_FILE,
    load_gait_library,
)

ID = "ExopedWalkTest-v1"
SHORT = 2.0  # s: a test of 100 ticks
FLOAT32_VALUE = 1e-6  # m or s: an action's float32 rounding, mapped back to gait parameters


def _clock(env: gym.Env | gym.vector.VectorEnv, obs: np.ndarray) -> np.ndarray:
    """The observed elapsed time in seconds (the entry times its scale)."""
    f = env.unwrapped.observation_structure["elapsed_time"]
    return obs[..., f.index.start] * f.scale[0]


# --- the env ----------------------------------------------------------------------------------


def test_gymnasium_and_sb3_checkers_pass_without_warnings():
    env = gym.make(ID)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # "human" rendering needs a display: rendering is tested with Exoped-v2's face
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)
    assert [str(w.message) for w in caught] == []


def test_layout_defaults_and_reward_without_a_speed_command():
    env = gym.make(ID)
    u = env.unwrapped
    s = u.observation_structure
    assert env.observation_space.shape == (28,)
    assert "speed_command" not in s and "walking_speed" not in s
    # the clock right after the base fields, the pilot last
    assert s["elapsed_time"].index == slice(25, 26) and s["elapsed_time"].unit == "s"
    assert s["elapsed_time"].scale == (WalkTestSettings.test_duration,)
    assert s["pilot_height"].index.start == 26 and s["pilot_mass"].index.start == 27
    assert not u.core.tasks["command"].settings.commanded
    assert u.test_duration == WalkTestSettings.test_duration == 360.0
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(3, dtype=np.float32))
    terms = {k: v for k, v in info.items() if k.startswith("reward_")}
    assert set(terms) == {
        "reward_progress",
        "reward_smoothness",
        "reward_effort",
        "reward_heat",
        "reward_overload",
        "reward_slip",
        "reward_fall",
    }
    assert reward == pytest.approx(sum(terms.values()), rel=1e-12)
    assert info["reward_progress"] == pytest.approx(info["x_velocity"], rel=1e-12)  # weight 1


def test_elapsed_time_is_ticks_times_dt_and_starts_over_at_reset():
    env = gym.make(ID, test_duration=SHORT)
    scale = env.unwrapped.observation_structure["elapsed_time"].scale[0]
    assert scale == SHORT
    obs, _ = env.reset(seed=1)
    assert _clock(env, obs) == 0.0
    rng = np.random.default_rng(0)
    for k in range(1, 61):
        obs, *_ = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        # the tick's value k * dt divided by the scale (dt = 20 x 1 ms, 0.02 s to the last bit)
        assert obs[25] == k * env.unwrapped.dt * (1.0 / SHORT)
        assert _clock(env, obs) == pytest.approx(k * CONTROL_DT, rel=1e-15)
    obs, _ = env.reset(seed=2)
    assert _clock(env, obs) == 0.0
    obs, *_ = env.step(np.zeros(3, dtype=np.float32))
    assert _clock(env, obs) == pytest.approx(CONTROL_DT, rel=1e-15)


def test_the_test_truncates_itself_at_test_duration():
    # the registered limit is the default test: 360 s of 20 ms ticks
    assert gym.spec(ID).max_episode_steps == WALK_TEST_MAX_EPISODE_STEPS == 18000
    assert round(WalkTestSettings.test_duration / CONTROL_DT) == 18000
    assert ExopedWalkTestEnv().test_ticks == 18000
    assert ExopedWalkTestVectorEnv(1).max_episode_steps == 18000
    # a short test ends by itself, under the registered (longer) time limit
    env = gym.make(ID, test_duration=SHORT)
    env.reset(seed=0)
    ends = []
    for k in range(1, 151):
        obs, _, terminated, truncated, _ = env.step(np.zeros(3, dtype=np.float32))
        assert not terminated
        if truncated:
            ends.append(k)
            assert _clock(env, obs) == pytest.approx(SHORT, rel=1e-15)
            env.reset()
    assert ends == [100]
    # a shorter time limit ends it first; the vector env takes the shorter of the two
    env = gym.make(ID, test_duration=SHORT, max_episode_steps=40)
    env.reset(seed=0)
    truncated = [env.step(np.zeros(3, dtype=np.float32))[3] for _ in range(40)]
    assert truncated == [False] * 39 + [True]
    assert ExopedWalkTestVectorEnv(2, test_duration=SHORT).max_episode_steps == 100
    assert (
        ExopedWalkTestVectorEnv(2, test_duration=SHORT, max_episode_steps=40).max_episode_steps
        == 40
    )
    assert gym.make_vec(ID, num_envs=2, test_duration=SHORT).unwrapped.max_episode_steps == 100


def test_the_stride_interface_walks_the_whole_test():
    # the stride interface's 1000-tick default is an untimed task's: a test longer than that
    # runs to its end, single and batched; a max_episode_ticks given ends it first
    long = 24.0  # s: 1200 ticks, past the untimed default
    for make in (
        lambda **kw: gym.make(ID, decision="stride", test_duration=long, **kw),
        lambda **kw: gym.make_vec(ID, num_envs=2, decision="stride", test_duration=long, **kw),
    ):
        assert make().unwrapped.max_episode_ticks == 1200
        assert make(max_episode_ticks=300).unwrapped.max_episode_ticks == 300
    env = gym.make(ID, decision="stride", test_duration=long)
    env.reset(seed=0)
    ticks, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, info = env.step(np.zeros(3, dtype=np.float32))
        assert not terminated
        ticks += info["ticks"]
    assert ticks == 1200


@pytest.mark.parametrize("duration", [0.01, -1.0, float("nan"), 1e6])
def test_a_bad_test_duration_names_the_argument(duration):
    with pytest.raises(ValueError, match="test_duration"):
        gym.make(ID, test_duration=duration)


def _single_run(seed: int, actions: np.ndarray):
    """One env with next-step autoreset by hand, as Gymnasium's vector envs do it."""
    env = gym.make(ID, test_duration=SHORT, reset_noise_scale=0.02)
    obs, _ = env.reset(seed=seed)
    observations, rewards, truncations = [obs], [], []
    autoreset = False
    for action in actions:
        if autoreset:
            obs, _ = env.reset()
            reward, truncated, autoreset = 0.0, False, False
        else:
            obs, reward, terminated, truncated, _ = env.step(action)
            autoreset = terminated or truncated
        observations.append(obs)
        rewards.append(reward)
        truncations.append(truncated)
    return np.array(observations), np.array(rewards), truncations


def test_a_batch_of_3_is_3_single_envs_bit_for_bit_through_the_tests_ends():
    n, ticks, seed = 3, 250, 20
    actions = np.random.default_rng(3).uniform(-1.0, 1.0, (ticks, n, 3))
    venv = gym.make_vec(ID, num_envs=n, nthread=2, test_duration=SHORT, reset_noise_scale=0.02)
    obs, _ = venv.reset(seed=seed)
    observations, rewards, truncations = [obs], [], []
    for action in actions:
        obs, reward, _, truncated, _ = venv.step(action)
        observations.append(obs)
        rewards.append(reward)
        truncations.append(truncated)
    observations, rewards, truncations = map(np.array, (observations, rewards, truncations))
    assert truncations.sum(axis=0).tolist() == [2, 2, 2]  # at ticks 100 and 201
    for i in range(n):
        s_obs, s_rewards, s_trunc = _single_run(seed + i, actions[:, i])
        np.testing.assert_array_equal(observations[:, i], s_obs, err_msg=f"env {i}")
        np.testing.assert_array_equal(rewards[:, i], s_rewards, err_msg=f"env {i}")
        assert truncations[:, i].tolist() == s_trunc


# --- the baselines ----------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", [ID, "Exoped-v2"])
@pytest.mark.parametrize("spec", ["fastest_gait", "thermal_pacing"])
def test_baselines_walk_within_the_action_space(env_id, spec):
    venv = gym.make_vec(env_id, num_envs=2, nthread=1)
    policy = make_baseline(spec, venv)
    obs, _ = venv.reset(seed=4)
    start = np.ones(2, dtype=bool)
    x0 = venv.unwrapped.core.physics.qpos[:, 0].copy()
    for _ in range(300):
        actions, _ = policy.predict(obs, episode_start=start)
        assert venv.action_space.contains(actions)
        obs, _, terminated, _, info = venv.step(actions)
        assert not terminated.any()
        start[:] = False
    assert (info["x_position"] - x0 > 0.5).all()  # 6 s of the library's fastest gait walk
    space = venv.single_observation_space
    space.seed(0)
    actions, _ = policy.predict(np.stack([space.sample() for _ in range(4)]))
    assert actions.shape == (4, 3) and np.all(np.abs(actions) <= 1.0)


def test_fastest_gait_is_the_band_s_highest_measured_speed():
    env = gym.make(ID)
    policy = make_baseline("fastest_gait", env)
    table = load_gait_library(SPEED_MATCHED_FILE)  # its levels: the speed-matched table
    structure = env.unwrapped.observation_structure
    for band, height in enumerate((1.6, 1.75, 1.9)):
        obs = np.zeros(env.observation_space.shape)
        obs[structure["pilot_height"].index.start] = height / structure["pilot_height"].scale[0]
        policy.reset()
        action, _ = policy.predict(obs)
        values = env.unwrapped.action_map.to_values(action.astype(np.float64))
        values[0] *= step_length_scale(height)  # the pilot's step-length range
        expected = table.gaits[band, np.argmax(table.speeds[band])]
        np.testing.assert_allclose(values, expected, atol=FLOAT32_VALUE)


def test_thermal_pacing_slows_above_its_threshold_and_speeds_up_below_the_lower_one():
    env = gym.make(ID, ambient_temperature=30.0)
    u = env.unwrapped
    context = GaitContext.from_env(env)
    assert context.ambient_temperature == 30.0
    policy = make_baseline("thermal_pacing", context)
    derating = DriveParams().derating_start
    assert policy.slow_above == PACING_SLOW_ABOVE == derating - 10.0 == 90.0
    assert policy.speed_up_below == PACING_SPEED_UP_BELOW == derating - 20.0
    s = u.observation_structure
    band = 1  # 1.68-1.81 m
    fast, slow = policy.levels[band, 0], policy.levels[band, 1]
    slower = policy.levels[band, min(2, policy.n_levels[band] - 1)]  # one more step down
    assert policy.level_speeds[band, 1] < policy.level_speeds[band, 0]

    def observe(hottest: float, swing: float) -> np.ndarray:
        """An observation of a 1.75 m pilot with one winding at ``hottest`` deg C."""
        obs = np.zeros(u.observation_space.shape)
        obs[s["pilot_height"].index.start] = 1.75 / s["pilot_height"].scale[0]
        f = s["winding_temperature"]
        obs[f.index] = 10.0 / f.scale[0]  # K above ambient: cool
        obs[f.index.start + 2] = (hottest - 30.0) / f.scale[0]
        obs[s["swing_leg"].index.start] = swing
        return obs

    def gait(hottest: float, swing: float, start: bool = False) -> np.ndarray:
        action, _ = policy.predict(observe(hottest, swing), episode_start=np.array([start]))
        return u.action_map.to_values(action.astype(np.float64))  # 1.75 m: scale 1

    # (hottest winding deg C, swing leg: a flip starts a stride) -> gait in force
    steps = [
        (40.0, 1.0, fast),  # a cold start: the fastest gait
        (95.0, 1.0, fast),  # hot within the stride: held to its end
        (95.0, -1.0, slow),  # a new stride above 90 deg C: one step slower
        (95.0, -1.0, slow),  # within that stride: held
        (95.0, 1.0, slower),  # still hot at the next stride: another step (or the slowest)
        (85.0, -1.0, slower),  # between the thresholds: kept
        (79.0, 1.0, slow),  # below 80 deg C: one step faster
        (79.0, -1.0, fast),  # and again: the fastest
        (89.0, 1.0, fast),  # between the thresholds: kept
    ]
    for k, (hottest, swing, expected) in enumerate(steps):
        np.testing.assert_allclose(
            gait(hottest, swing), expected, atol=FLOAT32_VALUE, err_msg=f"step {k}"
        )
    np.testing.assert_allclose(gait(95.0, -1.0), slow, atol=FLOAT32_VALUE)  # slowed again
    # a new episode starts cold, at the fastest gait
    np.testing.assert_allclose(gait(40.0, 1.0, start=True), fast, atol=FLOAT32_VALUE)


def test_thermal_pacing_checks_its_thresholds():
    env = gym.make(ID)
    with pytest.raises(ValueError, match="speed_up_below"):
        make_baseline("thermal_pacing:slow_above=80,speed_up_below=85", env)
    with pytest.raises(ValueError, match="slow_above"):
        make_baseline("thermal_pacing:slow_above=130", env)


def test_distance_gait_walks_its_table_s_gait_of_each_height_band():
    env = gym.make(ID)
    policy = make_baseline("distance_gait", env)
    table = load_gait_library(DISTANCE_FILE)
    assert table.gaits.shape[1] == 1  # one gait per height band
    structure = env.unwrapped.observation_structure
    for band, height in enumerate(
        0.5 * (np.r_[1.55, table.height_edges] + np.r_[table.height_edges, 1.95])
    ):
        obs = np.zeros(env.observation_space.shape)
        obs[structure["pilot_height"].index.start] = height / structure["pilot_height"].scale[0]
        policy.reset()
        action, _ = policy.predict(obs)
        values = env.unwrapped.action_map.to_values(action.astype(np.float64))
        values[0] *= step_length_scale(height)
        np.testing.assert_allclose(values, table.gaits[band, 0], atol=FLOAT32_VALUE)
