"""Sagittal-plane MuJoCo model of a paraplegic pilot wearing Exoped, built with mujoco.MjSpec.

Every length and mass comes from ``exoped_env.core.body.PilotParams`` (Winter's anthropometric
fractions of body height H and body mass M; the table is in ``exoped_env.core.body``),
``ExoParams`` (the exoskeleton's own parts, assumptions) and
``exoped_env.core.actuators.DriveParams`` (motor + gearhead). ``build_spec`` assembles the model
from its builders, in this order:

    the floor (model_ground) -> the torso and both legs, pilot and exo parts in each body
    (model_body, model_exo) -> the drives and the arms' support (model_drives) -> the sensors
    -> the obstacle boxes (model_ground);  ModelIndex (model_index) finds them in the compiled
    model.

Coordinates and signs (the planner's): x forward, z up, y to the pilot's left; the right leg is
at -y. All sagittal hinges (root_pitch, hips, knees, ankles) turn about -y, i.e. a positive angle
is counter-clockwise as seen by the side camera: hip and knee are 0 with the leg straight down, a
positive hip angle moves the foot forward, knee flexion is negative, a positive ankle angle lifts
the toe (dorsiflexion) and a positive root_pitch leans the torso backward. The root slide joints
read world coordinates of the hip joint centre: qpos[root_x] = x, qpos[root_z] = z.

Physics: implicitfast integrator, 1 ms steps, 30 solver iterations.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import mujoco

from exoped_env.core.body import PilotParams
from exoped_env.core.checks import check_number, check_positive
from exoped_env.core.drive_data import (
    AMBIENT_TEMPERATURE,
    DEFAULT_KD,
    DEFAULT_KI,
    DEFAULT_KP,
    JOINT_NAMES,
    PHYSICS_DT,
    DriveParams,
)
from exoped_env.model.body import add_leg, add_torso
from exoped_env.model.drives import add_arms, add_drive
from exoped_env.model.exo import ExoParams, JointLimits
from exoped_env.model.ground import add_floor, add_obstacles

__all__ = [
    "ANKLE_DAMPING",
    "ARM_DAMPING",
    "ANKLE_STIFFNESS",
    "FRICTION",
    "MODEL_BOUNDS",
    "SUPPORT_DAMPING",
    "SUPPORT_STIFFNESS",
    "Bound",
    "build_model",
    "build_spec",
    "check_model_argument",
]

#: Default passive ankle, torso support and foot friction (the env's defaults too).
ANKLE_STIFFNESS = 800.0  # N m/rad
ANKLE_DAMPING = 10.0  # N m s/rad
SUPPORT_STIFFNESS = 3000.0  # N m/rad
SUPPORT_DAMPING = 300.0  # N m s/rad
FRICTION = 1.0  # foot-ground sliding friction coefficient
#: 1/s: the arms' damping per kg of body mass; braking an excess speed takes about 1/20 s
ARM_DAMPING = 20.0


class Bound(NamedTuple):
    """The closed interval a numeric argument must lie in, with its unit."""

    low: float
    high: float
    unit: str = ""


#: The allowed values of the model's numeric arguments; the envs' keyword arguments of the
#: same names are checked against these too (one source of the bounds).
MODEL_BOUNDS: dict[str, Bound] = {
    "ankle_stiffness": Bound(0.0, 1e5, "N m/rad"),
    "ankle_damping": Bound(0.0, 1e4, "N m s/rad"),
    "support_stiffness": Bound(0.0, 1e6, "N m/rad"),
    "support_damping": Bound(0.0, 1e5, "N m s/rad"),
    "physics_dt": Bound(1e-4, 0.01, "s"),
    "friction": Bound(0.05, 5.0),
    "kp": Bound(0.0, 1e6, "N m/rad"),
    "ki": Bound(0.0, 1e6, "N m/(rad s)"),
    "kd": Bound(0.0, 1e5, "N m s/rad"),
    "ambient_temperature": Bound(-20.0, 60.0, "deg C"),
    "obstacle_depth": Bound(0.01, 0.5, "m"),
}


def check_model_argument(name: str, value: Any) -> float:
    """``value`` as a float inside ``MODEL_BOUNDS[name]``, else a ValueError naming both."""
    low, high, unit = MODEL_BOUNDS[name]
    return check_number(name, value, low, high, unit)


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
    arm_damping: float = 0.0,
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
        arm_support_limit: N; > 0 adds the pilot's arms on the parallel bars or walker, a
            brake and a steadying force on the pelvis' horizontal slide, each limited to this
            (``model_drives.add_arms``). 0: no arms.
        arm_damping: N s/m, the brake's damping above its reference speed.
    """
    pilot = PilotParams() if pilot is None else pilot
    exo = ExoParams() if exo is None else exo
    drive = DriveParams() if drive is None else drive
    limits = JointLimits() if joint_limits is None else joint_limits
    for name, value in (
        ("ankle_stiffness", ankle_stiffness),
        ("ankle_damping", ankle_damping),
        ("support_stiffness", support_stiffness),
        ("support_damping", support_damping),
        ("physics_dt", physics_dt),
        ("obstacle_depth", obstacle_depth),
        ("friction", friction),
        ("ambient_temperature", ambient_temperature),
        *([] if pid_gains is None else zip(("kp", "ki", "kd"), pid_gains, strict=True)),
    ):
        check_model_argument(name, value)
    check_positive("obstacle_max_height", obstacle_max_height, "m")
    check_positive("obstacle_width", obstacle_width, "m")
    check_positive("arm_support_limit", arm_support_limit, "N", allow_zero=True)
    check_positive("arm_damping", arm_damping, "N s/m", allow_zero=True)
    if not (isinstance(n_obstacles, int) and n_obstacles >= 0):
        raise ValueError(f"n_obstacles must be an int >= 0, got {n_obstacles!r}")
    if not (isinstance(solver_iterations, int) and solver_iterations >= 1):
        raise ValueError(f"solver_iterations must be an int >= 1, got {solver_iterations!r}")
    drive_settings = (
        None
        if pid_gains is None
        else drive.dcmotor(*pid_gains, ambient=ambient_temperature, voltage_limited=voltage_limited)
    )

    spec = _new_spec(physics_dt, solver_iterations)
    add_floor(spec, friction)
    support = (support_stiffness, support_damping) if torso_support else None
    torso = add_torso(spec, pilot, exo, support)
    for side in ("r", "l"):
        add_leg(
            torso,
            side,
            pilot=pilot,
            exo=exo,
            drive=drive,
            limits=limits,
            ankle=(ankle_stiffness, ankle_damping),
            friction=friction,
            # the rotor's inertia enters through the dcmotor's armature (x gear^2), else here
            joint_armature=drive_settings is None,
        )
    for joint in JOINT_NAMES:
        add_drive(spec, joint, drive_settings)
    if arm_support_limit > 0.0:
        add_arms(spec, arm_support_limit, arm_damping)
    _add_sensors(spec)
    add_obstacles(spec, n_obstacles, obstacle_max_height, obstacle_depth, obstacle_width, friction)
    return spec


def build_model(**kwargs: Any) -> mujoco.MjModel:
    """Compile the pilot + Exoped model; keyword arguments as for :func:`build_spec`."""
    return build_spec(**kwargs).compile()


def _new_spec(physics_dt: float, solver_iterations: int) -> mujoco.MjSpec:
    """An empty spec with the model's compiler, physics and offscreen-rendering options."""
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
    return spec


def _add_sensors(spec: mujoco.MjSpec) -> None:
    """What the logs, rewards and audit read at every physics step.

    Sensors are evaluated before the step integrates: the state the actuators acted on.
    Columns in this order: joint positions, joint velocities, joint torques of the drives
    (JOINT_NAMES order), then per foot (right, left) and sole half (heel, ball) the contact
    force inside the half and the sole's linear velocity there (world frame).
    """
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
            for suffix, sensor_type in (
                ("touch", mujoco.mjtSensor.mjSENS_TOUCH),
                ("vel", mujoco.mjtSensor.mjSENS_FRAMELINVEL),
            ):
                spec.add_sensor(
                    name=f"{site}_{suffix}",
                    type=sensor_type,
                    objtype=mujoco.mjtObj.mjOBJ_SITE,
                    objname=site,
                )
