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

from exoped_env.core.checks import check_number, check_range
from exoped_env.core.rewards import MAX_WEIGHT
from exoped_env.model.spec import check_model_argument
from exoped_env.sim.observations import N_BASE_OBS, ObsField, fields
from exoped_env.sim.task import Task, TaskContext, TickOutcome, TickState

SENSOR_RANGE = 3.0  # m, how far ahead the terrain sensor sees obstacles (and reports if none)
_FRONTAL_NORMAL = 0.5  # |x| of a contact normal above which an obstacle contact is frontal
_LEFT_BEHIND = 1.0  # m behind the rear foot beyond which an obstacle is moved ahead
_SIDES = ("r", "l")
MAX_OBSTACLES = 64  # boxes in the model at most


@dataclass(frozen=True)
class ObstacleSettings:
    """The obstacle course: boxes across the path, recycled ahead as the walker passes them.

    ``n_obstacles`` boxes in the model, ``obstacle_depth`` long in x, heights uniform in
    ``obstacle_height_range``, the first near face ``first_obstacle_range`` from the start and
    the gaps between near faces uniform in ``obstacle_spacing_range``; the next
    ``n_obstacles_observed`` are observed; ``reward_trip`` is ``-trip_penalty`` per trip.
    """

    n_obstacles: int = 6
    obstacle_height_range: tuple[float, float] = (0.02, 0.05)  # m: sills, curbs
    obstacle_spacing_range: tuple[float, float] = (1.2, 2.4)  # m, between near faces
    first_obstacle_range: tuple[float, float] = (0.6, 1.0)  # m, first near face from the start
    obstacle_depth: float = 0.1  # m, along x
    n_obstacles_observed: int = 2
    trip_penalty: float = 5.0

    def __post_init__(self) -> None:
        n = int(check_number("n_obstacles", self.n_obstacles, 1, MAX_OBSTACLES))
        checked = {
            "n_obstacles": n,
            "obstacle_height_range": check_range(
                "obstacle_height_range", self.obstacle_height_range, 0.0, 0.25
            ),
            "obstacle_spacing_range": check_range(
                "obstacle_spacing_range", self.obstacle_spacing_range, 0.2, 10.0
            ),
            "first_obstacle_range": check_range(
                "first_obstacle_range", self.first_obstacle_range, 0.2, 10.0
            ),
            "obstacle_depth": check_model_argument("obstacle_depth", self.obstacle_depth),
            "n_obstacles_observed": int(
                check_number("n_obstacles_observed", self.n_obstacles_observed, 1, n)
            ),
            "trip_penalty": check_number("trip_penalty", self.trip_penalty, 0.0, MAX_WEIGHT),
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)


def obstacle_observation(n_observed: int, start: int = N_BASE_OBS) -> dict[str, ObsField]:
    """The obstacle task's entries, for the next ``n_observed`` obstacles, from ``start`` on
    (by default right after level walking's)."""
    entries = []
    for i in range(n_observed):
        distance = f"hip to near face ({SENSOR_RANGE:g} if none)"
        entries.append((f"obstacle_{i}_distance", 1, "m", 1.0, distance))
        entries.append((f"obstacle_{i}_height", 1, "m", 0.1, "height above floor (0 if none)"))
    return fields(entries, start)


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


class ObstacleCourse(Task):
    """The obstacles of N envs: positions and heights ``(N, K)`` (m), trips so far ``(N,)``."""

    name = "obstacles"
    Settings = ObstacleSettings
    ROW_STATE = ("obstacle_x", "obstacle_h", "touching", "trip_stride", "trips")

    def model_arguments(self) -> dict[str, float]:
        """The model's obstacle boxes for this course (``build_spec`` keyword arguments)."""
        s = self.settings
        return {
            "n_obstacles": s.n_obstacles,
            "obstacle_max_height": max(s.obstacle_height_range[1], 0.01),
            "obstacle_depth": s.obstacle_depth,
        }

    def add_sensors(self, spec: mujoco.MjSpec) -> None:
        add_trip_sensors(spec, self.settings.n_obstacles)

    def observation(self, start: int) -> dict[str, ObsField]:
        return obstacle_observation(self.settings.n_obstacles_observed, start)

    def bind(self, context: TaskContext) -> None:
        super().bind(context)
        n, k = context.n_envs, self.settings.n_obstacles
        self.physics, self.index = context.physics, context.index
        self.obstacle_x = np.zeros((n, k))
        self.obstacle_h = np.zeros((n, k))
        self.touching = np.zeros((n, 2, k), dtype=bool)  # (env, leg, obstacle) this stride
        self.trip_stride = np.full(n, -1)
        self.trips = np.zeros(n, dtype=np.int64)
        self.new_trips = np.zeros(n, dtype=np.int64)
        self._found_cols, self._normal_cols = _trip_sensor_columns(context.model, k)
        self._root_x = int(context.index.root_qpos[0])
        self._start = context.observation_structure["obstacle_0_distance"].index.start

    def reset(self, ids: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """A new course for each of envs ``ids``, drawn from its generator."""
        cfg = self.settings
        for i in ids.tolist():
            rng = rngs[i]
            x = float(rng.uniform(*cfg.first_obstacle_range))
            for k in range(cfg.n_obstacles):
                if k > 0:
                    x += float(rng.uniform(*cfg.obstacle_spacing_range))
                self.obstacle_x[i, k] = x
                self.obstacle_h[i, k] = float(rng.uniform(*cfg.obstacle_height_range))
            self._place(i, slice(None))
        self.touching[ids] = False
        self.trip_stride[ids] = -1
        self.trips[ids] = 0

    def advance(self, outcome: TickOutcome) -> None:
        """The new trips of this tick (none where the physics failed)."""
        new_trips = self.count_trips(outcome.sensors, outcome.stride)
        new_trips[~outcome.ok] = 0
        self.new_trips = new_trips

    def reward_terms(self, outcome: TickOutcome, terminated: np.ndarray) -> dict[str, np.ndarray]:
        return {"trip": -self.settings.trip_penalty * self.new_trips}

    def info(self, outcome: TickOutcome) -> dict[str, np.ndarray]:
        return {"trips": self.trips.copy(), "new_trips": self.new_trips}

    def end_tick(self, stepped: np.ndarray | None, rngs: list[np.random.Generator]) -> None:
        self.recycle(stepped, rngs)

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

    def recycle(self, stepped: np.ndarray | None, rngs: list[np.random.Generator]) -> None:
        """Move obstacles both feet have left well behind to the front of the course (among
        the envs ``stepped``; None: all)."""
        cfg = self.settings
        behind = self.obstacle_x + cfg.obstacle_depth < self._rear_foot_x()[:, None] - _LEFT_BEHIND
        if stepped is not None:  # only the envs stepped ((N,) bool)
            behind &= stepped[:, None]
        for i, k in zip(*np.nonzero(behind), strict=True):  # rare: one per metre walked
            rng = rngs[int(i)]
            gap = float(rng.uniform(*cfg.obstacle_spacing_range))
            self.obstacle_x[i, k] = float(self.obstacle_x[i].max()) + gap
            self.obstacle_h[i, k] = float(rng.uniform(*cfg.obstacle_height_range))
            self._place(int(i), np.array([k]))

    def observe(self, obs: np.ndarray, state: TickState) -> None:
        """Fill the obstacle entries of ``obs`` (N, n_obs), unscaled: distance from the hip to
        the near face and height of the next obstacles the rear foot has not passed, as far as
        the sensor sees (else its range and 0)."""
        cfg = self.settings
        n = self.physics.n_envs
        hip_x = self.physics.qpos[:, self._root_x]
        rear = self._rear_foot_x()
        ahead = self.obstacle_x + cfg.obstacle_depth > rear[:, None]
        key = np.where(ahead, self.obstacle_x, np.inf)
        order = np.argsort(key, axis=1, kind="stable")[:, : cfg.n_obstacles_observed]
        rows = np.arange(n)[:, None]
        x, h = self.obstacle_x[rows, order], self.obstacle_h[rows, order]
        valid = np.isfinite(key[rows, order])
        distance = x - 0.5 * cfg.obstacle_depth - hip_x[:, None]
        seen = valid & (distance <= SENSOR_RANGE)
        out = obs[:, self._start : self._start + 2 * cfg.n_obstacles_observed]
        out[:, 0::2] = np.where(seen, distance, SENSOR_RANGE)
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
