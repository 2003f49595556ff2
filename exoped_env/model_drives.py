"""The actuators of the MuJoCo model: Exoped's four drives and the pilot's arms.

The hip and knee drives are MuJoCo's ``dcmotor`` actuators (driver PID, voltage and current
limits, winding heating; their parameters from ``exoped_env.core.actuators.DriveParams``);
the arms on the parallel bars push the pelvis along x.
"""

from __future__ import annotations

import mujoco

from exoped_env.core.actuators import DCMotorSettings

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


def add_arm_support(spec: mujoco.MjSpec, limit: float) -> None:
    """The actuator "arm_support": a horizontal force on the pelvis (root_x, ctrl = force, N)
    limited to ``limit``, the pilot's arms pushing and pulling on the bars."""
    arms = spec.add_actuator(name="arm_support", target="root_x", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    arms.set_to_motor()
    arms.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    arms.forcerange = [-limit, limit]
