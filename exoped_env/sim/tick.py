"""The control tick of N exoskeletons at once: the one implementation behind every env face.

    actions (N, 3) -> ActionMap -> gait parameters -> gait generator (one tick of references)
      -> joint setpoints (clamped to the joint limits) -> MuJoCo, N simulations in C
         (physics.py; dcmotor drives: PID, voltage and current limits, winding heating)
      -> housing thermal node and current derating (drives.py)
      -> the env's tasks (``exoped_env.tasks``, through the interface of task.py): their
         reward terms, terminations and observation entries, laid out by observations.py

Every array has a leading env axis; the single ``gym.Env`` is a batch of one, the vector envs
are batches of N. Elementwise numpy keeps env i of a batch equal, bit for bit, to a batch of
one fed the same actions. Per-env Python runs only on rare events (a reset, an obstacle moved
ahead of the walker). The tick knows no task by name: an env passes the list it is made of.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any, NamedTuple

import mujoco
import numpy as np

from exoped_env.core.actions import ActionMap
from exoped_env.core.checks import check_number
from exoped_env.core.drive_data import DriveParams
from exoped_env.core.gait_batch import BatchGaitGenerator
from exoped_env.model.index import ModelIndex
from exoped_env.model.spec import check_model_argument
from exoped_env.sim.arms import bind_arms
from exoped_env.sim.drives import Drives
from exoped_env.sim.observations import inverse_scale, normalise, size
from exoped_env.sim.patients import Patients, check_pilot
from exoped_env.sim.physics import BatchPhysics
from exoped_env.sim.setpoints import PARAMETER_UPDATES, Setpoints
from exoped_env.sim.strides import SWING_COLUMN, stride_starts
from exoped_env.sim.task import (
    Task,
    TaskContext,
    TickOutcome,
    TickState,
    add_sensors,
    combine_terms,
    observation_layout,
)

__all__ = [
    "CONTROL_DT",
    "ExopedBatch",
    "StepResult",
    "TickRecord",
]

CONTROL_DT = 0.02  # s, default control tick (50 Hz)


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


def _delegate(part: str, name: str, doc: str) -> property:
    """A read-only attribute of the batch that is ``name`` of its part ``part``."""
    return property(lambda self: getattr(getattr(self, part), name), doc=doc)


def _substeps(physics_dt: float, control_dt: float) -> int:
    """Physics steps per control tick; control_dt must be an integer multiple of physics_dt."""
    substeps = control_dt / physics_dt
    if abs(substeps - round(substeps)) > 1e-9 * substeps:
        raise ValueError(
            f"control_dt must be an integer multiple of physics_dt, got "
            f"control_dt={control_dt} s, physics_dt={physics_dt} s (ratio {substeps:.6g})"
        )
    return int(round(substeps))


class ExopedBatch:
    """N Exoped envs stepped together; ``exoped_env.envs.exoped.ExopedEnv`` specifies them.

    ``tasks`` are the env's tasks (``exoped_env.sim.task.Task``, built from its keyword
    arguments, not yet bound); the other keyword arguments are the env's own (its signature
    holds their defaults; ``envs.face.make_core`` fills them in), plus ``n_envs`` and
    ``nthread``. ``tasks`` maps each task's name to it once bound; ``task_ticks`` is the
    fewest ticks after which a task ends an episode (None: none does), where the faces
    truncate.
    """

    def __init__(
        self,
        *,
        tasks: Sequence[Task],
        n_envs: int = 1,
        nthread: int | None = None,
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
        parameter_updates: str = "tick",
        kp: float,
        ki: float,
        kd: float,
        drive_limits: str,
        ambient_temperature: float,
        ankle_stiffness: float,
        ankle_damping: float,
        torso_support: bool,
        arm_support: float,
        arm_damping: float,
        support_stiffness: float,
        support_damping: float,
        friction: float,
        reset_noise_scale: float,
    ) -> None:
        physics_dt = check_model_argument("physics_dt", physics_dt)
        control_dt = check_number("control_dt", control_dt, physics_dt, 1.0, "s")
        self.n_substeps = _substeps(physics_dt, control_dt)
        if drive_limits not in ("full", "peak_only"):
            raise ValueError(f"drive_limits must be 'full' or 'peak_only', got {drive_limits!r}")
        if not isinstance(torso_support, bool):
            raise ValueError(f"torso_support must be True or False, got {torso_support!r}")
        self.n_envs = n = int(check_number("n_envs", n_envs, 1, 4096))
        if parameter_updates not in PARAMETER_UPDATES:
            raise ValueError(
                f"parameter_updates must be one of {PARAMETER_UPDATES}, got {parameter_updates!r}"
            )
        names = [task.name for task in tasks]
        if not names or len(set(names)) != len(names):
            raise ValueError(f"tasks must be one or more tasks of distinct names, got {names}")
        self._per_stride = parameter_updates == "stride"
        self.physics_dt = physics_dt
        self.dt = self.n_substeps * physics_dt
        self.action_map = ActionMap(step_length_range, clearance_range, step_time_range)
        if self.dt > self.action_map.step_time[0] + 1e-12:  # else a tick may end two strides
            raise ValueError(
                f"control_dt must be at most the shortest step time, step_time_range[0] (a "
                f"tick ends one stride at most), got control_dt={control_dt} s and "
                f"step_time_range={self.action_map.step_time} s"
            )
        self.reset_noise_scale = check_number("reset_noise_scale", reset_noise_scale, 0.0, 0.1)
        self.drive_limits = drive_limits
        self.ambient = check_model_argument("ambient_temperature", ambient_temperature)
        self.drive = DriveParams()
        spec_kwargs = dict(
            drive=self.drive,
            ankle_stiffness=check_model_argument("ankle_stiffness", ankle_stiffness),
            ankle_damping=check_model_argument("ankle_damping", ankle_damping),
            torso_support=torso_support,
            support_stiffness=check_model_argument("support_stiffness", support_stiffness),
            support_damping=check_model_argument("support_damping", support_damping),
            physics_dt=physics_dt,
            friction=check_model_argument("friction", friction),
            pid_gains=(
                check_model_argument("kp", kp),
                check_model_argument("ki", ki),
                check_model_argument("kd", kd),
            ),
            ambient_temperature=self.ambient,
            voltage_limited=drive_limits == "full",
        )
        for task in tasks:
            spec_kwargs.update(task.model_arguments())

        self.patients = Patients(
            n,
            pilot_height=pilot_height,
            pilot_mass=pilot_mass,
            height_range=pilot_height_range,
            bmi_range=pilot_bmi_range,
            spec_kwargs=spec_kwargs,
            arm_support=check_number("arm_support", arm_support, 0.0, 0.5),
            arm_damping=check_number("arm_damping", arm_damping, 0.0, 1000.0, "1/s"),
            add_sensors=partial(add_sensors, tasks=tuple(tasks)),
        )
        self.model = self.patients.model
        self.index = index = ModelIndex.from_model(self.model)
        self.physics = BatchPhysics(self.model, n, self.n_substeps, nthread)
        # One source of truth: the planner uses the leg lengths the model was built with.
        self.gait = BatchGaitGenerator(
            index.thigh_length,
            index.shank_length,
            n,
            peak_mode=peak_mode,
            min_remaining=check_number("min_remaining", min_remaining, 0.05, 1.0, "s"),
        )
        self.drives = Drives(
            self.physics,
            index,
            self.drive,
            dt=self.dt,
            ambient=self.ambient,
            full_limits=drive_limits == "full",
        )
        self.observation_structure = observation_layout(tasks)
        self.n_obs = size(self.observation_structure)
        self._inverse_obs_scale = inverse_scale(self.observation_structure)
        self._set_up_rows()
        self.tasks = {task.name: task for task in tasks}
        context = TaskContext(
            n_envs=n,
            dt=self.dt,
            model=self.model,
            index=index,
            observation_structure=self.observation_structure,
            physics=self.physics,
            drive=self.drive,
            ambient=self.ambient,
        )
        for task in tasks:
            task.bind(context)
        limits = [t.episode_ticks for t in tasks if t.episode_ticks is not None]
        self.task_ticks: int | None = min(limits) if limits else None

    def _set_up_rows(self) -> None:
        """Per-env state and the model's addresses the tick reads."""
        n, index = self.n_envs, self.index
        self._root_x = int(index.root_qpos[0])
        self._root_z = int(index.root_qpos[1])
        self.arms = bind_arms(self.physics, n, self.physics_dt)
        sensors = index.joint_position_sensors, index.joint_velocity_sensors, index.torque_sensors
        self._q_cols, self._qd_cols, self._tau_cols = (np.asarray(c) for c in sensors)
        self.rngs = [np.random.default_rng() for _ in range(n)]
        self.setpoints = Setpoints(
            self.action_map,
            index.joint_range,
            self.physics_dt,
            self.n_substeps,
            self.patients.step_length_scale,
            per_stride=self._per_stride,
        )
        self.last_tick: TickRecord | None = None
        self.last_obs = np.zeros((n, self.n_obs))
        self.episode_ticks = np.zeros(n, dtype=np.int64)  # ticks since reset
        #: (N,) bool: the last observation starts a stride (an episode's first, or its swing
        #: leg changed: ``strides.stride_starts``); the stride interface, per-stride updates
        #: and per-stride policies go by it
        self.stride_start = np.ones(n, dtype=bool)

    # ------------------------------------------------------------------ per-env state
    pilot = _delegate("patients", "base", "The model's base pilot (PilotParams).")
    pilot_height_range = _delegate("patients", "height_range", "m, or None: one pilot.")
    pilot_bmi_range = _delegate("patients", "bmi_range", "kg/m^2, or None: one pilot.")
    pilot_height = _delegate("patients", "height", "(N,) m: each env's pilot height.")
    pilot_mass = _delegate("patients", "mass", "(N,) kg: each env's pilot mass.")
    step_length_scale = _delegate(
        "patients", "step_length_scale", "(N,): each pilot's scale of the step-length range."
    )
    params = _delegate("setpoints", "params", "(N, 3): the gait parameters in force.")
    torque_limit = _delegate("drives", "torque_limit", "(N, 4) N m: the derated limits.")
    housing_rise = _delegate("drives", "housing_rise", "(N, 4) K: housings above ambient.")

    def _use_patient(self, i: int, model: mujoco.MjModel, index: ModelIndex) -> None:
        """Env ``i`` simulates ``model`` from now on and plans for its legs."""
        self.physics.set_model(np.array([i]), model)
        self.gait.set_legs([i], index.thigh_length, index.shank_length)

    def set_patient(self, i: int, pilot_height: float, pilot_mass: float) -> None:
        """Env ``i`` walks the pilot of ``pilot_height`` (m) and ``pilot_mass`` (kg) from its
        next reset on: patients of different size side by side, each as a single env with
        that pilot fixed. With drawn patients (no ``pilot_height``) each reset draws anew."""
        pilot = check_pilot(pilot_height, pilot_mass)
        self.patients.put(int(i), pilot, self._use_patient)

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
        if self.patients.drawn:
            self.patients.draw(ids, self.rngs, self._use_patient)
        qpos = self.patients.standing_qpos[ids].copy()
        qvel = np.zeros((len(ids), m.nv))
        s = self.reset_noise_scale
        joints = self.index.joint_qpos
        if s > 0:
            for j, i in enumerate(ids.tolist()):
                rng = self.rngs[i]
                noisy = qpos[j, joints] + rng.uniform(-s, s, 4)
                qpos[j, joints] = self.setpoints.clip_joints(noisy)
                qvel[j] = rng.uniform(-s, s, m.nv)
        self.setpoints.reset(ids, self.gait, self.patients.step_length_scale)
        self.physics.reset(ids, qpos, qvel)
        self.drives.reset(ids)
        if self.arms is not None:
            self.arms.reset(ids)
        for task in self.tasks.values():
            task.reset(ids, self.rngs)
        self.episode_ticks[ids] = 0
        self.stride_start[ids] = True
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
            active = np.asarray(active, dtype=bool)
            saved = self._save_rows(~active)
            actions = np.where(active[:, None], actions, 0.0)  # theirs need not be valid
            result = self._step(actions, np.flatnonzero(active), hold=~active, stepped=active)
            self._restore_rows(saved)
            return result
        return self._step(actions, None)

    _ROW_STATE = ("last_obs", "episode_ticks", "stride_start")

    def _row_owners(self) -> list[Any]:
        """This batch and its parts that hold per-env state (each names it in ROW_STATE)."""
        parts = [self.setpoints, self.drives, *(t for t in self.tasks.values() if t.ROW_STATE)]
        parts += [] if self.arms is None else [self.arms]
        return [self, *parts]

    def _save_rows(self, rows: np.ndarray) -> dict[str, Any]:
        """Copies of the per-env state of ``rows`` (a bool mask), for _restore_rows."""
        saved: dict[str, Any] = {"rows": rows, "act": self.physics.act[rows].copy()}
        for owner in self._row_owners():
            saved[id(owner)] = {
                name: getattr(owner, name)[rows].copy()
                for name in (self._ROW_STATE if owner is self else owner.ROW_STATE)
            }
        saved["gait"] = self.gait.save_rows(rows)
        return saved

    def _restore_rows(self, saved: dict[str, Any]) -> None:
        rows = saved["rows"]
        self.physics.act[rows] = saved["act"]
        for owner in self._row_owners():
            for name, values in saved[id(owner)].items():
                getattr(owner, name)[rows] = values
        self.gait.restore_rows(saved["gait"])
        self.drives.write_torque_limit()

    def _step(
        self,
        actions: np.ndarray,
        ids: np.ndarray | None,
        hold: np.ndarray | None = None,
        stepped: np.ndarray | None = None,
    ) -> StepResult:
        scale = self.patients.step_length_scale
        planned = self.setpoints.plan(self.gait, actions, scale, hold, self.stride_start)
        plan, reference = planned.samples, planned.reference
        ctrl = self.physics.control_buffer()
        self.drives.set_setpoints(ctrl, reference, planned.reference_velocity)
        if self.arms is not None:  # along the pelvis' (hip x) planned motion
            p = self.patients
            pelvis = plan["velocity"][:, :, 0], plan["acceleration"][:, :, 0]
            full = (self.drives.torque_limit >= self.drive.peak_torque).all(axis=1)
            self.arms.set_controls(ctrl, *pelvis, p.body_mass, p.arm_damping, p.arm_limit, full)
        x_before = self.physics.qpos[:, self._root_x].copy()
        act_before = self.physics.act.copy()
        record = self.physics.tick(ctrl, ids)
        self.episode_ticks += 1
        ok = record.error == ""
        sensors = record.sensordata
        q = sensors[:, :, self._q_cols]
        qd = sensors[:, :, self._qd_cols]
        tau = sensors[:, :, self._tau_cols]
        drives = self.drives.after_tick(ctrl, act_before, record.act, q, qd, tau)
        audit = dict(drives.audit)
        if self.arms is not None:
            audit["arm_work"] = self.arms.after_tick(sensors, plan["stride"][:, -1])

        x_after = np.where(ok, self.physics.qpos[:, self._root_x], x_before)
        outcome = TickOutcome(
            ok=ok,
            sensors=sensors,
            stride=plan["stride"][:, -1],
            x_before=x_before,
            x_after=x_after,
            pelvis_speed=(x_after - x_before) / self.dt,
            jerk=plan["jerk"],
            winding_rise=drives.winding_rise,
            standing_height=self.patients.standing_height,
            audit=audit,
        )
        terminated = ~ok
        for task in self.tasks.values():
            task.advance(outcome)
            ends = task.terminated(outcome)
            if ends is not None:
                terminated = terminated | ends
        terms: dict[str, np.ndarray] = {}
        for task in self.tasks.values():
            terms = combine_terms(terms, task.reward_terms(outcome, terminated), task.replaces())
        for task in self.tasks.values():
            task.end_tick(stepped, self.rngs)
        info: dict[str, np.ndarray] = {}
        for task in self.tasks.values():
            info.update(task.info(outcome))
        reward = np.zeros(self.n_envs)
        for name, value in terms.items():
            value = np.where(np.isfinite(value), value, 0.0)
            terms[name] = value
            reward += value
        obs = self._observation()
        obs[~ok] = self.last_obs[~ok]
        self.stride_start = stride_starts(obs[:, SWING_COLUMN], self.last_obs[:, SWING_COLUMN])
        self.last_obs = obs
        info.update({f"reward_{k}": v for k, v in terms.items()})
        info.update(
            x_position=x_after,
            x_velocity=outcome.pelvis_speed,
            **planned.info(q),
            winding_temperature=drives.winding,
            housing_temperature=self.ambient + self.drives.housing_rise,
            torque_limit=self.drives.torque_limit.copy(),
            physics_error=record.error,
            **audit,
        )
        self.last_tick = TickRecord(
            time=plan["time"],
            joint_reference=reference,
            joint_position=q,
            joint_velocity=qd,
            torque=tau,
            current=drives.current,
            planned_position=plan["position"],
            planned_jerk=plan["jerk"],
            pelvis=record.qpos[:, :, [self._root_x, self._root_z]],
            winding_temperature=self.ambient + drives.rise,
        )
        return StepResult(obs, reward, terminated, info)

    def tick_state(self) -> TickState:
        """What the tasks observe of every env besides the simulations, now."""
        gait = self.gait
        start, end = gait.stride_start, gait.stride_end
        planned = np.isfinite(end)
        phase = (gait.time - start) / np.where(planned, end - start, 1.0)
        return TickState(
            swing=gait.swing,
            stride_phase=np.where(planned, np.minimum(np.maximum(phase, 0.0), 1.0), 0.0),
            gait_action=self.setpoints.gait_action(self.patients.step_length_scale),
            winding_rise=self.drives.winding_rise(),
            standing_height=self.patients.standing_height,
            episode_time=self.episode_ticks * self.dt,
        )

    def _observation(self) -> np.ndarray:
        """The observation of every env's current state, ``(N, n_obs)``, a new array."""
        s = self.observation_structure
        obs = np.empty((self.n_envs, self.n_obs))
        state = self.tick_state()
        for task in self.tasks.values():
            task.observe(obs, state)
        obs[:, s["pilot_height"].index.start] = self.patients.height
        obs[:, s["pilot_mass"].index.start] = self.patients.mass
        return normalise(obs, self._inverse_obs_scale)
