"""The level-walking task over the shared tick: its observation, reward terms and termination.

Every Exoped task walks: the base observation (joints, torso, pelvis, gait phase and
parameters, ankles, winding temperatures), the reward terms of ``exoped_env.core.rewards``
(progress, smoothness, effort, heat, overload, slip, fall) and the end of an episode on a
fall. The speed command and the obstacle course add theirs (``exoped_env.tasks.command``,
``exoped_env.tasks.obstacles``).
"""

from __future__ import annotations

import numpy as np

from exoped_env.core.gait_batch import BatchGaitGenerator
from exoped_env.core.gait_sample import RIGHT
from exoped_env.core.rewards import RewardWeights, reward_terms
from exoped_env.model.index import ModelIndex
from exoped_env.sim.observations import ObsField
from exoped_env.sim.physics import BatchPhysics

_TOUCH_FORCE = 1.0  # N: a sole half touches the ground above this normal force
_SLIP_DEADBAND = 0.01  # m/s: slower sliding is the soft contact's creep, not slip


class LevelWalking:
    """What the level task reads from N simulations stepped by ``physics``.

    A fall: the pelvis below ``fall_height`` times its standing height, or ``|torso pitch|``
    above ``max_pitch`` (rad).
    """

    def __init__(
        self, physics: BatchPhysics, index: ModelIndex, *, fall_height: float, max_pitch: float
    ) -> None:
        self.physics, self.index = physics, index
        self.fall_height, self.max_pitch = fall_height, max_pitch
        self.root_x, self.root_z, self.root_pitch = (int(i) for i in index.root_qpos)
        self._root_x_dof, _, self._root_pitch_dof = (int(i) for i in index.root_qvel)
        self._touch_cols = np.asarray(index.sole_touch_sensors)  # (2, 2)
        self._slipvel_cols = np.asarray(index.sole_velocity_sensors)  # (2, 2), x columns

    def fallen(self, standing_height: np.ndarray) -> np.ndarray:
        """(N,) bool: the pilot has fallen (pelvis ``standing_height`` (N,) m when upright)."""
        qpos = self.physics.qpos
        return (qpos[:, self.root_z] < self.fall_height * standing_height) | (
            np.abs(qpos[:, self.root_pitch]) > self.max_pitch
        )

    def slip(self, sensors: np.ndarray, dt: float) -> dict[str, np.ndarray]:
        """Sliding of the feet in contact over the tick (``sensors``: (N, n, nsensordata)):
        ``slip_speed`` (mean, m/s, summed over feet) and ``slip`` (m in the tick of ``dt``)."""
        touch = sensors[:, :, self._touch_cols] > _TOUCH_FORCE  # (N, n, 2 legs, 2 halves)
        vx = np.abs(sensors[:, :, self._slipvel_cols])
        # (N, n, 2): per foot, m/s
        sliding = np.where(touch & (vx > _SLIP_DEADBAND), vx, 0.0).max(axis=3)
        slip_speed = sliding.sum(axis=2).sum(axis=1) / sensors.shape[1]
        return {"slip_speed": slip_speed, "slip": slip_speed * dt}

    def reward_terms(
        self,
        weights: RewardWeights,
        *,
        dt: float,
        x_before: np.ndarray,
        x_after: np.ndarray,
        jerk: np.ndarray,
        audit: dict[str, np.ndarray],
        winding_rise: np.ndarray,
        max_rise: float,
        continuous_torque: float,
        fallen: np.ndarray,
    ) -> dict[str, np.ndarray]:
        """The level task's named reward terms (``exoped_env.core.rewards.reward_terms``)."""
        return reward_terms(
            weights,
            dt=dt,
            x_before=x_before,
            x_after=x_after,
            jerk=jerk,
            power=audit["electrical_power"],
            winding_rise=winding_rise,
            max_rise=max_rise,
            torque_sq=audit["joint_torque_sq"],
            continuous_torque=continuous_torque,
            slip_speed=audit["slip_speed"],
            fallen=fallen,
        )

    def observe(
        self,
        obs: np.ndarray,
        structure: dict[str, ObsField],
        gait: BatchGaitGenerator,
        gait_action: np.ndarray,
        standing_height: np.ndarray,
        temperature_act: np.ndarray,
    ) -> None:
        """Fill the base entries of ``obs`` (N, n_obs), unscaled: ``gait_action`` (N, 3) are
        the gait parameters in force in action units, ``temperature_act`` the act columns of
        the windings' rise."""
        p = self.physics
        qpos, qvel = p.qpos, p.qvel
        s = structure
        obs[:, s["joint_angles"].index] = qpos[:, self.index.joint_qpos]
        obs[:, s["joint_velocities"].index] = qvel[:, self.index.joint_qvel]
        hip_x, hip_z = qpos[:, self.root_x], qpos[:, self.root_z]
        # root_pitch turns about -y like the other hinges: forward lean is its negative
        obs[:, s["torso_pitch"].index.start] = -qpos[:, self.root_pitch]
        obs[:, s["torso_pitch_rate"].index.start] = -qvel[:, self._root_pitch_dof]
        obs[:, s["pelvis_height"].index.start] = hip_z - standing_height
        obs[:, s["pelvis_velocity"].index.start] = qvel[:, self._root_x_dof]
        obs[:, s["swing_leg"].index.start] = np.where(gait.swing == RIGHT, 1.0, -1.0)
        start, end = gait.stride_start, gait.stride_end
        planned = np.isfinite(end)
        phase = (gait.time - start) / np.where(planned, end - start, 1.0)
        obs[:, s["stride_phase"].index.start] = np.where(
            planned, np.minimum(np.maximum(phase, 0.0), 1.0), 0.0
        )
        obs[:, s["gait_parameters"].index] = gait_action
        ankles = p.site_xpos[:, self.index.ankle_sites]  # (N, 2, 3)
        a = s["ankles"].index.start
        obs[:, a : a + 4 : 2] = ankles[:, :, 0] - hip_x[:, None]
        obs[:, a + 1 : a + 4 : 2] = ankles[:, :, 2] - hip_z[:, None]
        obs[:, s["winding_temperature"].index] = p.act[:, temperature_act]
