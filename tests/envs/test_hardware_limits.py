"""The simulated drives stay within what Exoped's hardware can do: voltage, current, heat, slip."""

from __future__ import annotations

import numpy as np
import pytest

from exoped_env.core.actuators import torque_limits
from exoped_env.core.drive_data import DriveParams
from exoped_env.core.experiments import EXPERIMENT_1, EXPERIMENT_1_DURATION, params_at
from exoped_env.core.gait_params import GaitParams
from exoped_env.envs.exoped import ExopedEnv

DRIVE = DriveParams()
TOLERANCE = 1e-6  # N m: round-off of the line and of MuJoCo's clamp
FASTEST = GaitParams(0.8, 0.2, 0.5)  # the longest and quickest steps of the action ranges
OVERLOAD = GaitParams(0.8, 0.06, 0.7)  # the best constant gait when only the peak was limited


def _action(env: ExopedEnv, params: GaitParams) -> np.ndarray:
    return np.clip(env.action_map.to_action(params), -1.0, 1.0)


def _excess_over_the_line(env: ExopedEnv, actions) -> float:
    """Largest amount (N m) by which any physics step's joint torque left the drive's bounds."""
    worst = -np.inf
    env.reset(seed=0)
    for action in actions:
        _, _, terminated, _, _ = env.step(action)
        tick = env.last_tick
        lower, upper = torque_limits(tick.joint_velocity, DRIVE)  # cold winding: the widest
        excess = np.maximum(tick.torque - upper, lower - tick.torque)
        worst = max(worst, float(excess.max()))
        if terminated:
            env.reset()
    return worst


def test_no_physics_step_exceeds_the_speed_torque_line():
    env = ExopedEnv()
    rng = np.random.default_rng(0)
    random = rng.uniform(-1.0, 1.0, (400, 3))
    assert _excess_over_the_line(env, random) <= TOLERANCE
    fastest = [_action(env, FASTEST)] * 400
    assert _excess_over_the_line(env, fastest) <= TOLERANCE


def test_the_line_check_catches_drives_limited_only_at_their_peak():
    env = ExopedEnv(drive_limits="peak_only")
    assert _excess_over_the_line(env, [_action(env, FASTEST)] * 400) > 1.0  # N m


def _winding_trace(env: ExopedEnv, params_of_tick, ticks: int):
    temperatures, limits = [], []
    env.reset(seed=0)
    for k in range(ticks):
        _, _, terminated, _, info = env.step(_action(env, params_of_tick(k * env.dt)))
        temperatures.append(info["winding_temperature"])
        limits.append(info["torque_limit"])
        if terminated:
            break
    return np.array(temperatures), np.array(limits)


def test_an_overloading_gait_heats_faster_than_experiment_1_and_is_derated_in_time():
    env = ExopedEnv()
    ticks = int(round(EXPERIMENT_1_DURATION / env.dt))
    paper, _ = _winding_trace(env, lambda t: params_at(EXPERIMENT_1, t), ticks)
    hot, limits = _winding_trace(env, lambda t: OVERLOAD, 3000)  # up to 60 s
    assert hot[ticks - 1].max() - 25.0 > 3.0 * (paper[ticks - 1].max() - 25.0)
    derated = np.flatnonzero((limits < DRIVE.peak_torque - 1e-9).any(axis=1))
    assert derated.size > 0  # the driver lowered its current limit...
    t_max = DRIVE.motor.max_winding_temperature
    assert hot.max() < t_max  # ...before any winding passed its maximum
    assert hot[derated[0]].max() >= DRIVE.derating_start - 1.0  # and not before it had to


def test_slip_is_zero_for_planted_feet():
    env = ExopedEnv()
    env.reset(seed=0)
    stand = _action(env, GaitParams(0.0, 0.02, 4.0))
    for _ in range(20):  # let the contacts settle
        env.step(stand)
    slip = sum(env.step(stand)[4]["slip"] for _ in range(80))
    assert slip < 1e-4  # m over 1.6 s, both feet (the soft contact's creep is not slip)


def test_slip_equals_the_sliding_of_dragged_feet():
    env = ExopedEnv(friction=0.05, arm_support=0.0)  # the arms would hold the pilot
    env.reset(seed=0)
    u = env.unwrapped
    stand = _action(env, GaitParams(0.0, 0.02, 4.0))
    heels = u.index.heel_sites
    start = u.data.site_xpos[heels, 0].copy()
    u.data.xfrc_applied[u.index.torso_body, 0] = 100.0  # N: drags the pilot forward
    slip = sum(env.step(stand)[4]["slip"] for _ in range(50))
    sliding = float((u.data.site_xpos[heels, 0] - start).sum())  # both feet, m
    assert sliding > 0.3
    assert slip == pytest.approx(sliding, rel=0.05)
