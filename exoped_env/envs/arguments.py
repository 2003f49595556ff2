"""The envs' keyword arguments as the tick's settings: reward weights, speed command, obstacles.

The env classes (``exoped_env.envs.exoped``) declare the keyword arguments with their defaults; this
module checks the task-level ones and groups them into ``RewardWeights``, ``SpeedCommand`` and
``ObstacleSettings``. The rest go to ``ExopedBatch`` as they are, which checks them (the
model's against ``exoped_env.model.spec.MODEL_BOUNDS``).
"""

from __future__ import annotations

from typing import Any

from exoped_env.core.checks import check_number, check_range
from exoped_env.core.rewards import RewardWeights
from exoped_env.model.spec import check_model_argument
from exoped_env.tasks.command import SpeedCommand
from exoped_env.tasks.obstacles import ObstacleSettings

#: The face's own keyword arguments (rendering, the decision interface), not the tick's.
FACE_KEYS = ("render_mode", "width", "height", "decision", "max_episode_ticks")
_MAX_WEIGHT = 1e6
#: keyword argument -> RewardWeights field, each a weight in [0, _MAX_WEIGHT]
_WEIGHTS = {
    "progress_weight": "progress",
    "smoothness_weight": "smoothness",
    "effort_weight": "effort",
    "heat_weight": "heat",
    "overload_weight": "overload",
    "slip_weight": "slip",
    "fall_penalty": "fall_penalty",
}
_COMMAND_KEYS = (
    "speed_command_range",
    "speed_command_period",
    "stop_probability",
    "speed_filter_time",
    "tracking_width",
    "tracking_weight",
)
_OBSTACLE_KEYS = (
    "n_obstacles",
    "obstacle_height_range",
    "obstacle_spacing_range",
    "first_obstacle_range",
    "obstacle_depth",
    "n_obstacles_observed",
    "trip_penalty",
)
_DEFAULT_TRIP_PENALTY = 5.0  # of the level task's RewardWeights (it never trips)
_MAX_OBSTACLES = 64


def speed_command(k: dict[str, Any]) -> SpeedCommand | None:
    """The speed command of the env keyword arguments ``k`` (None: ``speed_command_range``
    is None, no command)."""
    if k["speed_command_range"] is None:
        return None
    return SpeedCommand(
        speed_range=check_range("speed_command_range", k["speed_command_range"], 0.0, 1.0),
        period_range=check_range("speed_command_period", k["speed_command_period"], 0.2, 100.0),
        stop_probability=check_number("stop_probability", k["stop_probability"], 0.0, 1.0),
        filter_time=check_number("speed_filter_time", k["speed_filter_time"], 0.02, 10.0, "s"),
        tracking_width=check_number("tracking_width", k["tracking_width"], 1e-3, 10.0, "m/s"),
    )


def obstacle_settings(k: dict[str, Any]) -> ObstacleSettings:
    """The obstacle course of the env keyword arguments ``k``."""
    n = int(check_number("n_obstacles", k["n_obstacles"], 1, _MAX_OBSTACLES))
    return ObstacleSettings(
        n_obstacles=n,
        height_range=check_range("obstacle_height_range", k["obstacle_height_range"], 0.0, 0.25),
        spacing_range=check_range("obstacle_spacing_range", k["obstacle_spacing_range"], 0.2, 10.0),
        first_range=check_range("first_obstacle_range", k["first_obstacle_range"], 0.2, 10.0),
        depth=check_model_argument("obstacle_depth", k["obstacle_depth"]),
        n_observed=int(check_number("n_obstacles_observed", k["n_obstacles_observed"], 1, n)),
    )


def tick_arguments(k: dict[str, Any], *, obstacles: bool) -> dict[str, Any]:
    """``ExopedBatch``'s keyword arguments from an env's (all of them, the face's removed):
    with ``weights``, ``command`` and, for an obstacle task, ``obstacles``."""
    for name in _WEIGHTS:
        check_number(name, k[name], 0.0, _MAX_WEIGHT)
    check_number("jerk_scale", k["jerk_scale"], 1e-6, _MAX_WEIGHT, "m/s^3")
    command = speed_command(k)
    tracking = check_number("tracking_weight", k["tracking_weight"], 0.0, _MAX_WEIGHT)
    course, trip_penalty = None, _DEFAULT_TRIP_PENALTY
    if obstacles:
        course = obstacle_settings(k)
        trip_penalty = check_number("trip_penalty", k["trip_penalty"], 0.0, _MAX_WEIGHT)
    weights = RewardWeights(
        tracking=tracking,
        jerk_scale=k["jerk_scale"],
        trip_penalty=trip_penalty,
        **{field: k[name] for name, field in _WEIGHTS.items()},
    )
    dropped = {*_WEIGHTS, "jerk_scale", *_COMMAND_KEYS, *_OBSTACLE_KEYS}
    rest = {name: value for name, value in k.items() if name not in dropped}
    return {**rest, "obstacles": course, "command": command, "weights": weights}
