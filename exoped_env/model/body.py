"""The rigid bodies of the MuJoCo model: the pilot's torso and legs, each with its exo part.

Every body's mass and inertia combine the pilot's segment (``exoped_env.core.body.PilotParams``,
Winter's fractions) with the exoskeleton's part on it (``exoped_env.model.exo.ExoParams``);
``exoped_env.core.body.leg_lengths`` gives the thigh and shank lengths that the model and the
planner / inverse kinematics share. The standing hip (greater trochanter) height is thigh +
shank + ankle height = 0.530 H, as in Winter's Fig. 4.1; the hip joint centre is put at the
greater trochanter.

Feet: each foot is one rigid body on a passive ankle hinge; its mass and inertia are those of
the whole foot (a uniform box from heel to toe tip), but only its rigid part bears on the floor.
The sole box runs from the heel, ``ExoParams.heel_fraction`` = 0.25 of the foot length behind
the ankle, to the metatarsal heads (the ball of the foot), ``ExoParams.sole_fraction`` = 0.725
of the foot length from the heel: 0.475 foot lengths (0.126 m for H = 1.75 m) ahead of the
ankle. Source: the lower-limb model of Delp et al. (IEEE Trans. Biomed. Eng. 37(8), 1990) as
distributed with OpenSim (gait2392, a 1.8 m subject) puts the metatarsophalangeal (MTP) axis
0.130 m ahead of the ankle axis (talus to calcaneus -0.049 m, calcaneus to MTP +0.179 m), 0.475
of its 0.274 m (0.152 x 1.8 m) foot. The toes beyond (0.275 of the foot, 7 cm) bend at the MTP
joints, and the paralysed pilot has no toe flexors to stiffen them: they are a box that meets
obstacles (a toe that hits a step stops the foot) but not the floor. An orthotic foot plate of
sulcus length ends at the same place, behind the toes.

Why the sole ends at the ball: a rigid sole out to the toe tip (0.20 m ahead of the ankle)
makes the swing foot a stilt. In early swing the shank leans forward 10-35 deg and the ankle
spring keeps the foot square to it, so the toe tip hangs 0.20 m x sin(lean) = 3.5-12 cm below
the ankle's sole level, more than the planned ankle height for most of the swing, and the
spring can press that toe down with up to k_ankle x angle / 0.20 m, about the body weight at
800 N m/rad and 12 deg: the swing foot would carry the pilot and drag while the unloaded stance
foot slid back.

Passive ankles: a spring-damper per ankle (default 800 N m/rad, 10 N m s/rad). Without torso
support the straight-legged body stands on them only if 2 k_ankle exceeds its gravity moment
about the ankles, m g h_COM ~ 820 N m/rad (95 kg, COM 0.88 m above the ankles): the default 800
has a 2x margin. With the torso support the ankle spring also carries part of the gravity
moment about the stance ankle that the stance hip would otherwise carry.

Torso support: a paraplegic pilot balances with parallel bars, walker or crutches (paper,
Section I). It is modelled as a stiff rotational spring-damper on root_pitch that holds the
torso upright; it gives no vertical or horizontal support.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco

from exoped_env.core.body import PilotParams, leg_lengths
from exoped_env.core.drive_data import DriveParams
from exoped_env.model.exo import ExoParams, JointLimits
from exoped_env.model.ground import FLOOR_BIT, OBSTACLE_BIT, geom_friction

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
_SKIN = (0.85, 0.7, 0.6, 1.0)
_FRAME = (0.25, 0.3, 0.35, 1.0)
_Y_AXIS_QUAT = [math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0]  # turns z onto y (looking along +y)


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


def _set_inertial(body: mujoco.MjsBody, parts: list[_Part]) -> None:
    """The body's mass and inertia: its parts combined."""
    part = _combine(parts)
    # Only Iyy matters for planar motion; Ixx = Izz = Iyy keeps the tensor valid.
    body.mass = part.mass
    body.ipos = [part.com[0], 0.0, part.com[1]]
    body.inertia = [part.inertia] * 3
    body.explicitinertial = True


def _visual(body: mujoco.MjsBody, rgba: tuple[float, ...], **kwargs: object) -> mujoco.MjsGeom:
    return body.add_geom(contype=0, conaffinity=0, group=2, rgba=list(rgba), **kwargs)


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


def _set_spring(joint: mujoco.MjsJoint, stiffness: float, damping: float) -> None:
    """A spring-damper about the joint's zero."""
    joint.stiffness = [stiffness, 0.0, 0.0]
    joint.damping = [damping, 0.0, 0.0]
    joint.springref = 0.0


def add_torso(
    spec: mujoco.MjSpec,
    pilot: PilotParams,
    exo: ExoParams,
    support: tuple[float, float] | None,
) -> mujoco.MjsBody:
    """The torso: the pilot's head, arms and trunk with the exo's pelvis frame, on the root
    joints (x, z slides reading the hip joint centre, pitch hinge), with the side camera.

    ``support``: (stiffness N m/rad, damping N m s/rad) of the parallel bars' hold on the
    torso pitch, or None for no support.
    """
    hip_height = sum(leg_lengths(pilot))  # standing, soles on the floor
    torso = spec.worldbody.add_body(name="torso", pos=[0.0, 0.0, hip_height])
    hat = _rod(pilot.hat_mass, (0.0, pilot.hat_com), pilot.hat_gyration)
    pelvis = _rod(exo.pelvis_mass, exo.pelvis_com, exo.gyration_fraction * 2 * exo.hip_half_width)
    _set_inertial(torso, [hat, pelvis])
    torso.add_joint(name="root_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
    # ref = hip height: qpos[root_z] is the hip's world z, and qpos0 is the standing pose.
    torso.add_joint(
        name="root_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0], ref=hip_height
    )
    pitch = torso.add_joint(name="root_pitch", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0])
    if support is not None:
        _set_spring(pitch, *support)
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
        quat=_Y_AXIS_QUAT,  # looking along +y, z up
    )
    torso.add_light(
        name="light",
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
        pos=[0.0, -1.0, 3.0],
        dir=[0.0, 0.3, -1.0],
        castshadow=False,
    )
    return torso


def _add_segment(
    parent: mujoco.MjsBody,
    name: str,
    joint: str,
    pos: list[float],
    length: float,
    parts: list[_Part],
    limits: tuple[float, float],
    armature: float,
    lateral: float,
    capsule: dict[str, Any],
) -> mujoco.MjsBody:
    """A leg segment (thigh or shank) hanging ``length`` below its hinge ``joint`` at ``pos``
    of ``parent``: a capsule (``capsule``: its contact and look), the drive's disc, a site."""
    segment = parent.add_body(name=name, pos=pos)
    _set_inertial(segment, parts)
    _add_hinge(segment, joint, limits, armature)
    segment.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[0.0, 0.0, 0.0, 0.0, 0.0, -length],
        contype=0,
        rgba=list(_SKIN),
        **capsule,
    )
    _visual(  # the drive: a flat motor disc at the joint, on the outside of the leg
        segment,
        _FRAME,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[_DRIVE_RADIUS, _DRIVE_HALF_WIDTH, 0.0],
        pos=[0.0, math.copysign(_THIGH_RADIUS + _DRIVE_HALF_WIDTH, lateral), 0.0],
        quat=_Y_AXIS_QUAT,  # cylinder axis along y
    )
    segment.add_site(name=f"{joint}_site", pos=[0.0, 0.0, 0.0])
    return segment


def _segment_parts(pilot: PilotParams, exo: ExoParams, segment: str, length: float) -> list[_Part]:
    """The pilot's ``segment`` ("thigh" or "shank") and the exo's frame on it, as rods along
    -z from the joint above."""
    return [
        _rod(
            getattr(pilot, f"{segment}_mass"),
            (0.0, -getattr(pilot, f"{segment}_com")),
            getattr(pilot, f"{segment}_gyration"),
        ),
        _rod(
            getattr(exo, f"{segment}_mass"),
            (0.0, -getattr(exo, f"{segment}_com_fraction") * length),
            exo.gyration_fraction * length,
        ),
    ]


def add_leg(
    torso: mujoco.MjsBody,
    side: str,
    *,
    pilot: PilotParams,
    exo: ExoParams,
    drive: DriveParams,
    limits: JointLimits,
    ankle: tuple[float, float],
    friction: float,
    joint_armature: bool,
) -> None:
    """Thigh, shank and foot of one leg (side "r" at -y or "l" at +y of the torso).

    ``ankle``: (stiffness N m/rad, damping N m s/rad) of the passive ankle. With
    ``joint_armature`` the rotor's inertia sits at the hip and knee joints (for plain torque
    motors; a dcmotor carries it as its own armature).
    """
    l_thigh, l_shank, h_ankle = leg_lengths(pilot)
    lateral = exo.hip_half_width if side == "l" else -exo.hip_half_width
    armature = drive.reflected_inertia if joint_armature else 0.0
    thigh = _add_segment(
        torso,
        f"thigh_{side}",
        f"hip_{side}",
        [0.0, lateral, 0.0],
        l_thigh,
        _segment_parts(pilot, exo, "thigh", l_thigh),
        limits.hip,
        armature,
        lateral,
        {"size": [_THIGH_RADIUS, 0.0, 0.0], "conaffinity": 0, "group": 2},
    )
    shank = _add_segment(
        thigh,
        f"shank_{side}",
        f"knee_{side}",
        [0.0, 0.0, -l_thigh],
        l_shank,
        _segment_parts(pilot, exo, "shank", l_shank),
        limits.knee,
        armature,
        lateral,
        {  # collides with obstacles only
            "name": f"shank_{side}",
            "size": [_SHANK_RADIUS, 0.0, 0.0],
            "conaffinity": OBSTACLE_BIT,
            "friction": geom_friction(friction),
        },
    )
    _add_foot(shank, side, pilot, exo, limits, ankle, friction, l_shank, h_ankle)


def _add_foot(
    shank: mujoco.MjsBody,
    side: str,
    pilot: PilotParams,
    exo: ExoParams,
    limits: JointLimits,
    ankle: tuple[float, float],
    friction: float,
    l_shank: float,
    h_ankle: float,
) -> None:
    """The foot on its passive ankle: the rigid sole (floor and obstacles), the toes
    (obstacles only), the sites of heel, ball, toe tip and the sole's halves."""
    foot = shank.add_body(name=f"foot_{side}", pos=[0.0, 0.0, -l_shank])
    length, width = pilot.foot_length, pilot.foot_width
    heel_x = -exo.heel_fraction * length  # x of the heel, the ball and the toe tip from the ankle
    ball_x = (exo.sole_fraction - exo.heel_fraction) * length
    toe_x = (1.0 - exo.heel_fraction) * length
    centre = (0.5 * (heel_x + toe_x), -0.5 * h_ankle)  # of the whole foot; sole at z = -h_ankle
    _set_inertial(
        foot,
        [
            _box(pilot.foot_mass, centre, length, h_ankle),
            _box(exo.foot_mass, centre, length, h_ankle),
        ],
    )
    _set_spring(_add_hinge(foot, f"ankle_{side}", limits.ankle), *ankle)
    toe_height = _TOE_HEIGHT_FRACTION * h_ankle
    for name, x0, x1, height, affinity, rgba in (
        # the rigid sole, heel to ball: the only part that bears on the floor
        (f"foot_{side}", heel_x, ball_x, h_ankle, FLOOR_BIT | OBSTACLE_BIT, _FRAME),
        # toes and shoe tip: they bend away from the floor, but stub on obstacles
        (f"toes_{side}", ball_x, toe_x, toe_height, OBSTACLE_BIT, _SKIN),
    ):
        foot.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[0.5 * (x0 + x1), 0.0, -h_ankle + 0.5 * height],
            size=[0.5 * (x1 - x0), 0.5 * width, 0.5 * height],
            contype=0,
            conaffinity=affinity,
            condim=3,
            friction=geom_friction(friction),
            rgba=list(rgba),
        )
    foot.add_site(name=f"ankle_{side}_site", pos=[0.0, 0.0, 0.0])
    for part, x in (("heel", heel_x), ("ball", ball_x), ("toe", toe_x)):
        foot.add_site(name=f"{part}_{side}_site", pos=[x, 0.0, -h_ankle])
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
