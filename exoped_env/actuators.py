"""Exoped's joint drives (motor + gearhead) and the joint PID.

Plain numpy, no MuJoCo: a robot controller could import this module as it is.

Exoped drives its four joints (hips and knees) with maxon "EC 90 flat" brushless motors fed by
36 V, each coupled with a 1:135 gearhead, under a PID loop per joint (paper, Section II). The
paper gives no other drive data; the numbers below are the catalogue values of the 90 W EC 90
flat and the assumptions needed to close the model. This table and the dataclass defaults below
are the only place they are written.

========================  ===============  ===========================================  ========
Quantity                  Value            Source                                       Status
========================  ===============  ===========================================  ========
Motor                     EC 90 flat,      paper, Section II                            given
                          90 W, Hall
                          sensors
Nominal voltage           36 V             paper, Section II ("fed by 36V")             given
Nominal (max. continuous) 0.444 N m        maxon catalogue, EC 90 flat 90 W, order      second-
torque                                     no. 323772 (later editions; the April 2006   hand
                                           provisional sheet lists 0.387 N m)
Rotor inertia             3060 g cm^2      same sheet (winding-independent)             second-
                                                                                        hand
Torque constant           0.1058 N m/A     derived: 323772 (24 V, 70.5 mN m/A) x 36/24  derived
Terminal resistance       0.817 Ohm        derived: 323772 (0.363 Ohm) x (36/24)^2      derived
No-load speed             3190 rpm         derived: same as 323772 at its 24 V          derived
Max. permissible speed    5000 rpm         not confirmed; above the no-load speed, so   assumed
                                           the no-load speed is the binding limit
Gear ratio                135              paper, Section II                            given
Gear efficiency           0.75             typical of a 3-stage planetary gearhead      assumed
                                           (70-80 %); the paper does not name it
Peak / continuous current 4                driver current limit, short-time overload    assumed
                                           (not a thermal model). For scale: a 15 A
                                           peak driver would allow 3.6x the 4.2 A
                                           nominal current
========================  ===============  ===========================================  ========

"Second-hand": read from public transcriptions of the maxon sheet (the 24 V and 48 V windings,
rotor inertia, torque constants and resistances agree between two independent ones), not from
maxon's own PDF. The 24 V winding 323772: 70.5 mN m/A, 0.363 Ohm (0.343 Ohm in one source),
135 rpm/V, 3190 rpm no-load; the 48 V winding 244879: 217 mN m/A, 2.30 Ohm, 2080 rpm no-load.

No 36 V winding of the 90 W EC 90 flat could be confirmed in the catalogue sheets found (24 V:
323772, 48 V: 244879). The 36 V winding here is the 24 V winding rewound with 1.5x the turns:
the torque constant scales by 1.5 and the resistance by 1.5^2, so the motor constant
k_M = k_t / sqrt(R) = 0.117 N m/sqrt(W), the copper loss at a given torque, the stall torque and
the no-load speed at nominal voltage are those of 323772. (The 48 V winding 244879 has
k_M = 0.143 N m/sqrt(W): its copper loss at a given torque is 33 % lower.) If instead the paper's
motors were the 24 V winding fed by 36 V, the copper loss per torque is the same and only the
speed limits rise (4860 rpm no-load, joint 3.8 rad/s instead of 2.5 rad/s).

Derived joint values (defaults): continuous torque 45.0 N m, peak torque 179.8 N m, reflected
rotor inertia 5.58 kg m^2 (rotor inertia x 135^2; the gearhead's own inertia, ~0.1 % of it, is
neglected), max joint speed 2.47 rad/s. The 36 V supply bounds the torque along the motion by
the speed-torque line 472 N m - 187 N m s/rad x |velocity| (``torque_limits``): below the peak
torque above 1.56 rad/s. Motor friction and iron losses are neglected.

Sign conventions: joint torque and velocity as in the MuJoCo model (see model.py); the order of
the four actuated joints is right hip, right knee, left hip, left knee.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "DEFAULT_KD",
    "DEFAULT_KI",
    "DEFAULT_KP",
    "JOINT_NAMES",
    "PHYSICS_DT",
    "DriveParams",
    "JointPID",
    "TickPID",
    "MotorParams",
    "TorqueLimits",
    "copper_loss",
    "electrical_power",
    "motor_current",
    "power_from_current",
    "torque_limits",
]

JOINT_NAMES: tuple[str, ...] = ("hip_r", "knee_r", "hip_l", "knee_l")
"""The actuated joints, in the order of every 4-vector of this module and of the model."""

_RPM = 2.0 * math.pi / 60.0  # rad/s per rpm
_G_CM2 = 1e-7  # kg m^2 per g cm^2
_WINDING_SCALE = 36.0 / 24.0  # turns ratio of the 36 V winding to the 24 V winding 323772

PHYSICS_DT = 0.001  # s, default physics step (the model's and the PID's)
# Default PID gains. With the reflected rotor inertia (~5.6 kg m^2; 6-8 kg m^2 with the leg) they
# give ~3.5 Hz closed-loop bandwidth, damping ratio ~1.1-1.3, and 1 ms steps far from
# instability. On the MuJoCo model with the torso hung up (tests/test_model.py), a 0.5 Hz swing
# (hip 0..46 deg, knee 0..-57 deg) is tracked to 0.16 / 0.23 deg RMS, a 1 Hz one to 1.0 / 0.7 deg
# (~150 N m peak). To be re-tuned against the full gait.
#: Default joint PID gains (the env's defaults too).
DEFAULT_KP = 4000.0  # N m/rad
DEFAULT_KI = 4000.0  # N m/(rad s)
DEFAULT_KD = 400.0  # N m s/rad


def _check_positive(name: str, value: float, unit: str) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be finite and > 0 {unit}, got {value!r}")


@dataclass(frozen=True)
class MotorParams:
    """One brushless motor: maxon EC 90 flat, 90 W, 36 V winding (see the module table).

    All fields are SI: N m, N m/A, Ohm, kg m^2, V, rad/s.
    """

    name: str = "maxon EC 90 flat 90 W, 36 V winding (derived from 323772)"
    nominal_torque: float = 0.444  # N m, max. continuous torque
    torque_constant: float = 0.0705 * _WINDING_SCALE  # N m/A
    terminal_resistance: float = 0.363 * _WINDING_SCALE**2  # Ohm, phase to phase
    rotor_inertia: float = 3060.0 * _G_CM2  # kg m^2
    nominal_voltage: float = 36.0  # V
    no_load_speed: float = 3190.0 * _RPM  # rad/s, at the nominal voltage
    max_speed: float = 5000.0 * _RPM  # rad/s, max. permissible speed (not confirmed)

    def __post_init__(self) -> None:
        _check_positive("nominal_torque", self.nominal_torque, "N m")
        _check_positive("torque_constant", self.torque_constant, "N m/A")
        _check_positive("terminal_resistance", self.terminal_resistance, "Ohm")
        _check_positive("rotor_inertia", self.rotor_inertia, "kg m^2")
        _check_positive("nominal_voltage", self.nominal_voltage, "V")
        _check_positive("no_load_speed", self.no_load_speed, "rad/s")
        _check_positive("max_speed", self.max_speed, "rad/s")

    @property
    def nominal_current(self) -> float:
        """Max. continuous current (A): nominal torque / torque constant."""
        return self.nominal_torque / self.torque_constant

    @property
    def motor_constant(self) -> float:
        """k_M = k_t / sqrt(R) (N m/sqrt(W)): copper loss is (torque / k_M)^2."""
        return self.torque_constant / math.sqrt(self.terminal_resistance)


@dataclass(frozen=True)
class DriveParams:
    """Motor + gearhead + driver current limit of one Exoped joint (see the module table)."""

    motor: MotorParams = field(default_factory=MotorParams)
    gear_ratio: float = 135.0  # motor turns per joint turn
    gear_efficiency: float = 0.75  # 0..1, assumed
    peak_current_ratio: float = 4.0  # peak / continuous current of the driver, assumed

    def __post_init__(self) -> None:
        _check_positive("gear_ratio", self.gear_ratio, "")
        if not (math.isfinite(self.gear_efficiency) and 0.0 < self.gear_efficiency <= 1.0):
            raise ValueError(f"gear_efficiency must be in (0, 1], got {self.gear_efficiency!r}")
        if not (math.isfinite(self.peak_current_ratio) and self.peak_current_ratio >= 1.0):
            raise ValueError(
                f"peak_current_ratio must be finite and >= 1, got {self.peak_current_ratio!r}"
            )

    @property
    def continuous_torque(self) -> float:
        """Continuous joint torque limit (N m): nominal motor torque x ratio x efficiency."""
        return self.motor.nominal_torque * self.gear_ratio * self.gear_efficiency

    @property
    def peak_torque(self) -> float:
        """Peak joint torque limit (N m): continuous limit x peak current ratio."""
        return self.continuous_torque * self.peak_current_ratio

    @property
    def reflected_inertia(self) -> float:
        """Rotor inertia seen at the joint (kg m^2): rotor inertia x ratio^2 (MuJoCo armature)."""
        return self.motor.rotor_inertia * self.gear_ratio**2

    @property
    def max_joint_speed(self) -> float:
        """Joint speed limit (rad/s): the lower of no-load and permissible motor speed / ratio."""
        return min(self.motor.no_load_speed, self.motor.max_speed) / self.gear_ratio

    @property
    def stall_torque(self) -> float:
        """Joint torque (N m) the nominal voltage drives through the winding at standstill.

        tau = ratio x efficiency x k_t x U / R; with the speed-torque slope it gives the joint
        torque the voltage allows at speed (see torque_limits).
        """
        motor = self.motor
        current = motor.nominal_voltage / motor.terminal_resistance
        return self.gear_ratio * self.gear_efficiency * motor.torque_constant * current

    @property
    def torque_speed_slope(self) -> float:
        """Loss of available joint torque per joint speed (N m s/rad): ratio^2 eta k_t^2 / R."""
        motor = self.motor
        kt2 = motor.torque_constant**2
        return self.gear_ratio**2 * self.gear_efficiency * kt2 / motor.terminal_resistance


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


def _joint_array(name: str, value: ArrayLike, n: int, unit: str, positive: bool) -> list[float]:
    """A scalar or an n-vector as a list of n floats, checked finite and >= 0 (or > 0)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got shape {arr.shape}")
    bound = "> 0" if positive else ">= 0"
    for i, v in enumerate(arr.tolist()):
        if not math.isfinite(v) or v < 0.0 or (positive and v == 0.0):
            where = name if n == 1 else f"{name}[{i}] ({JOINT_NAMES[i] if n == 4 else i})"
            raise ValueError(f"{where} must be finite and {bound} {unit}, got {v!r}")
    return arr.tolist()


def _readonly(values: list[float]) -> NDArray[np.float64]:
    out = np.array(values)
    out.flags.writeable = False
    return out


class _Gains(NamedTuple):
    """Validated per-joint PID settings (lists of floats), shared by both PID classes."""

    kp: list[float]
    ki: list[float]
    kd: list[float]
    torque_limit: list[float]
    integral_limit: list[float]
    integral_bound: list[float]  # rad s: |integral| <= integral_limit / ki (0 where ki = 0)


def _gains(
    kp: ArrayLike,
    ki: ArrayLike,
    kd: ArrayLike,
    torque_limit: ArrayLike | None,
    integral_limit: ArrayLike | None,
    drive: DriveParams,
    n: int,
) -> _Gains:
    kp_ = _joint_array("kp", kp, n, "N m/rad", positive=False)
    ki_ = _joint_array("ki", ki, n, "N m/(rad s)", positive=False)
    kd_ = _joint_array("kd", kd, n, "N m s/rad", positive=False)
    limit = drive.peak_torque if torque_limit is None else torque_limit
    limit_ = _joint_array("torque_limit", limit, n, "N m", positive=True)
    ilimit = limit_ if integral_limit is None else integral_limit
    ilimit_ = _joint_array("integral_limit", ilimit, n, "N m", positive=False)
    bounds = [il / k if k > 0.0 else 0.0 for il, k in zip(ilimit_, ki_, strict=True)]
    return _Gains(kp_, ki_, kd_, limit_, ilimit_, bounds)


class JointPID:
    """Joint-space PID of the actuated joints, run at the physics rate (paper, Fig. 2).

    torque = kp e + ki integral(e dt) + kd (ref_vel - qvel),   e = ref - qpos,

    saturated at +-torque_limit per joint (and, if voltage_limited, by the speed-torque line).
    Anti-windup: the integral is clamped so that its term |ki integral| never exceeds
    integral_limit, and it does not integrate while the output is saturated in the direction of
    the error (conditional integration).

    The integral is the rectangle rule over the constant step dt: time is passed in at
    construction, never read from a clock. Call it once per physics step.

    Args:
        kp: proportional gain, N m/rad (scalar or one per joint).
        ki: integral gain, N m/(rad s).
        kd: derivative gain on the velocity error, N m s/rad.
        dt: physics step, s.
        torque_limit: output saturation, N m; default: the drive's peak joint torque.
        integral_limit: bound on |ki integral|, N m; default: torque_limit.
        drive: drive parameters for the default torque limit and the voltage limit.
        n_joints: number of joints (4: right hip, right knee, left hip, left knee).
        voltage_limited: also bound the torque along the motion by the drive's speed-torque
            line (see torque_limits): the 36 V supply cannot push the motor past its no-load
            speed. Off by default: the bound is then +-torque_limit only.

    Attributes:
        saturated: bool array, which joints' output was clipped at the last call.
        integral: the integrals of the error (rad s), a copy.
        kp, ki, kd, torque_limit, integral_limit: per-joint read-only arrays; to change a gain,
            build a new JointPID.
    """

    def __init__(
        self,
        kp: ArrayLike = DEFAULT_KP,
        ki: ArrayLike = DEFAULT_KI,
        kd: ArrayLike = DEFAULT_KD,
        dt: float = PHYSICS_DT,
        torque_limit: ArrayLike | None = None,
        integral_limit: ArrayLike | None = None,
        drive: DriveParams | None = None,
        n_joints: int = len(JOINT_NAMES),
        voltage_limited: bool = False,
    ) -> None:
        if not (isinstance(n_joints, int) and n_joints >= 1):
            raise ValueError(f"n_joints must be an int >= 1, got {n_joints!r}")
        _check_positive("dt", float(dt), "s")
        n = n_joints
        drive = DriveParams() if drive is None else drive
        self.dt = float(dt)
        kp_, ki_, kd_, limit_, ilimit_, bounds = _gains(
            kp, ki, kd, torque_limit, integral_limit, drive, n
        )
        self._params = tuple(zip(kp_, ki_, kd_, limit_, bounds, strict=True))
        # Read-only views for inspection: the gains are fixed at construction.
        self.kp, self.ki, self.kd = _readonly(kp_), _readonly(ki_), _readonly(kd_)
        self.torque_limit, self.integral_limit = _readonly(limit_), _readonly(ilimit_)
        self.n_joints = n
        self.voltage_limited = bool(voltage_limited)
        self._stall_torque = drive.stall_torque
        self._torque_speed_slope = drive.torque_speed_slope
        self._integral = [0.0] * n
        self._saturated = [False] * n
        self._torque = np.zeros(n)

    def reset(self) -> None:
        """Zero the integrals and the saturation flags (start of an episode)."""
        self._integral = [0.0] * self.n_joints
        self._saturated = [False] * self.n_joints
        self._torque[:] = 0.0

    @property
    def saturated(self) -> NDArray[np.bool_]:
        return np.array(self._saturated, dtype=bool)

    @property
    def integral(self) -> NDArray[np.float64]:
        return np.array(self._integral)

    def __call__(
        self,
        ref: NDArray[np.float64],
        ref_vel: NDArray[np.float64],
        qpos: NDArray[np.float64],
        qvel: NDArray[np.float64],
        out: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """Joint torques (N m) for references ref (rad), ref_vel (rad/s) and the joint state.

        The four inputs are float arrays of length n_joints (a wrong length raises ValueError;
        the values are not checked: this runs every 1 ms).
        The torques are written into out if given (e.g. MjData.ctrl) and returned; otherwise
        into an internal array that the next call overwrites (copy it to keep it).
        """
        # A scalar loop: for 4 joints it takes ~3 us, the same logic as ~20 in-place numpy ufunc
        # calls (out=...) ~19 us, each call costing ~1 us on arrays this small.
        dt = self.dt
        integral = self._integral
        saturated = self._saturated
        voltage_limited = self.voltage_limited
        stall, slope = self._stall_torque, self._torque_speed_slope
        torques = []
        for i, (r, rv, q, qv, (kp, ki, kd, limit, bound)) in enumerate(
            zip(
                ref.tolist(),
                ref_vel.tolist(),
                qpos.tolist(),
                qvel.tolist(),
                self._params,
                strict=True,
            )
        ):
            upper, lower = limit, -limit
            if voltage_limited and qv != 0.0:
                along = stall - slope * (qv if qv > 0.0 else -qv)
                along = 0.0 if along < 0.0 else along
                if qv > 0.0 and along < upper:
                    upper = along
                elif qv < 0.0 and along < limit:
                    lower = -along
            err = r - q
            pd = kp * err + kd * (rv - qv)
            acc = integral[i]
            before = pd + ki * acc
            # Integrate unless the output is already saturated in the direction of the error.
            if (err > 0.0 and before < upper) or (err < 0.0 and before > lower):
                acc += err * dt
                if acc > bound:
                    acc = bound
                elif acc < -bound:
                    acc = -bound
                integral[i] = acc
            u = pd + ki * acc
            if u > upper:
                u = upper
                saturated[i] = True
            elif u < lower:
                u = lower
                saturated[i] = True
            else:
                saturated[i] = False
            torques.append(u)
        if out is None:
            out = self._torque
        out[:] = torques
        return out


class TickPID:
    """The joint PID of :class:`JointPID`, split for a simulator that runs its PD part.

    A physics engine whose actuators compute, at every physics step,

        torque = clip(u - kp q - kd qdot, -torque_limit, +torque_limit)

    (MuJoCo general actuators with gain 1 and bias ``[0, -kp, -kd]``, see
    ``model.build_spec(servo_gains=...)``) runs the same law as ``JointPID`` when it is fed

        u = kp ref + kd ref_vel + ki integral(e dt).

    This class computes ``u`` for a whole control tick of references at once
    (:meth:`command`) and, after the tick, updates the integral from the error of every
    physics step of it (:meth:`update`): the P and D terms and the saturation act at the
    physics rate, the integral term is refreshed once per tick (its time constant kp/ki,
    1 s by default, is 50 times the 20 ms tick). Anti-windup as in ``JointPID``: the integral
    is clamped so that ``|ki integral| <= integral_limit``, and samples whose torque was
    saturated in the direction of the error are not integrated.

    Args: as :class:`JointPID` (kp, ki, kd, dt, torque_limit, integral_limit, drive).

    Attributes:
        saturated: bool array, which joints hit their torque limit during the last tick.
        integral: the integrals of the error (rad s), a copy.
    """

    def __init__(
        self,
        kp: ArrayLike = DEFAULT_KP,
        ki: ArrayLike = DEFAULT_KI,
        kd: ArrayLike = DEFAULT_KD,
        dt: float = PHYSICS_DT,
        torque_limit: ArrayLike | None = None,
        integral_limit: ArrayLike | None = None,
        drive: DriveParams | None = None,
    ) -> None:
        n = len(JOINT_NAMES)
        _check_positive("dt", float(dt), "s")
        drive = DriveParams() if drive is None else drive
        self.dt = float(dt)
        gains = _gains(kp, ki, kd, torque_limit, integral_limit, drive, n)
        self.kp, self.ki, self.kd = _readonly(gains.kp), _readonly(gains.ki), _readonly(gains.kd)
        self.torque_limit = _readonly(gains.torque_limit)
        self.integral_limit = _readonly(gains.integral_limit)
        self._bound = np.array(gains.integral_bound)
        # a torque this close to its limit counts as saturated (MuJoCo clamps exactly)
        self._at_limit = self.torque_limit * (1.0 - 1e-9)
        self.reset()

    def reset(self) -> None:
        """Zero the integrals and the saturation flags (start of an episode)."""
        self._integral = np.zeros(len(JOINT_NAMES))
        self.saturated = np.zeros(len(JOINT_NAMES), dtype=bool)

    @property
    def integral(self) -> NDArray[np.float64]:
        return self._integral.copy()

    def command(
        self, ref: NDArray[np.float64], ref_vel: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``u = kp ref + kd ref_vel + ki integral`` for references ``(n, 4)`` of a tick."""
        return self.kp * ref + self.kd * ref_vel + self.ki * self._integral

    def update(
        self, ref: NDArray[np.float64], qpos: NDArray[np.float64], torque: NDArray[np.float64]
    ) -> None:
        """Integrate the errors ``ref - qpos`` of the tick's physics steps, ``(n, 4)`` each.

        ``torque`` is what the actuators produced at those steps (for the anti-windup).
        """
        err = ref - qpos
        at_limit = np.abs(torque) >= self._at_limit
        # saturated in the direction of the error: torque and error of the same sign
        err[at_limit & (torque * err > 0.0)] = 0.0
        integral = self._integral + err.sum(axis=0) * self.dt
        self._integral = np.minimum(np.maximum(integral, -self._bound), self._bound)
        self.saturated = at_limit.any(axis=0)
