"""Exoped's joint drives: torque limits, current, power, housing heat, derating (plain numpy).

The drive data (motor, gearhead, driver, thermal figures and their sources) are in
``exoped_env.core.drive_data``; this module computes with them.

How the simulation uses this (``exoped_env.model.spec.build_spec``): each joint is driven by
MuJoCo's own DC motor actuator (``dcmotor``), which runs, at every physics step and inside
``mj_step``, the driver's PID on position and velocity setpoints (integral clamped), the
voltage clamp at the supply voltage (which is the speed-torque line), the current limit, and a
winding thermal node whose resistance rises with temperature. ``DriveParams.dcmotor`` gives its
motor-side settings.
MuJoCo's gear is ideal (one ratio for torque and speed), so the gear efficiency eta is folded into
an effective terminal resistance R / eta: stall torque, the speed-torque slope, the no-load speed
and the current per joint torque are then those of the table (in the driving quadrant; braking
is charged the same, a conservative choice), and the thermal node's resistance and capacitance
are scaled by 1 / eta and eta so that the winding heats as the real one. What MuJoCo does not
model stays here, in numpy, once per control tick: the housing, a second and slower thermal node
between the winding and the ambient (``HousingNode``), and the driver's derating of the current
limit as the winding nears its maximum temperature (``derated_torque_limit``).

Sign conventions: joint torque and velocity as in the MuJoCo model (see ``exoped_env.model.spec``);
the order of the four actuated joints is right hip, right knee, left hip, left knee.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exoped_env.core.checks import check_positive
from exoped_env.core.drive_data import DriveParams

__all__ = [
    "HousingNode",
    "TorqueLimits",
    "copper_loss",
    "derated_torque_limit",
    "electrical_power",
    "motor_current",
    "power_from_current",
    "thermal_step_response",
    "torque_limits",
    "winding_resistance",
]


class TorqueLimits(NamedTuple):
    """Joint torque bounds (N m): lower <= 0 <= upper."""

    lower: NDArray[np.float64]
    upper: NDArray[np.float64]


def torque_limits(joint_velocity: ArrayLike, drive: DriveParams | None = None) -> TorqueLimits:
    """Joint torque the drive can give at a joint velocity (rad/s): peak current and voltage.

    Driving along the motion, the back-EMF leaves (U - k_t omega_motor) / R of current: the
    bound is min(peak, stall_torque - torque_speed_slope |velocity|), 0 beyond the no-load speed.
    Against the motion (braking) the back-EMF helps, and only the peak limit applies. With the
    defaults the voltage bound falls below the 180 N m peak above 1.56 rad/s and reaches 0 at
    2.52 rad/s. Vectorised.
    """
    drive = DriveParams() if drive is None else drive
    vel = np.asarray(joint_velocity, dtype=np.float64)
    peak = drive.peak_torque
    along = np.clip(drive.stall_torque - drive.torque_speed_slope * np.abs(vel), 0.0, peak)
    upper = np.where(vel > 0.0, along, peak)
    lower = -np.where(vel < 0.0, along, peak)
    return TorqueLimits(lower, upper)


def _motor_torque(
    joint_torque: NDArray[np.float64], joint_velocity: NDArray[np.float64], drive: DriveParams
) -> NDArray[np.float64]:
    """Motor torque (N m) that gives joint_torque: the gear loses power in either direction."""
    eta = drive.gear_efficiency
    driving = joint_torque * joint_velocity >= 0.0  # the motor delivers power (or holds)
    return joint_torque * np.where(driving, 1.0 / (eta * drive.gear_ratio), eta / drive.gear_ratio)


def motor_current(
    joint_torque: ArrayLike,
    joint_velocity: ArrayLike = 0.0,
    drive: DriveParams | None = None,
) -> NDArray[np.float64]:
    """Motor current (A, signed) for a joint torque (N m) at a joint velocity (rad/s).

    When the motor drives the joint (torque and velocity of the same sign, or at rest) it
    supplies joint_torque / (ratio x efficiency); when the joint back-drives the motor it only
    needs joint_torque x efficiency / ratio. Vectorised: any broadcastable shapes.
    """
    drive = DriveParams() if drive is None else drive
    tau = np.asarray(joint_torque, dtype=np.float64)
    vel = np.asarray(joint_velocity, dtype=np.float64)
    return _motor_torque(tau, vel, drive) / drive.motor.torque_constant


def copper_loss(
    joint_torque: ArrayLike,
    joint_velocity: ArrayLike = 0.0,
    drive: DriveParams | None = None,
) -> NDArray[np.float64]:
    """Winding (Joule) loss R I^2 (W, >= 0) per joint; see motor_current."""
    drive = DriveParams() if drive is None else drive
    current = motor_current(joint_torque, joint_velocity, drive)
    return drive.motor.terminal_resistance * current**2


def electrical_power(
    joint_torque: ArrayLike,
    joint_velocity: ArrayLike,
    drive: DriveParams | None = None,
) -> NDArray[np.float64]:
    """Electrical power into each motor (W, signed): copper loss + back-EMF power.

    P = R I^2 + k_t I omega_motor with omega_motor = ratio x joint_velocity. When driving this is
    copper loss + joint_torque x joint_velocity / efficiency; a negative value is power the joint
    returns (regeneration). Clip it at 0 for a driver that cannot regenerate. Friction and iron
    losses of the motor are neglected.
    """
    drive = DriveParams() if drive is None else drive
    vel = np.asarray(joint_velocity, dtype=np.float64)
    current = motor_current(joint_torque, vel, drive)
    return power_from_current(current, vel, drive)


def power_from_current(
    current: NDArray[np.float64], joint_velocity: NDArray[np.float64], drive: DriveParams
) -> NDArray[np.float64]:
    """Electrical power (W, signed) from the motor currents of motor_current: see electrical_power.

    P = R I^2 + k_t I omega_motor = I (R I + k_t ratio joint_velocity).
    """
    motor = drive.motor
    return current * (
        motor.terminal_resistance * current
        + (motor.torque_constant * drive.gear_ratio) * joint_velocity
    )


def winding_resistance(temperature: ArrayLike, drive: DriveParams) -> NDArray[np.float64]:
    """Terminal resistance (Ohm) at a winding temperature (deg C): R (1 + alpha (T - T_ref))."""
    motor = drive.motor
    t = np.asarray(temperature, dtype=np.float64)
    return motor.terminal_resistance * (
        1.0 + motor.resistance_tempcoef * (t - motor.reference_temperature)
    )


def derated_torque_limit(temperature: ArrayLike, drive: DriveParams) -> NDArray[np.float64]:
    """Joint torque limit (N m) of the driver at a winding temperature (deg C).

    The peak torque up to ``derating_start``, falling linearly to the continuous torque at
    ``derating_end`` and to 0 at the motor's maximum winding temperature, as a servo driver's
    I2t protection lowers its current limit. Vectorised.
    """
    t_max = drive.motor.max_winding_temperature
    return np.interp(
        np.asarray(temperature, dtype=np.float64),
        (drive.derating_start, drive.derating_end, t_max),
        (drive.peak_torque, drive.continuous_torque, 0.0),
    )


class HousingNode:
    """The motor housing: the thermal node between the winding and the ambient (numpy).

    MuJoCo's ``dcmotor`` integrates one node per motor, the winding, whose heat flows through
    the winding-housing resistance R1 to its ambient temperature. The real path goes on through
    the housing (heat capacity C_h, resistance R2 to the ambient), which warms over minutes
    and so raises the winding's temperature. Once per control tick of length ``dt`` this class

    - integrates the housing's rise h above ambient exactly for the tick, with the winding's
      mean rise w over the tick held: C_h dh/dt = (w - h) / R1 - h / R2;
    - returns the heat the housing sends back into the winding node, as the change of the
      winding's rise over the tick, dt h / (R1 C_w) = dt h / tau_w, which MuJoCo's node (whose
      sink is the ambient) leaves out.

    Together these integrate the two-node model (winding and housing, the catalogue's two
    resistances and time constants) with an error of order dt / tau_w in the coupling.
    Arrays have any shape (e.g. (N, 4) for N envs and four motors).
    """

    def __init__(self, drive: DriveParams, dt: float) -> None:
        check_positive("dt", dt, "s")
        motor = drive.motor
        r1, r2 = motor.thermal_resistance_winding, motor.thermal_resistance_housing
        c_h = motor.housing_capacitance
        rate = (1.0 / r1 + 1.0 / r2) / c_h  # 1/s, the housing's own decay rate
        self.dt = float(dt)
        self._decay = math.exp(-rate * self.dt)
        self._gain = (1.0 / r1) / (1.0 / r1 + 1.0 / r2)  # h_inf = gain * w
        self._feedback = self.dt / motor.winding_time_constant

    def step(
        self, housing_rise: NDArray[np.float64], winding_rise: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(new housing rise, change of the winding rise) after one tick; rises in K."""
        target = self._gain * winding_rise
        new = target + (housing_rise - target) * self._decay
        return new, self._feedback * housing_rise


def thermal_step_response(
    copper_loss: float, time: ArrayLike, drive: DriveParams
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Closed-form rise (K) of the winding and of the housing for a constant copper loss (W).

    The linear two-node model of :class:`HousingNode`, started at the ambient: C_w w' = P -
    (w - h) / R1, C_h h' = (w - h) / R1 - h / R2. Returns (w(t), h(t)) for the times given.
    With a temperature-independent resistance, a constant current gives a constant loss.
    """
    motor = drive.motor
    r1, r2 = motor.thermal_resistance_winding, motor.thermal_resistance_housing
    c_w, c_h = motor.winding_capacitance, motor.housing_capacitance
    a = np.array(
        [[-1.0 / (r1 * c_w), 1.0 / (r1 * c_w)], [1.0 / (r1 * c_h), -(1.0 / r1 + 1.0 / r2) / c_h]]
    )
    steady = np.array([copper_loss * (r1 + r2), copper_loss * r2])
    rates, vectors = np.linalg.eig(a)
    weights = np.linalg.solve(vectors, -steady)  # x(0) = 0
    t = np.asarray(time, dtype=np.float64)
    x = steady[:, None] + vectors @ (weights[:, None] * np.exp(np.outer(rates, t.ravel())))
    return x[0].reshape(t.shape), x[1].reshape(t.shape)
