"""Gymnasium environments: an agent chooses Exoped's gait parameters every control tick.

``ExopedEnv`` and ``ExopedObstaclesEnv`` are single-env faces over ``ExopedBatch`` with one
env: the tick itself (planner, drives, physics, rewards, observation) lives in
``exoped_env.batch_env``.
"""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from exoped_env.batch_env import (
    CONTROL_DT,
    OBS_LIMIT,
    ExopedBatch,
    ObstacleSettings,
    SpeedCommand,
    _check_number,
    _check_range,
)
from exoped_env.core.actions import (
    DEFAULT_CLEARANCE_RANGE,
    DEFAULT_STEP_LENGTH_RANGE,
    DEFAULT_STEP_TIME_RANGE,
)
from exoped_env.core.actuators import (
    AMBIENT_TEMPERATURE,
    DEFAULT_KD,
    DEFAULT_KI,
    DEFAULT_KP,
    PHYSICS_DT,
)
from exoped_env.core.gait import DEFAULT_MIN_REMAINING, GaitGenerator
from exoped_env.core.rewards import RewardWeights
from exoped_env.model import (
    ANKLE_DAMPING,
    ANKLE_STIFFNESS,
    FRICTION,
    SUPPORT_DAMPING,
    SUPPORT_STIFFNESS,
)

#: m, the patients' heights drawn per episode (1.55 m: 5th percentile women, 1.95 m: 99th men)
PILOT_HEIGHT_RANGE = (1.55, 1.95)
#: kg/m^2, their body mass index: WHO's normal weight and overweight classes
PILOT_BMI_RANGE = (18.5, 30.0)
#: m/s, the commanded walking speeds: the gait library walks every height band at 0.29-0.31 m/s
#: within 1.2x the drives' continuous rating (``docs/gait_library.md``)
SPEED_COMMAND_RANGE = (0.1, 0.3)
#: m, ExopedObstacles-v1's default range of Ls (reference pilot): a foot lands up to 0.5 m
#: ahead of the other, room for the stance toe, an obstacle and the landing heel.
OBSTACLES_STEP_LENGTH_RANGE = (0.0, 1.0)
# what a user may write into env.data between ticks (state, pushes, forces); it reaches the
# simulation at the next step or reset
_USER_FIELDS = ("qpos", "qvel", "act", "xfrc_applied", "qfrc_applied")


class ExopedEnv(gym.Env):
    """Exoped-v1: walk a patient in the Exoped exoskeleton on level ground at the commanded speed.

    Each episode draws a patient (height and body mass index, Winter's segment fractions:
    the simulated body, the planner's leg lengths and the inverse kinematics are all that
    patient's) and the user's intent, a walking speed commanded through the episode (new
    every few seconds, stops included). The agent sees both, and is paid for walking at the
    commanded speed within what the drives can do.

    Each control tick (default 20 ms) the agent chooses the three walking parameters of
    Kazemi and Ozgoli's gait planner: step length Ls, foot clearance Hs and step time ts. The
    paper's pattern generator (Theorems 1 and 2, Tables 1-2, eq. 22-23) turns them into the
    planned x and y of the hip and both ankles for every physics substep of the tick (default
    1 ms), the leg inverse kinematics (eq. 3, sign corrected) into joint setpoints, and the
    drives of the four joints follow them: MuJoCo's DC motor actuators, with the driver's PID
    on position and velocity, its 36 V voltage clamp (the speed-torque line), its current
    limit and the winding's heating, all inside ``mj_step``; the housing's slower thermal
    node and the driver's derating of the current limit as the winding heats run once per
    tick (``exoped_env.core.actuators``). Parameters may change every tick: the planner keeps the
    motion C2. The MuJoCo model is a sagittal-plane pilot (Winter's anthropometry) wearing
    the exoskeleton, with passive spring-damper ankles and foot-ground
    contact; parallel bars hold the torso upright and the pilot's arms on them push the pelvis
    along its planned motion (``arm_support``, a force limited to a share of body weight).

    ## Action Space
    ``Box(-1, 1, (3,), float32)``, mapped linearly (``ActionMap``, also ``env.action_map``) to

    | index | parameter | default range | unit |
    |---|---|---|---|
    | 0 | step length Ls | (0.0 - 0.9) x pilot height / 1.75 m | m |
    | 1 | foot clearance Hs | 0.02 - 0.2 | m |
    | 2 | step time ts | 0.7 - 4.0 | s |

    The step-length range is scaled by the pilot's height over the reference 1.75 m
    (``env.step_length_scale``; leg lengths scale with height), so the zero action, the
    middle of every range, is the same slow walk (about 0.1 m/s) for every patient.

    Finite actions outside [-1, 1] are clipped into the safe ranges and reported in
    ``info["action_clipped"]``; NaN or infinite actions raise ``ValueError``. The swing foot
    lands ``Ls / 2`` ahead of the stance foot (a stride from feet together is a half step);
    ``ts`` counts from the start of the current stride, and a cut that would end the stride
    now ends it ``min_remaining`` later instead. Joint setpoints are clamped to the joint
    limits, and the drives cannot exceed their voltage, current and thermal limits, whatever
    the action.

    ## Observation Space
    ``Box(-10, 10, (29,), float64)`` (``ExopedObstacles-v1`` adds obstacle readings), what
    the exoskeleton senses or knows, each divided by a fixed scale so that typical values are
    O(1), then clipped to [-10, 10]. ``env.observation_structure`` holds this table (name,
    slice, unit, scale) for code that reads observations:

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
    | 21-24 | winding temperature above ambient, joint order (drive sensors) | K | 100 |
    | 25 | speed_command: the commanded walking speed | m/s | 1 |
    | 26 | walking_speed: pelvis forward speed, low-pass filtered | m/s | 1 |
    | 27 | pilot_height: this episode's patient | m | 1 |
    | 28 | pilot_mass: this episode's patient | kg | 100 |

    Without a speed command (``speed_command_range=None``) entries 25-26 are absent; the
    obstacle task puts its readings before them (see ``observation_structure``).

    ## Rewards
    The sum of the terms below, each reported in ``info`` as ``reward_<name>`` (their sum is
    the reward); weights are keyword arguments:

    - ``reward_tracking = tracking_weight * exp(-((v - v_cmd) / tracking_width)^2)``: v is
      the pelvis speed low-pass filtered over ``speed_filter_time`` (a stride's stop-and-go
      is no error), v_cmd the command; 1 per tick at the commanded speed.
    - Without a speed command (``speed_command_range=None``) ``reward_progress =
      progress_weight * v`` (mean forward pelvis velocity, m/s) replaces it.
    - ``reward_smoothness = -smoothness_weight * log(1 + J / jerk_scale^2)``: J is the mean
      over the tick of the summed squared jerk of the six planned trajectories (m^2/s^6).
      The log has no flat region: a jerkier plan always costs more.
    - ``reward_effort = -effort_weight * P``: mean electrical power of the four motors (W,
      copper loss at the winding's temperature plus mechanical; no credit for regeneration).
    - ``reward_heat = -heat_weight * sum((T - T_amb) / (T_max - T_amb))``: the thermal
      budget used by the four windings (0 cold, 1 each at 125 deg C).
    - ``reward_overload = -overload_weight * sum(max(0, mean(tau^2) / tau_c^2 - 1))``: mean
      squared joint torque of the tick above the continuous rating tau_c (45 N m).
    - ``reward_slip = -slip_weight * s``: sliding speed of the feet in contact (m/s, summed
      over feet): distance gained by a sliding stance foot does not pay.
    - ``reward_fall = -fall_penalty`` on the tick the pilot falls (or the physics fails).
    - ``ExopedObstacles-v1`` adds ``reward_trip = -trip_penalty * (new trips this tick)``.

    ## Info
    Per tick, besides the ``reward_<name>`` terms (arrays over joints in joint order):

    | key | meaning | unit |
    |---|---|---|
    | x_position, x_velocity | pelvis x after the tick, its mean velocity | m, m/s |
    | walking_speed, speed_command | pelvis speed low-pass filtered; the command (0 if none) | m/s |
    | step_length, clearance, step_time | the gait parameters in force | m, m, s |
    | action_clipped | the action lay outside [-1, 1] | - |
    | reference_clipped | a joint setpoint was clamped to the joint limits | - |
    | ik_clamped, ik_excess | the planned leg was out of reach, and by how much | -, m |
    | step_time_clamped, landing_committed | ts was cut too short; the landing was locked | - |
    | clearance_unreachable | the swing foot was already above the asked clearance | - |
    | tracking_error | RMS joint setpoint minus joint angle over the tick | rad |
    | jerk_sq | summed squared jerk of the six planned trajectories, mean over the tick | m^2/s^6 |
    | stride, fallen | index of the stride; the pilot fell | - |
    | winding_temperature, housing_temperature | per motor | deg C |
    | torque_limit | the driver's current limit after derating, joint side (4,) | N m |
    | joint_torque_sq | mean squared joint torque over the tick (4,) | N^2 m^2 |
    | torque_at_limit | share of the tick's physics steps at a current or voltage limit (4,) | - |
    | max_joint_speed | largest joint speed of the tick (4,) | rad/s |
    | electrical_power | mean electrical power drawn by the four motors | W |
    | slip_speed, slip | sliding of the feet in contact: mean speed, distance this tick | m/s, m |
    | physics_error | "" or what made the physics fail (the episode ends) | - |
    | trips, new_trips | obstacle task: trips so far, new this tick | - |

    ## Starting State
    Standing with straight legs and the feet together, right ankle at x = 0, the right leg
    about to swing, motors at the ambient temperature; then the actuated joint angles and
    all joint velocities get uniform noise of ``reset_noise_scale`` (rad, rad/s; 0: none).
    The patient, the first command and the noise come from the reset's seed.

    ## Episode End
    Terminates on a fall (pelvis below ``fall_height`` times its standing height, or
    ``|torso pitch| > max_pitch``) and on a physics error (``info["physics_error"]``; the
    observation is then the last valid one and ``reset()`` recovers). Truncated by the
    registered time limit (1000 ticks, 20 s).

    ## Arguments
    All keyword-only; ``configs/env/exoped.yaml`` lists them one to one.

    | argument | default | unit | meaning |
    |---|---|---|---|
    | render_mode | None | - | "rgb_array" (offscreen) or "human" |
    | width, height | 480, 480 | px | rendered image size |
    | pilot_height, pilot_mass | None, None | m, kg | fix one pilot (mass: 75 x (h/1.75)^2) |
    | pilot_height_range | (1.55, 1.95) | m | else a pilot per episode, height uniform here |
    | pilot_bmi_range | (18.5, 30.0) | kg/m^2 | and body mass index uniform here |
    | physics_dt | 0.001 | s | physics and driver PID step |
    | control_dt | 0.02 | s | agent's step; an integer multiple of physics_dt |
    | step_length_range | (0.0, 0.9) | m | action range of Ls (1.75 m pilot; scaled) |
    | clearance_range | (0.02, 0.2) | m | action range of Hs |
    | step_time_range | (0.7, 4.0) | s | action range of ts |
    | peak_mode | "exact" | - | "exact" or "paper" (eq. 20 as printed) clearance weight |
    | min_remaining | 0.2 | s | shortest end of a stride cut short by ts |
    | kp, ki, kd | 4000, 4000, 400 | N m/rad, N m/(rad s), N m s/rad | joint PID gains |
    | drive_limits | "full" | - | "full": voltage, current, derating; "peak_only": peak only |
    | ambient_temperature | 25 | deg C | the motors' ambient |
    | ankle_stiffness, ankle_damping | 800, 10 | N m/rad, N m s/rad | passive ankles |
    | torso_support | True | - | parallel bars hold the torso upright |
    | arm_support | 0.15 | body weight | limit of the arms' horizontal push (0: none) |
    | support_stiffness, support_damping | 3000, 300 | N m/rad, N m s/rad | torso support |
    | friction | 1.0 | - | foot-ground sliding friction |
    | progress_weight | 1.0 | per m/s | reward_progress (without a speed command) |
    | speed_command_range | (0.1, 0.3) | m/s | commanded speeds, uniform (None: no command) |
    | speed_command_period | (3.0, 6.0) | s | time between commands, uniform |
    | stop_probability | 0.2 | - | chance that a new command is 0 (stop) |
    | speed_filter_time | 1.0 | s | time constant of the walking speed that is tracked |
    | tracking_weight, tracking_width | 1.0, 0.1 | -, m/s | reward_tracking |
    | smoothness_weight, jerk_scale | 0.01, 10 | -, m/s^3 | reward_smoothness |
    | effort_weight | 2e-4 | per W | reward_effort |
    | heat_weight | 0.05 | per winding budget | reward_heat |
    | overload_weight | 0.05 | per unit | reward_overload |
    | slip_weight | 2.0 | per m/s | reward_slip |
    | fall_penalty | 50.0 | - | reward_fall on a fall |
    | fall_height | 0.75 | - | fall below this fraction of the standing pelvis height |
    | max_pitch | 0.6 | rad | fall beyond this torso pitch |
    | reset_noise_scale | 0.01 | rad, rad/s | uniform noise on the start |

    ## Version History
    - v1 (since exoped 0.3): a patient and a speed command per episode, both observed;
      speed tracking instead of distance as the reward; start noise 0.01; the step-length
      range scaled per patient and the ranges centred on a walking gait. Before, v1 had one
      pilot, no command and a still start: pass ``pilot_height=1.75,
      speed_command_range=None, reset_noise_scale=0.0`` and the old ranges for that task.
    - v1: the drives are MuJoCo DC motors with the EC 90 flat's voltage and current limits,
      winding heating, a housing thermal node and current derating; the arms' horizontal
      support; winding temperatures in the observation; reward terms for heat, overload and
      foot slip, and a log-compressed smoothness term (no cap); audit values in ``info``.
      ``effort`` and ``smoothness_cap`` are gone. v0 (unlimited drives) is no longer
      registered: a policy trained on it asks for more than the hardware can do.
    - v0: initial release.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        *,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        pilot_height: float | None = None,
        pilot_mass: float | None = None,
        pilot_height_range: tuple[float, float] = PILOT_HEIGHT_RANGE,
        pilot_bmi_range: tuple[float, float] = PILOT_BMI_RANGE,
        physics_dt: float = PHYSICS_DT,
        control_dt: float = CONTROL_DT,
        step_length_range: tuple[float, float] = DEFAULT_STEP_LENGTH_RANGE,
        clearance_range: tuple[float, float] = DEFAULT_CLEARANCE_RANGE,
        step_time_range: tuple[float, float] = DEFAULT_STEP_TIME_RANGE,
        peak_mode: str = "exact",
        min_remaining: float = DEFAULT_MIN_REMAINING,
        kp: float = DEFAULT_KP,
        ki: float = DEFAULT_KI,
        kd: float = DEFAULT_KD,
        drive_limits: str = "full",
        ambient_temperature: float = AMBIENT_TEMPERATURE,
        ankle_stiffness: float = ANKLE_STIFFNESS,
        ankle_damping: float = ANKLE_DAMPING,
        torso_support: bool = True,
        arm_support: float = 0.15,
        support_stiffness: float = SUPPORT_STIFFNESS,
        support_damping: float = SUPPORT_DAMPING,
        friction: float = FRICTION,
        progress_weight: float = 1.0,
        speed_command_range: tuple[float, float] | None = SPEED_COMMAND_RANGE,
        speed_command_period: tuple[float, float] = (3.0, 6.0),
        stop_probability: float = 0.2,
        speed_filter_time: float = 1.0,
        tracking_weight: float = 1.0,
        tracking_width: float = 0.1,
        smoothness_weight: float = 0.01,
        jerk_scale: float = 10.0,
        effort_weight: float = 2e-4,
        heat_weight: float = 0.05,
        overload_weight: float = 0.05,
        slip_weight: float = 2.0,
        fall_penalty: float = 50.0,
        fall_height: float = 0.75,
        max_pitch: float = 0.6,
        reset_noise_scale: float = 0.01,
    ) -> None:
        kwargs = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        self._set_up(kwargs)

    def _set_up(self, kwargs: dict[str, Any]) -> None:
        """Check the face's own arguments, then build the tick of one env."""
        render_mode = kwargs["render_mode"]
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.width = int(_check_number("width", kwargs["width"], 16, 4096, "px"))
        self.height = int(_check_number("height", kwargs["height"], 16, 4096, "px"))
        self.core = core = make_core(type(self), kwargs, n_envs=1, nthread=1)
        self.dt = core.dt  # control period (s), as in Gymnasium's envs
        self.physics_dt = core.physics_dt
        self.n_substeps = core.n_substeps
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        self.action_map = core.action_map
        self.model = core.model
        self.index = core.index
        self.drive = core.drive
        self.pilot = core.pilot
        self.observation_structure = core.observation_structure
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.observation_space = spaces.Box(
            -OBS_LIMIT, OBS_LIMIT, shape=(core.n_obs,), dtype=np.float64
        )
        self._data: mujoco.MjData | None = None
        self._renderer = None
        self._ids = np.zeros(1, dtype=np.intp)

    # ------------------------------------------------------------------ MuJoCo state
    @property
    def data(self) -> mujoco.MjData:
        """The simulation's live MjData, as in Gymnasium's MuJoCo envs.

        It follows the simulation after every step and reset; what a user writes into its
        state or inputs (``qpos``, ``qvel``, ``act``, ``xfrc_applied``, ``qfrc_applied``)
        acts from the next step on.
        """
        if self._data is None:
            self._pull()
        return self._data

    def _pull(self) -> None:
        """Copy the simulation into ``self._data`` and remember what it held."""
        self._data = self.core.physics.get_data(0, self._data)
        self._synced = {name: getattr(self._data, name).copy() for name in _USER_FIELDS}

    def _push(self) -> None:
        """Write into the simulation what a user changed in ``self._data`` since the pull."""
        if self._data is None:
            return
        # no forward pass here: the next tick's first mj_step computes from the new state
        # (and reports a bad one as that tick's physics error)
        batch = self.core.physics.batch
        for name in _USER_FIELDS:
            value = getattr(self._data, name)
            if not np.array_equal(value, self._synced[name], equal_nan=True):
                batch.bind(name)[0] = value

    @property
    def patient_model(self) -> mujoco.MjModel:
        """This episode's MjModel: the patient's body in the exoskeleton (``model`` is the
        reference pilot's, whose structure and indices every patient's model shares)."""
        if self.core.pilot_height_range is None:
            return self.model
        key = (float(self.core.pilot_height[0]), float(self.core.pilot_mass[0]))
        cached = getattr(self, "_patient_model", None)
        if cached is None or cached[0] != key:
            self._patient_model = (key, self.core.physics.get_model(0))
        return self._patient_model[1]

    @property
    def gait(self) -> GaitGenerator:
        """The gait generator of this env (a face over the tick's batch of one)."""
        face = getattr(self, "_gait_face", None)
        if face is None or face._batch is not self.core.gait:
            face = self._gait_face = GaitGenerator.over(self.core.gait)
        else:
            face._set_face()  # this episode's patient's leg lengths
        return face

    @property
    def step_length_scale(self) -> float:
        """This episode's pilot height over the reference (1.75 m): the factor on the action
        map's step-length range (``action_map.to_action(params, env.step_length_scale)``)."""
        return float(self.core.step_length_scale[0])

    @property
    def pilot_height(self) -> float:
        """This episode's pilot height (m)."""
        return float(self.core.pilot_height[0])

    @property
    def pilot_mass(self) -> float:
        """This episode's pilot mass (kg)."""
        return float(self.core.pilot_mass[0])

    @property
    def last_tick(self) -> Any:
        """What happened in the substeps of the last tick (``batch_env.TickRecord``), or None."""
        tick = self.core.last_tick
        return None if tick is None else type(tick)(*(field[0] for field in tick))

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        obs = self.core.reset(self._ids, [seed])
        if self._data is not None:
            self._pull()
        x = float(self.core.physics.qpos[0, self.index.root_qpos[0]])
        return obs[0].copy(), {"x_position": x}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (3,):
            raise ValueError(f"action must have 3 entries (Ls, Hs, ts), got shape {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {a.tolist()}")
        self._push()
        result = self.core.step(a[None])
        if self._data is not None:
            self._pull()
        # one env's values: (1,) arrays as Python numbers, (1, ...) arrays as (...) arrays
        info = {k: v.item() if v.ndim == 1 else v[0].copy() for k, v in result.info.items()}
        if not info["physics_error"]:
            del info["physics_error"]
        if self.render_mode == "human":
            self.render()
        return (
            result.observation[0].copy(),
            float(result.reward[0]),
            bool(result.terminated[0]),
            False,
            info,
        )

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to make().")
            return None
        data = self.data
        model = self.patient_model
        if self._renderer is not None and self._renderer.model is not model:
            self._renderer.close()  # another patient this episode
            self._renderer = None
        if self._renderer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            self._renderer = MujocoRenderer(
                model, data, width=self.width, height=self.height, camera_name="track"
            )
        self._renderer.data = data
        mujoco.mj_forward(self._renderer.model, data)
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # recreated lazily in the process that renders
        state["_data"] = None  # pulled again from the simulation on first use
        state.pop("_synced", None)
        state.pop("_patient_model", None)  # taken from the simulation again
        return state


class ExopedObstaclesEnv(ExopedEnv):
    """ExopedObstacles-v1: Exoped-v1 with obstacles of random height and spacing to step over.

    Everything of ``ExopedEnv`` applies; in addition:

    ## Task
    Boxes (``obstacle_depth`` long in x, as wide as the walkway) lie across the path, the
    first ``first_obstacle_range`` ahead of the start, then at random spacings; their heights
    are uniform in ``obstacle_height_range``. As the walker passes them, obstacles left behind
    are moved ahead, so the course never ends. A frontal contact (contact normal mostly along
    x) of a leg (shank, foot or toes) with an obstacle, in any physics step, is a trip,
    counted once per leg, obstacle and stride in ``info["trips"]`` and penalised. Stepping on
    top of an obstacle is not a trip.

    ## Action Space
    As in ``Exoped-v1`` but with step length Ls in 0.0 - 1.0 m by default: the swing foot
    lands ``Ls / 2`` ahead of the stance foot, and crossing an obstacle needs that reach to
    span the stance foot's toe (0.2 m ahead of its ankle), the obstacle (0.1 m) and the
    landing heel (0.07 m behind the ankle), about 0.37 m.

    ## Observation Space
    The 25 values of ``Exoped-v1`` followed by, for each of the next ``n_obstacles_observed``
    obstacles not yet passed by the rear foot (a terrain sensor of range 3 m):

    | index | observation | unit | scale |
    |---|---|---|---|
    | 25 + 2i | distance from the hip to the obstacle's near face (3 if none) | m | 1 |
    | 26 + 2i | obstacle height above the floor (0 if none) | m | 0.1 |

    ## Rewards
    Those of ``Exoped-v1`` plus ``reward_trip = -trip_penalty`` per new trip.

    ## Arguments
    Those of ``Exoped-v1`` plus:

    | argument | default | unit | meaning |
    |---|---|---|---|
    | step_length_range | (0.0, 1.0) | m | action range of Ls, 1.75 m pilot (Exoped-v1: 0.9) |
    | n_obstacles | 6 | - | obstacles in the model (recycled along the course) |
    | obstacle_height_range | (0.02, 0.05) | m | uniform obstacle heights (sills, curbs) |
    | obstacle_spacing_range | (1.2, 2.4) | m | uniform gaps between obstacles' near faces |
    | first_obstacle_range | (0.6, 1.0) | m | distance of the first obstacle from the start |
    | obstacle_depth | 0.1 | m | obstacle length along x |
    | n_obstacles_observed | 2 | - | obstacles in the observation |
    | trip_penalty | 5.0 | - | reward_trip per trip |

    ## Version History
    - v1 (since exoped 0.3): as Exoped-v1 (patient, command, start noise); obstacles 2-5 cm
      high, 1.2-2.4 m apart (were 3-10 cm, 0.8-1.6 m: under the drive limits no baseline
      crossed them without stalling the drives).
    - v1: as Exoped-v1; trips are detected in every physics step (contact sensors), not
      only at the end of a tick.
    - v0: initial release.
    """

    def __init__(
        self,
        *,
        step_length_range: tuple[float, float] = OBSTACLES_STEP_LENGTH_RANGE,
        n_obstacles: int = 6,
        obstacle_height_range: tuple[float, float] = (0.02, 0.05),
        obstacle_spacing_range: tuple[float, float] = (1.2, 2.4),
        first_obstacle_range: tuple[float, float] = (0.6, 1.0),
        obstacle_depth: float = 0.1,
        n_obstacles_observed: int = 2,
        trip_penalty: float = 5.0,
        **kwargs: Any,
    ) -> None:
        kwargs = {**keyword_defaults(ExopedEnv), **kwargs}
        own = {k: v for k, v in locals().items() if k not in ("self", "__class__", "kwargs")}
        kwargs.update(own)
        self._set_up(kwargs)
        self.obstacle_depth = self.core.obstacles.depth  # m, for baselines that plan steps


def keyword_defaults(cls: type[ExopedEnv] = ExopedEnv) -> dict[str, Any]:
    """Every keyword argument of an exoped env class (its bases' included) with its default."""
    out: dict[str, Any] = {}
    for klass in reversed(cls.__mro__):
        if isinstance(klass, type) and issubclass(klass, ExopedEnv) and "__init__" in vars(klass):
            for name, p in inspect.signature(klass.__init__).parameters.items():
                if p.kind is inspect.Parameter.KEYWORD_ONLY:
                    out[name] = p.default
    return out


_OBSTACLE_KEYS = (
    "n_obstacles",
    "obstacle_height_range",
    "obstacle_spacing_range",
    "first_obstacle_range",
    "obstacle_depth",
    "n_obstacles_observed",
    "trip_penalty",
)
_FACE_KEYS = ("render_mode", "width", "height")


def make_core(
    env_cls: type[ExopedEnv], kwargs: dict[str, Any], n_envs: int, nthread: int | None
) -> ExopedBatch:
    """The batched tick of ``n_envs`` envs of ``env_cls`` with the env keyword arguments.

    ``kwargs`` are the keyword arguments of ``env_cls`` (unknown names raise TypeError,
    missing ones take their defaults); the single env and the vector envs build their tick
    here, so both check and mean every argument alike.
    """
    defaults = keyword_defaults(env_cls)
    unknown = sorted(set(kwargs) - set(defaults))
    if unknown:
        raise TypeError(f"{env_cls.__name__} got unexpected keyword arguments {unknown}")
    k = {**defaults, **kwargs}
    for name in (
        "progress_weight",
        "smoothness_weight",
        "effort_weight",
        "heat_weight",
        "overload_weight",
        "slip_weight",
        "fall_penalty",
    ):
        _check_number(name, k[name], 0.0, 1e6)
    _check_number("jerk_scale", k["jerk_scale"], 1e-6, 1e6, "m/s^3")
    command = None
    if k["speed_command_range"] is not None:
        command = SpeedCommand(
            speed_range=_check_range("speed_command_range", k["speed_command_range"], 0.0, 1.0),
            period_range=_check_range(
                "speed_command_period", k["speed_command_period"], 0.2, 100.0
            ),
            stop_probability=_check_number("stop_probability", k["stop_probability"], 0.0, 1.0),
            filter_time=_check_number("speed_filter_time", k["speed_filter_time"], 0.02, 10.0, "s"),
            tracking_width=_check_number("tracking_width", k["tracking_width"], 1e-3, 10.0, "m/s"),
        )
    tracking = _check_number("tracking_weight", k["tracking_weight"], 0.0, 1e6)
    for name in (
        "speed_command_range",
        "speed_command_period",
        "stop_probability",
        "speed_filter_time",
        "tracking_width",
        "tracking_weight",
    ):
        k.pop(name)
    obstacles, trip_penalty = None, 5.0
    if issubclass(env_cls, ExopedObstaclesEnv):
        n = int(_check_number("n_obstacles", k["n_obstacles"], 1, 64))
        trip_penalty = _check_number("trip_penalty", k["trip_penalty"], 0.0, 1e6)
        obstacles = ObstacleSettings(
            n_obstacles=n,
            height_range=_check_range(
                "obstacle_height_range", k["obstacle_height_range"], 0.0, 0.25
            ),
            spacing_range=_check_range(
                "obstacle_spacing_range", k["obstacle_spacing_range"], 0.2, 10.0
            ),
            first_range=_check_range("first_obstacle_range", k["first_obstacle_range"], 0.2, 10.0),
            depth=_check_number("obstacle_depth", k["obstacle_depth"], 0.01, 0.5, "m"),
            n_observed=int(_check_number("n_obstacles_observed", k["n_obstacles_observed"], 1, n)),
        )
    weights = RewardWeights(
        progress=k.pop("progress_weight"),
        tracking=tracking,
        smoothness=k.pop("smoothness_weight"),
        jerk_scale=k.pop("jerk_scale"),
        effort=k.pop("effort_weight"),
        heat=k.pop("heat_weight"),
        overload=k.pop("overload_weight"),
        slip=k.pop("slip_weight"),
        fall_penalty=k.pop("fall_penalty"),
        trip_penalty=trip_penalty,
    )
    for name in _OBSTACLE_KEYS + _FACE_KEYS:
        k.pop(name, None)
    return ExopedBatch(
        n_envs=n_envs,
        nthread=nthread,
        obstacles=obstacles,
        command=command,
        weights=weights,
        **k,
    )
