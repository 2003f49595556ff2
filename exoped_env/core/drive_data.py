"""Exoped's drive data: motor, gearhead, driver and thermal figures with their sources.

Exoped drives its four joints (hips and knees) with maxon "EC 90 flat" brushless motors fed by
36 V, each coupled with a 1:135 gearhead, under a PID loop per joint (paper, Section II). The
paper gives no other drive data; the numbers below are the catalogue values of the 90 W EC 90
flat and the assumptions needed to close the model. This table and the dataclass defaults below
are the only place they are written.

==========================  ===============  =========================================  ========
Quantity                    Value            Source                                     Status
==========================  ===============  =========================================  ========
Motor                       EC 90 flat,      paper, Section II                          given
                            90 W, Hall
                            sensors
Supply (driver) voltage     36 V             paper, Section II ("fed by 36V")           given
Nominal (max. continuous)   0.444 N m        maxon catalogue, EC 90 flat 90 W, order    second-
torque                                       no. 323772 (later editions; the April      hand
                                             2006 provisional sheet lists 0.387 N m)
Rotor inertia               3060 g cm^2      same sheet (winding-independent)           second-
                                                                                        hand
Torque constant             0.1058 N m/A     derived: 323772 (24 V, 70.5 mN m/A) x      derived
                                             36/24
Terminal resistance         0.817 Ohm        derived: 323772 (0.363 Ohm) x (36/24)^2,   derived
(at 25 deg C)                                at 25 deg C as maxon's sheets state it
No-load speed               3190 rpm         derived: same as 323772 at its 24 V        derived
Thermal resistance          2.99 K/W         maxon catalogue April 2006, p. 197, EC 90  second-
winding-housing                              flat 90 W (one thermal block for all       hand
                                             windings)
Thermal resistance          1.89 K/W         same                                       second-
housing-ambient                                                                         hand
Thermal time constant,      52.6 s           same                                       second-
winding                                                                                 hand
Thermal time constant,      281 s            same                                       second-
motor                                                                                   hand
Max. winding temperature    125 deg C        same                                       second-
                                                                                        hand
Temperature coefficient     0.00393 1/K      annealed copper (IEC 60028); no maxon      assumed
of the winding resistance                    figure found
Ambient temperature         25 deg C         the catalogue's reference; an env keyword  assumed
Gear ratio                  135              paper, Section II                          given
Gear efficiency             0.75             typical of a 3-stage planetary gearhead    assumed
                                             (70-80 %); the paper does not name it
Peak / continuous current   4                driver current limit, short-time overload  assumed
                                             (a 15 A driver would allow 3.6x the 4.2 A
                                             nominal current)
Current derating            peak below       a servo driver's I2t protection: from the  assumed
                            100 deg C,       peak to the continuous current as the
                            continuous at    winding nears its maximum, and to 0 at it
                            115, 0 at 125
==========================  ===============  =========================================  ========

"Second-hand": read from public transcriptions of the maxon sheets (two independent ones agree on
the 24 V and 48 V windings, rotor inertia, torque constants and resistances), not from maxon's
own PDF. The 24 V winding 323772: 70.5 mN m/A, 0.363 Ohm (0.343 Ohm in one source, probably a
later edition), 135 rpm/V, 3190 rpm no-load; the 48 V winding 244879: 217 mN m/A, 2.30 Ohm, 2080
rpm no-load. The nominal torque and the resistance come from different editions; no later
edition's thermal block was found.

No 36 V winding of the 90 W EC 90 flat could be confirmed in the catalogue sheets found. The 36 V
winding here is the 24 V winding rewound with 1.5x the turns: the torque constant scales by 1.5
and the resistance by 1.5^2, so the motor constant k_M = k_t / sqrt(R) = 0.117 N m/sqrt(W), the
copper loss at a given torque, the stall torque and the no-load speed at 36 V are those of 323772
at 24 V. If instead the paper's motors were the 24 V winding fed by 36 V, the copper loss per
torque is the same and only the speed limits rise (joint no-load speed 3.8 rad/s instead of 2.5).

Derived joint values (defaults): continuous torque 45.0 N m, peak torque 179.8 N m, reflected
rotor inertia 5.58 kg m^2 (rotor inertia x 135^2; the gearhead's own inertia, ~0.1 % of it, is
neglected), no-load joint speed 2.52 rad/s. The 36 V supply bounds the torque along the motion
by the speed-torque line 472 N m - 187 N m s/rad x |velocity| (``torque_limits``): below the peak
torque above 1.56 rad/s. Motor friction and iron losses are neglected.

``MotorParams`` and ``DriveParams`` hold these numbers; ``DriveParams.dcmotor`` turns them into the
settings of MuJoCo's ``dcmotor`` actuator (``exoped_env.core.actuators`` describes how the
simulation uses them and models what MuJoCo does not). ``exoped_env.core.actuators`` re-exports
every public name of this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from exoped_env.core.checks import check_number, check_positive

__all__ = [
    "AMBIENT_TEMPERATURE",
    "DEFAULT_KD",
    "DEFAULT_KI",
    "DEFAULT_KP",
    "JOINT_NAMES",
    "PHYSICS_DT",
    "DCMotorSettings",
    "DriveParams",
    "MotorParams",
]

JOINT_NAMES: tuple[str, ...] = ("hip_r", "knee_r", "hip_l", "knee_l")
"""The actuated joints, in the order of every 4-vector of this module and of the model."""

_RPM = 2.0 * math.pi / 60.0  # rad/s per rpm
_G_CM2 = 1e-7  # kg m^2 per g cm^2
_WINDING_SCALE = 36.0 / 24.0  # turns ratio of the 36 V winding to the 24 V winding 323772

PHYSICS_DT = 0.001  # s, default physics step (the model's and the driver PID's)
AMBIENT_TEMPERATURE = 25.0  # deg C, default ambient (the catalogue's reference)
#: Default joint PID gains (the env's defaults too), joint side. With the reflected rotor
#: inertia (~5.6 kg m^2; 6-8 kg m^2 with the leg) they give ~3.5 Hz closed-loop bandwidth and a
#: damping ratio of ~1.1-1.3; 1 ms physics steps are far from instability.
DEFAULT_KP = 4000.0  # N m/rad
DEFAULT_KI = 4000.0  # N m/(rad s)
DEFAULT_KD = 400.0  # N m s/rad


@dataclass(frozen=True)
class MotorParams:
    """One brushless motor: maxon EC 90 flat, 90 W, 36 V winding (see the module table).

    All fields are SI (N m, N m/A, Ohm, kg m^2, V, rad/s, K/W, s, 1/K) with temperatures in
    deg C.
    """

    name: str = "maxon EC 90 flat 90 W, 36 V winding (derived from 323772)"
    nominal_torque: float = 0.444  # N m, max. continuous torque
    torque_constant: float = 0.0705 * _WINDING_SCALE  # N m/A
    terminal_resistance: float = 0.363 * _WINDING_SCALE**2  # Ohm, phase to phase, at 25 deg C
    rotor_inertia: float = 3060.0 * _G_CM2  # kg m^2
    nominal_voltage: float = 36.0  # V
    no_load_speed: float = 3190.0 * _RPM  # rad/s, at the nominal voltage
    thermal_resistance_winding: float = 2.99  # K/W, winding to housing
    thermal_resistance_housing: float = 1.89  # K/W, housing to ambient
    winding_time_constant: float = 52.6  # s
    motor_time_constant: float = 281.0  # s, of the housing
    max_winding_temperature: float = 125.0  # deg C
    resistance_tempcoef: float = 0.00393  # 1/K, copper
    reference_temperature: float = 25.0  # deg C, at which terminal_resistance holds

    def __post_init__(self) -> None:
        for name, unit in (
            ("nominal_torque", "N m"),
            ("torque_constant", "N m/A"),
            ("terminal_resistance", "Ohm"),
            ("rotor_inertia", "kg m^2"),
            ("nominal_voltage", "V"),
            ("no_load_speed", "rad/s"),
            ("thermal_resistance_winding", "K/W"),
            ("thermal_resistance_housing", "K/W"),
            ("winding_time_constant", "s"),
            ("motor_time_constant", "s"),
        ):
            check_positive(name, getattr(self, name), unit)
        check_number(
            "resistance_tempcoef", self.resistance_tempcoef, 0.0, 0.1, "1/K", high_open=True
        )
        # the winding's maximum lies above the temperature its resistance is given at
        reference = check_number("reference_temperature", self.reference_temperature, unit="deg C")
        check_number(
            "max_winding_temperature",
            self.max_winding_temperature,
            reference,
            unit="deg C",
            low_open=True,
        )

    @property
    def nominal_current(self) -> float:
        """Max. continuous current (A): nominal torque / torque constant."""
        return self.nominal_torque / self.torque_constant

    @property
    def motor_constant(self) -> float:
        """k_M = k_t / sqrt(R) (N m/sqrt(W)): copper loss is (torque / k_M)^2."""
        return self.torque_constant / math.sqrt(self.terminal_resistance)

    @property
    def winding_capacitance(self) -> float:
        """Heat capacity of the winding (J/K): its time constant / its thermal resistance."""
        return self.winding_time_constant / self.thermal_resistance_winding

    @property
    def housing_capacitance(self) -> float:
        """Heat capacity of the housing (J/K): the motor's time constant / R_housing."""
        return self.motor_time_constant / self.thermal_resistance_housing


class DCMotorSettings(NamedTuple):
    """Motor-side settings of MuJoCo's ``dcmotor`` actuator for one joint drive.

    Gains are in torque space on the motor side (N m per rad of motor angle, ...): a joint gain
    g becomes g / ratio^2 because the motor turns ratio times as far and the joint gets ratio
    times its torque. Setpoints are motor angles: ratio x the joint reference.
    """

    gear: float  # transmission ratio (motor rad per joint rad)
    motorconst: float  # N m/A
    resistance: float  # Ohm, effective (R / eta, at reference_temperature)
    armature: float  # kg m^2, rotor inertia on the motor side
    torque_limit: float  # N m, motor side (the driver's peak current)
    controller: tuple[float, float, float, float, float, float]  # kp ki kd slewmax Imax Vmax
    thermal: tuple[float, float, float, float, float, float]  # R_th C tau alpha T_ref T_amb


@dataclass(frozen=True)
class DriveParams:
    """Motor + gearhead + driver of one Exoped joint (see the module table).

    Attributes:
        motor: the motor.
        gear_ratio: motor turns per joint turn.
        gear_efficiency: 0..1 (assumed).
        peak_current_ratio: driver peak / continuous current (assumed).
        supply_voltage: driver supply, V: the voltage clamp of the drive's PID.
        derating_start, derating_end: winding temperatures (deg C) between which the driver
            lowers its current limit from the peak to the continuous current; it falls to 0 at
            the motor's max_winding_temperature.
    """

    motor: MotorParams = field(default_factory=MotorParams)
    gear_ratio: float = 135.0
    gear_efficiency: float = 0.75
    peak_current_ratio: float = 4.0
    supply_voltage: float = 36.0
    derating_start: float = 100.0
    derating_end: float = 115.0

    def __post_init__(self) -> None:
        check_positive("gear_ratio", self.gear_ratio)
        check_positive("supply_voltage", self.supply_voltage, "V")
        check_number("gear_efficiency", self.gear_efficiency, 0.0, 1.0, low_open=True)
        check_number("peak_current_ratio", self.peak_current_ratio, 1.0)
        # derating_start < derating_end < the motor's max_winding_temperature
        t_max = self.motor.max_winding_temperature
        start = check_number("derating_start", self.derating_start, high=t_max, unit="deg C")
        check_number(
            "derating_end", self.derating_end, start, t_max, "deg C", low_open=True, high_open=True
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
        """Rotor inertia seen at the joint (kg m^2): rotor inertia x ratio^2."""
        return self.motor.rotor_inertia * self.gear_ratio**2

    @property
    def no_load_joint_speed(self) -> float:
        """Joint speed (rad/s) at which the supply voltage balances the back-EMF: V / (k_t r)."""
        return self.supply_voltage / (self.motor.torque_constant * self.gear_ratio)

    @property
    def max_joint_speed(self) -> float:
        """Joint speed limit (rad/s): catalogue no-load motor speed / ratio."""
        return self.motor.no_load_speed / self.gear_ratio

    @property
    def stall_torque(self) -> float:
        """Joint torque (N m) the supply voltage drives through the cold winding at standstill.

        tau = ratio x efficiency x k_t x U / R; with the speed-torque slope it gives the joint
        torque the voltage allows at speed (see torque_limits).
        """
        motor = self.motor
        current = self.supply_voltage / motor.terminal_resistance
        return self.gear_ratio * self.gear_efficiency * motor.torque_constant * current

    @property
    def torque_speed_slope(self) -> float:
        """Loss of available joint torque per joint speed (N m s/rad): ratio^2 eta k_t^2 / R."""
        motor = self.motor
        kt2 = motor.torque_constant**2
        return self.gear_ratio**2 * self.gear_efficiency * kt2 / motor.terminal_resistance

    def dcmotor(
        self,
        kp: float = DEFAULT_KP,
        ki: float = DEFAULT_KI,
        kd: float = DEFAULT_KD,
        ambient: float = AMBIENT_TEMPERATURE,
        voltage_limited: bool = True,
    ) -> DCMotorSettings:
        """Settings of MuJoCo's ``dcmotor`` for this drive with joint-side PID gains.

        Args:
            kp, ki, kd: joint-side PID gains (N m/rad, N m/(rad s), N m s/rad).
            ambient: ambient temperature, deg C.
            voltage_limited: clamp the driver's voltage at supply_voltage (the speed-torque
                line). False drops the clamp: only the peak current limits the torque.

        The integral is clamped so that its torque never exceeds the peak torque.
        """
        for name, value, unit in (
            ("kp", kp, "N m/rad"),
            ("ki", ki, "N m/(rad s)"),
            ("kd", kd, "N m s/rad"),
        ):
            check_positive(name, value, unit, allow_zero=True)
        check_number("ambient", ambient, -40.0, self.derating_start, "deg C")
        r, eta, motor = self.gear_ratio, self.gear_efficiency, self.motor
        r2 = r * r
        # the integral state is the motor-side angle error integrated (rad s): its torque
        # ki_m x_I, at the joint ki x integral, stays within the peak torque
        imax = r * self.peak_torque / ki if ki > 0.0 else 0.0
        vmax = self.supply_voltage if voltage_limited else 0.0
        return DCMotorSettings(
            gear=r,
            motorconst=motor.torque_constant,
            resistance=motor.terminal_resistance / eta,
            armature=motor.rotor_inertia,
            torque_limit=self.peak_torque / r,
            controller=(kp / r2, ki / r2, kd / r2, 0.0, imax, vmax),
            thermal=(
                motor.thermal_resistance_winding / eta,
                motor.winding_capacitance * eta,
                0.0,
                motor.resistance_tempcoef,
                motor.reference_temperature,
                float(ambient),
            ),
        )
