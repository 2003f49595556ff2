"""Exoped-v2 and ExopedObstacles-v2: API conformance, physics of the paper's gaits, bad input."""

import ast
import os
import pickle
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest
import yaml
from conftest import FIXED_TASK
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import exoped_env  # noqa: F401  (registers the ids)
from exoped_env.core.actions import ActionMap
from exoped_env.core.experiments import EXPERIMENT_1, EXPERIMENT_1_DURATION, params_at
from exoped_env.core.gait_params import GaitParams
from exoped_env.envs.exoped import ExopedEnv, ExopedObstaclesEnv, ExopedWalkTestEnv
from exoped_env.envs.face import keyword_defaults

IDS = ("Exoped-v2", "ExopedObstacles-v2")
CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "env"


def action_for(env: gym.Env, params: GaitParams) -> np.ndarray:
    """The action asking this episode's pilot for ``params`` (step length in metres)."""
    u = env.unwrapped
    action = u.action_map.to_action(params, u.step_length_scale)
    return np.clip(action, -1.0, 1.0).astype(np.float32)


def run_constant(env: gym.Env, params: GaitParams, ticks: int, seed: int = 0):
    env.reset(seed=seed)
    action = action_for(env, params)
    infos = []
    for _ in range(ticks):
        _, _, terminated, truncated, info = env.step(action)
        infos.append(info)
        if terminated or truncated:
            break
    return infos


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_and_sb3_checkers_pass_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # The render check makes an env per declared render mode; "human" needs a display,
        # which test machines lack: rendering is tested on its own below.
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_actions_same_trajectory(env_id):
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, (150, 3)).astype(np.float32)
    runs = []
    for _ in range(2):
        env = gym.make(env_id, reset_noise_scale=0.01)
        obs, _ = env.reset(seed=123)
        trace = [obs]
        rewards = []
        for a in actions:
            obs, reward, terminated, truncated, _ = env.step(a)
            trace.append(obs)
            rewards.append(reward)
            if terminated or truncated:
                break
        runs.append((np.array(trace), np.array(rewards)))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


def test_spaces_and_gymnasium_attributes():
    env = gym.make("Exoped-v2")
    u = env.unwrapped
    assert env.action_space.shape == (3,)
    # 25 base entries, the speed command and walking speed, the pilot's height and mass
    assert env.observation_space.shape == (29,)
    assert gym.make("ExopedObstacles-v2").observation_space.shape == (33,)  # + 4 obstacle
    assert gym.make("Exoped-v2", speed_command_range=None).observation_space.shape == (27,)
    structure = u.observation_structure
    assert structure["winding_temperature"].index == slice(21, 25)
    assert structure["speed_command"].index == slice(25, 26)
    assert structure["walking_speed"].index == slice(26, 27)
    assert structure["pilot_height"].index == slice(27, 28)
    assert structure["pilot_mass"].index == slice(28, 29)
    assert max(f.index.stop for f in structure.values()) == 29
    assert u.dt == pytest.approx(0.02)
    assert u.model.opt.timestep == pytest.approx(0.001)
    assert u.data.qpos.shape == (u.model.nq,)
    assert env.spec.max_episode_steps == 1000


def test_action_map_and_inverse():
    u = gym.make("Exoped-v2").unwrapped
    np.testing.assert_allclose(u.action_map.to_values([-1, -1, -1]), [0.0, 0.02, 0.7])
    np.testing.assert_allclose(u.action_map.to_values([1, 1, 1]), [0.9, 0.2, 4.0])
    obstacles = gym.make("ExopedObstacles-v2").unwrapped.action_map
    np.testing.assert_allclose(obstacles.to_values([-1, -1, -1]), [0.0, 0.02, 0.7])
    np.testing.assert_allclose(obstacles.to_values([1, 1, 1]), [1.0, 0.2, 4.0])
    p = GaitParams(0.6, 0.1, 2.0)
    mapped = u.action_map.to_params(u.action_map.to_action(p)).params
    assert mapped == pytest.approx(p)
    # a pilot's scale: the reference map's Ls times the scale is the step in metres
    scale = 1.9 / 1.75
    values = u.action_map.to_values(u.action_map.to_action(p, scale))
    np.testing.assert_allclose(values * [scale, 1.0, 1.0], [0.6, 0.1, 2.0])
    env = gym.make("Exoped-v2", pilot_height=1.9)
    env.reset(seed=0)
    assert env.unwrapped.step_length_scale == pytest.approx(scale)
    _, _, _, _, info = env.step(action_for(env, p))
    assert info["step_length"] == pytest.approx(0.6)


def test_per_tick_float_maps_equal_the_checked_and_vectorised_ones():
    """to_params skips GaitParams' checks (in range by construction) and maps in floats."""
    for ranges in (
        {},
        {"step_length": (0.0, 1.0), "clearance": (0.0, 0.3), "step_time": (0.1, 10)},
    ):
        action_map = ActionMap(**ranges)
        for a in np.random.default_rng(0).uniform(-1.5, 1.5, (2000, 3)):
            params = action_map.to_params(a).params
            values = (params.step_length, params.clearance, params.step_time)
            assert all(type(v) is float for v in values)
            checked = GaitParams(*values)  # raises if a value left PARAM_RANGES
            assert params == checked and hash(params) == hash(checked)
            expected = action_map.to_values(np.clip(a, -1, 1))
            np.testing.assert_array_equal(
                values, np.clip(expected, action_map.low, action_map.high)
            )
            # and back: the float path for a GaitParams is the vectorised map
            np.testing.assert_array_equal(
                action_map.to_action(params), action_map.to_action(np.array(values))
            )


def test_experiment1_walks_as_planned():
    """The paper's experiment 1 through the simulated exoskeleton (issue acceptance)."""
    env = gym.make("Exoped-v2", **FIXED_TASK)  # the paper's pilot, from a still start
    u = env.unwrapped
    env.reset(seed=0)
    errors, torques = [], []
    for i in range(int(round(EXPERIMENT_1_DURATION / u.dt))):
        _, _, terminated, _, info = env.step(action_for(env, params_at(EXPERIMENT_1, i * u.dt)))
        assert not terminated, f"fell at t = {i * u.dt:.2f} s"
        errors.append(u.last_tick.joint_reference - u.last_tick.joint_position)
        torques.append(u.last_tick.torque)
    errors, torques = np.concatenate(errors), np.concatenate(torques)
    planned = u.last_tick.planned_position[-1, 0]
    assert planned == pytest.approx(0.9)
    assert abs(info["x_position"] - planned) <= 0.15 * planned
    rms_deg = np.degrees(np.sqrt(np.mean(errors**2, axis=0)))
    assert (rms_deg <= 3.0).all(), rms_deg
    assert (np.abs(torques) <= u.index.torque_limit + 1e-9).all()


def test_constant_gait_walks_a_whole_episode():
    env = gym.make("Exoped-v2")
    infos = run_constant(env, GaitParams(0.6, 0.1, 1.2), env.spec.max_episode_steps)
    assert len(infos) == env.spec.max_episode_steps
    assert not any(i["fallen"] for i in infos)
    assert infos[-1]["x_position"] > 2.0


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize(
    "kwargs, speed_term, other",
    [
        ({}, "reward_tracking", "reward_progress"),  # the default speed command is tracked
        ({"speed_command_range": None}, "reward_progress", "reward_tracking"),  # no command
    ],
    ids=["command", "no_command"],
)
def test_reward_terms_add_up(env_id, kwargs, speed_term, other):
    env = gym.make(env_id, **kwargs)
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    names = set()
    for _ in range(100):
        _, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 3))
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        names |= terms.keys()
        assert reward == pytest.approx(sum(terms.values()), abs=1e-12)
        if terminated or truncated:
            env.reset()
    assert {speed_term, "reward_smoothness", "reward_effort", "reward_fall"} <= names
    assert other not in names
    if env_id == "ExopedObstacles-v2":
        assert "reward_trip" in names


OBSTACLE_X = 0.92  # m, centre of the test obstacle


def _obstacle_env():
    # One thin obstacle, 4 cm high, 0.92 m ahead: the constant gait below (Ls 0.6 m, ts 1.2 s)
    # swings the left foot over it in its third stride without landing on it.
    return gym.make(
        "ExopedObstacles-v2",
        **FIXED_TASK,
        obstacle_height_range=(0.04, 0.04),
        obstacle_depth=0.03,
        first_obstacle_range=(OBSTACLE_X, OBSTACLE_X),
        obstacle_spacing_range=(9.0, 9.0),
    )


def test_low_clearance_trips_and_ample_clearance_gets_past():
    # The passive ankle keeps the foot square to the shank, so in swing the toes hang several
    # centimetres below the ankle: 5 cm of clearance keeps hitting a 4 cm obstacle; 16 cm
    # gets past it (a toe may brush its face once on the way: trips count in every physics
    # step).
    low = run_constant(_obstacle_env(), GaitParams(0.6, 0.05, 2.0), 500)
    ample = run_constant(_obstacle_env(), GaitParams(0.6, 0.16, 2.0), 500)
    assert max(i["trips"] for i in low) >= 3
    assert any(i["reward_trip"] < 0 for i in low)
    assert low[-1]["x_position"] < OBSTACLE_X  # held up behind the obstacle
    assert max(i["trips"] for i in ample) <= 1
    assert ample[-1]["x_position"] > OBSTACLE_X + 0.2  # walked past it


def test_obstacle_observation_shows_the_next_obstacle():
    env = _obstacle_env()
    obs, _ = env.reset(seed=0)
    structure = env.unwrapped.observation_structure
    distance, height = structure["obstacle_0_distance"], structure["obstacle_0_height"]
    assert distance.index.start == 25
    assert obs[distance.index][0] * distance.scale[0] == pytest.approx(OBSTACLE_X - 0.015)
    assert obs[height.index][0] * height.scale[0] == pytest.approx(0.04)


def test_nan_action_raises_and_out_of_range_action_is_clipped():
    env = gym.make("Exoped-v2")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, np.inf, 0.0]))
    _, _, _, _, info = env.step(np.array([5.0, -3.0, 0.0]))
    assert info["action_clipped"]
    # the top of the reference range, scaled to this episode's pilot
    assert info["step_length"] == pytest.approx(0.9 * env.unwrapped.step_length_scale)
    assert info["clearance"] == pytest.approx(0.02)
    _, _, _, _, info = env.step(np.zeros(3))
    assert not info["action_clipped"]


def test_joint_references_stay_inside_the_joint_limits():
    env = gym.make("Exoped-v2")
    env.reset(seed=0)
    u = env.unwrapped
    rng = np.random.default_rng(2)
    for _ in range(300):
        _, _, terminated, _, _ = env.step(rng.choice([-1.0, 1.0], 3))
        ref = u.last_tick.joint_reference
        assert (ref >= u.index.joint_range[:, 0]).all() and (ref <= u.index.joint_range[:, 1]).all()
        if terminated:
            env.reset()


def test_physics_error_ends_the_episode_and_reset_recovers():
    env = gym.make("Exoped-v2")
    obs0, _ = env.reset(seed=0)
    env.step(np.zeros(3))
    env.unwrapped.data.qvel[:] = np.nan
    obs, reward, terminated, _, info = env.step(np.zeros(3))
    assert terminated and "physics_error" in info
    assert np.isfinite(obs).all() and np.isfinite(reward)
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs, obs0)
    _, _, terminated, _, info = env.step(np.zeros(3))
    assert not terminated and "physics_error" not in info


@pytest.mark.parametrize("env_id", ["Exoped-v2", "ExopedObstacles-v2"])
def test_a_tick_of_physics_equals_a_python_loop_of_mj_step(env_id):
    """The batch's rollout of a tick is mj_step per substep with the drives' setpoints as ctrl,
    with the sensors read at the start of each step, bit for bit."""
    env = gym.make(env_id)
    env.reset(seed=3)
    for _ in range(40):  # walking, with contacts (and obstacles placed by mocap)
        env.step(np.array([0.5, 0.2, -0.4]))
    u = env.unwrapped
    physics = u.core.physics
    m = physics.get_model(0)  # this episode's pilot (u.model is the 1.75 m base model)
    reference = physics.get_data(0)
    rng = np.random.default_rng(0)
    ctrl = physics.control_buffer()
    ctrl[:] = rng.normal(0.0, 5.0, ctrl.shape)  # arbitrary motor-side setpoints
    controls = ctrl[0].copy()
    record = physics.tick(ctrl)
    assert record.error[0] == ""
    for i in range(u.n_substeps):
        reference.ctrl[:] = controls[i]
        mujoco.mj_step(m, reference)
        np.testing.assert_array_equal(record.qpos[0, i], reference.qpos)
        np.testing.assert_array_equal(record.act[0, i], reference.act)
    np.testing.assert_array_equal(physics.qvel[0], reference.qvel)
    np.testing.assert_array_equal(physics.qacc_warmstart[0], reference.qacc_warmstart)
    np.testing.assert_array_equal(physics.mocap_pos[0], reference.mocap_pos)
    # sensors: evaluated before each step integrates (mj_step's forward pass)
    np.testing.assert_array_equal(record.sensordata[0, -1], reference.sensordata)


def test_applied_forces_set_by_a_user_act_through_the_tick():
    """Perturbations through MjData (xfrc_applied, as robustness studies use) are kept."""
    runs = []
    for push in (0.0, 150.0):  # N forward on the torso
        env = gym.make("Exoped-v2")
        env.reset(seed=0)
        u = env.unwrapped
        u.data.xfrc_applied[u.index.torso_body, 0] = push
        for _ in range(10):
            env.step(np.zeros(3))
        assert u.data.xfrc_applied[u.index.torso_body, 0] == push
        runs.append(float(u.data.qpos[u.index.root_qpos[0]]))
    assert runs[1] > runs[0] + 0.005  # m: the push moved the pelvis forward


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"control_dt": 0.0205}, "integer multiple"),
        ({"physics_dt": -0.001}, "physics_dt"),
        ({"kp": -1.0}, "kp"),
        ({"pilot_height": 3.0}, r"pilot_height must be in \[1.4, 2.1\]"),
        ({"step_length_range": (0.0, 2.0)}, "step_length_range"),
        ({"clearance_range": (0.1, 0.05)}, "clearance_range"),
        ({"drive_limits": "none"}, "drive_limits"),
        ({"ambient_temperature": 200.0}, "ambient_temperature"),
        ({"slip_weight": -1.0}, "slip"),
        ({"peak_mode": "approx"}, "peak_mode"),
        ({"render_mode": "video"}, "render_mode"),
        ({"torso_support": "yes"}, "torso_support"),
    ],
)
@pytest.mark.filterwarnings("ignore:.*render_mode=.video.:UserWarning")
def test_invalid_constructor_arguments_name_the_argument(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("Exoped-v2", **kwargs)


def test_unknown_constructor_argument_fails():
    with pytest.raises(TypeError, match="not_an_argument"):
        gym.make("Exoped-v2", not_an_argument=1)
    with pytest.raises(ValueError, match="obstacle_height_range"):
        gym.make("ExopedObstacles-v2", obstacle_height_range=(0.1, 0.5))


@pytest.mark.parametrize(
    "cls, name",
    [
        (ExopedEnv, "exoped.yaml"),
        (ExopedObstaclesEnv, "exoped_obstacles.yaml"),
        (ExopedWalkTestEnv, "exoped_walk_test.yaml"),
    ],
)
def test_env_config_mirrors_the_keyword_arguments(cls, name):
    config = yaml.safe_load((CONFIGS / name).read_text())
    defaults = {k: list(v) if isinstance(v, tuple) else v for k, v in keyword_defaults(cls).items()}
    assert config == defaults
    env = cls(**config)  # and every key is accepted by the constructor
    env.close()


def test_env_pickles_without_a_renderer():
    env = gym.make("Exoped-v2")
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    a = np.array([0.2, 0.1, -0.3])
    for _ in range(5):
        np.testing.assert_array_equal(clone.step(a)[0], env.unwrapped.step(a)[0])


def test_rgb_array_render_has_the_requested_size():
    os.environ.setdefault("MUJOCO_GL", "egl")
    env = gym.make("ExopedObstacles-v2", render_mode="rgb_array", width=320, height=240)
    env.reset(seed=0)
    try:
        frame = env.render()
    except Exception as error:  # no EGL/OSMesa on this machine
        pytest.skip(f"offscreen OpenGL not available ({type(error).__name__}: {error})")
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 0  # not a blank image
    env.close()


def test_smoothness_penalty_has_no_flat_region():
    env = gym.make("Exoped-v2")
    u = env.unwrapped
    run_constant(env, GaitParams(0.6, 0.1, 4.0), 50)  # 1 s into a 4 s stride
    _, _, _, _, steady = env.step(action_for(env, GaitParams(0.6, 0.1, 4.0)))
    _, _, _, _, cut = env.step(action_for(env, GaitParams(0.6, 0.1, 0.5)))  # cut: ends now
    assert cut["step_time_clamped"]
    jerk_sq = np.mean(np.sum(u.last_tick.planned_jerk**2, axis=1))
    assert jerk_sq > 1e5  # the cut asks for far more jerk than walking...
    expected = -0.01 * np.log1p(jerk_sq / 10.0**2)
    assert cut["reward_smoothness"] == pytest.approx(expected)  # ...and pays for all of it
    assert cut["reward_smoothness"] < steady["reward_smoothness"] < 0.0


def _arguments_table(cls: type) -> dict[str, Any]:
    """The defaults of the ``## Arguments`` table of an env class's docstring, by argument."""
    section = cls.__doc__.split("## Arguments", 1)[1].split("\n    ## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 4 or cells[0] in ("argument", "---"):
            continue
        names = [n.strip() for n in cells[0].split(",")]
        values = ast.literal_eval(f"({cells[1]},)")
        assert len(values) == len(names), f"{cls.__name__}: row {line.strip()!r}"
        rows.update(zip(names, values, strict=True))
    return rows


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b and type(a) is not bool or a is b


@pytest.mark.parametrize("cls", [ExopedEnv, ExopedObstaclesEnv, ExopedWalkTestEnv])
def test_the_docstring_arguments_table_holds_the_signature_defaults(cls):
    table, defaults = _arguments_table(cls), keyword_defaults(cls)
    wrong = {
        n: (v, defaults.get(n, "missing"))
        for n, v in table.items()
        if n not in defaults or not _same(v, defaults[n])
    }
    assert not wrong, f"{cls.__name__}'s Arguments table differs from its signature: {wrong}"
    base = keyword_defaults(cls.__mro__[1]) if cls is not ExopedEnv else {}
    own = {n for n, v in defaults.items() if n not in base or not _same(v, base[n])}
    assert own <= set(table), f"{cls.__name__}'s table lacks {sorted(own - set(table))}"
