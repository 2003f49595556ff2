"""Sagittal-plane MuJoCo model of a paraplegic pilot wearing Exoped, built with mujoco.MjSpec.

Every length and mass comes from ``exoped_env.core.body.PilotParams`` (Winter's anthropometric
fractions of body height H and body mass M; the table is in ``exoped_env.core.body``),
``ExoParams`` (the exoskeleton's own parts, assumptions) and
``exoped_env.core.actuators.DriveParams`` (motor + gearhead). ``exoped_env.core.body.leg_lengths``
is the one source of the thigh and shank lengths that the model and the planner / inverse
kinematics share. The standing hip (greater trochanter) height is thigh + shank + ankle height =
0.530 H, as in Winter's Fig. 4.1; the hip joint centre is put at the greater trochanter.

Feet: each foot is one rigid body on a passive ankle hinge; its mass and inertia are those of the
whole foot (a uniform box from heel to toe tip), but only its rigid part bears on the floor. The
sole box runs from the heel, ``ExoParams.heel_fraction`` = 0.25 of the foot length behind the
ankle, to the metatarsal heads (the ball of the foot), ``ExoParams.sole_fraction`` = 0.725 of the
foot length from the heel: 0.475 foot lengths (0.126 m for H = 1.75 m) ahead of the ankle. Source:
the lower-limb model of Delp et al. (IEEE Trans. Biomed. Eng. 37(8), 1990) as distributed with
OpenSim (gait2392, a 1.8 m subject) puts the metatarsophalangeal (MTP) axis 0.130 m ahead of the
ankle axis (talus to calcaneus -0.049 m, calcaneus to MTP +0.179 m), 0.475 of its 0.274 m
(0.152 x 1.8 m) foot. The toes beyond (0.275 of the foot, 7 cm) bend at the MTP joints, and the
paralysed pilot has no toe flexors to stiffen them: they are a box that meets obstacles (a toe
that hits a step stops the foot) but not the floor. An orthotic foot plate of sulcus length ends at
the same place, behind the toes.

Why it matters: a rigid sole out to the toe tip (0.20 m ahead of the ankle) made the swing foot a
stilt. In early swing the shank leans forward 10-35 deg and the ankle spring keeps the foot square
to it, so the toe tip hangs 0.20 m x sin(lean) = 3.5-12 cm below the ankle's sole level, more than
the planned ankle height for most of the swing; the spring can press that toe down with up to
k_ankle x angle / 0.20 m, about the body weight at 800 N m/rad and 12 deg. In experiment 1 the
swing foot then carried the whole pilot (~900 N, 2.4-3.8 s) and was dragged forward while the
stance foot, unloaded, slid back: the pelvis ended at 0.53 m of the planned 0.90 m. With the sole
ending at the ball it ends at 0.89 m.

Exoskeleton parts (``ExoParams``): the paper gives no masses. The defaults are assumptions for a
20 kg exoskeleton of Exoped's type (4 drives of ~2 kg each: EC 90 flat 0.6 kg + gearhead and
housing): pelvis frame + battery + two hip drives 8 kg, each thigh frame + knee drive 3.5 kg,
each shank frame 1.5 kg, each foot plate (with shoe) 1.0 kg.

Coordinates and signs (the planner's): x forward, z up, y to the pilot's left; the right leg is
at -y. All sagittal hinges (root_pitch, hips, knees, ankles) turn about -y, i.e. a positive angle
is counter-clockwise as seen by the side camera: hip and knee are 0 with the leg straight down, a
positive hip angle moves the foot forward, knee flexion is negative, a positive ankle angle lifts
the toe (dorsiflexion) and a positive root_pitch leans the torso backward. The root slide joints
read world coordinates of the hip joint centre: qpos[root_x] = x, qpos[root_z] = z.

Torso support: a paraplegic pilot balances with parallel bars, walker or crutches (paper,
Section I). It is modelled as a stiff rotational spring-damper on root_pitch that holds the torso
upright; it gives no vertical or horizontal support. ``torso_support=False`` removes it.

Passive ankles: a spring-damper per ankle (default 800 N m/rad, 10 N m s/rad). Without torso
support the straight-legged body stands on them only if 2 k_ankle exceeds its gravity moment about
the ankles, m g h_COM ~ 820 N m/rad (95 kg, COM 0.88 m above the ankles): the default 800 has a
2x margin. With the torso support the ankle spring also carries part of the gravity moment about
the stance ankle that the stance hip would otherwise carry (a prototype with box feet fell
at 200 N m/rad); with the soles described above, experiment 1 walks at 100-1500 N m/rad.

Contacts: only sole-floor and sole/toes/shank-obstacle pairs exist (contype/conaffinity);
obstacles do not touch the floor and the legs never touch each other. Friction 1.0 (condim 3),
MuJoCo's default soft-contact parameters (the standing feet sink ~0.5 mm). Physics: implicitfast
integrator, 1 ms steps, 30 solver iterations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from exoped_env.core.actuators import (
    AMBIENT_TEMPERATURE,
    DEFAULT_KD,
    DEFAULT_KI,
    DEFAULT_KP,
    JOINT_NAMES,
    PHYSICS_DT,
    DCMotorSettings,
    DriveParams,
)
from exoped_env.core.body import PilotParams, leg_lengths

__all__ = [
    "ANKLE_DAMPING",
    "ANKLE_STIFFNESS",
    "FRICTION",
    "SUPPORT_DAMPING",
    "SUPPORT_STIFFNESS",
    "ExoParams",
    "JointLimits",
    "ModelIndex",
    "build_model",
    "build_spec",
    "standing_qpos",
]

_DEG = math.pi / 180.0  # rad per degree

#: Default passive ankle, torso support and foot friction (the env's defaults too).
ANKLE_STIFFNESS = 800.0  # N m/rad
ANKLE_DAMPING = 10.0  # N m s/rad
SUPPORT_STIFFNESS = 3000.0  # N m/rad
SUPPORT_DAMPING = 300.0  # N m s/rad
FRICTION = 1.0  # foot-ground sliding friction coefficient

# Collision bit masks: a pair collides if contype of one & conaffinity of the other is nonzero.
_FLOOR_BIT = 1
_OBSTACLE_BIT = 2

# Visual-only sizes (m): they have no mass and no contact.
_TRUNK_RADIUS = 0.12
_HEAD_RADIUS = 0.10
_THIGH_RADIUS = 0.07
_SHANK_RADIUS = 0.05  # also the shank's obstacle-contact capsule
_TOE_HEIGHT_FRACTION = 0.5  # toe box height / ankle height (~3.4 cm: toes in a shoe's toe cap)
_DRIVE_RADIUS = 0.045  # EC 90 flat: 90 mm diameter
_DRIVE_HALF_WIDTH = 0.02
_PELVIS_HALF_SIZE = 0.06
_CAMERA_DISTANCE = 3.5  # m, side camera from the torso's COM

_POS_VEL_INPUT = 3  # dcmotor input signature "pos vel" (mjINPUT_POS | mjINPUT_VEL)
_OBSTACLE_PARK_X = -100.0  # m, far behind the start: where unused obstacles wait
_SKIN = (0.85, 0.7, 0.6, 1.0)
_FRAME = (0.25, 0.3, 0.35, 1.0)


def _check(name: str, value: float, unit: str, *, allow_zero: bool = False) -> None:
    ok = math.isfinite(value) and (value >= 0.0 if allow_zero else value > 0.0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound} {unit}, got {value!r}")


@dataclass(frozen=True)
class ExoParams:
    """Exoped's own parts. The paper gives none of these: all are documented assumptions."""

    pelvis_mass: float = 8.0  # kg: pelvis frame + battery + both hip drives
    pelvis_com: tuple[float, float] = (-0.05, 0.05)  # m (x, z) from the hip centre; battery behind
    thigh_mass: float = 3.5  # kg per leg: thigh frame + knee drive
    thigh_com_fraction: float = 0.6  # of the thigh length from the hip (knee drive near the knee)
    shank_mass: float = 1.5  # kg per leg: shank frame
    shank_com_fraction: float = 0.4  # of the shank length from the knee
    foot_mass: float = 1.0  # kg per leg: foot plate and shoe, COM at the foot's centre
    gyration_fraction: float = 0.3  # radius of gyration of a frame part / its segment length
    hip_half_width: float = 0.10  # m, lateral distance of each hip joint from the midline
    heel_fraction: float = 0.25  # of the foot length behind the ankle (the rest is in front)
    # Of the foot length from the heel: where the rigid sole (foot plate) ends, at the metatarsal
    # heads (the ball of the foot); the toes beyond it bend and carry no floor load (module text).
    sole_fraction: float = 0.725

    def __post_init__(self) -> None:
        for name in ("pelvis_mass", "thigh_mass", "shank_mass", "foot_mass"):
            _check(name, getattr(self, name), "kg", allow_zero=True)
        for name in ("thigh_com_fraction", "shank_com_fraction", "heel_fraction"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 1.0):
                raise ValueError(f"{name} must be in [0, 1], got {value!r}")
        sole = self.sole_fraction
        if not (math.isfinite(sole) and self.heel_fraction < sole < 1.0):
            raise ValueError(
                f"sole_fraction must be in (heel_fraction, 1) = ({self.heel_fraction}, 1): the "
                f"sole ends ahead of the ankle and before the toe tip, got {sole!r}"
            )
        _check("gyration_fraction", self.gyration_fraction, "")
        _check("hip_half_width", self.hip_half_width, "m")
        if not all(math.isfinite(c) for c in self.pelvis_com):
            raise ValueError(f"pelvis_com must be finite (m), got {self.pelvis_com!r}")

    @property
    def total_mass(self) -> float:
        """kg: pelvis + two legs."""
        return self.pelvis_mass + 2.0 * (self.thigh_mass + self.shank_mass + self.foot_mass)


@dataclass(frozen=True)
class JointLimits:
    """Safe joint ranges of the exoskeleton (rad), enforced as joint limits in the model.

    The env clamps its joint references to these (read them from ``ModelIndex.joint_range``).
    Hip: 30 deg extension to 100 deg flexion (walking needs about -20..+40, sitting 90); knee:
    110 deg flexion to full extension, with a hard stop at 0 (no hyperextension); ankle (passive):
    +-30 deg.
    """

    hip: tuple[float, float] = (-30.0 * _DEG, 100.0 * _DEG)
    knee: tuple[float, float] = (-110.0 * _DEG, 0.0 * _DEG)
    ankle: tuple[float, float] = (-30.0 * _DEG, 30.0 * _DEG)

    def __post_init__(self) -> None:
        for name in ("hip", "knee", "ankle"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"{name} range must be finite with low < high (rad), got {lo, hi}")


@dataclass(frozen=True)
class _Part:
    """A rigid part of a body: mass (kg), COM (x, z) in the body frame (m), inertia Iyy (kg m^2)."""

    mass: float
    com: tuple[float, float]
    inertia: float


def _rod(mass: float, com: tuple[float, float], gyration: float) -> _Part:
    return _Part(mass, com, mass * gyration**2)


def _box(mass: float, centre: tuple[float, float], length: float, height: float) -> _Part:
    return _Part(mass, centre, mass * (length**2 + height**2) / 12.0)


def _combine(parts: list[_Part]) -> _Part:
    """One rigid body from several parts (parallel-axis theorem in the sagittal plane)."""
    mass = sum(p.mass for p in parts)
    x = sum(p.mass * p.com[0] for p in parts) / mass
    z = sum(p.mass * p.com[1] for p in parts) / mass
    inertia = sum(p.inertia + p.mass * ((p.com[0] - x) ** 2 + (p.com[1] - z) ** 2) for p in parts)
    return _Part(mass, (x, z), inertia)


def _set_inertial(body: mujoco.MjsBody, part: _Part) -> None:
    # Only Iyy matters for planar motion; Ixx = Izz = Iyy keeps the tensor valid.
    body.mass = part.mass
    body.ipos = [part.com[0], 0.0, part.com[1]]
    body.inertia = [part.inertia] * 3
    body.explicitinertial = True


def _friction(sliding: float) -> list[float]:
    """Geom friction: the sliding coefficient, MuJoCo's default torsional and rolling ones."""
    return [sliding, 0.005, 0.0001]


def _visual(body: mujoco.MjsBody, rgba: tuple[float, ...], **kwargs: object) -> mujoco.MjsGeom:
    geom = body.add_geom(contype=0, conaffinity=0, group=2, rgba=list(rgba), **kwargs)
    return geom


def _add_drive_visual(body: mujoco.MjsBody, lateral: float) -> None:
    """A flat motor disc at the body's joint, on the outside of the leg (lateral: its side)."""
    _visual(
        body,
        _FRAME,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[_DRIVE_RADIUS, _DRIVE_HALF_WIDTH, 0.0],
        pos=[0.0, math.copysign(_THIGH_RADIUS + _DRIVE_HALF_WIDTH, lateral), 0.0],
        quat=[math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0],  # cylinder axis along y
    )


def _add_hinge(
    body: mujoco.MjsBody, name: str, limits: tuple[float, float], armature: float = 0.0
) -> mujoco.MjsJoint:
    return body.add_joint(
        name=name,
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0.0, -1.0, 0.0],
        range=list(limits),
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        armature=armature,
    )


def _add_leg(
    spec: mujoco.MjSpec,
    torso: mujoco.MjsBody,
    side: str,
    lateral: float,
    *,
    pilot: PilotParams,
    exo: ExoParams,
    drive: DriveParams,
    limits: JointLimits,
    ankle_stiffness: float,
    ankle_damping: float,
    friction: float,
    drive_settings: DCMotorSettings | None,
) -> None:
    """Thigh, shank and foot of one leg (side "r" or "l"), hip at (0, lateral, 0) of the torso."""
    l_thigh, l_shank, h_ankle = leg_lengths(pilot)
    # the rotor's inertia enters through the dcmotor's armature (x gear^2), else at the joint
    armature = drive.reflected_inertia if drive_settings is None else 0.0

    thigh = torso.add_body(name=f"thigh_{side}", pos=[0.0, lateral, 0.0])
    _set_inertial(
        thigh,
        _combine(
            [
                _rod(pilot.thigh_mass, (0.0, -pilot.thigh_com), pilot.thigh_gyration),
                _rod(
                    exo.thigh_mass,
                    (0.0, -exo.thigh_com_fraction * l_thigh),
                    exo.gyration_fraction * l_thigh,
                ),
            ]
        ),
    )
    _add_hinge(thigh, f"hip_{side}", limits.hip, armature)
    _visual(
        thigh,
        _SKIN,
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0.0, 0.0, 0.0, 0.0, 0.0, -l_thigh],
        size=[_THIGH_RADIUS, 0.0, 0.0],
    )
    _add_drive_visual(thigh, lateral)
    thigh.add_site(name=f"hip_{side}_site", pos=[0.0, 0.0, 0.0])

    shank = thigh.add_body(name=f"shank_{side}", pos=[0.0, 0.0, -l_thigh])
    _set_inertial(
        shank,
        _combine(
            [
                _rod(pilot.shank_mass, (0.0, -pilot.shank_com), pilot.shank_gyration),
                _rod(
                    exo.shank_mass,
                    (0.0, -exo.shank_com_fraction * l_shank),
                    exo.gyration_fraction * l_shank,
                ),
            ]
        ),
    )
    _add_hinge(shank, f"knee_{side}", limits.knee, armature)
    shank.add_geom(  # collides with obstacles only
        name=f"shank_{side}",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0.0, 0.0, 0.0, 0.0, 0.0, -l_shank],
        size=[_SHANK_RADIUS, 0.0, 0.0],
        contype=0,
        conaffinity=_OBSTACLE_BIT,
        friction=_friction(friction),
        rgba=list(_SKIN),
    )
    _add_drive_visual(shank, lateral)
    shank.add_site(name=f"knee_{side}_site", pos=[0.0, 0.0, 0.0])

    foot = shank.add_body(name=f"foot_{side}", pos=[0.0, 0.0, -l_shank])
    length, width = pilot.foot_length, pilot.foot_width
    heel_x = -exo.heel_fraction * length  # x of the heel, the ball and the toe tip from the ankle
    ball_x = (exo.sole_fraction - exo.heel_fraction) * length
    toe_x = (1.0 - exo.heel_fraction) * length
    centre = (0.5 * (heel_x + toe_x), -0.5 * h_ankle)  # of the whole foot; sole at z = -h_ankle
    _set_inertial(
        foot,
        _combine(
            [
                _box(pilot.foot_mass, centre, length, h_ankle),
                _box(exo.foot_mass, centre, length, h_ankle),
            ]
        ),
    )
    ankle = _add_hinge(foot, f"ankle_{side}", limits.ankle)
    ankle.stiffness = [ankle_stiffness, 0.0, 0.0]
    ankle.damping = [ankle_damping, 0.0, 0.0]
    ankle.springref = 0.0
    foot.add_geom(  # the rigid sole, heel to ball: the only part that bears on the floor
        name=f"foot_{side}",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0.5 * (heel_x + ball_x), 0.0, -0.5 * h_ankle],
        size=[0.5 * (ball_x - heel_x), 0.5 * width, 0.5 * h_ankle],
        contype=0,
        conaffinity=_FLOOR_BIT | _OBSTACLE_BIT,
        condim=3,
        friction=_friction(friction),
        rgba=list(_FRAME),
    )
    toe_height = _TOE_HEIGHT_FRACTION * h_ankle
    foot.add_geom(  # toes and shoe tip: they bend away from the floor, but stub on obstacles
        name=f"toes_{side}",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0.5 * (ball_x + toe_x), 0.0, -h_ankle + 0.5 * toe_height],
        size=[0.5 * (toe_x - ball_x), 0.5 * width, 0.5 * toe_height],
        contype=0,
        conaffinity=_OBSTACLE_BIT,
        condim=3,
        friction=_friction(friction),
        rgba=list(_SKIN),
    )
    foot.add_site(name=f"ankle_{side}_site", pos=[0.0, 0.0, 0.0])
    foot.add_site(name=f"heel_{side}_site", pos=[heel_x, 0.0, -h_ankle])
    foot.add_site(name=f"ball_{side}_site", pos=[ball_x, 0.0, -h_ankle])
    foot.add_site(name=f"toe_{side}_site", pos=[toe_x, 0.0, -h_ankle])

    for joint in ("hip", "knee"):
        _add_drive(spec, f"{joint}_{side}", drive_settings)
    # halves of the sole, for the slip sensors: touch sums the contact force inside a site's
    # volume and velocimeter-like framelinvel reads the sole's velocity there
    half = 0.25 * (ball_x - heel_x)
    for part, centre_x in (("heel", heel_x + half), ("ball", ball_x - half)):
        foot.add_site(
            name=f"{part}_{side}_sole",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[centre_x, 0.0, -h_ankle],
            size=[half, 0.5 * width + 0.01, 0.01],
            group=5,
        )


def _add_drive(spec: mujoco.MjSpec, joint: str, drive: DCMotorSettings | None) -> None:
    """The joint's drive: MuJoCo's dcmotor (driver PID, voltage and current limits, winding
    heating; see ``actuators.DriveParams.dcmotor``), or a plain torque motor if None."""
    actuator = spec.add_actuator(name=joint, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    if drive is None:  # ctrl is the joint torque, unlimited
        actuator.set_to_motor()
        return
    actuator.set_to_dcmotor(
        motorconst=[drive.motorconst, 0.0],
        resistance=drive.resistance,
        saturation=[drive.torque_limit, 0.0, 0.0],
        controller=list(drive.controller),
        thermal=list(drive.thermal),
        ctrlspec=_POS_VEL_INPUT,
    )
    actuator.gear[0] = drive.gear
    actuator.armature = drive.armature


def build_spec(
    *,
    pilot: PilotParams | None = None,
    exo: ExoParams | None = None,
    drive: DriveParams | None = None,
    joint_limits: JointLimits | None = None,
    ankle_stiffness: float = ANKLE_STIFFNESS,
    ankle_damping: float = ANKLE_DAMPING,
    torso_support: bool = True,
    support_stiffness: float = SUPPORT_STIFFNESS,
    support_damping: float = SUPPORT_DAMPING,
    physics_dt: float = PHYSICS_DT,
    n_obstacles: int = 0,
    obstacle_max_height: float = 0.20,
    obstacle_depth: float = 0.10,
    obstacle_width: float = 0.60,
    friction: float = FRICTION,
    solver_iterations: int = 30,
    pid_gains: tuple[float, float, float] | None = (DEFAULT_KP, DEFAULT_KI, DEFAULT_KD),
    ambient_temperature: float = AMBIENT_TEMPERATURE,
    voltage_limited: bool = True,
    arm_support_limit: float = 0.0,
) -> mujoco.MjSpec:
    """The pilot + Exoped model as an MjSpec (to edit, compile or save as XML).

    Args:
        pilot: body height and mass (Winter's fractions give the rest).
        exo: the exoskeleton's own masses and geometry.
        drive: motor + gearhead: actuator torque limit = +-peak joint torque, hip and knee
            armature = reflected rotor inertia.
        joint_limits: safe joint ranges (rad).
        ankle_stiffness: passive ankle spring, N m/rad. With the torso support, experiment 1
            walks from 100 to 1500; below ~500 the stance hip, which carries the gravity moment
            about the ankle that the spring does not, saturates more often in faster gaits.
        ankle_damping: passive ankle damping, N m s/rad; 10 is about critical for the swinging
            foot (~0.025 kg m^2 about the ankle).
        torso_support: parallel bars holding the torso upright: a rotational spring-damper on
            root_pitch.
        support_stiffness: N m/rad; far above the torso's gravity moment m g h (~160 N m/rad).
        support_damping: N m s/rad; about critical (316) for the torso (8.3 kg m^2 about the
            hip) on the support spring.
        physics_dt: physics step, s.
        n_obstacles: number of mocap obstacle boxes "obstacle_<i>", parked far behind the start.
        obstacle_max_height: box height, m: the tallest obstacle possible.
        obstacle_depth: box length along x, m.
        obstacle_width: box width along y, m (covers both feet).
        friction: sliding friction coefficient of feet, shanks, floor and obstacles.
        solver_iterations: constraint solver iterations (line search: half of it).
        pid_gains: joint-side (kp, ki, kd) of the drivers' PID (N m/rad, N m/(rad s),
            N m s/rad). The hips and knees are MuJoCo dcmotor actuators with ctrl = (motor-side
            position, velocity) setpoints per joint: ``gear_ratio`` x the joint reference and
            its rate (see ``actuators.DriveParams.dcmotor``). None: plain torque motors
            (ctrl = joint torque, no limits), for tests of the mechanics alone.
        ambient_temperature: deg C, the motors' ambient (their thermal node's sink).
        voltage_limited: clamp the driver voltage at the supply (the speed-torque line);
            False leaves only the peak current limit.
        arm_support_limit: N; > 0 adds the actuator "arm_support", a horizontal force on the
            pelvis (root_x, ctrl = force) limited to this: the pilot's arms pushing and pulling
            on the parallel bars or walker. 0: no such actuator.
    """
    pilot = PilotParams() if pilot is None else pilot
    exo = ExoParams() if exo is None else exo
    drive = DriveParams() if drive is None else drive
    drive_settings = (
        None
        if pid_gains is None
        else drive.dcmotor(*pid_gains, ambient=ambient_temperature, voltage_limited=voltage_limited)
    )
    limits = JointLimits() if joint_limits is None else joint_limits
    _check("ankle_stiffness", ankle_stiffness, "N m/rad", allow_zero=True)
    _check("ankle_damping", ankle_damping, "N m s/rad", allow_zero=True)
    _check("support_stiffness", support_stiffness, "N m/rad", allow_zero=True)
    _check("support_damping", support_damping, "N m s/rad", allow_zero=True)
    _check("physics_dt", physics_dt, "s")
    _check("obstacle_max_height", obstacle_max_height, "m")
    _check("obstacle_depth", obstacle_depth, "m")
    _check("obstacle_width", obstacle_width, "m")
    _check("friction", friction, "")
    _check("arm_support_limit", arm_support_limit, "N", allow_zero=True)
    if not (isinstance(n_obstacles, int) and n_obstacles >= 0):
        raise ValueError(f"n_obstacles must be an int >= 0, got {n_obstacles!r}")
    if not (isinstance(solver_iterations, int) and solver_iterations >= 1):
        raise ValueError(f"solver_iterations must be an int >= 1, got {solver_iterations!r}")

    l_thigh, l_shank, h_ankle = leg_lengths(pilot)
    hip_height = l_thigh + l_shank + h_ankle  # standing, soles on the floor

    spec = mujoco.MjSpec()
    spec.modelname = "exoped"
    spec.compiler.degree = False  # radians everywhere (MJCF's default is degrees)
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.autolimits = False
    spec.option.timestep = physics_dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.iterations = solver_iterations
    spec.option.ls_iterations = max(1, solver_iterations // 2)
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720

    grid = spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.35, 0.4, 0.45],
        rgb2=[0.25, 0.3, 0.35],
        width=300,
        height=300,
    )
    floor_material = spec.add_material(name="floor", texrepeat=[4.0, 4.0], texuniform=True)
    floor_material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = grid.name

    world = spec.worldbody
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 0.05],
        contype=_FLOOR_BIT,
        conaffinity=0,
        condim=3,
        friction=_friction(friction),
        material="floor",
    )

    torso = world.add_body(name="torso", pos=[0.0, 0.0, hip_height])
    hat = _rod(pilot.hat_mass, (0.0, pilot.hat_com), pilot.hat_gyration)
    pelvis = _rod(exo.pelvis_mass, exo.pelvis_com, exo.gyration_fraction * 2 * exo.hip_half_width)
    _set_inertial(torso, _combine([hat, pelvis]))
    torso.add_joint(name="root_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
    # ref = hip height: qpos[root_z] is the hip's world z, and qpos0 is the standing pose.
    torso.add_joint(
        name="root_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0], ref=hip_height
    )
    pitch = torso.add_joint(name="root_pitch", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0])
    if torso_support:
        pitch.stiffness = [support_stiffness, 0.0, 0.0]
        pitch.damping = [support_damping, 0.0, 0.0]
        pitch.springref = 0.0
    _visual(
        torso,
        _SKIN,
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0.0, 0.0, _TRUNK_RADIUS, 0.0, 0.0, pilot.hat_length],
        size=[_TRUNK_RADIUS, 0.0, 0.0],
    )
    _visual(
        torso,
        _SKIN,
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        pos=[0.0, 0.0, pilot.hat_length + _HEAD_RADIUS + _TRUNK_RADIUS],
        size=[_HEAD_RADIUS, 0.0, 0.0],
    )
    _visual(  # pelvis frame and battery
        torso,
        _FRAME,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[exo.pelvis_com[0], 0.0, exo.pelvis_com[1]],
        size=[_PELVIS_HALF_SIZE, exo.hip_half_width, _PELVIS_HALF_SIZE],
    )
    torso.add_site(name="pelvis", pos=[0.0, 0.0, 0.0])
    torso.add_camera(
        name="track",
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
        pos=[0.0, -_CAMERA_DISTANCE, 0.0],
        quat=[math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0],  # looking along +y, z up
    )
    torso.add_light(
        name="light",
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
        pos=[0.0, -1.0, 3.0],
        dir=[0.0, 0.3, -1.0],
        castshadow=False,
    )

    for side, lateral in (("r", -exo.hip_half_width), ("l", exo.hip_half_width)):
        _add_leg(
            spec,
            torso,
            side,
            lateral,
            pilot=pilot,
            exo=exo,
            drive=drive,
            limits=limits,
            ankle_stiffness=ankle_stiffness,
            ankle_damping=ankle_damping,
            friction=friction,
            drive_settings=drive_settings,
        )

    if arm_support_limit > 0.0:
        arms = spec.add_actuator(
            name="arm_support", target="root_x", trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        arms.set_to_motor()
        arms.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        arms.forcerange = [-arm_support_limit, arm_support_limit]

    # What the logs, rewards and audit read at every physics step (sensors are evaluated
    # before the step integrates: the state the actuators acted on). Columns in this order:
    # joint positions, joint velocities, joint torques of the drives (JOINT_NAMES order),
    # then per foot (right, left) and sole half (heel, ball) the contact force inside the
    # half and the sole's linear velocity there (world frame).
    for kind, sensor_type in (
        ("pos", mujoco.mjtSensor.mjSENS_JOINTPOS),
        ("vel", mujoco.mjtSensor.mjSENS_JOINTVEL),
        ("torque", mujoco.mjtSensor.mjSENS_JOINTACTFRC),
    ):
        for joint in JOINT_NAMES:
            spec.add_sensor(
                name=f"{joint}_{kind}",
                type=sensor_type,
                objtype=mujoco.mjtObj.mjOBJ_JOINT,
                objname=joint,
            )
    for side in ("r", "l"):
        for part in ("heel", "ball"):
            site = f"{part}_{side}_sole"
            spec.add_sensor(
                name=f"{site}_touch",
                type=mujoco.mjtSensor.mjSENS_TOUCH,
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                objname=site,
            )
            spec.add_sensor(
                name=f"{site}_vel",
                type=mujoco.mjtSensor.mjSENS_FRAMELINVEL,
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                objname=site,
            )

    for i in range(n_obstacles):
        obstacle = world.add_body(
            name=f"obstacle_{i}", mocap=True, pos=[_OBSTACLE_PARK_X, 0.0, -obstacle_max_height]
        )
        obstacle.add_geom(
            name=f"obstacle_{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.5 * obstacle_depth, 0.5 * obstacle_width, 0.5 * obstacle_max_height],
            contype=_OBSTACLE_BIT,
            conaffinity=0,
            condim=3,
            friction=_friction(friction),
            rgba=[0.8, 0.4, 0.1, 1.0],
        )
    return spec


def build_model(**kwargs: Any) -> mujoco.MjModel:
    """Compile the pilot + Exoped model; keyword arguments as for :func:`build_spec`."""
    return build_spec(**kwargs).compile()


def _ids(model: mujoco.MjModel, objtype: mujoco.mjtObj, names: list[str]) -> NDArray[np.intp]:
    ids = [mujoco.mj_name2id(model, objtype, name) for name in names]
    missing = [name for name, i in zip(names, ids, strict=True) if i < 0]
    if missing:
        raise ValueError(f"model has no {objtype.name} named {missing}")
    return _frozen(ids, np.intp)


def _sensor_columns(model: mujoco.MjModel, names: list[str]) -> NDArray[np.intp]:
    """Columns of data.sensordata of the named one-value sensors."""
    sensors = _ids(model, mujoco.mjtObj.mjOBJ_SENSOR, names)
    return _frozen(model.sensor_adr[sensors], np.intp)


def _frozen(values: ArrayLike, dtype: type = np.float64) -> NDArray:
    """A read-only copy (ModelIndex is frozen, and so are its arrays)."""
    out = np.array(values, dtype=dtype)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class ModelIndex:
    """Addresses and ids in a compiled model, looked up once so step() never uses names.

    Joint 4-vectors are in JOINT_NAMES order (right hip, right knee, left hip, left knee); leg
    2-vectors are (right, left). Build it with ``ModelIndex.from_model(model)``.
    """

    root_qpos: NDArray[np.intp]  # (3,) root_x, root_z, root_pitch
    root_qvel: NDArray[np.intp]  # (3,)
    joint_qpos: NDArray[np.intp]  # (4,) actuated joints
    joint_qvel: NDArray[np.intp]  # (4,)
    ankle_qpos: NDArray[np.intp]  # (2,)
    ankle_qvel: NDArray[np.intp]  # (2,)
    actuators: NDArray[np.intp]  # (4,) actuator ids
    joint_range: NDArray[np.float64]  # (4, 2) rad, the actuated joints' limits
    torque_limit: NDArray[np.float64]  # (4,) N m at the joint: forcerange x gear (inf: none)
    gear: NDArray[np.float64]  # (4,) transmission ratios of the drives
    torso_body: int
    floor_geom: int
    foot_geoms: NDArray[np.intp]  # (2,) the rigid soles (floor and obstacle contact)
    toe_geoms: NDArray[np.intp]  # (2,) the toes ahead of the soles (obstacle contact only)
    shank_geoms: NDArray[np.intp]  # (2,)
    obstacle_geoms: NDArray[np.intp]  # (n_obstacles,)
    obstacle_mocap: NDArray[np.intp]  # (n_obstacles,) rows of data.mocap_pos
    hip_sites: NDArray[np.intp]  # (2,)
    knee_sites: NDArray[np.intp]  # (2,)
    ankle_sites: NDArray[np.intp]  # (2,)
    heel_sites: NDArray[np.intp]  # (2,) back end of the sole, on its underside
    ball_sites: NDArray[np.intp]  # (2,) front end of the rigid sole (metatarsal heads)
    toe_sites: NDArray[np.intp]  # (2,) tip of the toes, at sole level
    joint_position_sensors: NDArray[np.intp]  # (4,) columns of data.sensordata, rad
    joint_velocity_sensors: NDArray[np.intp]  # (4,) rad/s
    torque_sensors: NDArray[np.intp]  # (4,) joint torques of the drives, N m
    sole_touch_sensors: NDArray[np.intp]  # (2, 2) leg x (heel, ball): contact force, N
    sole_velocity_sensors: NDArray[np.intp]  # (2, 2) leg x (heel, ball): first of 3 columns
    thigh_length: float  # m, read from the compiled model
    shank_length: float  # m
    ankle_height: float  # m: world z of the ankle when the sole is on the floor
    obstacle_max_height: float  # m (0 without obstacles)
    obstacle_park_pos: NDArray[np.float64]  # (3,) mocap_pos of an unused obstacle

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> ModelIndex:
        jnt = mujoco.mjtObj.mjOBJ_JOINT
        root = _ids(model, jnt, ["root_x", "root_z", "root_pitch"])
        joints = _ids(model, jnt, list(JOINT_NAMES))
        ankles = _ids(model, jnt, ["ankle_r", "ankle_l"])
        geom = mujoco.mjtObj.mjOBJ_GEOM
        site = mujoco.mjtObj.mjOBJ_SITE
        legs = ("r", "l")
        n_obstacles = sum(
            1
            for i in range(model.nbody)
            if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i).startswith("obstacle_")
        )
        obstacle_names = [f"obstacle_{i}" for i in range(n_obstacles)]
        obstacle_geoms = _ids(model, geom, obstacle_names)
        obstacle_bodies = _ids(model, mujoco.mjtObj.mjOBJ_BODY, obstacle_names)
        max_height = 2.0 * float(model.geom_size[obstacle_geoms[0], 2]) if n_obstacles else 0.0
        actuators = _ids(model, mujoco.mjtObj.mjOBJ_ACTUATOR, list(JOINT_NAMES))
        shank_body = _ids(model, mujoco.mjtObj.mjOBJ_BODY, ["shank_r", "foot_r"])
        ankle_sites = _ids(model, site, [f"ankle_{s}_site" for s in legs])
        heel_sites = _ids(model, site, [f"heel_{s}_site" for s in legs])
        return cls(
            root_qpos=_frozen(model.jnt_qposadr[root], np.intp),
            root_qvel=_frozen(model.jnt_dofadr[root], np.intp),
            joint_qpos=_frozen(model.jnt_qposadr[joints], np.intp),
            joint_qvel=_frozen(model.jnt_dofadr[joints], np.intp),
            ankle_qpos=_frozen(model.jnt_qposadr[ankles], np.intp),
            ankle_qvel=_frozen(model.jnt_dofadr[ankles], np.intp),
            actuators=actuators,
            joint_range=_frozen(model.jnt_range[joints]),
            torque_limit=_frozen(
                np.where(
                    model.actuator_forcelimited[actuators] > 0,
                    model.actuator_forcerange[actuators, 1] * model.actuator_gear[actuators, 0],
                    np.inf,
                )
            ),
            gear=_frozen(model.actuator_gear[actuators, 0]),
            torso_body=int(_ids(model, mujoco.mjtObj.mjOBJ_BODY, ["torso"])[0]),
            floor_geom=int(_ids(model, geom, ["floor"])[0]),
            foot_geoms=_ids(model, geom, [f"foot_{s}" for s in legs]),
            toe_geoms=_ids(model, geom, [f"toes_{s}" for s in legs]),
            shank_geoms=_ids(model, geom, [f"shank_{s}" for s in legs]),
            obstacle_geoms=obstacle_geoms,
            obstacle_mocap=_frozen(model.body_mocapid[obstacle_bodies], np.intp),
            hip_sites=_ids(model, site, [f"hip_{s}_site" for s in legs]),
            knee_sites=_ids(model, site, [f"knee_{s}_site" for s in legs]),
            ankle_sites=ankle_sites,
            heel_sites=heel_sites,
            ball_sites=_ids(model, site, [f"ball_{s}_site" for s in legs]),
            toe_sites=_ids(model, site, [f"toe_{s}_site" for s in legs]),
            joint_position_sensors=_sensor_columns(model, [f"{j}_pos" for j in JOINT_NAMES]),
            joint_velocity_sensors=_sensor_columns(model, [f"{j}_vel" for j in JOINT_NAMES]),
            torque_sensors=_sensor_columns(model, [f"{j}_torque" for j in JOINT_NAMES]),
            sole_touch_sensors=_sensor_columns(
                model, [f"{p}_{s}_sole_touch" for s in legs for p in ("heel", "ball")]
            ).reshape(2, 2),
            sole_velocity_sensors=_sensor_columns(
                model, [f"{p}_{s}_sole_vel" for s in legs for p in ("heel", "ball")]
            ).reshape(2, 2),
            thigh_length=float(-model.body_pos[shank_body[0], 2]),
            shank_length=float(-model.body_pos[shank_body[1], 2]),
            ankle_height=float(-model.site_pos[heel_sites[0], 2]),
            obstacle_max_height=max_height,
            obstacle_park_pos=_frozen([_OBSTACLE_PARK_X, 0.0, -max_height]),
        )

    def obstacle_pos(self, x: float, height: float) -> NDArray[np.float64]:
        """mocap_pos that makes an obstacle protrude ``height`` (m) above the floor at ``x``.

        The box is obstacle_max_height tall; its centre goes to z = height - max_height / 2, so
        the rest of it is hidden below the floor (with which it does not collide).
        """
        if not (0.0 <= height <= self.obstacle_max_height):
            raise ValueError(
                f"obstacle height must be in [0, {self.obstacle_max_height}] m, got {height!r}"
            )
        return np.array([x, 0.0, height - 0.5 * self.obstacle_max_height])


def standing_qpos(model: mujoco.MjModel) -> NDArray[np.float64]:
    """The initial standing state: legs straight, feet together, ankles at x = 0, soles at z = 0.

    The model is built so that this is its reference configuration qpos0 (root_z = hip height);
    the returned array is a copy. Velocities start at zero.
    """
    return np.array(model.qpos0, dtype=np.float64)
