"""Gymnasium environments: an agent chooses Exoped's gait parameters every control tick.

The only module that joins the planner, kinematics and PID with MuJoCo and Gymnasium:

    action -> ActionMap -> GaitParams -> GaitGenerator.plan (one tick of references at once)
           -> joint references (clamped to the joint limits) -> PID at the physics rate
              (TickPID's command; P, D and torque limit in MuJoCo's servo actuators)
           -> MuJoCo (one rollout call per tick) -> observation, reward terms
"""

from __future__ import annotations

import inspect
import math
from typing import Any, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from mujoco import rollout

from exoped_env import rewards
from exoped_env.actions import (
    DEFAULT_CLEARANCE_RANGE,
    DEFAULT_STEP_LENGTH_RANGE,
    DEFAULT_STEP_TIME_RANGE,
    ActionMap,
)
from exoped_env.actuators import (
    DEFAULT_KD,
    DEFAULT_KI,
    DEFAULT_KP,
    PHYSICS_DT,
    DriveParams,
    TickPID,
    motor_current,
)
from exoped_env.gait import DEFAULT_MIN_REMAINING, RIGHT, GaitGenerator, GaitParams, PeakMode
from exoped_env.model import (
    ANKLE_DAMPING,
    ANKLE_STIFFNESS,
    FRICTION,
    SUPPORT_DAMPING,
    SUPPORT_STIFFNESS,
    ModelIndex,
    PilotParams,
    build_model,
    standing_qpos,
)
from exoped_env.rewards import EffortMeasure

CONTROL_DT = 0.02  # s, default control tick (50 Hz)
_SENSOR_RANGE = 3.0  # m, how far ahead the terrain sensor sees obstacles
_FRONTAL_NORMAL = 0.5  # |x| of a contact normal above which a contact is frontal (a trip)
_INSTABILITY_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)
_PHYSICS_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS  # time, qpos, qvel, act, ...
_USER_INPUTS = mujoco.mjtState.mjSTATE_USER  # ctrl, applied forces, mocap, eq_active, userdata
OBS_LIMIT = 10.0  # normalised observations are clipped to [-OBS_LIMIT, OBS_LIMIT]

#: Normalisation of the observation (divide by these), index by index; see ExopedEnv.
_OBS_SCALE_BASE = np.array(
    [1.0] * 4  # joint angles, rad
    + [5.0] * 4  # joint velocities, rad/s
    + [0.5, 2.0]  # torso pitch rad, pitch rate rad/s
    + [0.1, 1.0]  # pelvis height above standing m, forward velocity m/s
    + [1.0, 1.0]  # swing leg, stride phase
    + [1.0] * 3  # current gait parameters, already in action units
    + [0.5] * 4  # ankles relative to the hip (x, z) right then left, m
)
N_BASE_OBS = _OBS_SCALE_BASE.size


class TickRecord(NamedTuple):
    """Everything that happened in the physics substeps of the last control tick.

    Arrays have one row per physics substep. Joint columns are right hip, right knee, left
    hip, left knee; planned coordinates follow ``gait.COORDINATES``.
    """

    time: np.ndarray  # s
    joint_reference: np.ndarray  # rad, after clamping to the joint limits
    joint_position: np.ndarray  # rad, measured (before each PID update)
    joint_velocity: np.ndarray  # rad/s
    torque: np.ndarray  # N m, PID output (the control signal)
    current: np.ndarray  # A, motor current for that torque
    planned_position: np.ndarray  # m, (n, 6) planner frame
    planned_jerk: np.ndarray  # m/s^3, (n, 6)
    pelvis: np.ndarray  # (n, 2) world x, z of the hip joint, m


def _columns(columns: np.ndarray) -> slice | np.ndarray:
    """A slice for consecutive columns (a view, no copy), else the index array."""
    first = int(columns[0])
    if np.array_equal(columns, np.arange(first, first + len(columns))):
        return slice(first, first + len(columns))
    return columns


def _check_number(name: str, value: Any, low: float, high: float, unit: str = "") -> float:
    """Validate a constructor argument: a finite number in [low, high]."""
    unit = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ValueError(f"{name} must be a number in [{low}, {high}]{unit}, got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and low <= value <= high):
        raise ValueError(f"{name} must be in [{low}, {high}]{unit}, got {value!r}")
    return value


class ExopedEnv(gym.Env):
    """Exoped-v0: walk a pilot in the Exoped exoskeleton forward on level ground.

    Each control tick (default 20 ms) the agent chooses the three walking parameters of
    Kazemi and Ozgoli's gait planner: step length Ls, foot clearance Hs and step time ts. The
    paper's pattern generator (Theorems 1 and 2, Tables 1-2, eq. 22-23) turns them into the
    planned x and y of the hip and both ankles for every physics substep of the tick (default
    1 ms), the leg inverse kinematics (eq. 3, sign corrected) into joint references, and a
    PID loop per joint into motor torques of the simulated Maxon EC 90 flat + 1:135 drives
    (P, D and the torque limit act at every physics step inside ``mj_step``; the integral is
    refreshed once per tick from the errors of all its steps: ``actuators.TickPID``).
    Parameters may change every tick: the planner keeps the motion C2 (position, velocity and
    acceleration continuous). The MuJoCo model is a sagittal-plane pilot (Winter's
    anthropometry, default 1.75 m, 75 kg) wearing the exoskeleton, with passive spring-damper
    ankles, foot-ground contact and, by default, the torso held upright as parallel bars would.

    ## Action Space
    ``Box(-1, 1, (3,), float32)``, mapped linearly (``ActionMap``, also ``env.action_map``) to

    | index | parameter | default range | unit |
    |---|---|---|---|
    | 0 | step length Ls | 0.0 - 0.8 | m |
    | 1 | foot clearance Hs | 0.02 - 0.2 | m |
    | 2 | step time ts | 0.5 - 4.0 | s |

    Finite actions outside [-1, 1] are clipped into the safe ranges and reported in
    ``info["action_clipped"]``; NaN or infinite actions raise ``ValueError``. The swing foot
    lands ``Ls / 2`` ahead of the stance foot (a stride from feet together is a half step);
    ``ts`` counts from the start of the current stride, and a cut that would end the stride
    now ends it ``min_remaining`` later instead.

    ## Observation Space
    ``Box(-10, 10, (21,), float64)`` (``ExopedObstacles-v0`` adds obstacle readings), what
    the exoskeleton senses or knows, each divided by a fixed scale so that typical values are
    O(1), then clipped to [-10, 10]:

    | index | observation | unit | scale |
    |---|---|---|---|
    | 0-3 | joint angles: right hip, right knee, left hip, left knee (encoders) | rad | 1 |
    | 4-7 | joint velocities, same order | rad/s | 5 |
    | 8 | torso pitch (forward lean positive) | rad | 0.5 |
    | 9 | torso pitch rate | rad/s | 2 |
    | 10 | pelvis (hip joint) height minus its standing height | m | 0.1 |
    | 11 | pelvis forward velocity | m/s | 1 |
    | 12 | swing leg: +1 right, -1 left | - | 1 |
    | 13 | stride phase (t - t0) / (t_f - t0) in [0, 1] | - | 1 |
    | 14-16 | gait parameters in force (Ls, Hs, ts) in action units | - | 1 |
    | 17-20 | right ankle x, z and left ankle x, z relative to the hip (kinematics) | m | 0.5 |

    ## Rewards
    The reward is the sum of the terms below, each reported in ``info`` as
    ``reward_<name>`` (their sum equals the reward):

    - ``reward_progress = progress_weight * v``: mean forward velocity of the pelvis over the
      tick (m/s).
    - ``reward_smoothness = -smoothness_weight * min(mean(sum(jerk^2)), smoothness_cap)``:
      squared jerk of the six planned trajectories (m^2/s^6), averaged over the substeps and
      capped (a constant gait scores about 2e2, a new random action every tick 1e3-1e7).
    - ``reward_effort = -effort_weight * mean(effort)``: with ``effort="electrical"`` the
      electrical power drawn by the four motors (W, copper loss + mechanical, no credit for
      regeneration); with ``"torque"`` the summed squared joint torque (N^2 m^2).
    - ``reward_fall = -fall_penalty`` on the tick the pilot falls, else 0.
    - ``ExopedObstacles-v0`` adds ``reward_trip = -trip_penalty * (new trips this tick)``.

    Scale, with the defaults: a constant gait (Ls 0.6 m, Hs 0.1 m, ts 1.2 s) earns about +266
    of progress and -41 of effort (205 W) over a 20 s episode on level ground; standing still
    earns about 0. The weights keep efficiency and smoothness in play without making standing
    still (or ending the episode) the best policy.

    ## Starting State
    Standing with straight legs and the feet together, right ankle at x = 0, the right leg
    about to swing. With ``reset_noise_scale > 0`` the actuated joint angles and all joint
    velocities get uniform noise of that size (rad, rad/s).

    ## Episode End
    Terminates on a fall (pelvis below ``fall_height`` times its standing height, or
    ``|torso pitch| > max_pitch``) and on a physics error (non-finite state or a MuJoCo
    instability warning; ``info["physics_error"]`` then says what, the observation is the
    last valid one and ``reset()`` recovers). Truncated by the registered time limit
    (1000 ticks, 20 s).

    ## Arguments
    All keyword-only; ``configs/env/exoped.yaml`` lists them one to one.

    | argument | default | unit | meaning |
    |---|---|---|---|
    | render_mode | None | - | "rgb_array" (offscreen) or "human" |
    | width, height | 480, 480 | px | rendered image size |
    | pilot_height, pilot_mass | 1.75, 75.0 | m, kg | pilot (Winter's segment fractions) |
    | physics_dt | 0.001 | s | physics and PID step |
    | control_dt | 0.02 | s | agent's step; an integer multiple of physics_dt |
    | step_length_range | (0.0, 0.8) | m | action range of Ls |
    | clearance_range | (0.02, 0.2) | m | action range of Hs |
    | step_time_range | (0.5, 4.0) | s | action range of ts |
    | peak_mode | "exact" | - | "exact" or "paper" (eq. 20 as printed) clearance weight |
    | min_remaining | 0.2 | s | shortest end of a stride cut short by ts; landing committed then |
    | kp, ki, kd | 4000, 4000, 400 | N m/rad, N m/(rad s), N m s/rad | joint PID gains |
    | ankle_stiffness, ankle_damping | 800, 10 | N m/rad, N m s/rad | passive ankles |
    | torso_support | True | - | parallel bars hold the torso upright |
    | support_stiffness, support_damping | 3000, 300 | N m/rad, N m s/rad | that support |
    | friction | 1.0 | - | foot-ground sliding friction |
    | progress_weight | 1.0 | per m/s | weight of reward_progress |
    | smoothness_weight | 1e-5 | per m^2/s^6 | weight of reward_smoothness |
    | smoothness_cap | 1e5 | m^2/s^6 | cap of the squared jerk in reward_smoothness |
    | effort_weight | 2e-4 | per W | weight of reward_effort |
    | effort | "electrical" | - | "electrical" or "torque" |
    | fall_penalty | 50.0 | - | reward_fall on a fall |
    | fall_height | 0.75 | - | fall below this fraction of the standing pelvis height |
    | max_pitch | 0.6 | rad | fall beyond this torso pitch |
    | reset_noise_scale | 0.0 | rad, rad/s | uniform noise on the start |

    ## Version History
    - v0: initial release.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        *,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        pilot_height: float = 1.75,
        pilot_mass: float = 75.0,
        physics_dt: float = PHYSICS_DT,
        control_dt: float = CONTROL_DT,
        step_length_range: tuple[float, float] = DEFAULT_STEP_LENGTH_RANGE,
        clearance_range: tuple[float, float] = DEFAULT_CLEARANCE_RANGE,
        step_time_range: tuple[float, float] = DEFAULT_STEP_TIME_RANGE,
        peak_mode: PeakMode = "exact",
        min_remaining: float = DEFAULT_MIN_REMAINING,
        kp: float = DEFAULT_KP,
        ki: float = DEFAULT_KI,
        kd: float = DEFAULT_KD,
        ankle_stiffness: float = ANKLE_STIFFNESS,
        ankle_damping: float = ANKLE_DAMPING,
        torso_support: bool = True,
        support_stiffness: float = SUPPORT_STIFFNESS,
        support_damping: float = SUPPORT_DAMPING,
        friction: float = FRICTION,
        progress_weight: float = 1.0,
        smoothness_weight: float = 1e-5,
        smoothness_cap: float = 1e5,
        effort_weight: float = 2e-4,
        effort: EffortMeasure = "electrical",
        fall_penalty: float = 50.0,
        fall_height: float = 0.75,
        max_pitch: float = 0.6,
        reset_noise_scale: float = 0.0,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.width = int(_check_number("width", width, 16, 4096, "px"))
        self.height = int(_check_number("height", height, 16, 4096, "px"))
        physics_dt = _check_number("physics_dt", physics_dt, 1e-4, 0.01, "s")
        control_dt = _check_number("control_dt", control_dt, physics_dt, 1.0, "s")
        substeps = control_dt / physics_dt
        if abs(substeps - round(substeps)) > 1e-9 * substeps:
            raise ValueError(
                f"control_dt must be an integer multiple of physics_dt, got "
                f"control_dt={control_dt} s, physics_dt={physics_dt} s (ratio {substeps:.6g})"
            )
        self.physics_dt = physics_dt
        self.n_substeps = int(round(substeps))
        self.dt = self.n_substeps * physics_dt  # control period (s), as in Gymnasium's envs
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        self.action_map = ActionMap(step_length_range, clearance_range, step_time_range)
        if effort not in ("electrical", "torque"):
            raise ValueError(f"effort must be 'electrical' or 'torque', got {effort!r}")
        self.effort_measure: EffortMeasure = effort
        self.progress_weight = _check_number("progress_weight", progress_weight, 0.0, 1e6)
        self.smoothness_weight = _check_number("smoothness_weight", smoothness_weight, 0.0, 1e6)
        self.smoothness_cap = _check_number("smoothness_cap", smoothness_cap, 1.0, 1e12, "m^2/s^6")
        self.effort_weight = _check_number("effort_weight", effort_weight, 0.0, 1e6)
        self.fall_penalty = _check_number("fall_penalty", fall_penalty, 0.0, 1e6)
        self.fall_height = _check_number("fall_height", fall_height, 0.1, 0.99)
        self.max_pitch = _check_number("max_pitch", max_pitch, 0.05, math.pi / 2, "rad")
        self.reset_noise_scale = _check_number("reset_noise_scale", reset_noise_scale, 0.0, 0.1)
        if not isinstance(torso_support, bool):
            raise ValueError(f"torso_support must be True or False, got {torso_support!r}")

        self.pilot = PilotParams(
            height=_check_number("pilot_height", pilot_height, 1.4, 2.1, "m"),
            mass=_check_number("pilot_mass", pilot_mass, 40.0, 150.0, "kg"),
        )
        self.drive = DriveParams()
        self.model = build_model(
            pilot=self.pilot,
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
            servo_gains=(
                _check_number("kp", kp, 0.0, 1e6, "N m/rad"),
                _check_number("kd", kd, 0.0, 1e5, "N m s/rad"),
            ),
            **self._model_extras(),
        )
        self.data = mujoco.MjData(self.model)
        # live views of MuJoCo's warning counters (the rollout zeroes them every tick)
        self._instability_warnings = [self.data.warning[w] for w in _INSTABILITY_WARNINGS]
        self.index = ModelIndex.from_model(self.model)
        # One source of truth: the planner uses the leg lengths the model was built with.
        self.gait = GaitGenerator(
            self.index.thigh_length,
            self.index.shank_length,
            peak_mode=peak_mode,
            min_remaining=_check_number("min_remaining", min_remaining, 0.05, 1.0, "s"),
        )
        # The PID's P and D terms and the torque limit run inside mj_step (servo actuators);
        # TickPID feeds them and keeps the integral (see actuators.TickPID).
        self.pid = TickPID(
            kp=kp,
            ki=_check_number("ki", ki, 0.0, 1e6, "N m/(rad s)"),
            kd=kd,
            dt=physics_dt,
            drive=self.drive,
        )
        self._standing_qpos = standing_qpos(self.model)
        self._standing_height = float(self._standing_qpos[self.index.root_qpos[1]])
        root = self.index.root_qpos[:2]
        assert root[1] == root[0] + 1, "root_x and root_z must be adjacent in qpos"
        self._joint_low = self.index.joint_range[:, 0].copy()
        self._joint_high = self.index.joint_range[:, 1].copy()

        # One control tick of physics is one call of MuJoCo's rollout (the substeps run in
        # C): it starts from the full physics state and the warm start, and gets per substep
        # the user inputs (ctrl = the PID command, plus whatever else a user set: mocap
        # bodies, applied forces) and returns the state and the sensors after every substep.
        index, model = self.index, self.model
        self._rollout: rollout.Rollout | None = None  # created on first use (not picklable)
        self._initial_state = np.empty(mujoco.mj_stateSize(model, _PHYSICS_STATE))
        self._initial_warmstart = np.empty((1, model.nv))
        self._user_inputs = np.empty(mujoco.mj_stateSize(model, _USER_INPUTS))
        self._inputs = np.empty((1, self.n_substeps, self._user_inputs.size))
        self._sensor_columns = (
            _columns(index.joint_position_sensors),
            _columns(index.joint_velocity_sensors),
            _columns(index.torque_sensors),
        )
        # FULLPHYSICS state = (time, qpos, qvel, ...): the pelvis x, z are two qpos columns
        self._pelvis_state = slice(1 + int(index.root_qpos[0]), 3 + int(index.root_qpos[0]))
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        n_obs = N_BASE_OBS + self._n_extra_obs()
        self.observation_space = spaces.Box(-OBS_LIMIT, OBS_LIMIT, shape=(n_obs,), dtype=np.float64)
        self._obs_scale = np.concatenate([_OBS_SCALE_BASE, self._extra_obs_scale()])
        self._inverse_obs_scale = 1.0 / self._obs_scale
        # addresses as plain ints and slices for step(): no name lookups, few copies
        self._root_x, self._root_z, self._root_pitch = (int(i) for i in index.root_qpos)
        self._root_x_dof, _, self._root_pitch_dof = (int(i) for i in index.root_qvel)
        self._joint_qpos = _columns(index.joint_qpos)
        self._joint_qvel = _columns(index.joint_qvel)
        self._ankle_sites = index.ankle_sites
        self._renderer = None
        self._params = self._standing_params()
        self.last_tick: TickRecord | None = None
        self._last_obs = np.zeros(n_obs)
        self._last_reference = np.zeros(4)

    # ------------------------------------------------------------------ hooks for subclasses
    def _model_extras(self) -> dict[str, Any]:
        return {}

    def _n_extra_obs(self) -> int:
        return 0

    def _extra_obs_scale(self) -> np.ndarray:
        return np.zeros(0)

    def _extra_obs(self) -> np.ndarray:
        return np.zeros(0)

    def _reset_task(self) -> None:
        """Place the task's objects for a new episode (uses ``self.np_random``)."""

    def _task_rewards(self) -> dict[str, float]:
        """Extra reward terms of the task for the tick just simulated."""
        return {}

    def _task_info(self) -> dict[str, Any]:
        return {}

    # ------------------------------------------------------------------ gym API
    def _standing_params(self) -> GaitParams:
        """Parameters shown in the observation before the first action: the range centres."""
        return GaitParams(*self.action_map.to_values(np.zeros(3)).tolist())

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:] = self._standing_qpos
        if self.reset_noise_scale > 0:
            s = self.reset_noise_scale
            d.qpos[self.index.joint_qpos] += self.np_random.uniform(-s, s, 4)
            d.qpos[self.index.joint_qpos] = np.clip(
                d.qpos[self.index.joint_qpos], self._joint_low, self._joint_high
            )
            d.qvel[:] = self.np_random.uniform(-s, s, m.nv)
        self.gait.reset()
        self.pid.reset()
        self._params = self._standing_params()
        self._last_reference = np.clip(self.gait.joint_angles(), self._joint_low, self._joint_high)
        self._reset_task()
        mujoco.mj_forward(m, d)
        self.last_tick = None
        self._last_obs = self._observation()
        return self._last_obs.copy(), {"x_position": float(d.qpos[self.index.root_qpos[0]])}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        mapped = self.action_map.to_params(action)
        params = self._params = mapped.params
        d, n, dt = self.data, self.n_substeps, self.physics_dt

        plan = self.gait.plan(dt, n, params)
        reference = np.minimum(np.maximum(plan.joints, self._joint_low), self._joint_high)
        reference_clipped = bool((reference != plan.joints).any())
        reference_velocity = np.empty_like(reference)
        reference_velocity[0] = reference[0] - self._last_reference
        np.subtract(reference[1:], reference[:-1], out=reference_velocity[1:])
        reference_velocity *= 1.0 / dt
        self._last_reference = reference[-1]

        root_x = self._root_x
        x_before = float(d.qpos[root_x])
        states, sensors = self._simulate(self.pid.command(reference, reference_velocity))
        q_log, qd_log, tau_log = (sensors[:, columns] for columns in self._sensor_columns)
        self.pid.update(reference, q_log, tau_log)

        physics_error = self._physics_error(states[-1])
        x_after = float(d.qpos[root_x]) if not physics_error else x_before
        current = motor_current(tau_log, qd_log, self.drive)
        self.last_tick = TickRecord(
            time=plan.time,
            joint_reference=reference,
            joint_position=q_log,
            joint_velocity=qd_log,
            torque=tau_log,
            current=current,
            planned_position=plan.position,
            planned_jerk=plan.jerk,
            pelvis=states[:, self._pelvis_state],
        )

        fallen = False if physics_error else self._fallen()
        terms = {
            "progress": self.progress_weight * rewards.progress(x_before, x_after, self.dt),
            "smoothness": self.smoothness_weight
            * rewards.smoothness(plan.jerk, self.smoothness_cap),
            "effort": self.effort_weight
            * rewards.effort(tau_log, qd_log, self.effort_measure, self.drive, current=current),
            "fall": -self.fall_penalty if (fallen or physics_error) else 0.0,
        }
        if not physics_error:
            terms.update(self._task_rewards())
        reward = 0.0
        for name, value in terms.items():
            if not math.isfinite(value):
                terms[name] = value = 0.0
            reward += value
        if physics_error:
            obs = self._last_obs
        else:
            obs = self._last_obs = self._observation()
        info: dict[str, Any] = {f"reward_{k}": v for k, v in terms.items()}
        tracking = reference - q_log
        info.update(
            x_position=x_after,
            x_velocity=(x_after - x_before) / self.dt,
            step_length=params.step_length,
            clearance=params.clearance,
            step_time=params.step_time,
            action_clipped=mapped.clipped,
            reference_clipped=reference_clipped,
            ik_clamped=bool(plan.ik_clamped.any()),
            ik_excess=float(np.abs(plan.ik_excess).max()),
            step_time_clamped=bool(plan.step_time_clamped.any()),
            landing_committed=bool(plan.locked.any()),
            clearance_unreachable=bool(plan.clearance_unreachable.any()),
            torque_saturated=bool(self.pid.saturated.any()),
            tracking_error=math.sqrt(float(np.vdot(tracking, tracking)) / tracking.size),
            stride=int(plan.stride[-1]),
            fallen=fallen,
        )
        info.update(self._task_info())
        if physics_error:
            info["physics_error"] = physics_error
        if self.render_mode == "human":
            self.render()
        return obs.copy(), reward, bool(fallen or physics_error), False, info

    # ------------------------------------------------------------------ pieces
    def _simulate(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Run one control tick of physics with ``command`` (n_substeps, 4) as ctrl.

        Returns the FULLPHYSICS state after each substep ``(n, nstate)`` and the sensors of
        each substep ``(n, nsensordata)``, fresh arrays. MuJoCo's rollout restarts the data
        from the state given (so it resets the warning counters: they count this tick only).
        """
        m, d = self.model, self.data
        if self._rollout is None:
            self._rollout = rollout.Rollout(nthread=0)  # on the calling thread
        mujoco.mj_getState(m, d, self._initial_state, _PHYSICS_STATE)
        mujoco.mj_getState(m, d, self._user_inputs, _USER_INPUTS)
        self._initial_warmstart[0] = d.qacc_warmstart  # a copy: the rollout resets d first
        inputs = self._inputs
        inputs[0] = self._user_inputs  # held through the tick
        inputs[0, :, : m.nu] = command  # ctrl comes first in the user inputs
        n = self.n_substeps
        states = np.empty((1, n, self._initial_state.size))
        sensors = np.empty((1, n, m.nsensordata))
        self._rollout.rollout(
            [m],
            [d],
            self._initial_state[None],
            inputs,
            control_spec=_USER_INPUTS,
            skip_checks=True,
            nstep=n,
            initial_warmstart=self._initial_warmstart,
            state=states,
            sensordata=sensors,
        )
        return states[0], sensors[0]

    def _physics_error(self, final_state: np.ndarray) -> str:
        """'' if the tick went fine, else what went wrong (MuJoCo resets itself on bad values).

        ``final_state`` is the FULLPHYSICS state after the last substep.
        """
        if any(w.number > 0 for w in self._instability_warnings):  # counted this tick
            return "MuJoCo instability: NaN, Inf or huge value in qpos, qvel or qacc"
        if not np.isfinite(final_state).all():
            return "non-finite qpos or qvel"
        return ""

    def _fallen(self) -> bool:
        qpos = self.data.qpos
        return bool(
            qpos[self._root_z] < self.fall_height * self._standing_height
            or abs(qpos[self._root_pitch]) > self.max_pitch
        )

    def _observation(self) -> np.ndarray:
        """The observation of the current state (see the class docstring), a new array."""
        d = self.data
        qpos, qvel = d.qpos, d.qvel
        obs = np.empty(self._obs_scale.size)
        obs[0:4] = qpos[self._joint_qpos]
        obs[4:8] = qvel[self._joint_qvel]
        hip_x, hip_z = qpos[self._root_x], qpos[self._root_z]
        pitch_sign = -1.0  # root_pitch turns about -y like the other hinges: forward lean > 0
        obs[8] = pitch_sign * qpos[self._root_pitch]
        obs[9] = pitch_sign * qvel[self._root_pitch_dof]
        obs[10] = hip_z - self._standing_height
        obs[11] = qvel[self._root_x_dof]
        obs[12] = 1.0 if self.gait.swing == RIGHT else -1.0
        obs[13] = self._phase()
        obs[14:17] = self.action_map.to_action(self._params)
        ankles = d.site_xpos[self._ankle_sites]  # (2, 3) world x, y, z
        obs[17:21:2] = ankles[:, 0] - hip_x
        obs[18:21:2] = ankles[:, 2] - hip_z
        if obs.size > N_BASE_OBS:
            obs[N_BASE_OBS:] = self._extra_obs()
        obs *= self._inverse_obs_scale
        if not np.isfinite(obs).all():
            obs[~np.isfinite(obs)] = 0.0
        np.minimum(obs, OBS_LIMIT, out=obs)
        return np.maximum(obs, -OBS_LIMIT, out=obs)

    def _phase(self) -> float:
        end = self.gait.stride_end
        if end is None:
            return 0.0
        start = self.gait.stride_start
        return min(max((self.gait.time - start) / (end - start), 0.0), 1.0)

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to make().")
            return None
        if self._renderer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            self._renderer = MujocoRenderer(
                self.model,
                self.data,
                width=self.width,
                height=self.height,
                camera_name="track",
            )
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # recreated lazily in the process that renders
        state["_rollout"] = None  # and so is the rollout runner
        del state["_instability_warnings"]  # views into this process's MjData
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._instability_warnings = [self.data.warning[w] for w in _INSTABILITY_WARNINGS]


#: m, ExopedObstacles-v0's default range of Ls: a foot lands up to 0.5 m ahead of the other
#: (0.4 m with Exoped-v0's 0.8 m), room for the stance toe, an obstacle and the landing heel.
OBSTACLES_STEP_LENGTH_RANGE = (0.0, 1.0)


class ExopedObstaclesEnv(ExopedEnv):
    """ExopedObstacles-v0: Exoped-v0 with obstacles of random height and spacing to step over.

    Everything of ``ExopedEnv`` applies; in addition:

    ## Task
    Boxes (``obstacle_depth`` long in x, as wide as the walkway) lie across the path, the
    first ``first_obstacle`` ahead of the start, then at random spacings; their heights are
    uniform in ``obstacle_height_range``. As the walker passes them, obstacles left behind
    are moved ahead, so the course never ends. A frontal contact (contact normal mostly along
    x) of a foot, its toes or its shank with an obstacle is a trip, counted once per leg,
    obstacle and stride in ``info["trips"]`` and penalised. Stepping on top of an obstacle is
    not a trip.

    ## Action Space
    As in ``Exoped-v0`` but with step length Ls in 0.0 - 1.0 m by default
    (``step_length_range``; Exoped-v0: 0.0 - 0.8 m). The swing foot lands ``Ls / 2`` ahead of
    the stance foot, and crossing an obstacle needs that reach to span the stance foot's toe
    (0.2 m ahead of its ankle), the obstacle (0.1 m) and the landing heel (0.07 m behind the
    ankle): about 0.37 m, which Exoped-v0's 0.4 m left almost no margin for. Constant gaits
    with Ls up to 1.0 m walk on level ground (Ls 1.0 m, Hs 0.06 m, ts 0.7 s: 16 m in 20 s).

    ## Observation Space
    The 21 values of ``Exoped-v0`` followed by, for each of the next ``n_obstacles_observed``
    obstacles not yet passed by the rear foot (a terrain sensor of range 3 m):

    | index | observation | unit | scale |
    |---|---|---|---|
    | 21 + 2i | distance from the hip to the obstacle's near face (3 if none) | m | 1 |
    | 22 + 2i | obstacle height above the floor (0 if none) | m | 0.1 |

    ## Rewards
    Those of ``Exoped-v0`` plus ``reward_trip = -trip_penalty`` per new trip.

    ## Arguments
    Those of ``Exoped-v0`` plus:

    | argument | default | unit | meaning |
    |---|---|---|---|
    | step_length_range | (0.0, 1.0) | m | action range of Ls (Exoped-v0: (0.0, 0.8)) |
    | n_obstacles | 6 | - | obstacles in the model (recycled along the course) |
    | obstacle_height_range | (0.03, 0.10) | m | uniform obstacle heights |
    | obstacle_spacing_range | (0.8, 1.6) | m | uniform gaps between obstacles' near faces |
    | first_obstacle_range | (0.6, 1.0) | m | distance of the first obstacle from the start |
    | obstacle_depth | 0.1 | m | obstacle length along x |
    | n_obstacles_observed | 2 | - | obstacles in the observation |
    | trip_penalty | 5.0 | - | reward_trip per trip |

    ## Version History
    - v0: initial release; the default ``step_length_range`` widened from (0.0, 0.8) to
      (0.0, 1.0) m so that obstacles can be stepped over with a margin.
    """

    def __init__(
        self,
        *,
        step_length_range: tuple[float, float] = OBSTACLES_STEP_LENGTH_RANGE,
        n_obstacles: int = 6,
        obstacle_height_range: tuple[float, float] = (0.03, 0.10),
        obstacle_spacing_range: tuple[float, float] = (0.8, 1.6),
        first_obstacle_range: tuple[float, float] = (0.6, 1.0),
        obstacle_depth: float = 0.1,
        n_obstacles_observed: int = 2,
        trip_penalty: float = 5.0,
        **kwargs: Any,
    ) -> None:
        self.n_obstacles = int(_check_number("n_obstacles", n_obstacles, 1, 64))
        self.n_obstacles_observed = int(
            _check_number("n_obstacles_observed", n_obstacles_observed, 1, self.n_obstacles)
        )
        self.obstacle_height_range = self._range(
            "obstacle_height_range", obstacle_height_range, 0.0, 0.25
        )
        self.obstacle_spacing_range = self._range(
            "obstacle_spacing_range", obstacle_spacing_range, 0.2, 10.0
        )
        self.first_obstacle_range = self._range(
            "first_obstacle_range", first_obstacle_range, 0.2, 10.0
        )
        self.obstacle_depth = _check_number("obstacle_depth", obstacle_depth, 0.01, 0.5, "m")
        self.trip_penalty = _check_number("trip_penalty", trip_penalty, 0.0, 1e6)
        self._obstacle_x = np.zeros(self.n_obstacles)
        self._obstacle_h = np.zeros(self.n_obstacles)
        self._touching: set[tuple[int, int]] = set()  # (leg, obstacle) tripped this stride
        self._trip_stride = -1
        self._trips = 0
        self._new_trips = 0
        super().__init__(step_length_range=step_length_range, **kwargs)
        index = self.index
        self._leg_of = {
            int(g): leg
            for geoms in (index.foot_geoms, index.toe_geoms, index.shank_geoms)
            for leg, g in enumerate(geoms)
        }
        self._obstacle_of = {int(g): i for i, g in enumerate(index.obstacle_geoms)}

    @staticmethod
    def _range(name: str, value: Any, low: float, high: float) -> tuple[float, float]:
        try:
            a, b = (float(v) for v in value)
        except (TypeError, ValueError):
            raise ValueError(
                f"{name} must be a pair (low, high) in [{low}, {high}], got {value!r}"
            ) from None
        if not (math.isfinite(a) and math.isfinite(b) and low <= a <= b <= high):
            raise ValueError(f"{name} must satisfy {low} <= low <= high <= {high}, got {value!r}")
        return a, b

    def _model_extras(self) -> dict[str, Any]:
        return {
            "n_obstacles": self.n_obstacles,
            "obstacle_max_height": max(self.obstacle_height_range[1], 0.01),
            "obstacle_depth": self.obstacle_depth,
        }

    def _n_extra_obs(self) -> int:
        return 2 * self.n_obstacles_observed

    def _extra_obs_scale(self) -> np.ndarray:
        return np.tile([1.0, 0.1], self.n_obstacles_observed)

    def _sample_obstacle(self, after_x: float) -> tuple[float, float]:
        gap = self.np_random.uniform(*self.obstacle_spacing_range)
        return after_x + gap, float(self.np_random.uniform(*self.obstacle_height_range))

    def _place(self, i: int) -> None:
        self.data.mocap_pos[self.index.obstacle_mocap[i]] = self.index.obstacle_pos(
            self._obstacle_x[i], self._obstacle_h[i]
        )

    def _reset_task(self) -> None:
        x = float(self.np_random.uniform(*self.first_obstacle_range))
        for i in range(self.n_obstacles):
            if i > 0:
                x, h = self._sample_obstacle(x)
            else:
                h = float(self.np_random.uniform(*self.obstacle_height_range))
            self._obstacle_x[i], self._obstacle_h[i] = x, h
            self._place(i)
        self._touching = set()
        self._trip_stride = -1
        self._trips = 0
        self._new_trips = 0

    def _rear_foot_x(self) -> float:
        return float(self.data.site_xpos[self.index.heel_sites, 0].min())

    def _recycle(self) -> None:
        """Move obstacles both feet have left well behind to the front of the course."""
        rear = self._rear_foot_x()
        for i in np.flatnonzero(self._obstacle_x + self.obstacle_depth < rear - 1.0):
            self._obstacle_x[i], self._obstacle_h[i] = self._sample_obstacle(
                float(self._obstacle_x.max())
            )
            self._place(int(i))

    def _count_trips(self) -> None:
        """Count a trip for each leg that runs into an obstacle's face, once per stride."""
        d = self.data
        stride = self.gait.stride
        if stride != self._trip_stride:
            self._trip_stride, self._touching = stride, set()
        trips = set()
        for c in d.contact[: d.ncon] if d.ncon else ():
            geoms = (int(c.geom1), int(c.geom2))
            obstacle = self._obstacle_of.get(geoms[0], self._obstacle_of.get(geoms[1]))
            leg = self._leg_of.get(geoms[0], self._leg_of.get(geoms[1]))
            if obstacle is not None and leg is not None and abs(c.frame[0]) > _FRONTAL_NORMAL:
                trips.add((leg, obstacle))
        new = trips - self._touching
        self._new_trips = len(new)
        self._trips += self._new_trips
        self._touching |= new

    def _task_rewards(self) -> dict[str, float]:
        self._count_trips()
        self._recycle()
        return {"trip": -self.trip_penalty * self._new_trips}

    def _task_info(self) -> dict[str, Any]:
        return {"trips": self._trips, "new_trips": self._new_trips}

    def _extra_obs(self) -> np.ndarray:
        hip_x = float(self.data.qpos[self.index.root_qpos[0]])
        rear = self._rear_foot_x()
        ahead = np.flatnonzero(self._obstacle_x + self.obstacle_depth > rear)
        ahead = ahead[np.argsort(self._obstacle_x[ahead])][: self.n_obstacles_observed]
        out = np.tile([_SENSOR_RANGE, 0.0], self.n_obstacles_observed)
        for j, i in enumerate(ahead):
            distance = self._obstacle_x[i] - 0.5 * self.obstacle_depth - hip_x
            if distance <= _SENSOR_RANGE:
                out[2 * j], out[2 * j + 1] = distance, self._obstacle_h[i]
        return out


def keyword_defaults(cls: type[ExopedEnv] = ExopedEnv) -> dict[str, Any]:
    """Every keyword argument of an exoped env class (its bases' included) with its default."""
    out: dict[str, Any] = {}
    for klass in reversed(cls.__mro__):
        if isinstance(klass, type) and issubclass(klass, ExopedEnv) and "__init__" in vars(klass):
            for name, p in inspect.signature(klass.__init__).parameters.items():
                if p.kind is inspect.Parameter.KEYWORD_ONLY:
                    out[name] = p.default
    return out
