"""Tests of the baseline policies: registry, predict() contract, vector envs, the paper's
schedule through the env, and the obstacle-aware planner."""

from __future__ import annotations

import functools
import json

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import exoped_env  # noqa: F401
from exoped_env.core.actions import ActionMap
from exoped_env.core.experiments import EXPERIMENT_1, EXPERIMENT_2, params_at
from exoped_env.core.gait import GaitGenerator
from exoped_env.sim.observations import N_BASE_OBS
from exoped_rl.paper import experiments as paper
from policies import BASELINES, make_baseline, parse_baseline
from policies.base import (
    ANKLE_SCALE,
    OBS_LEFT_ANKLE_X,
    OBS_RIGHT_ANKLE_X,
    OBS_SWING,
    GaitContext,
)
from policies.libraries import LIBRARY_FILE, load_gait_library
from policies.obstacle_aware import ObstacleAwareGait
from policies.schedules import ConstantGait

ENVS = ("Exoped-v2", "ExopedObstacles-v2")
CONTEXT = GaitContext(ActionMap(), dt=0.02, toe=0.2, heel=0.07, obstacle_depth=0.1)
FLOAT32_VALUE = 1e-6  # m or s: float32 actions carry ~1e-7 relative round-off


def _context(env_id: str) -> GaitContext:
    env = gym.make(env_id)
    context = GaitContext.from_env(env)
    env.close()
    return context


@functools.cache
def _run(env_id: str, spec: str, seed: int = 0, max_steps: int | None = None):
    """One episode; returns the infos and whether every action was inside the space
    (cached: several tests look at the same full episodes)."""
    env = gym.make(env_id, max_episode_steps=max_steps)
    policy = make_baseline(spec, env)
    obs, _ = env.reset(seed=seed)
    infos, inside, start = [], True, True
    while True:
        action, state = policy.predict(obs, episode_start=np.array([start]))
        assert state is None
        start = False
        inside &= bool(env.action_space.contains(action))
        obs, _, terminated, truncated, info = env.step(action)
        infos.append(info)
        if terminated or truncated:
            env.close()
            return infos, inside


# --- registry and parsing -------------------------------------------------------------------


def test_registry_names():
    assert set(BASELINES) == {
        "experiment1",
        "experiment2",
        "constant",
        "obstacle_aware",
        "scaling",
        "gait_library",
        "speed_matched_library",
        "fastest_gait",
        "distance_gait",
        "thermal_pacing",
    }


def test_parse_baseline():
    assert parse_baseline("constant") == ("constant", {})
    assert parse_baseline("constant:step_length=0.5, clearance=0.08,step_time=1") == (
        "constant",
        {"step_length": 0.5, "clearance": 0.08, "step_time": 1.0},
    )
    with pytest.raises(ValueError, match="unknown baseline 'walk'"):
        parse_baseline("walk")
    with pytest.raises(ValueError, match="has no parameter 'speed'; it takes: step_length"):
        parse_baseline("constant:speed=1")
    with pytest.raises(ValueError, match="must be a number, got '1\\+1'"):
        parse_baseline("constant:step_length=1+1")
    with pytest.raises(ValueError, match="must be key=value"):
        parse_baseline("constant:0.5")
    with pytest.raises(ValueError, match="no parameter 'schedule'"):
        parse_baseline("experiment1:schedule=1")  # fixed by the registry


def test_parameters_outside_the_action_ranges_are_refused():
    with pytest.raises(ValueError, match="step_time must be in the env's action range"):
        make_baseline("constant:step_time=5", CONTEXT)
    with pytest.raises(ValueError, match="obstacle_aware needs an obstacle env"):
        make_baseline("obstacle_aware", _context("Exoped-v2"))


def test_context_from_env_and_from_vec_env_agree():
    for env_id in ENVS:
        venv = make_vec_env(env_id, n_envs=2)
        assert GaitContext.from_env(venv) == _context(env_id)
        venv.close()
    context = _context("ExopedObstacles-v2")
    assert context.dt == pytest.approx(0.02)
    assert context.toe > context.heel > 0
    assert context.obstacle_depth == pytest.approx(0.1)
    assert _context("Exoped-v2").obstacle_depth is None


def test_ankle_observation_layout_matches_the_env():
    """The baselines read ankle x relative to the hip at indices 17 and 19, scale 0.5 m."""
    env = gym.make("Exoped-v2")
    obs, _ = env.reset(seed=0)
    for _ in range(30):
        obs, *_ = env.step(np.array([0.5, 0.0, -0.5], dtype=np.float32))
    base = env.unwrapped
    hip_x = base.data.qpos[base.index.root_qpos[0]]
    ankles_x = base.data.site_xpos[base.index.ankle_sites, 0] - hip_x
    observed = obs[[OBS_RIGHT_ANKLE_X, OBS_LEFT_ANKLE_X]] * ANKLE_SCALE
    np.testing.assert_allclose(observed, ankles_x, atol=1e-9)


# --- predict() contract ---------------------------------------------------------------------


@pytest.mark.parametrize("spec", sorted(BASELINES))
def test_predict_shapes_dtype_and_bounds(spec):
    context = _context("ExopedObstacles-v2")
    space = gym.make("ExopedObstacles-v2").observation_space
    space.seed(0)
    policy = make_baseline(spec, context)
    single, state = policy.predict(space.sample())
    assert single.shape == (3,) and single.dtype == np.float32 and state is None
    batch = np.stack([space.sample() for _ in range(5)])
    for _ in range(3):
        actions, _ = policy.predict(batch, episode_start=np.zeros(5, dtype=bool))
        assert actions.shape == (5, 3) and actions.dtype == np.float32
        assert np.all(actions >= -1.0) and np.all(actions <= 1.0)


def test_predict_rejects_non_exoped_observations():
    with pytest.raises(ValueError, match="expects Exoped observations"):
        make_baseline("constant", CONTEXT).predict(np.zeros(5))
    with pytest.raises(ValueError, match="needs ExopedObstacles-v2 observations"):
        ObstacleAwareGait(CONTEXT).predict(np.zeros(N_BASE_OBS))


def test_constant_gait_maps_back_to_its_parameters():
    policy = ConstantGait(CONTEXT, 0.5, 0.08, 1.0)
    action, _ = policy.predict(np.zeros(N_BASE_OBS))
    values = CONTEXT.action_map.to_values(action.astype(np.float64))
    np.testing.assert_allclose(values, [0.5, 0.08, 1.0], atol=FLOAT32_VALUE)


def test_schedule_counts_time_per_env_and_resets_on_episode_start():
    policy = make_baseline("experiment1", CONTEXT)
    obs = np.zeros((2, N_BASE_OBS))
    ticks_to_2s = int(round(2.0 / CONTEXT.dt))
    for k in range(ticks_to_2s):
        actions, _ = policy.predict(obs, episode_start=np.array([k == 0, k == 0]))
    # Tick 100 (t = 2 s) is the first of the 4 s steps; env 0 starts a new episode instead.
    actions, _ = policy.predict(obs, episode_start=np.array([True, False]))
    values = CONTEXT.action_map.to_values(actions.astype(np.float64))
    np.testing.assert_allclose(values[0], [0.6, 0.1, 2.0], atol=FLOAT32_VALUE)
    np.testing.assert_allclose(values[1], [0.6, 0.1, 4.0], atol=FLOAT32_VALUE)
    policy.reset()
    actions, _ = policy.predict(obs[0])
    np.testing.assert_allclose(
        CONTEXT.action_map.to_values(actions.astype(np.float64)), [0.6, 0.1, 2.0], atol=1e-6
    )


@pytest.mark.parametrize("env_id", ENVS)
def test_baselines_under_a_vector_env_with_sb3_evaluate_policy(env_id):
    venv = make_vec_env(env_id, n_envs=2, seed=3, env_kwargs={"max_episode_steps": 40})
    specs = ["experiment1", "experiment2", "constant"] + (
        ["obstacle_aware"] if env_id == "ExopedObstacles-v2" else []
    )
    for spec in specs:
        rewards, lengths = evaluate_policy(
            make_baseline(spec, venv), venv, n_eval_episodes=4, return_episode_rewards=True
        )
        assert lengths == [40] * 4, spec
        assert all(np.isfinite(rewards)), spec
    venv.close()


# --- full episodes --------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize(
    "env_id, spec",
    [(e, s) for e in ENVS for s in ("experiment1", "experiment2", "constant")]
    + [("ExopedObstacles-v2", "obstacle_aware")],
)
def test_baselines_run_full_episodes_inside_the_action_space(env_id, spec):
    infos, inside = _run(env_id, spec, 0)
    assert inside
    assert len(infos) == exoped_env.MAX_EPISODE_STEPS or infos[-1]["fallen"]
    assert not any(i.get("physics_error") for i in infos)
    assert not any(i["action_clipped"] for i in infos)


@pytest.mark.parametrize(
    "experiment, schedule", [("experiment1", EXPERIMENT_1), ("experiment2", EXPERIMENT_2)]
)
def test_experiment_policy_through_the_env_reproduces_the_planned_schedule(experiment, schedule):
    """Parameters in force at every tick are the schedule's, and the env's planner follows
    the paper's walking pattern (``paper.gait_run``, an independent driver of the planner)
    to round-off, stride ends included."""
    duration = {"experiment1": 12.0, "experiment2": 11.2}[experiment]
    env = gym.make("Exoped-v2")
    base = env.unwrapped
    policy = make_baseline(experiment, env)
    n = int(round(duration / base.dt))
    obs, _ = env.reset(seed=0)
    params, planned, strides = [], [], []
    for k in range(n):
        action, _ = policy.predict(obs, episode_start=np.array([k == 0]))
        obs, _, terminated, truncated, info = env.step(action)
        params.append([info["step_length"], info["clearance"], info["step_time"]])
        planned.append(base.last_tick.planned_position[-1])
        strides.append(info["stride"])
        assert not terminated
    expected = [params_at(schedule, k * base.dt) for k in range(n)]
    np.testing.assert_allclose(
        params,
        [[p.step_length, p.clearance, p.step_time] for p in expected],
        atol=FLOAT32_VALUE,
    )
    run = paper.gait_run(experiment, GaitGenerator(base.gait.thigh, base.gait.shank), base.dt)
    np.testing.assert_allclose(planned, run.sample.position[:n], atol=1e-5)
    if experiment == "experiment1":
        # Strides end at 2, 6, 10 and 12 s: the tick ending then (index 99, 299, ...) reports
        # the next stride if the float32 action put ts a hair (~1e-7 s) short, else the one
        # after it does.
        first_ticks = np.flatnonzero(np.diff(strides)) + 1
        assert len(first_ticks) == 4
        assert np.all(np.abs(first_ticks - np.array([99, 299, 499, 599])) <= 1), first_ticks
    env.close()


# --- the obstacle-aware planner --------------------------------------------------------------


def _obs(swing: float, right_x: float, left_x: float, obstacles=()) -> np.ndarray:
    """A synthetic ExopedObstacles-v2 observation: swing leg, ankles, two obstacle slots."""
    obs = np.zeros(N_BASE_OBS + 4)
    obs[OBS_SWING] = swing
    obs[OBS_RIGHT_ANKLE_X], obs[OBS_LEFT_ANKLE_X] = right_x / 0.5, left_x / 0.5
    obs[N_BASE_OBS:] = [3.0, 0.0, 3.0, 0.0]
    for i, (distance, height) in enumerate(obstacles):
        obs[N_BASE_OBS + 2 * i], obs[N_BASE_OBS + 1 + 2 * i] = distance, height / 0.1
    return obs


def test_obstacle_aware_walks_the_nominal_gait_without_obstacles():
    policy = ObstacleAwareGait(CONTEXT)
    params = policy.plan_stride(_obs(1.0, -0.3, 0.0))
    np.testing.assert_allclose(params, [0.6, 0.12, 1.2])


def test_obstacle_aware_sees_obstacles_in_the_stance_foot_frame():
    policy = ObstacleAwareGait(CONTEXT)
    s0, obstacles = policy.obstacles(_obs(-1.0, 0.1, -0.2, [(0.5, 0.06)]))
    assert s0 == pytest.approx(-0.3)  # left swings, 0.3 m behind the right (stance) foot
    np.testing.assert_allclose(obstacles, [[0.4, 0.5, 0.06]])


def test_obstacle_aware_crosses_an_obstacle_in_reach_with_raised_clearance():
    policy = ObstacleAwareGait(CONTEXT)
    # Right swings from 0.35 m behind; the obstacle's near face 0.23 m ahead of the left
    # (stance) ankle: the toe (0.2 m) has a 3 cm gap, a full step lands past it.
    params = policy.plan_stride(_obs(1.0, -0.35, 0.0, [(0.23, 0.05)]))
    ls, hs, _ = params
    heel_at_landing = 0.5 * ls - CONTEXT.heel
    assert heel_at_landing >= 0.33 - policy.max_heel_on_top - 1e-9  # past (or on) the far face
    assert hs >= 0.05 / policy.peak_fraction + policy.height_margin - 1e-9


def test_obstacle_aware_stops_short_of_an_obstacle_out_of_reach():
    policy = ObstacleAwareGait(CONTEXT)
    params = policy.plan_stride(_obs(1.0, -0.3, 0.0, [(0.55, 0.08)]))
    ls, hs, _ = params
    toe_at_landing = 0.5 * ls + CONTEXT.toe
    assert toe_at_landing <= 0.55 - policy.toe_margin + 1e-9
    assert hs == pytest.approx(policy.nominal.clearance)  # nothing crossed this stride


def test_obstacle_aware_holds_its_parameters_through_a_stride():
    policy = ObstacleAwareGait(CONTEXT)
    first, _ = policy.predict(_obs(1.0, -0.3, 0.0), episode_start=np.array([True]))
    same_stride, _ = policy.predict(_obs(1.0, -0.2, 0.0, [(0.25, 0.08)]))
    np.testing.assert_array_equal(first, same_stride)
    next_stride, _ = policy.predict(_obs(-1.0, 0.0, -0.3, [(0.25, 0.08)]))
    assert not np.array_equal(first, next_stride)


@pytest.mark.slow
def test_obstacle_aware_beats_the_constant_gait_on_obstacles():
    seeds = (0, 1)
    # the planner over the constant gait: what it adds to that gait is the obstacle planning
    aware = [_run("ExopedObstacles-v2", "obstacle_aware:over=constant", s)[0] for s in seeds]
    constant = [_run("ExopedObstacles-v2", "constant", s)[0] for s in seeds]

    def returns(runs):
        return np.mean(
            [sum(sum(v for k, v in i.items() if k.startswith("reward_")) for i in r) for r in runs]
        )

    def distance(runs):
        return np.mean([r[-1]["x_position"] for r in runs])

    def trips(runs):
        return np.mean([r[-1]["trips"] for r in runs])

    assert returns(aware) > returns(constant)
    assert distance(aware) > distance(constant) + 1.0
    assert trips(aware) < trips(constant)


@pytest.mark.parametrize("height", [1.55, 1.95])
@pytest.mark.parametrize("speed", [0.1, 0.35])
@pytest.mark.parametrize("name", ["scaling", "gait_library"])
def test_speed_baselines_walk_small_and_tall_pilots_at_slow_and_fast_commands(name, height, speed):
    env = gym.make(
        "Exoped-v2",
        pilot_height_range=(height, height),
        pilot_bmi_range=(24.0, 24.0),
        speed_command_range=(speed, speed),
        stop_probability=0.0,
        max_episode_steps=750,
    )
    policy = make_baseline(name, env)
    obs, _ = env.reset(seed=0)
    speeds = []
    for k in range(750):
        action, _ = policy.predict(obs, episode_start=np.array([k == 0]))
        obs, _, terminated, truncated, info = env.step(action)
        assert not terminated, f"fell at tick {k}"
        speeds.append(info["walking_speed"])
    # after the first strides: the command, or the fastest the library walks this pilot
    # within the drives' rating (its gaits' measured speeds)
    reach = load_gait_library().speeds[np.searchsorted(load_gait_library().height_edges, height)]
    expected = min(speed, reach.max()) if name == "gait_library" else speed
    assert np.mean(speeds[250:]) == pytest.approx(expected, rel=0.2)


def test_scaling_rule_stands_on_a_stop_command_and_reads_the_layout_from_the_env():
    env = gym.make("Exoped-v2", speed_command_range=(0.2, 0.2), stop_probability=1.0)
    policy = make_baseline("scaling", env)
    assert policy._command is not None and policy._pilot_height_field is not None  # both observed
    silent = make_baseline("scaling", gym.make("Exoped-v2", speed_command_range=None))
    assert (
        silent._command is None and silent._pilot_height_field is not None
    )  # no command: not observed
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs, episode_start=np.array([True]))
    values = env.unwrapped.action_map.to_values(action.astype(np.float64))
    assert values[0] == pytest.approx(0.0, abs=1e-6)  # feet together


def test_gait_library_switches_at_stride_starts_by_band():
    # the mechanics, on the speed-matched 3 x 3 table (whose slowest command stands)
    env = gym.make(
        "Exoped-v2",
        pilot_height_range=(1.6, 1.9),
        pilot_bmi_range=(20.0, 28.0),
        speed_command_range=(0.1, 0.3),
    )
    policy = make_baseline("speed_matched_library", env)
    s = env.unwrapped.observation_structure
    obs, _ = env.reset(seed=0)
    obs = np.tile(obs, (3, 1))
    obs[:, s["pilot_height"].index.start] = [1.6, 1.75, 1.9]
    obs[:, s["speed_command"].index.start] = [0.0, 0.2, 0.3]
    action, _ = policy.predict(obs, episode_start=np.ones(3, dtype=bool))
    values = env.unwrapped.action_map.to_values(action.astype(np.float64))
    values[:, 0] *= np.array([1.6, 1.75, 1.9]) / 1.75  # each pilot's step length, m
    assert values[0, 0] == pytest.approx(0.0, abs=1e-6)  # a stop: feet together
    np.testing.assert_allclose(values[1], policy.gaits[1, 1], atol=1e-6)
    np.testing.assert_allclose(values[2], policy.gaits[2, 2], atol=1e-6)
    obs[:, s["speed_command"].index.start] = 0.1  # a new command, mid-stride: held
    again, _ = policy.predict(obs, episode_start=np.zeros(3, dtype=bool))
    np.testing.assert_array_equal(again, action)


def test_the_gait_library_is_the_table_chosen_by_return_and_walks_its_stop_band():
    env = gym.make("Exoped-v2")
    library, matched = (make_baseline(n, env) for n in ("gait_library", "speed_matched_library"))
    assert library.gaits.shape == (7, 10, 3) and matched.gaits.shape == (3, 3, 3)
    data = json.loads(LIBRARY_FILE.read_text())
    assert data["chosen_by"].startswith("the return of Exoped-v2's reward")
    s = env.unwrapped.observation_structure
    obs, _ = env.reset(seed=0)
    obs = np.tile(obs, (2, 1))
    obs[:, s["pilot_height"].index.start] = 1.75
    obs[:, s["speed_command"].index.start] = 0.0  # a stop: the band's gait chosen by return
    action, _ = library.predict(obs, episode_start=np.ones(2, dtype=bool))
    values = env.unwrapped.action_map.to_values(action[0].astype(np.float64))
    band = np.searchsorted(library.height_edges, 1.75, side="right")
    np.testing.assert_allclose(values, library.gaits[band, 0], atol=1e-6)
    assert library.gaits[band, 0, 0] > 0.0  # it walks (the speed-matched table stands)


def test_obstacle_aware_reads_only_the_obstacle_entries_of_the_observation():
    env = gym.make("ExopedObstacles-v2", n_obstacles_observed=2)
    obs, _ = env.reset(seed=0)
    for _ in range(60):
        obs, *_ = env.step(np.zeros(3))
    policy = make_baseline("obstacle_aware", env)
    _, obstacles = policy.obstacles(obs)
    course = env.unwrapped.core.tasks["obstacles"]
    # the speed command's and the pilot's entries, which follow, are no obstacles
    assert obstacles.shape[0] <= 2
    heights = set(np.round(course.obstacle_h[0], 12))
    assert all(round(h, 12) in heights for h in obstacles[:, 2])
