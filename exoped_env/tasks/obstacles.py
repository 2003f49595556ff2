"""The obstacle task over the shared tick: a course of boxes per env, its trips and readings.

Boxes lie across the path of each env (the model's mocap obstacles, ``exoped_env.model.ground``)
and are recycled ahead as the walker passes them. Contact sensors per leg and obstacle find
frontal contacts in every physics step: a trip, counted once per leg, obstacle and stride and
paid for with ``reward_trip``. The observation gains, for the next obstacles ahead, the
distance from the hip to the near face and the height.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from exoped_env.model.index import ModelIndex
from exoped_env.sim.observations import N_BASE_OBS, ObsField, fields
from exoped_env.sim.physics import BatchPhysics

_SENSOR_RANGE = 3.0  # m, how far ahead the terrain sensor sees obstacles
_FRONTAL_NORMAL = 0.5  # |x| of a contact normal above which an obstacle contact is frontal
_LEFT_BEHIND = 1.0  # m behind the rear foot beyond which an obstacle is moved ahead
_SIDES = ("r", "l")


@dataclass(frozen=True)
class ObstacleSettings:
    """The obstacle course: boxes across the path, recycled ahead as the walker passes them."""

    n_obstacles: int = 6
    height_range: tuple[float, float] = (0.03, 0.10)  # m
    spacing_range: tuple[float, float] = (0.8, 1.6)  # m, between near faces
    first_range: tuple[float, float] = (0.6, 1.0)  # m, first near face from the start
    depth: float = 0.1  # m, along x
    n_observed: int = 2

    def model_arguments(self) -> dict[str, float]:
        """The model's obstacle boxes for this course (``build_spec`` keyword arguments)."""
        return {
            "n_obstacles": self.n_obstacles,
            "obstacle_max_height": max(self.height_range[1], 0.01),
            "obstacle_depth": self.depth,
        }


def obstacle_observation(n_observed: int) -> dict[str, ObsField]:
    """The obstacle task's appended entries, for the next ``n_observed`` obstacles."""
    entries = []
    for i in range(n_observed):
        entries.append((f"obstacle_{i}_distance", 1, "m", 1.0, "hip to near face (3 if none)"))
        entries.append((f"obstacle_{i}_height", 1, "m", 0.1, "height above floor (0 if none)"))
    return fields(entries, N_BASE_OBS)


def add_trip_sensors(spec: mujoco.MjSpec, n_obstacles: int) -> None:
    """Contact sensors per (leg, obstacle): found, and the normal of the strongest contact."""
    for side in _SIDES:
        for k in range(n_obstacles):
            s = spec.add_sensor(
                name=f"trip_{side}_{k}",
                type=mujoco.mjtSensor.mjSENS_CONTACT,
                objtype=mujoco.mjtObj.mjOBJ_XBODY,
                objname=f"shank_{side}",
                reftype=mujoco.mjtObj.mjOBJ_BODY,
                refname=f"obstacle_{k}",
            )
            s.intprm[0] = 1 | 32  # data: found, normal
            s.intprm[1] = 2  # reduce: maxforce
            s.intprm[2] = 1  # num


def _trip_sensor_columns(model: mujoco.MjModel, n_obstacles: int) -> tuple[np.ndarray, np.ndarray]:
    """Columns of sensordata, (2 legs, n_obstacles): "found", and the contact normal's x."""
    found = np.zeros((2, n_obstacles), np.intp)
    for leg, side in enumerate(_SIDES):
        for k in range(n_obstacles):
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"trip_{side}_{k}")
            found[leg, k] = model.sensor_adr[sid]
    return found, found + 1  # the normal's x follows "found"


class ObstacleCourse:
    """The obstacles of N envs stepped by ``physics``: positions and heights ``(N, K)`` (m),
    trips so far ``(N,)``; ``ROW_STATE`` names the per-env state."""

    ROW_STATE = ("obstacle_x", "obstacle_h", "touching", "trip_stride", "trips")

    def __init__(
        self, settings: ObstacleSettings, physics: BatchPhysics, index: ModelIndex
    ) -> None:
        n, k = physics.n_envs, settings.n_obstacles
        self.settings, self.physics, self.index = settings, physics, index
        self.obstacle_x = np.zeros((n, k))
        self.obstacle_h = np.zeros((n, k))
        self.touching = np.zeros((n, 2, k), dtype=bool)  # (env, leg, obstacle) this stride
        self.trip_stride = np.full(n, -1)
        self.trips = np.zeros(n, dtype=np.int64)
        self._found_cols, self._normal_cols = _trip_sensor_columns(physics.model, k)

    def reset(self, ids: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """A new course for each of envs ``ids``, drawn from its generator."""
        cfg = self.settings
        for i in ids.tolist():
            rng = rngs[i]
            x = float(rng.uniform(*cfg.first_range))
            for k in range(cfg.n_obstacles):
                if k > 0:
                    x += float(rng.uniform(*cfg.spacing_range))
                self.obstacle_x[i, k] = x
                self.obstacle_h[i, k] = float(rng.uniform(*cfg.height_range))
            self._place(i, slice(None))
        self.touching[ids] = False
        self.trip_stride[ids] = -1
        self.trips[ids] = 0

    def count_trips(self, sensors: np.ndarray, stride: np.ndarray) -> np.ndarray:
        """New trips of this tick per env: a leg's frontal contact with an obstacle, counted
        once per leg, obstacle and stride (``sensors``: (N, n, nsensordata))."""
        found = sensors[:, :, self._found_cols] > 0.0  # (N, n, 2, K)
        frontal = np.abs(sensors[:, :, self._normal_cols]) > _FRONTAL_NORMAL
        hit = (found & frontal).any(axis=1)  # (N, 2, K)
        new_stride = stride != self.trip_stride
        self.touching[new_stride] = False
        self.trip_stride = stride.copy()
        new = hit & ~self.touching
        self.touching |= new
        count = new.sum(axis=(1, 2))
        self.trips += count
        return count

    def recycle(self, ids: np.ndarray | None, rngs: list[np.random.Generator]) -> None:
        """Move obstacles both feet have left well behind to the front of the course (among
        envs ``ids``; None: all)."""
        cfg = self.settings
        behind = self.obstacle_x + cfg.depth < self._rear_foot_x()[:, None] - _LEFT_BEHIND
        if ids is not None:  # only the envs stepped
            stepped = np.zeros(self.physics.n_envs, dtype=bool)
            stepped[ids] = True
            behind &= stepped[:, None]
        for i, k in zip(*np.nonzero(behind), strict=True):  # rare: one per metre walked
            rng = rngs[int(i)]
            gap = float(rng.uniform(*cfg.spacing_range))
            self.obstacle_x[i, k] = float(self.obstacle_x[i].max()) + gap
            self.obstacle_h[i, k] = float(rng.uniform(*cfg.height_range))
            self._place(int(i), np.array([k]))

    def observe(self, obs: np.ndarray, hip_x: np.ndarray) -> None:
        """Fill the obstacle entries of ``obs`` (N, n_obs), unscaled: distance from the hip
        (x ``hip_x``, m) to the near face and height of the next obstacles the rear foot has
        not passed, as far as the sensor sees (else its range and 0)."""
        cfg = self.settings
        n = self.physics.n_envs
        rear = self._rear_foot_x()
        ahead = self.obstacle_x + cfg.depth > rear[:, None]
        key = np.where(ahead, self.obstacle_x, np.inf)
        order = np.argsort(key, axis=1, kind="stable")[:, : cfg.n_observed]
        rows = np.arange(n)[:, None]
        x, h = self.obstacle_x[rows, order], self.obstacle_h[rows, order]
        valid = np.isfinite(key[rows, order])
        distance = x - 0.5 * cfg.depth - hip_x[:, None]
        seen = valid & (distance <= _SENSOR_RANGE)
        out = obs[:, N_BASE_OBS : N_BASE_OBS + 2 * cfg.n_observed]
        out[:, 0::2] = np.where(seen, distance, _SENSOR_RANGE)
        out[:, 1::2] = np.where(seen, h, 0.0)

    def _rear_foot_x(self) -> np.ndarray:
        return self.physics.site_xpos[:, self.index.heel_sites, 0].min(axis=1)

    def _place(self, i: int, k: np.ndarray | slice) -> None:
        """Put env ``i``'s obstacles ``k`` where the course has them (the box below the floor
        but for its height)."""
        rows = self.index.obstacle_mocap[k]
        pos = self.physics.mocap_pos
        pos[i, rows, 0] = self.obstacle_x[i, k]
        pos[i, rows, 1] = 0.0
        pos[i, rows, 2] = self.obstacle_h[i, k] - 0.5 * self.index.obstacle_max_height
