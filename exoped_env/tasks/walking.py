"""Level walking, the task every Exoped env is made of: base observation, reward terms, falls.

Every Exoped task walks: the base observation (joints, torso, pelvis, gait phase and
parameters, ankles, winding temperatures), the reward terms of ``exoped_env.core.rewards``
(progress, smoothness, effort, heat, overload, slip, fall), the feet's slip and the end of an
episode on a fall. The speed command, the obstacle course and the walk test add theirs
(``exoped_env.tasks.command``, ``.obstacles``, ``.walk_test``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exoped_env.core.checks import check_number
from exoped_env.core.gait_sample import RIGHT
from exoped_env.core.rewards import RewardWeights, reward_terms
from exoped_env.sim.observations import BASE_OBSERVATION, ObsField
from exoped_env.sim.task import Task, TaskContext, TickOutcome, TickState

_TOUCH_FORCE = 1.0  # N: a sole half touches the ground above this normal force
_SLIP_DEADBAND = 0.01  # m/s: slower sliding is the soft contact's creep, not slip


@dataclass(frozen=True)
class WalkingSettings(RewardWeights):
    """The level task's reward weights (``RewardWeights``) and when the pilot has fallen: the
    pelvis below ``fall_height`` times its standing height, or ``|torso pitch|`` above
    ``max_pitch`` (rad)."""

    fall_height: float = 0.75  # share of the standing pelvis height
    max_pitch: float = 0.6  # rad

    def __post_init__(self) -> None:
        super().__post_init__()
        height = check_number("fall_height", self.fall_height, 0.1, 0.99)
        object.__setattr__(self, "fall_height", height)
        pitch = check_number("max_pitch", self.max_pitch, 0.05, math.pi / 2, "rad")
        object.__setattr__(self, "max_pitch", pitch)


class LevelWalking(Task):
    """What the level task reads from the tick's N simulations: falls, slip, its reward terms
    and the base observation."""

    name = "walking"
    Settings = WalkingSettings

    def observation(self, start: int) -> dict[str, ObsField]:
        assert start == 0, "level walking's entries come first"
        return dict(BASE_OBSERVATION)

    def bind(self, context: TaskContext) -> None:
        super().bind(context)
        index = context.index
        self.root_x, self.root_z, self.root_pitch = (int(i) for i in index.root_qpos)
        self._root_x_dof, _, self._root_pitch_dof = (int(i) for i in index.root_qvel)
        self._touch_cols = np.asarray(index.sole_touch_sensors)  # (2, 2)
        self._slipvel_cols = np.asarray(index.sole_velocity_sensors)  # (2, 2), x columns
        self._joint_qpos, self._joint_qvel = index.joint_qpos, index.joint_qvel
        self._ankle_sites = index.ankle_sites
        drive = context.drive
        self._max_rise = drive.motor.max_winding_temperature - context.ambient  # K
        self.slip = {"slip_speed": np.zeros(context.n_envs), "slip": np.zeros(context.n_envs)}

    def fallen(self, standing_height: np.ndarray) -> np.ndarray:
        """(N,) bool: the pilot has fallen, by the simulations' current state and each
        pilot's standing pelvis height (m, (N,))."""
        qpos, s = self.context.physics.qpos, self.settings
        return (qpos[:, self.root_z] < s.fall_height * standing_height) | (
            np.abs(qpos[:, self.root_pitch]) > s.max_pitch
        )

    def advance(self, outcome: TickOutcome) -> None:
        """Sliding of the feet in contact over the tick: ``slip_speed`` (mean, m/s, summed
        over feet) and ``slip`` (m in the tick)."""
        sensors = outcome.sensors
        touch = sensors[:, :, self._touch_cols] > _TOUCH_FORCE  # (N, n, 2 legs, 2 halves)
        vx = np.abs(sensors[:, :, self._slipvel_cols])
        # (N, n, 2): per foot, m/s
        sliding = np.where(touch & (vx > _SLIP_DEADBAND), vx, 0.0).max(axis=3)
        slip_speed = sliding.sum(axis=2).sum(axis=1) / sensors.shape[1]
        self.slip = {"slip_speed": slip_speed, "slip": slip_speed * self.context.dt}
        self._fallen = outcome.ok & self.fallen(outcome.standing_height)

    def terminated(self, outcome: TickOutcome) -> np.ndarray:
        return self._fallen

    def reward_terms(self, outcome: TickOutcome, terminated: np.ndarray) -> dict[str, np.ndarray]:
        """The level task's named reward terms (``exoped_env.core.rewards.reward_terms``)."""
        audit = outcome.audit
        return reward_terms(
            self.settings,
            pelvis_speed=outcome.pelvis_speed,
            jerk=outcome.jerk,
            power=audit["electrical_power"],
            winding_rise=outcome.winding_rise,
            max_rise=self._max_rise,
            torque_sq=audit["joint_torque_sq"],
            continuous_torque=self.context.drive.continuous_torque,
            slip_speed=self.slip["slip_speed"],
            fallen=terminated,
        )

    def info(self, outcome: TickOutcome) -> dict[str, np.ndarray]:
        return {"fallen": self._fallen, **self.slip}

    def observe(self, obs: np.ndarray, state: TickState) -> None:
        """Fill the base entries of ``obs`` (N, n_obs), unscaled."""
        p, s = self.context.physics, self.context.observation_structure
        qpos, qvel = p.qpos, p.qvel
        obs[:, s["joint_angles"].index] = qpos[:, self._joint_qpos]
        obs[:, s["joint_velocities"].index] = qvel[:, self._joint_qvel]
        hip_x, hip_z = qpos[:, self.root_x], qpos[:, self.root_z]
        # root_pitch turns about -y like the other hinges: forward lean is its negative
        obs[:, s["torso_pitch"].index.start] = -qpos[:, self.root_pitch]
        obs[:, s["torso_pitch_rate"].index.start] = -qvel[:, self._root_pitch_dof]
        obs[:, s["pelvis_height"].index.start] = hip_z - state.standing_height
        obs[:, s["pelvis_velocity"].index.start] = qvel[:, self._root_x_dof]
        obs[:, s["swing_leg"].index.start] = np.where(state.swing == RIGHT, 1.0, -1.0)
        obs[:, s["stride_phase"].index.start] = state.stride_phase
        obs[:, s["gait_parameters"].index] = state.gait_action
        ankles = p.site_xpos[:, self._ankle_sites]  # (N, 2, 3)
        a = s["ankles"].index.start
        obs[:, a : a + 4 : 2] = ankles[:, :, 0] - hip_x[:, None]
        obs[:, a + 1 : a + 4 : 2] = ankles[:, :, 2] - hip_z[:, None]
        obs[:, s["winding_temperature"].index] = state.winding_rise
