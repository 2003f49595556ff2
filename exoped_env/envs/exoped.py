"""Gymnasium environments: an agent chooses Exoped's gait parameters every control tick.

The envs' classes: their specifications (the class docstrings), keyword arguments with their
defaults (read from the tasks' settings, ``exoped_env.tasks``) and the tasks each is made of.
They are single-env faces (``exoped_env.envs.face``) over ``ExopedBatch`` with one env: the
tick itself (planner, drives, physics, observation) lives in ``exoped_env.sim.tick``, what an
episode asks (rewards, terminations, the task's observations) in the tasks.
"""

from __future__ import annotations

from typing import Any, ClassVar

from exoped_env.core.actions import (
    DEFAULT_CLEARANCE_RANGE,
    DEFAULT_STEP_LENGTH_RANGE,
    DEFAULT_STEP_TIME_RANGE,
)
from exoped_env.core.drive_data import (
    AMBIENT_TEMPERATURE,
    DEFAULT_KD,
    DEFAULT_KI,
    DEFAULT_KP,
    PHYSICS_DT,
)
from exoped_env.core.gait_state import DEFAULT_MIN_REMAINING
from exoped_env.envs.face import ExopedFace, keyword_defaults
from exoped_env.model.spec import (
    ANKLE_DAMPING,
    ANKLE_STIFFNESS,
    ARM_DAMPING,
    FRICTION,
    SUPPORT_DAMPING,
    SUPPORT_STIFFNESS,
)
from exoped_env.sim.task import Task
from exoped_env.sim.tick import CONTROL_DT
from exoped_env.tasks.command import SpeedCommand, SpeedTracking
from exoped_env.tasks.obstacles import ObstacleCourse, ObstacleSettings
from exoped_env.tasks.walk_test import WalkTestClock, WalkTestSettings
from exoped_env.tasks.walking import LevelWalking, WalkingSettings

__all__ = [
    "OBSTACLES_STEP_LENGTH_RANGE",
    "PILOT_BMI_RANGE",
    "PILOT_HEIGHT_RANGE",
    "ExopedEnv",
    "ExopedObstaclesEnv",
    "ExopedWalkTestEnv",
]

#: m, the patients' heights drawn per episode (1.55 m: 5th percentile women, 1.95 m: 99th men)
PILOT_HEIGHT_RANGE = (1.55, 1.95)
#: kg/m^2, their body mass index: WHO's normal weight and overweight classes
PILOT_BMI_RANGE = (18.5, 30.0)
#: m, ExopedObstacles-v2's default range of Ls (reference pilot): a foot lands up to 0.5 m
#: ahead of the other, room for the stance toe, an obstacle and the landing heel.
OBSTACLES_STEP_LENGTH_RANGE = (0.0, 1.0)


class ExopedEnv(ExopedFace):
    """Exoped-v2: walk a patient in the Exoped exoskeleton on level ground at the commanded speed.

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
    tick (``exoped_env.core.actuators``). Parameters may change every tick: the planner keeps
    the motion C2. The MuJoCo model is a sagittal-plane pilot (Winter's anthropometry)
    wearing the exoskeleton, with passive spring-damper ankles and foot-ground contact;
    parallel bars hold the torso upright and the pilot's arms on them steady the pelvis:
    they brake it when it moves forward faster than planned, hold it against moving
    backward, and push it along its planned acceleration only with the energy they absorbed
    (and not while a drive is derated), so that they never add energy to the walk
    (``exoped_env.sim.arms``; ``arm_support``, each force limited to a share of body weight;
    ``arm_damping``). ``info["arm_work"]`` is their work each tick.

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
    now ends it ``min_remaining`` later instead. With ``parameter_updates="stride"`` an
    action is taken only on the first tick of each stride and held to the stride's end (the
    agent still acts every tick; the parameters in force are in the observation). A stride
    starts at an episode's first tick and after each observation whose swing leg changed
    (``exoped_env.sim.strides.StrideStarts``; the env's ``core.stride_start``). Joint
    setpoints are clamped to the joint limits, and the drives cannot exceed their voltage,
    current and thermal limits, whatever the action.

    ## Decision interface
    By default (``decision="tick"``) an env step is one control tick, as above. With
    ``decision="stride"`` an env step is one stride of the gait (one leg's swing): the action
    sets that stride's Ls, Hs and ts, held from its first tick to its last; the env runs the
    stride's ticks and returns the observation of the next stride's first tick, the sum of
    the ticks' rewards (each ``reward_<name>`` summed in ``info``), ``info["ticks"]`` (how
    many ticks ran) and the other ``info`` entries combined over the ticks as
    ``exoped_env.sim.strides.AGGREGATES`` says (sums, means, maxima, last values). A fall ends
    the step at once. The episode is still 1000 ticks (20 s) of simulated time: the env
    truncates itself at ``max_episode_ticks`` ticks (default 1000), in mid-stride if need be;
    the registered step limit then counts strides and is never reached first. The ticks are
    those of the tick interface with the action held over the stride, bit for bit.

    ## Observation Space
    ``Box(-10, 10, (29,), float64)`` (``ExopedObstacles-v2`` adds obstacle readings), what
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
    - ``ExopedObstacles-v2`` adds ``reward_trip = -trip_penalty * (new trips this tick)``.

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
    | stride, fallen | index of the stride at the tick's last physics step; the pilot fell | - |
    | winding_temperature, housing_temperature | per motor | deg C |
    | torque_limit | the driver's current limit after derating, joint side (4,) | N m |
    | joint_torque_sq | mean squared joint torque over the tick (4,) | N^2 m^2 |
    | torque_at_limit | share of the tick's physics steps at a current or voltage limit (4,) | - |
    | max_joint_speed | largest joint speed of the tick (4,) | rad/s |
    | electrical_power | mean electrical power drawn by the four motors | W |
    | slip_speed, slip | sliding of the feet in contact: mean speed, distance this tick | m/s, m |
    | arm_work | the arms' work on the pelvis this tick (positive: a push; absent: no arms) | J |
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
    registered time limit (1000 ticks, 20 s), or by the env itself after
    ``max_episode_ticks`` ticks (the stride interface's time limit).

    ## Arguments
    All keyword-only; ``configs/env/exoped.yaml`` lists them one to one.

    | argument | default | unit | meaning |
    |---|---|---|---|
    | render_mode | None | - | "rgb_array" (offscreen) or "human" |
    | width, height | 480, 480 | px | rendered image size |
    | decision | "tick" | - | an env step per control tick, or "stride": one per stride |
    | max_episode_ticks | None | ticks | the env truncates here (None: 1000 with "stride") |
    | pilot_height, pilot_mass | None, None | m, kg | fix one pilot (mass: 75 x (h/1.75)^2) |
    | pilot_height_range | (1.55, 1.95) | m | else a pilot per episode, height uniform here |
    | pilot_bmi_range | (18.5, 30.0) | kg/m^2 | and body mass index uniform here |
    | physics_dt | 0.001 | s | physics and driver PID step |
    | control_dt | 0.02 | s | agent's step; a multiple of physics_dt, at most step_time_range[0] |
    | step_length_range | (0.0, 0.9) | m | action range of Ls (1.75 m pilot; scaled) |
    | clearance_range | (0.02, 0.2) | m | action range of Hs |
    | step_time_range | (0.7, 4.0) | s | action range of ts |
    | peak_mode | "exact" | - | "exact" or "paper" (eq. 20 as printed) clearance weight |
    | min_remaining | 0.2 | s | shortest end of a stride cut short by ts |
    | parameter_updates | "tick" | - | "tick": each action in force; "stride": at stride starts |
    | kp, ki, kd | 4000, 4000, 400 | N m/rad, N m/(rad s), N m s/rad | joint PID gains |
    | drive_limits | "full" | - | "full": voltage, current, derating; "peak_only": peak only |
    | ambient_temperature | 25 | deg C | the motors' ambient |
    | ankle_stiffness, ankle_damping | 800, 10 | N m/rad, N m s/rad | passive ankles |
    | torso_support | True | - | parallel bars hold the torso upright |
    | arm_support | 0.15 | body weight | limit of each of the arms' forces (0: no arms) |
    | arm_damping | 20 | 1/s (N s/m per kg) | the arms' brake above the planned pelvis speed |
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
    - v2 (exoped 0.5): the stride interface (``decision``, ``max_episode_ticks``); the tick
      interface and its dynamics unchanged.
    - v2 (exoped 0.4): the arms on the bars never add energy to the walk: they brake the
      pelvis when it moves forward faster than planned, hold it against moving backward
      (``arm_damping``), and push it along its planned acceleration only with energy they
      absorbed and only while no drive is derated. In v1 they pushed and pulled
      with the body mass times the planned acceleration, which, once the legs lagged their
      setpoints, drove the walker up to two thirds faster than its gait. ``info["arm_work"]``
      added. v1 is no longer registered; runs trained on it evaluate on v2 with a note.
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

    #: the tasks the env is made of, in the order the tick calls them (``exoped_env.tasks``)
    tasks: ClassVar[tuple[type[Task], ...]] = (LevelWalking, SpeedTracking)

    def __init__(
        self,
        *,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        decision: str = "tick",
        max_episode_ticks: int | None = None,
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
        parameter_updates: str = "tick",
        kp: float = DEFAULT_KP,
        ki: float = DEFAULT_KI,
        kd: float = DEFAULT_KD,
        drive_limits: str = "full",
        ambient_temperature: float = AMBIENT_TEMPERATURE,
        ankle_stiffness: float = ANKLE_STIFFNESS,
        ankle_damping: float = ANKLE_DAMPING,
        torso_support: bool = True,
        arm_support: float = 0.15,
        arm_damping: float = ARM_DAMPING,
        support_stiffness: float = SUPPORT_STIFFNESS,
        support_damping: float = SUPPORT_DAMPING,
        friction: float = FRICTION,
        progress_weight: float = WalkingSettings.progress_weight,
        speed_command_range: tuple[float, float] | None = SpeedCommand.speed_command_range,
        speed_command_period: tuple[float, float] = SpeedCommand.speed_command_period,
        stop_probability: float = SpeedCommand.stop_probability,
        speed_filter_time: float = SpeedCommand.speed_filter_time,
        tracking_weight: float = SpeedCommand.tracking_weight,
        tracking_width: float = SpeedCommand.tracking_width,
        smoothness_weight: float = WalkingSettings.smoothness_weight,
        jerk_scale: float = WalkingSettings.jerk_scale,
        effort_weight: float = WalkingSettings.effort_weight,
        heat_weight: float = WalkingSettings.heat_weight,
        overload_weight: float = WalkingSettings.overload_weight,
        slip_weight: float = WalkingSettings.slip_weight,
        fall_penalty: float = WalkingSettings.fall_penalty,
        fall_height: float = WalkingSettings.fall_height,
        max_pitch: float = WalkingSettings.max_pitch,
        reset_noise_scale: float = 0.01,
    ) -> None:
        kwargs = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        self._set_up(kwargs)


class ExopedObstaclesEnv(ExopedEnv):
    """ExopedObstacles-v2: Exoped-v2 with obstacles of random height and spacing to step over.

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
    As in ``Exoped-v2`` but with step length Ls in 0.0 - 1.0 m by default: the swing foot
    lands ``Ls / 2`` ahead of the stance foot, and crossing an obstacle needs that reach to
    span the stance foot's toe (0.2 m ahead of its ankle), the obstacle (0.1 m) and the
    landing heel (0.07 m behind the ankle), about 0.37 m.

    ## Observation Space
    ``Box(-10, 10, (33,), float64)`` at the defaults: the 25 base values of ``Exoped-v2``
    (0-24), then, for each of the next ``n_obstacles_observed`` obstacles not yet passed by the
    rear foot (a terrain sensor of range 3 m), the two entries below; the speed command's and
    the pilot's entries follow (``observation_structure`` holds the layout):

    | index | observation | unit | scale |
    |---|---|---|---|
    | 25 + 2i | distance from the hip to the obstacle's near face (3 if none) | m | 1 |
    | 26 + 2i | obstacle height above the floor (0 if none) | m | 0.1 |

    ## Rewards
    Those of ``Exoped-v2`` plus ``reward_trip = -trip_penalty`` per new trip.

    ## Arguments
    Those of ``Exoped-v2`` plus:

    | argument | default | unit | meaning |
    |---|---|---|---|
    | step_length_range | (0.0, 1.0) | m | action range of Ls, 1.75 m pilot (Exoped-v2: 0.9) |
    | n_obstacles | 6 | - | obstacles in the model (recycled along the course) |
    | obstacle_height_range | (0.02, 0.05) | m | uniform obstacle heights (sills, curbs) |
    | obstacle_spacing_range | (1.2, 2.4) | m | uniform gaps between obstacles' near faces |
    | first_obstacle_range | (0.6, 1.0) | m | distance of the first obstacle from the start |
    | obstacle_depth | 0.1 | m | obstacle length along x |
    | n_obstacles_observed | 2 | - | obstacles in the observation |
    | trip_penalty | 5.0 | - | reward_trip per trip |

    ## Version History
    - v2 (exoped 0.4): as Exoped-v2 (arms that never add energy to the walk).
    - v1 (since exoped 0.3): as Exoped-v1 (patient, command, start noise); obstacles 2-5 cm
      high, 1.2-2.4 m apart (were 3-10 cm, 0.8-1.6 m: under the drive limits no baseline
      crossed them without stalling the drives).
    - v1: as Exoped-v1; trips are detected in every physics step (contact sensors), not
      only at the end of a tick.
    - v0: initial release.
    """

    tasks = (LevelWalking, ObstacleCourse, SpeedTracking)

    def __init__(
        self,
        *,
        step_length_range: tuple[float, float] = OBSTACLES_STEP_LENGTH_RANGE,
        n_obstacles: int = ObstacleSettings.n_obstacles,
        obstacle_height_range: tuple[float, float] = ObstacleSettings.obstacle_height_range,
        obstacle_spacing_range: tuple[float, float] = ObstacleSettings.obstacle_spacing_range,
        first_obstacle_range: tuple[float, float] = ObstacleSettings.first_obstacle_range,
        obstacle_depth: float = ObstacleSettings.obstacle_depth,
        n_obstacles_observed: int = ObstacleSettings.n_obstacles_observed,
        trip_penalty: float = ObstacleSettings.trip_penalty,
        **kwargs: Any,
    ) -> None:
        kwargs = {**keyword_defaults(ExopedEnv), **kwargs}
        own = {k: v for k, v in locals().items() if k not in ("self", "__class__", "kwargs")}
        kwargs.update(own)
        self._set_up(kwargs)
        # m, for baselines that plan steps
        self.obstacle_depth = self.core.tasks["obstacles"].settings.obstacle_depth


class ExopedWalkTestEnv(ExopedEnv):
    """ExopedWalkTest-v1: walk as far as the drives allow in six minutes, on level ground.

    Everything of ``ExopedEnv`` (``Exoped-v2``) applies, a patient drawn per episode
    included; in addition:

    ## Task
    A timed walk test, as the six-minute walk test of gait rehabilitation: the distance
    walked in ``test_duration`` (360 s) counts, with no speed command. Six minutes is several
    thermal time constants of the windings (53 s) and more than the housings' (281 s): a gait
    that loads the drives beyond their continuous rating heats the windings towards the
    driver's derating (from 100 deg C winding, ``DriveParams.derating_start``), whose lower
    current limit then slows it. The agent sees the time elapsed and the winding
    temperatures, and may pace itself.

    ## Observation Space
    ``Box(-10, 10, (28,), float64)``: the 25 base values of ``Exoped-v2`` (winding
    temperatures at 21-24), the clock, then the pilot; the speed command's entries are
    absent (``observation_structure`` holds the layout):

    | index | observation | unit | scale |
    |---|---|---|---|
    | 0-24 | as ``Exoped-v2`` | | |
    | 25 | elapsed_time: time since reset (the share of the test done, 0 to 1) | s | test_duration |
    | 26 | pilot_height: this episode's patient | m | 1 |
    | 27 | pilot_mass: this episode's patient | kg | 100 |

    With a speed command passed in (``speed_command_range``), its two entries come before the
    clock.

    ## Rewards
    ``Exoped-v2``'s reward without a speed command: ``reward_progress = progress_weight * v``
    (mean forward pelvis velocity of the tick, m/s; summed over the test it is the distance
    walked, times ``progress_weight / control_dt``) plus the hardware terms
    ``reward_smoothness``, ``reward_effort``, ``reward_heat``, ``reward_overload``,
    ``reward_slip`` and ``reward_fall``, with ``Exoped-v2``'s weights.

    ## Episode End
    Terminates as ``Exoped-v2`` (a fall, a physics error). Truncated when the test is over:
    the env itself truncates after ``round(test_duration / control_dt)`` ticks (18,000 ticks,
    360 s at the defaults), with or without a time limit. The registered time limit
    (``max_episode_steps``, 18,000 ticks) is the same at the defaults; a longer test needs a
    longer one (``gym.make("ExopedWalkTest-v1", test_duration=600.0,
    max_episode_steps=30000)``); a shorter test ends first by itself. The vector env
    truncates at the shorter of its ``max_episode_steps`` and the test.

    ## Arguments
    Those of ``Exoped-v2`` (``configs/env/exoped_walk_test.yaml`` lists all one to one), with
    ``max_episode_ticks`` None meaning the test's ticks in both interfaces, and:

    | argument | default | unit | meaning |
    |---|---|---|---|
    | speed_command_range | None | m/s | no speed command (Exoped-v2: (0.1, 0.3)) |
    | test_duration | 360.0 | s | the test's duration: truncation and the clock's scale |

    ## Version History
    - v1 (exoped 0.4): initial release, over ``Exoped-v2``'s model and drives.
    """

    tasks = (LevelWalking, SpeedTracking, WalkTestClock)

    def __init__(
        self,
        *,
        speed_command_range: tuple[float, float] | None = None,
        test_duration: float = WalkTestSettings.test_duration,
        **kwargs: Any,
    ) -> None:
        kwargs = {**keyword_defaults(ExopedEnv), **kwargs}
        kwargs.update(speed_command_range=speed_command_range, test_duration=test_duration)
        self._set_up(kwargs)
        self.test_duration = self.core.tasks["walk_test"].settings.test_duration  # s
        self.test_ticks = self.core.task_ticks  # the episode's length in ticks
