"""The actuators of the MuJoCo model: Exoped's four drives and the pilot's arms.

The hip and knee drives are MuJoCo's ``dcmotor`` actuators (driver PID, voltage and current
limits, winding heating; their parameters from ``exoped_env.core.actuators.DriveParams``);
the pilot's arms on the parallel bars can only brake the pelvis along x.
"""

from __future__ import annotations

import mujoco

from exoped_env.core.drive_data import DCMotorSettings

_POS_VEL_INPUT = 3  # dcmotor input signature "pos vel" (mjINPUT_POS | mjINPUT_VEL)


def add_drive(spec: mujoco.MjSpec, joint: str, drive: DCMotorSettings | None) -> None:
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


def add_arms(spec: mujoco.MjSpec, limit: float, damping: float) -> None:
    """The pilot's arms on the bars: two actuators on the pelvis' horizontal slide (root_x)
    and the sensors of their power (``exoped_env.sim.arms`` sets their controls).

    - "arm_brake": a damper towards a reference speed, evaluated in every physics step:
      force = ctrl - damping * xdot with ctrl = damping * (reference speed), clipped to
      [-limit, 0] N. It pulls back only while the pelvis moves forward faster than the
      reference; with a reference >= 0 its power is never positive.
    - "arm_hold": a damper towards rest, force = -damping * xdot clipped to [0, limit] N: it
      holds the pelvis against moving backward, its power never positive either.
    - "arm_steady": a forward push (ctrl, N) within [0, limit].
    - sensors "arm_brake", "arm_hold", "arm_steady" (their forces, N) and "pelvis_speed"
      (m/s).

    ``damping`` is in N s/m, ``limit`` in N.
    """
    brake = spec.add_actuator(name="arm_brake", target="root_x", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    brake.set_to_motor()  # gain 1: ctrl in N
    brake.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    brake.biasprm[:3] = [0.0, 0.0, -damping]
    brake.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    brake.forcerange = [-limit, 0.0]
    hold = spec.add_actuator(name="arm_hold", target="root_x", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    hold.set_to_motor()
    hold.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    hold.biasprm[:3] = [0.0, 0.0, -damping]
    hold.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    hold.forcerange = [0.0, limit]
    steady = spec.add_actuator(
        name="arm_steady", target="root_x", trntype=mujoco.mjtTrn.mjTRN_JOINT
    )
    steady.set_to_motor()
    steady.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    steady.forcerange = [0.0, limit]
    for name in ("arm_brake", "arm_hold", "arm_steady"):
        spec.add_sensor(
            name=name,
            type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR,
            objname=name,
        )
    spec.add_sensor(
        name="pelvis_speed",
        type=mujoco.mjtSensor.mjSENS_JOINTVEL,
        objtype=mujoco.mjtObj.mjOBJ_JOINT,
        objname="root_x",
    )
