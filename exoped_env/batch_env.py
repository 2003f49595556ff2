"""The control tick of N exoskeletons at once: the one implementation behind every env face.

    actions (N, 3) -> ActionMap -> gait parameters -> gait generator (one tick of references)
      -> joint setpoints (clamped to the joint limits) -> MuJoCo, N simulations in C
         (dcmotor drives: PID, voltage and current limits, winding heating)
      -> housing thermal node and current derating (numpy) -> observation, reward, audit

Every array has a leading env axis; the single ``gym.Env`` is a batch of one, the vector envs
are batches of N. Elementwise numpy keeps env i of a batch equal, bit for bit, to a batch of
one fed the same actions. Per-env Python runs only on rare events (a reset, an obstacle moved
ahead of the walker).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import mujoco
import numpy as np

from exoped_env.core import rewards
from exoped_env.core.actions import ActionMap, step_length_scale
from exoped_env.core.actuators import (
    DriveParams,
    HousingNode,
    derated_torque_limit,
    winding_resistance,
)
from exoped_env.core.body import PilotParams
from exoped_env.core.gait import RIGHT, BatchGaitGenerator
from exoped_env.core.rewards import RewardWeights, reward_terms
from exoped_env.model import (
    ModelIndex,
    build_spec,
    standing_qpos,
)
from exoped_env.physics import BatchPhysics

CONTROL_DT = 0.02  # s, default control tick (50 Hz)
OBS_LIMIT = 10.0  # normalised observations are clipped to [-OBS_LIMIT, OBS_LIMIT]
TEMPERATURE_SCALE = 100.0  # K: the observed winding rise above ambient is divided by this
_SENSOR_RANGE = 3.0  # m, how far ahead the terrain sensor sees obstacles
_FRONTAL_NORMAL = 0.5  # |x| of a contact normal above which an obstacle contact is frontal
_TOUCH_FORCE = 1.0  # N: a sole half touches the ground above this normal force
_SLIP_DEADBAND = 0.01  # m/s: slower sliding is the soft contact's creep, not slip
_AT_LIMIT = 1.0 - 1e-6  # a torque this close to a limit counts as at the limit


class ObsField(NamedTuple):
    """One entry of an observation structure: name, slice, unit and scale (obs = value / scale)."""

    name: str
    index: slice
    unit: str
    scale: tuple[float, ...]
    meaning: str


def _structure(
    entries: list[tuple[str, int, str, float, str]], start: int = 0
) -> dict[str, ObsField]:
    """Consecutive observation entries (name, size, unit, scale, meaning) from ``start`` on."""
    out = {}
    for name, size, unit, scale, meaning in entries:
        out[name] = ObsField(name, slice(start, start + size), unit, (scale,) * size, meaning)
        start += size
    return out


#: The observation of the level-walking task, in order (the obstacle task appends its own).
BASE_OBSERVATION = _structure(
    [
        ("joint_angles", 4, "rad", 1.0, "right hip, right knee, left hip, left knee"),
        ("joint_velocities", 4, "rad/s", 5.0, "same order"),
        ("torso_pitch", 1, "rad", 0.5, "forward lean positive"),
        ("torso_pitch_rate", 1, "rad/s", 2.0, "forward lean rate"),
        ("pelvis_height", 1, "m", 0.1, "hip joint height minus its standing height"),
        ("pelvis_velocity", 1, "m/s", 1.0, "forward velocity of the hip joint"),
        ("swing_leg", 1, "-", 1.0, "+1 right, -1 left"),
        ("stride_phase", 1, "-", 1.0, "(t - t0) / (t_f - t0) in [0, 1]"),
        ("gait_parameters", 3, "-", 1.0, "Ls, Hs, ts in force, in action units"),
        ("ankles", 4, "m", 0.5, "right ankle x, z, left ankle x, z relative to the hip"),
        ("winding_temperature", 4, "K", TEMPERATURE_SCALE, "winding rise above ambient"),
    ]
)
N_BASE_OBS = max(f.index.stop for f in BASE_OBSERVATION.values())


def obstacle_observation(n_observed: int) -> dict[str, ObsField]:
    """The obstacle task's appended entries, for the next ``n_observed`` obstacles."""
    entries = []
    for i in range(n_observed):
        entries.append((f"obstacle_{i}_distance", 1, "m", 1.0, "hip to near face (3 if none)"))
        entries.append((f"obstacle_{i}_height", 1, "m", 0.1, "height above floor (0 if none)"))
    return _structure(entries, N_BASE_OBS)


def pilot_observation(start: int) -> dict[str, ObsField]:
    """The pilot's size, appended at ``start`` when the env draws a pilot per episode."""
    return _structure(
        [
            ("pilot_height", 1, "m", 1.0, "body height of this episode's pilot"),
            ("pilot_mass", 1, "kg", 100.0, "body mass of this episode's pilot"),
        ],
        start,
    )


def command_observation(start: int) -> dict[str, ObsField]:
    """The walking-command entries, appended at ``start`` when the env has a speed command."""
    return _structure(
        [
            ("speed_command", 1, "m/s", 1.0, "the commanded walking speed"),
            ("walking_speed", 1, "m/s", 1.0, "pelvis forward speed, low-pass filtered"),
        ],
        start,
    )


@dataclass(frozen=True)
class SpeedCommand:
    """The user's intent: a commanded walking speed, resampled during an episode.

    Every ``period_range`` seconds (uniform) the command is drawn anew: 0 (stop) with
    ``stop_probability``, else uniform in ``speed_range``. The walking speed compared with it
    is the pelvis speed low-pass filtered with time constant ``filter_time`` (a stride's
    stop-and-go is not a tracking error).
    """

    speed_range: tuple[float, float] = (0.1, 0.35)  # m/s
    period_range: tuple[float, float] = (3.0, 6.0)  # s
    stop_probability: float = 0.2
    filter_time: float = 1.0  # s
    tracking_width: float = 0.1  # m/s: reward_tracking falls to 1/e this far off the command


def _check_number(name: str, value: Any, low: float, high: float, unit: str = "") -> float:
    """Validate a constructor argument: a finite number in [low, high]."""
    unit = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ValueError(f"{name} must be a number in [{low}, {high}]{unit}, got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and low <= value <= high):
        raise ValueError(f"{name} must be in [{low}, {high}]{unit}, got {value!r}")
    return value


def _check_range(name: str, value: Any, low: float, high: float) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a pair (low, high) in [{low}, {high}], got {value!r}"
        ) from None
    if not (math.isfinite(a) and math.isfinite(b) and low <= a <= b <= high):
        raise ValueError(f"{name} must satisfy {low} <= low <= high <= {high}, got {value!r}")
    return a, b


@dataclass(frozen=True)
class ObstacleSettings:
    """The obstacle course: boxes across the path, recycled ahead as the walker passes them."""

    n_obstacles: int = 6
    height_range: tuple[float, float] = (0.03, 0.10)  # m
    spacing_range: tuple[float, float] = (0.8, 1.6)  # m, between near faces
    first_range: tuple[float, float] = (0.6, 1.0)  # m, first near face from the start
    depth: float = 0.1  # m, along x
    n_observed: int = 2


class TickRecord(NamedTuple):
    """Everything that happened in the physics substeps of the last control tick.

    Arrays are ``(N, n_substeps, ...)``; joint columns are right hip, right knee, left hip,
    left knee, planned coordinates follow ``gait.COORDINATES``.
    """

    time: np.ndarray  # s
    joint_reference: np.ndarray  # rad, after clamping to the joint limits
    joint_position: np.ndarray  # rad, measured
    joint_velocity: np.ndarray  # rad/s
    torque: np.ndarray  # N m, joint torque of the drive
    current: np.ndarray  # A, motor current
    planned_position: np.ndarray  # m, (N, n, 6)
    planned_jerk: np.ndarray  # m/s^3, (N, n, 6)
    pelvis: np.ndarray  # (N, n, 2) world x, z of the hip joint, m
    winding_temperature: np.ndarray  # deg C


class StepResult(NamedTuple):
    """One tick for N envs: observation (N, n_obs), reward, terminated (N,), info arrays.

    Every array of ``info`` is new at each step (callers may keep or change them).
    """

    observation: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    info: dict[str, np.ndarray]


class ExopedBatch:
    """N Exoped envs stepped together; see ``exoped_env.env.ExopedEnv`` for the specification.

    The keyword arguments are the env's (``ExopedEnv``, whose signature holds their defaults;
    ``env.make_core`` fills them in), plus ``n_envs``, ``nthread``, the reward ``weights`` and,
    for the obstacle task and the user's intent, ``obstacles`` and ``command``.
    """

    def __init__(
        self,
        *,
        n_envs: int = 1,
        nthread: int | None = None,
        obstacles: ObstacleSettings | None = None,
        command: SpeedCommand | None = None,
        pilot_height: float | None,
        pilot_mass: float | None,
        pilot_height_range: tuple[float, float],
        pilot_bmi_range: tuple[float, float],
        physics_dt: float,
        control_dt: float,
        step_length_range: tuple[float, float],
        clearance_range: tuple[float, float],
        step_time_range: tuple[float, float],
        peak_mode: str,
        min_remaining: float,
        kp: float,
        ki: float,
        kd: float,
        drive_limits: str,
        ambient_temperature: float,
        ankle_stiffness: float,
        ankle_damping: float,
        torso_support: bool,
        arm_support: float,
        support_stiffness: float,
        support_damping: float,
        friction: float,
        weights: RewardWeights | None = None,
        fall_height: float,
        max_pitch: float,
        reset_noise_scale: float,
    ) -> None:
        physics_dt = _check_number("physics_dt", physics_dt, 1e-4, 0.01, "s")
        control_dt = _check_number("control_dt", control_dt, physics_dt, 1.0, "s")
        substeps = control_dt / physics_dt
        if abs(substeps - round(substeps)) > 1e-9 * substeps:
            raise ValueError(
                f"control_dt must be an integer multiple of physics_dt, got "
                f"control_dt={control_dt} s, physics_dt={physics_dt} s (ratio {substeps:.6g})"
            )
        if drive_limits not in ("full", "peak_only"):
            raise ValueError(f"drive_limits must be 'full' or 'peak_only', got {drive_limits!r}")
        if not isinstance(torso_support, bool):
            raise ValueError(f"torso_support must be True or False, got {torso_support!r}")
        self.n_envs = int(_check_number("n_envs", n_envs, 1, 4096))
        self.physics_dt = physics_dt
        self.n_substeps = int(round(substeps))
        self.dt = self.n_substeps * physics_dt
        self.action_map = ActionMap(step_length_range, clearance_range, step_time_range)
        self.weights = RewardWeights() if weights is None else weights
        self.fall_height = _check_number("fall_height", fall_height, 0.1, 0.99)
        self.max_pitch = _check_number("max_pitch", max_pitch, 0.05, math.pi / 2, "rad")
        self.reset_noise_scale = _check_number("reset_noise_scale", reset_noise_scale, 0.0, 0.1)
        self.drive_limits = drive_limits
        self.ambient = _check_number(
            "ambient_temperature", ambient_temperature, -20.0, 60.0, "deg C"
        )
        arm_support = _check_number("arm_support", arm_support, 0.0, 0.5)
        if pilot_height is None and pilot_mass is not None:
            raise ValueError(
                f"pilot_mass needs pilot_height (None: a pilot per episode), got {pilot_mass!r}"
            )
        if pilot_height is None:  # the model's base pilot; each episode draws its own
            self.pilot = PilotParams()
        else:
            height = _check_number("pilot_height", pilot_height, 1.4, 2.1, "m")
            if pilot_mass is None:  # the reference pilot's body mass index
                pilot_mass = PilotParams().mass * (height / PilotParams().height) ** 2
            mass = _check_number("pilot_mass", pilot_mass, 40.0, 150.0, "kg")
            self.pilot = PilotParams(height=height, mass=mass)
        self.drive = DriveParams()
        self.obstacles = obstacles
        model_extras = {}
        if obstacles is not None:
            model_extras = {
                "n_obstacles": obstacles.n_obstacles,
                "obstacle_max_height": max(obstacles.height_range[1], 0.01),
                "obstacle_depth": obstacles.depth,
            }
        # a patient per episode (unless pilot_height fixes one): height uniform in its range,
        # mass from a uniform body mass index
        self.pilot_height_range = self.pilot_bmi_range = None
        if pilot_height is None:
            self.pilot_height_range = _check_range(
                "pilot_height_range", pilot_height_range, 1.4, 2.1
            )
            self.pilot_bmi_range = _check_range("pilot_bmi_range", pilot_bmi_range, 15.0, 35.0)
            (h0, h1), (b0, b1) = self.pilot_height_range, self.pilot_bmi_range
            if b0 * h0 * h0 < 40.0 or b1 * h1 * h1 > 150.0:
                raise ValueError(
                    "pilot_bmi_range x pilot_height_range^2 must keep the mass in [40, 150] kg, "
                    f"got {b0 * h0 * h0:.1f} - {b1 * h1 * h1:.1f} kg"
                )
        self._arm_support = arm_support
        self._spec_kwargs = dict(
            drive=self.drive,
            ankle_stiffness=_check_number("ankle_stiffness", ankle_stiffness, 0.0, 1e5, "N m/rad"),
            ankle_damping=_check_number("ankle_damping", ankle_damping, 0.0, 1e4, "N m s/rad"),
            torso_support=torso_support,
            support_stiffness=_check_number(
                "support_stiffness", support_stiffness, 0.0, 1e6, "N m/rad"
            ),
            support_damping=_check_number(
                "support_damping", support_damping, 0.0, 1e5, "N m s/rad"
            ),
            physics_dt=physics_dt,
            friction=_check_number("friction", friction, 0.05, 5.0),
            pid_gains=(
                _check_number("kp", kp, 0.0, 1e6, "N m/rad"),
                _check_number("ki", ki, 0.0, 1e6, "N m/(rad s)"),
                _check_number("kd", kd, 0.0, 1e5, "N m s/rad"),
            ),
            ambient_temperature=self.ambient,
            voltage_limited=drive_limits == "full",
            arm_support_limit=1.0 if arm_support > 0.0 else 0.0,  # set per model below
            **model_extras,
        )
        self.model = self._compile(self.pilot)
        self.index = index = ModelIndex.from_model(self.model)
        self._trip_columns = _trip_sensor_columns(self.model, obstacles)
        self.physics = BatchPhysics(self.model, self.n_envs, self.n_substeps, nthread)
        self.housing = HousingNode(self.drive, self.dt)
        # One source of truth: the planner uses the leg lengths the model was built with.
        self.gait = BatchGaitGenerator(
            index.thigh_length,
            index.shank_length,
            self.n_envs,
            peak_mode=peak_mode,
            min_remaining=_check_number("min_remaining", min_remaining, 0.05, 1.0, "s"),
        )
        n = self.n_envs
        self._standing_qpos = np.tile(standing_qpos(self.model), (n, 1))
        self._standing_height = self._standing_qpos[:, index.root_qpos[1]].copy()
        self.pilot_height = np.full(n, self.pilot.height)  # m, per env
        self.pilot_mass = np.full(n, self.pilot.mass)  # kg, per env
        #: per env: the pilot's scale of the action map's step-length range
        self.step_length_scale = np.full(n, step_length_scale(self.pilot.height))
        self._joint_low = index.joint_range[:, 0].copy()
        self._joint_high = index.joint_range[:, 1].copy()
        self._root_x, self._root_z, self._root_pitch = (int(i) for i in index.root_qpos)
        self._root_x_dof, _, self._root_pitch_dof = (int(i) for i in index.root_qvel)
        self._joint_qpos = index.joint_qpos
        self._joint_qvel = index.joint_qvel
        self._temperature_act = _temperature_act(self.model, index)
        self._integral_act = self._temperature_act - 1 if ki > 0 else None
        self._dc = _DCMotorArrays.from_model(self.model, index)
        self._ctrl_pos = self.model.actuator_ctrladr[index.actuators]
        self._gear = index.gear.copy()
        arms = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, "arm_support")
        self._arm_ctrl = int(self.model.actuator_ctrladr[arms]) if arms >= 0 else -1
        self._mass = np.full(self.n_envs, float(self.model.body_mass.sum()))  # kg, per env
        sensors = index.joint_position_sensors, index.joint_velocity_sensors, index.torque_sensors
        self._q_cols, self._qd_cols, self._tau_cols = (np.asarray(c) for c in sensors)
        self._touch_cols = np.asarray(index.sole_touch_sensors)  # (2, 2)
        self._slipvel_cols = np.asarray(index.sole_velocity_sensors)  # (2, 2), x columns
        self.observation_structure = dict(BASE_OBSERVATION)
        if obstacles is not None:
            self.observation_structure.update(obstacle_observation(obstacles.n_observed))
        self.command = command
        if command is not None:
            start = max(f.index.stop for f in self.observation_structure.values())
            self.observation_structure.update(command_observation(start))
        start = max(f.index.stop for f in self.observation_structure.values())
        self.observation_structure.update(pilot_observation(start))
        self.n_obs = max(f.index.stop for f in self.observation_structure.values())
        self._obs_scale = np.ones(self.n_obs)
        for f in self.observation_structure.values():
            self._obs_scale[f.index] = f.scale
        self._inverse_obs_scale = 1.0 / self._obs_scale
        n = self.n_envs
        self.rngs = [np.random.default_rng() for _ in range(n)]
        self.params = self._zero_action_values()
        self._last_reference = np.zeros((n, 4))
        self.housing_rise = np.zeros((n, 4))
        self.torque_limit = np.full((n, 4), self.drive.peak_torque)
        self._derate = drive_limits == "full"
        if obstacles is not None:
            k = obstacles.n_obstacles
            self.obstacle_x = np.zeros((n, k))
            self.obstacle_h = np.zeros((n, k))
            self._touching = np.zeros((n, 2, k), dtype=bool)
            self._trip_stride = np.full(n, -1)
            self.trips = np.zeros(n, dtype=np.int64)
        self.speed_command = np.zeros(n)  # m/s
        self.walking_speed = np.zeros(n)  # m/s, filtered
        self._episode_time = np.zeros(n)  # s
        self._next_command = np.zeros(n)  # s, episode time of the next draw
        self.last_tick: TickRecord | None = None
        self.last_obs = np.zeros((n, self.n_obs))

    def _compile(self, pilot: PilotParams) -> mujoco.MjModel:
        """The model of ``pilot`` in the exoskeleton, with this task's sensors and limits."""
        spec = build_spec(pilot=pilot, **self._spec_kwargs)
        if self.obstacles is not None:
            _add_trip_sensors(spec, self.obstacles.n_obstacles)
        model = spec.compile()
        arms = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "arm_support")
        if arms >= 0:  # the arms push with up to this share of the pilot's weight
            limit = self._arm_support * 9.81 * float(model.body_mass.sum())
            model.actuator_forcerange[arms] = (-limit, limit)
        return model

    def _zero_action_values(self) -> np.ndarray:
        """Every env's gait parameters of the zero action, ``(N, 3)``."""
        values = np.tile(self.action_map.to_values(np.zeros(3)), (self.n_envs, 1))
        values[:, 0] *= self.step_length_scale
        return values

    def _set_patients(self, ids: np.ndarray) -> None:
        """Draw a patient for each of envs ``ids`` and put it into the model, planner and IK."""
        (h0, h1), (b0, b1) = self.pilot_height_range, self.pilot_bmi_range
        for i in ids.tolist():
            rng = self.rngs[i]
            height = float(rng.uniform(h0, h1))
            mass = float(rng.uniform(b0, b1)) * height * height
            model = self._compile(PilotParams(height=height, mass=mass))
            index = ModelIndex.from_model(model)
            self.physics.set_model(np.array([i]), model)
            self.gait.set_legs([i], index.thigh_length, index.shank_length)
            self.pilot_height[i], self.pilot_mass[i] = height, mass
            self.step_length_scale[i] = step_length_scale(height)
            self._standing_qpos[i] = standing_qpos(model)
            self._standing_height[i] = self._standing_qpos[i, index.root_qpos[1]]
            self._mass[i] = float(model.body_mass.sum())

    # ------------------------------------------------------------------ reset
    def reset(self, ids: np.ndarray, seeds: list[int | None] | None = None) -> np.ndarray:
        """Start new episodes in envs ``ids``; ``seeds[j]`` reseeds env ``ids[j]`` if not None.

        Returns the observations of those envs, ``(len(ids), n_obs)``.
        """
        ids = np.asarray(ids, dtype=np.intp)
        if seeds is not None:
            for i, seed in zip(ids.tolist(), seeds, strict=True):
                if seed is not None:
                    self.rngs[i] = np.random.default_rng(seed)
        m = self.model
        if self.pilot_height_range is not None:
            self._set_patients(ids)
        qpos = self._standing_qpos[ids].copy()
        qvel = np.zeros((len(ids), m.nv))
        s = self.reset_noise_scale
        if s > 0:
            for j, i in enumerate(ids.tolist()):
                rng = self.rngs[i]
                joints = qpos[j, self._joint_qpos] + rng.uniform(-s, s, 4)
                qpos[j, self._joint_qpos] = np.clip(joints, self._joint_low, self._joint_high)
                qvel[j] = rng.uniform(-s, s, m.nv)
        self.gait.reset(ids)
        self._last_reference[ids] = np.clip(
            self.gait.joint_angles()[ids], self._joint_low, self._joint_high
        )
        self.physics.reset(ids, qpos, qvel)
        self.params[ids] = self._zero_action_values()[ids]
        self.housing_rise[ids] = 0.0
        self.torque_limit[ids] = self.drive.peak_torque
        self._write_torque_limit()
        if self.obstacles is not None:
            self._reset_obstacles(ids)
        self._episode_time[ids] = 0.0
        self.walking_speed[ids] = 0.0
        if self.command is not None:
            self._next_command[ids] = 0.0
            self._draw_commands(ids)
        self.physics.batch.forward(ids)
        obs = self._observation()
        self.last_obs[ids] = obs[ids]
        return obs[ids]

    # ------------------------------------------------------------------ the tick
    def step(self, actions: np.ndarray, active: np.ndarray | None = None) -> StepResult:
        """Advance every env by one control tick with ``actions`` ``(N, 3)``.

        ``active`` (N,) bool steps only those envs: the others keep their state (their rows
        of the result are meaningless). It costs a copy of the others' state, for the rare
        tick in which some envs start over (a vector env's autoreset).

        Raises ValueError, naming the row, if an action is not finite; nothing is stepped then.
        """
        if active is not None and not np.all(active):
            saved = self._save_rows(~np.asarray(active, dtype=bool))
            actions = np.where(np.asarray(active)[:, None], actions, 0.0)
            result = self._step(actions, np.flatnonzero(active))
            self._restore_rows(saved)
            return result
        return self._step(actions, None)

    _ROW_STATE = (
        "params",
        "_last_reference",
        "housing_rise",
        "torque_limit",
        "last_obs",
        "obstacle_x",
        "obstacle_h",
        "_touching",
        "_trip_stride",
        "trips",
        "speed_command",
        "walking_speed",
        "_episode_time",
        "_next_command",
    )

    def _save_rows(self, rows: np.ndarray) -> dict[str, Any]:
        """Copies of the per-env state of ``rows`` (a bool mask), for _restore_rows."""
        saved: dict[str, Any] = {"rows": rows, "act": self.physics.act[rows].copy()}
        for name in self._ROW_STATE:
            if hasattr(self, name):
                saved[name] = getattr(self, name)[rows].copy()
        saved["gait"] = self.gait.save_rows(rows)
        return saved

    def _restore_rows(self, saved: dict[str, Any]) -> None:
        rows = saved["rows"]
        self.physics.act[rows] = saved["act"]
        for name in self._ROW_STATE:
            if name in saved:
                getattr(self, name)[rows] = saved[name]
        self.gait.restore_rows(saved["gait"])
        self._write_torque_limit()

    def _step(self, actions: np.ndarray, ids: np.ndarray | None) -> StepResult:
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (self.n_envs, 3):
            raise ValueError(
                f"actions must have shape ({self.n_envs}, 3) (Ls, Hs, ts per env), "
                f"got {actions.shape}"
            )
        finite = np.isfinite(actions).all(axis=1)
        if not finite.all():
            row = int(np.flatnonzero(~finite)[0])
            raise ValueError(
                f"action of env {row} must be finite, got {actions[row].tolist()}; "
                "nothing was stepped"
            )
        values, action_clipped = self.action_map.map_batch(actions, self.step_length_scale)
        self.params[:] = values
        dt = self.physics_dt
        plan = self._plan(values)
        reference = np.minimum(np.maximum(plan["joints"], self._joint_low), self._joint_high)
        reference_clipped = (reference != plan["joints"]).any(axis=(1, 2))
        reference_velocity = np.empty_like(reference)
        reference_velocity[:, 0] = reference[:, 0] - self._last_reference
        np.subtract(reference[:, 1:], reference[:, :-1], out=reference_velocity[:, 1:])
        reference_velocity *= 1.0 / dt
        self._last_reference = reference[:, -1].copy()

        ctrl = self.physics.control_buffer()
        ctrl[:, :, self._ctrl_pos] = reference * self._gear
        ctrl[:, :, self._ctrl_pos + 1] = reference_velocity * self._gear
        if self._arm_ctrl >= 0:  # the arms push the pelvis along its planned acceleration
            ctrl[:, :, self._arm_ctrl] = self._mass[:, None] * plan["acceleration"][:, :, 0]
        x_before = self.physics.qpos[:, self._root_x].copy()
        act_before = self.physics.act.copy()
        record = self.physics.tick(ctrl, ids)
        error = record.error
        ok = error == ""
        sensors = record.sensordata
        q = sensors[:, :, self._q_cols]
        qd = sensors[:, :, self._qd_cols]
        tau = sensors[:, :, self._tau_cols]

        # thermal: MuJoCo integrated the winding node; the housing node and its feedback, and
        # the heat of current the driver's limit did not let through, are accounted here
        rise = record.act[:, :, self._temperature_act]  # (N, n, 4) K above ambient
        self.housing_rise, feedback = self.housing.step(
            self.housing_rise, rise.sum(axis=1) / self.n_substeps
        )
        audit = self._audit(tau, qd, rise, sensors)
        limited = audit.pop("_at_current")  # (N, 4): a drive at its current limit this tick
        if limited.any():
            # the activations each substep started from (MuJoCo's drive computed with those)
            act_start = np.concatenate([act_before[:, None], record.act[:, :-1]], axis=1)
            excess = self._unlimited_heat(
                ctrl, act_start, q, qd, tau, act_start[:, :, self._temperature_act]
            )
            feedback = feedback - np.where(limited, excess, 0.0)
        act = self.physics.act
        act[:, self._temperature_act] += feedback
        winding = self.ambient + act[:, self._temperature_act]  # deg C, (N, 4)
        if self._derate:
            self.torque_limit = derated_torque_limit(winding, self.drive)
            self._write_torque_limit()

        x_after = np.where(ok, self.physics.qpos[:, self._root_x], x_before)
        fallen = ok & self._fallen()
        # the walking speed: the pelvis speed through a first-order low-pass (exact for the
        # tick's mean speed held over the tick)
        self._episode_time += self.dt
        alpha = 1.0 - math.exp(-self.dt / (self.command.filter_time if self.command else 1.0))
        self.walking_speed += alpha * ((x_after - x_before) / self.dt - self.walking_speed)
        terms = reward_terms(
            self.weights,
            dt=self.dt,
            x_before=x_before,
            x_after=x_after,
            jerk=plan["jerk"],
            power=audit["electrical_power"],
            winding_rise=act[:, self._temperature_act],
            max_rise=self.drive.motor.max_winding_temperature - self.ambient,
            torque_sq=audit["joint_torque_sq"],
            continuous_torque=self.drive.continuous_torque,
            slip_speed=audit["slip_speed"],
            fallen=fallen | ~ok,
        )
        if self.command is not None:  # the intent replaces distance as what pays
            del terms["progress"]
            match = rewards.tracking(
                self.walking_speed, self.speed_command, self.command.tracking_width
            )
            terms = {"tracking": self.weights.tracking * match, **terms}
        info: dict[str, np.ndarray] = {}
        if self.obstacles is not None:
            new_trips = self._count_trips(sensors, plan["stride"][:, -1])
            new_trips[~ok] = 0
            terms["trip"] = -self.weights.trip_penalty * new_trips
            self._recycle(ids)
            info["trips"] = self.trips.copy()
            info["new_trips"] = new_trips
        reward = np.zeros(self.n_envs)
        for name, value in terms.items():
            value = np.where(np.isfinite(value), value, 0.0)
            terms[name] = value
            reward += value
        if self.command is not None:  # new commands take effect from the next observation
            due = self._episode_time >= self._next_command - 1e-9
            if ids is not None:
                due &= np.isin(np.arange(self.n_envs), ids)
            if due.any():
                self._draw_commands(np.flatnonzero(due))
        obs = self._observation()
        obs[~ok] = self.last_obs[~ok]
        self.last_obs = obs
        tracking = reference - q
        info.update({f"reward_{k}": v for k, v in terms.items()})
        info.update(
            x_position=x_after,
            x_velocity=(x_after - x_before) / self.dt,
            walking_speed=self.walking_speed.copy(),
            speed_command=self.speed_command.copy(),
            step_length=values[:, 0].copy(),
            clearance=values[:, 1].copy(),
            step_time=values[:, 2].copy(),
            action_clipped=action_clipped,
            reference_clipped=reference_clipped,
            ik_clamped=plan["ik_clamped"].any(axis=(1, 2)),
            ik_excess=np.abs(plan["ik_excess"]).max(axis=(1, 2)),
            step_time_clamped=plan["step_time_clamped"].any(axis=1),
            landing_committed=plan["locked"].any(axis=1),
            clearance_unreachable=plan["clearance_unreachable"].any(axis=1),
            tracking_error=np.sqrt((tracking * tracking).sum(axis=(1, 2)) / tracking[0].size),
            jerk_sq=(plan["jerk"] * plan["jerk"]).sum(axis=2).sum(axis=1) / self.n_substeps,
            stride=plan["stride"][:, -1].copy(),
            fallen=fallen,
            winding_temperature=winding,
            housing_temperature=self.ambient + self.housing_rise,
            torque_limit=self.torque_limit.copy(),
            physics_error=error,
            **audit,
        )
        self.last_tick = TickRecord(
            time=plan["time"],
            joint_reference=reference,
            joint_position=q,
            joint_velocity=qd,
            torque=tau,
            current=audit.pop("_current"),
            planned_position=plan["position"],
            planned_jerk=plan["jerk"],
            pelvis=record.qpos[:, :, [self._root_x, self._root_z]],
            winding_temperature=self.ambient + rise,
        )
        info.pop("_current")
        return StepResult(obs, reward, fallen | ~ok, info)

    # ------------------------------------------------------------------ pieces
    def _plan(self, values: np.ndarray) -> dict[str, np.ndarray]:
        """One tick of the gait generator for every env: its samples as (N, n, ...) arrays."""
        # in range by construction: the action map's ranges lie inside gait.PARAM_RANGES
        sample = self.gait.plan(
            self.physics_dt, self.n_substeps, values[:, 0], values[:, 1], values[:, 2]
        )
        # C order: numpy reduces strided views in an order that depends on their strides,
        # hence on N; on contiguous rows every env's sums are those of a batch of one
        return {name: np.ascontiguousarray(value) for name, value in sample._asdict().items()}

    def _audit(
        self, tau: np.ndarray, qd: np.ndarray, rise: np.ndarray, sensors: np.ndarray
    ) -> dict[str, np.ndarray]:
        """What the tick asked of the hardware, per env (see the env's Info section)."""
        drive, motor = self.drive, self.drive.motor
        r, eta, kt = drive.gear_ratio, drive.gear_efficiency, motor.torque_constant
        # the driver's current: joint torque / (r eta k_t) (the model's R / eta convention)
        current = tau * (1.0 / (r * eta * kt))
        resistance = winding_resistance(self.ambient + rise, drive)
        power = current * (resistance * current + kt * r * qd)  # W, electrical, signed
        # at a limit: the current limit, or the voltage clamp (the speed-torque line at the
        # winding's resistance): |tau| >= r eta k_t (V - k_t r |qd|) / R along the motion
        limit = self.torque_limit[:, None, :]
        at_current = np.abs(tau) >= limit * _AT_LIMIT
        if self.drive_limits == "full":
            line = (r * eta * kt) * (drive.supply_voltage - kt * r * np.abs(qd)) / resistance
            along = tau * qd > 0.0
            at_voltage = along & (np.abs(tau) >= np.maximum(line, 0.0) * _AT_LIMIT)
        else:
            at_voltage = np.zeros_like(at_current)
        touch = sensors[:, :, self._touch_cols] > _TOUCH_FORCE  # (N, n, 2 legs, 2 halves)
        vx = np.abs(sensors[:, :, self._slipvel_cols])
        # (N, n, 2): per foot, m/s
        sliding = np.where(touch & (vx > _SLIP_DEADBAND), vx, 0.0).max(axis=3)
        n = self.n_substeps
        slip_speed = sliding.sum(axis=2).sum(axis=1) / n
        return {
            "electrical_power": np.maximum(power, 0.0).sum(axis=2).sum(axis=1) / n,
            "joint_torque_sq": (tau * tau).sum(axis=1) / n,
            "torque_at_limit": (at_current | at_voltage).sum(axis=1) / n,
            "_at_current": at_current.any(axis=1),
            "max_joint_speed": np.abs(qd).max(axis=1),
            "slip_speed": slip_speed,
            "slip": slip_speed * self.dt,
            "_current": current,
        }

    def _draw_commands(self, ids: np.ndarray) -> None:
        """New speed commands for envs ``ids`` (rare: every few seconds per env)."""
        cmd = self.command
        for i in ids.tolist():
            rng = self.rngs[i]
            stop = rng.uniform() < cmd.stop_probability
            speed = float(rng.uniform(*cmd.speed_range))
            self.speed_command[i] = 0.0 if stop else speed
            self._next_command[i] = self._episode_time[i] + float(rng.uniform(*cmd.period_range))

    def _unlimited_heat(
        self,
        ctrl: np.ndarray,
        act: np.ndarray,
        q: np.ndarray,
        qd: np.ndarray,
        tau: np.ndarray,
        rise: np.ndarray,
    ) -> np.ndarray:
        """Winding heating (K, (N, 4)) that MuJoCo's node counted beyond the current limit.

        MuJoCo's dcmotor heats its winding with the current its voltage drives, (V - K w) / R,
        and clamps only the torque at the current limit; the driver's current limit clamps the
        current itself. This rebuilds the driver's voltage at every substep from its PID (the
        same law as MuJoCo's, from the recorded setpoints, joint state and integral) and
        returns the heat of the current above the one that made the torque, for the tick.
        """
        st = self._dc
        r = self._gear
        length, velocity = q * r, qd * r  # motor side
        x_i = act[:, :, self._integral_act] if self._integral_act is not None else 0.0
        command = (
            st.kp * (ctrl[:, :, self._ctrl_pos] - length)
            + st.kd * (ctrl[:, :, self._ctrl_pos + 1] - velocity)
            + st.ki * x_i
        )
        voltage = st.resistance / st.k * command + st.k * velocity
        if st.vmax > 0:
            voltage = np.minimum(np.maximum(voltage, -st.vmax), st.vmax)
        hot = st.resistance * (1.0 + st.alpha * (rise + self.ambient - st.t_ref))
        driven = (voltage - st.k * velocity) / hot  # A, model side
        through = tau / (r * st.k)  # A, the current that made the (clamped) torque
        excess = hot * (driven * driven - through * through)  # W, >= 0 up to round-off
        return np.maximum(excess, 0.0).sum(axis=1) * (self.physics_dt / st.capacitance)

    def _write_torque_limit(self) -> None:
        limit = self.torque_limit / self._gear  # motor side
        acts = self.index.actuators
        self.physics.forcerange[:, acts, 0] = -limit
        self.physics.forcerange[:, acts, 1] = limit

    def _fallen(self) -> np.ndarray:
        qpos = self.physics.qpos
        return (qpos[:, self._root_z] < self.fall_height * self._standing_height) | (
            np.abs(qpos[:, self._root_pitch]) > self.max_pitch
        )

    def _observation(self) -> np.ndarray:
        """The observation of every env's current state, ``(N, n_obs)``, a new array."""
        p = self.physics
        qpos, qvel = p.qpos, p.qvel
        s = self.observation_structure
        obs = np.empty((self.n_envs, self.n_obs))
        obs[:, s["joint_angles"].index] = qpos[:, self._joint_qpos]
        obs[:, s["joint_velocities"].index] = qvel[:, self._joint_qvel]
        hip_x, hip_z = qpos[:, self._root_x], qpos[:, self._root_z]
        # root_pitch turns about -y like the other hinges: forward lean is its negative
        obs[:, s["torso_pitch"].index.start] = -qpos[:, self._root_pitch]
        obs[:, s["torso_pitch_rate"].index.start] = -qvel[:, self._root_pitch_dof]
        obs[:, s["pelvis_height"].index.start] = hip_z - self._standing_height
        obs[:, s["pelvis_velocity"].index.start] = qvel[:, self._root_x_dof]
        gait = self.gait
        obs[:, s["swing_leg"].index.start] = np.where(gait.swing == RIGHT, 1.0, -1.0)
        start, end = gait.stride_start, gait.stride_end
        planned = np.isfinite(end)
        phase = (gait.time - start) / np.where(planned, end - start, 1.0)
        obs[:, s["stride_phase"].index.start] = np.where(
            planned, np.minimum(np.maximum(phase, 0.0), 1.0), 0.0
        )
        obs[:, s["gait_parameters"].index] = self.action_map.to_action(
            self.params, self.step_length_scale
        )
        ankles = p.site_xpos[:, self.index.ankle_sites]  # (N, 2, 3)
        a = s["ankles"].index.start
        obs[:, a : a + 4 : 2] = ankles[:, :, 0] - hip_x[:, None]
        obs[:, a + 1 : a + 4 : 2] = ankles[:, :, 2] - hip_z[:, None]
        obs[:, s["winding_temperature"].index] = p.act[:, self._temperature_act]
        if self.obstacles is not None:
            obs[:, N_BASE_OBS : N_BASE_OBS + 2 * self.obstacles.n_observed] = self._obstacle_obs()
        if self.command is not None:
            obs[:, s["speed_command"].index.start] = self.speed_command
            obs[:, s["walking_speed"].index.start] = self.walking_speed
        obs[:, s["pilot_height"].index.start] = self.pilot_height
        obs[:, s["pilot_mass"].index.start] = self.pilot_mass
        obs *= self._inverse_obs_scale
        obs[~np.isfinite(obs)] = 0.0
        np.minimum(obs, OBS_LIMIT, out=obs)
        return np.maximum(obs, -OBS_LIMIT, out=obs)

    # ------------------------------------------------------------------ obstacles
    def _place(self, i: int, k: np.ndarray | slice) -> None:
        cfg, index = self.obstacles, self.index
        h_max = index.obstacle_max_height
        rows = index.obstacle_mocap[k]
        pos = self.physics.mocap_pos
        pos[i, rows, 0] = self.obstacle_x[i, k]
        pos[i, rows, 1] = 0.0
        pos[i, rows, 2] = self.obstacle_h[i, k] - 0.5 * h_max
        assert cfg is not None

    def _reset_obstacles(self, ids: np.ndarray) -> None:
        cfg = self.obstacles
        for i in ids.tolist():
            rng = self.rngs[i]
            x = float(rng.uniform(*cfg.first_range))
            for k in range(cfg.n_obstacles):
                if k > 0:
                    x += float(rng.uniform(*cfg.spacing_range))
                self.obstacle_x[i, k] = x
                self.obstacle_h[i, k] = float(rng.uniform(*cfg.height_range))
            self._place(i, slice(None))
        self._touching[ids] = False
        self._trip_stride[ids] = -1
        self.trips[ids] = 0

    def _rear_foot_x(self) -> np.ndarray:
        return self.physics.site_xpos[:, self.index.heel_sites, 0].min(axis=1)

    def _recycle(self, ids: np.ndarray | None = None) -> None:
        """Move obstacles both feet have left well behind to the front of the course."""
        cfg = self.obstacles
        behind = self.obstacle_x + cfg.depth < self._rear_foot_x()[:, None] - 1.0
        if ids is not None:  # only the envs stepped
            behind &= np.isin(np.arange(self.n_envs), ids)[:, None]
        for i, k in zip(*np.nonzero(behind), strict=True):  # rare: one per metre walked
            rng = self.rngs[int(i)]
            gap = float(rng.uniform(*cfg.spacing_range))
            self.obstacle_x[i, k] = float(self.obstacle_x[i].max()) + gap
            self.obstacle_h[i, k] = float(rng.uniform(*cfg.height_range))
            self._place(int(i), np.array([k]))

    def _count_trips(self, sensors: np.ndarray, stride: np.ndarray) -> np.ndarray:
        """New trips of this tick per env: a leg's frontal contact with an obstacle, counted
        once per leg, obstacle and stride."""
        found_cols, normal_cols = self._trip_columns
        found = sensors[:, :, found_cols] > 0.0  # (N, n, 2, K)
        frontal = np.abs(sensors[:, :, normal_cols]) > _FRONTAL_NORMAL
        hit = (found & frontal).any(axis=1)  # (N, 2, K)
        new_stride = stride != self._trip_stride
        self._touching[new_stride] = False
        self._trip_stride = stride.copy()
        new = hit & ~self._touching
        self._touching |= new
        count = new.sum(axis=(1, 2))
        self.trips += count
        return count

    def _obstacle_obs(self) -> np.ndarray:
        cfg = self.obstacles
        hip_x = self.physics.qpos[:, self._root_x]
        rear = self._rear_foot_x()
        ahead = self.obstacle_x + cfg.depth > rear[:, None]
        key = np.where(ahead, self.obstacle_x, np.inf)
        order = np.argsort(key, axis=1, kind="stable")[:, : cfg.n_observed]
        rows = np.arange(self.n_envs)[:, None]
        x, h = self.obstacle_x[rows, order], self.obstacle_h[rows, order]
        valid = np.isfinite(key[rows, order])
        distance = x - 0.5 * cfg.depth - hip_x[:, None]
        seen = valid & (distance <= _SENSOR_RANGE)
        out = np.empty((self.n_envs, 2 * cfg.n_observed))
        out[:, 0::2] = np.where(seen, distance, _SENSOR_RANGE)
        out[:, 1::2] = np.where(seen, h, 0.0)
        return out


class _DCMotorArrays(NamedTuple):
    """The dcmotor parameters of the four drives as compiled, for numpy's side of the drive."""

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    k: np.ndarray  # N m/A
    resistance: np.ndarray  # Ohm, at t_ref
    vmax: float
    alpha: np.ndarray
    t_ref: np.ndarray
    capacitance: np.ndarray  # J/K

    @classmethod
    def from_model(cls, model: mujoco.MjModel, index: ModelIndex) -> _DCMotorArrays:
        g = model.actuator_gainprm[index.actuators]
        dyn = model.actuator_dynprm[index.actuators]
        return cls(
            kp=g[:, 4].copy(),
            ki=g[:, 5].copy(),
            kd=g[:, 6].copy(),
            k=g[:, 1].copy(),
            resistance=g[:, 0].copy(),
            vmax=float(g[0, 7]),
            alpha=g[:, 2].copy(),
            t_ref=g[:, 3].copy(),
            capacitance=dyn[:, 3].copy(),
        )


def _temperature_act(model: mujoco.MjModel, index: ModelIndex) -> np.ndarray:
    """Columns of act holding each drive's winding temperature rise (dcmotor slot order:
    slew, integral, temperature)."""
    cols = []
    for a in index.actuators.tolist():
        slot = model.actuator_actadr[a]
        if model.actuator_dynprm[a, 7] > 0:  # slew limiter
            slot += 1
        if model.actuator_gainprm[a, 5] > 0:  # integral
            slot += 1
        cols.append(slot)
    return np.array(cols, dtype=np.intp)


def _add_trip_sensors(spec: mujoco.MjSpec, n_obstacles: int) -> None:
    """Contact sensors per (leg, obstacle): found, and the normal of the strongest contact."""
    for side in ("r", "l"):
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


def _trip_sensor_columns(
    model: mujoco.MjModel, obstacles: ObstacleSettings | None
) -> tuple[np.ndarray, np.ndarray]:
    if obstacles is None:
        return np.zeros((2, 0), np.intp), np.zeros((2, 0), np.intp)
    found = np.zeros((2, obstacles.n_obstacles), np.intp)
    for leg, side in enumerate(("r", "l")):
        for k in range(obstacles.n_obstacles):
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"trip_{side}_{k}")
            found[leg, k] = model.sensor_adr[sid]
    return found, found + 1  # the normal's x follows "found"
