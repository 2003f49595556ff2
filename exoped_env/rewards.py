"""Reward terms of the exoped environments, one function per term (plain numpy).

Each term is computed over one control tick from arrays of its physics substeps; the
environment multiplies it by its weight and reports it in ``info`` as ``reward_<name>``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from exoped_env.actuators import DriveParams, electrical_power, power_from_current

EffortMeasure = Literal["electrical", "torque"]


def progress(x_before: float, x_after: float, dt: float) -> float:
    """Mean forward velocity of the pelvis over the tick (m/s)."""
    return (x_after - x_before) / dt


def smoothness(jerk: np.ndarray, cap: float = np.inf) -> float:
    """Minus the mean over the tick of the summed squared jerk of the planned trajectories.

    ``jerk``: ``(n_substeps, 6)`` in m/s^3; result in m^2/s^6, in ``[-cap, 0]``. The cap keeps
    one abrupt re-plan (a cut of the step time can ask for 1e6 m/s^3) from dwarfing every
    other term of an episode's return.
    """
    jerk = np.ascontiguousarray(jerk)
    return -min(float(np.vdot(jerk, jerk)) / jerk.shape[0], cap)


def effort(
    torque: np.ndarray,
    joint_velocity: np.ndarray,
    measure: EffortMeasure = "electrical",
    drive: DriveParams | None = None,
    current: np.ndarray | None = None,
) -> float:
    """Minus the mean actuator effort over the tick (<= 0).

    ``"electrical"``: electrical power drawn by the four motors (W), regeneration not credited
    (a driver without regenerative braking). ``"torque"``: summed squared joint torque
    (N^2 m^2). ``torque`` and ``joint_velocity`` are ``(n_substeps, 4)``; ``current``, the
    motor currents of ``actuators.motor_current`` for them, saves computing them again.
    """
    n = torque.shape[0]
    if measure == "electrical":
        drive = DriveParams() if drive is None else drive
        if current is None:
            power = electrical_power(torque, joint_velocity, drive)
        else:
            power = power_from_current(current, joint_velocity, drive)
        return -float(np.maximum(power, 0.0).sum()) / n
    torque = np.ascontiguousarray(torque)
    return -float(np.vdot(torque, torque)) / n
