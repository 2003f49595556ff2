"""Addresses and ids in a compiled model, looked up once so the tick never uses names.

Joint 4-vectors are in ``JOINT_NAMES`` order (right hip, right knee, left hip, left knee);
leg 2-vectors are (right, left).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from exoped_env.core.drive_data import JOINT_NAMES
from exoped_env.model.ground import OBSTACLE_PARK_X

__all__ = ["ModelIndex", "standing_qpos"]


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
            obstacle_park_pos=_frozen([OBSTACLE_PARK_X, 0.0, -max_height]),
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
