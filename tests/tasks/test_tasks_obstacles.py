"""The obstacle course on its own: settings, the course drawn, trips, recycling, readings."""

from __future__ import annotations

import numpy as np
import pytest

from exoped_env.envs.exoped import ExopedObstaclesEnv
from exoped_env.envs.face import make_core
from exoped_env.tasks.obstacles import ObstacleCourse, ObstacleSettings


def _course(n: int = 2, **kwargs) -> tuple[object, ObstacleCourse]:
    core = make_core(ExopedObstaclesEnv, kwargs, n_envs=n, nthread=1)
    core.reset(np.arange(n), list(range(n)))
    return core, core.tasks["obstacles"]


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("n_obstacles", 0),
        ("obstacle_height_range", (0.0, 0.3)),
        ("n_obstacles_observed", 7),
        ("obstacle_depth", 1.0),
        ("trip_penalty", -1.0),
    ],
)
def test_bad_settings_name_the_argument(name, value):
    with pytest.raises(ValueError, match=name):
        ObstacleSettings(**{name: value})


def test_the_course_is_drawn_within_its_ranges_and_placed_in_the_model():
    core, course = _course(2, n_obstacles=5)
    s = course.settings
    x, h = course.obstacle_x, course.obstacle_h
    assert np.all((x[:, 0] >= s.first_obstacle_range[0]) & (x[:, 0] <= s.first_obstacle_range[1]))
    gaps = np.diff(x, axis=1)
    assert np.all((gaps >= s.obstacle_spacing_range[0]) & (gaps <= s.obstacle_spacing_range[1]))
    assert np.all((h >= s.obstacle_height_range[0]) & (h <= s.obstacle_height_range[1]))
    mocap = core.physics.mocap_pos[:, core.index.obstacle_mocap]
    np.testing.assert_array_equal(mocap[:, :, 0], x)
    # the box (max height tall) sticks out of the floor by the obstacle's height
    np.testing.assert_allclose(mocap[:, :, 2] + 0.5 * core.index.obstacle_max_height, h)
    assert not np.array_equal(x[0], x[1])  # each env its own course


def _sensors(course: ObstacleCourse, n: int, hits: list[tuple[int, int, int, float]]):
    """Sensor rows of one physics step: (env, leg, obstacle, normal x) contacts."""
    data = np.zeros((n, 1, course.context.model.nsensordata))
    for env, leg, k, normal in hits:
        data[env, 0, course._found_cols[leg, k]] = 1.0
        data[env, 0, course._normal_cols[leg, k]] = normal
    return data


def test_a_frontal_contact_is_one_trip_per_leg_obstacle_and_stride():
    core, course = _course(2)
    stride = np.zeros(2, dtype=np.int64)
    hit = _sensors(course, 2, [(0, 0, 1, -0.9), (1, 1, 0, 0.2)])  # env 1: from above
    np.testing.assert_array_equal(course.count_trips(hit, stride), [1, 0])
    np.testing.assert_array_equal(course.count_trips(hit, stride), [0, 0])  # same stride
    both = _sensors(course, 2, [(0, 0, 1, -0.9), (0, 1, 1, 0.8)])
    np.testing.assert_array_equal(course.count_trips(both, stride), [1, 0])  # the other leg
    np.testing.assert_array_equal(course.count_trips(hit, stride + 1), [1, 0])  # a new stride
    np.testing.assert_array_equal(course.trips, [3, 0])


def test_obstacles_left_behind_move_ahead_of_the_course_only_in_stepped_envs():
    core, course = _course(2, n_obstacles=3)
    course.obstacle_x[:, 0] = -5.0  # far behind both feet
    before = course.obstacle_x.copy()
    course.end_tick(np.array([False, True]), core.rngs)
    np.testing.assert_array_equal(course.obstacle_x[0], before[0])  # env 0 not stepped
    gap = course.obstacle_x[1, 0] - before[1].max()
    low, high = course.settings.obstacle_spacing_range
    assert low <= gap <= high
    assert core.physics.mocap_pos[1, core.index.obstacle_mocap[0], 0] == course.obstacle_x[1, 0]


def test_the_readings_are_the_next_near_faces_within_the_sensor_range():
    core, course = _course(1, n_obstacles=3, n_obstacles_observed=2)
    depth = course.settings.obstacle_depth
    course.obstacle_x[0] = [0.9, 2.0, 4.5]  # the third is beyond the sensor's 3 m
    course.obstacle_x[0, 2] = 1.5 + 3.0 + 0.5 * depth + 1.0
    course.obstacle_h[0] = [0.03, 0.04, 0.05]
    obs = np.zeros((1, core.n_obs))
    course.observe(obs, core.tick_state())
    hip = core.physics.qpos[0, core.index.root_qpos[0]]
    start = core.observation_structure["obstacle_0_distance"].index.start
    np.testing.assert_allclose(
        obs[0, start : start + 4], [0.9 - depth / 2 - hip, 0.03, 2.0 - depth / 2 - hip, 0.04]
    )
    course.obstacle_x[0, 1] = 10.0  # now out of range: the sensor's range and height 0
    course.observe(obs, core.tick_state())
    np.testing.assert_allclose(obs[0, start + 2 : start + 4], [3.0, 0.0])
