"""The pilot's arms on the parallel bars, for N envs in the tick: they steady, never propel.

Three actuators on the pelvis' horizontal slide (``model_drives.add_arms``):

- the brake and the hold, dampers MuJoCo evaluates in every physics step: the brake pulls
  back only while the pelvis moves forward faster than planned, the hold pushes only while
  it moves backward, so their power is never positive. The brake catches the body as each
  of the planner's stop-and-go strides slows down;
- the steadying push, body mass times the planned pelvis acceleration where that is
  forward, set here once per tick. It may push only with energy the arms absorbed: their
  credit (J) grows by the work they absorbed and shrinks by the work they did, a push is
  scaled down to what the credit pays for at the planned speed, and at each new stride the
  credit keeps at most what the last stride absorbed. So the arms' work summed from the
  episode's start is never more than one tick's overshoot (a push paid at the planned
  speed and done at a faster one), and in practice stays at or below zero: they carry the
  body from one stride into the next with energy they took from it, they do not drive it.
  While a drive is derated the arms do not push at all: the pilot holds on.

What the arms did is in the audit: ``arm_work`` (J this tick; positive: they pushed).
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from exoped_env.sim.physics import BatchPhysics


class ArmColumns(NamedTuple):
    """Where the arms live in the model: their controls and the sensors of their power."""

    brake_ctrl: int
    hold_ctrl: int
    steady_ctrl: int
    force_sensors: np.ndarray  # (3,) columns of sensordata: brake, hold, steady force, N
    speed_sensor: int  # column of the pelvis' forward velocity, m/s

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> ArmColumns | None:
        """The arms' columns, or None for a model without arms."""

        def find(kind: mujoco.mjtObj, name: str) -> int:
            return mujoco.mj_name2id(model, kind, name)

        brake = find(mujoco.mjtObj.mjOBJ_ACTUATOR, "arm_brake")
        if brake < 0:
            return None
        hold = find(mujoco.mjtObj.mjOBJ_ACTUATOR, "arm_hold")
        steady = find(mujoco.mjtObj.mjOBJ_ACTUATOR, "arm_steady")
        names = ("arm_brake", "arm_hold", "arm_steady")
        sensors = [find(mujoco.mjtObj.mjOBJ_SENSOR, name) for name in names]
        speed = find(mujoco.mjtObj.mjOBJ_SENSOR, "pelvis_speed")
        return cls(
            int(model.actuator_ctrladr[brake]),
            int(model.actuator_ctrladr[hold]),
            int(model.actuator_ctrladr[steady]),
            model.sensor_adr[sensors].astype(np.intp),
            int(model.sensor_adr[speed]),
        )


class Arms:
    """The arms of N envs: their controls before a tick, their work and credit after it.

    ``credit``, ``absorbed`` (J this stride) and ``stride`` (the stride the credit belongs
    to) are ``(N,)`` per-env state; ``ROW_STATE`` names them.
    """

    ROW_STATE = ("credit", "absorbed", "stride")

    def __init__(self, columns: ArmColumns, n_envs: int, physics_dt: float) -> None:
        self.columns = columns
        self.physics_dt = physics_dt
        self.credit = np.zeros(n_envs)
        self.absorbed = np.zeros(n_envs)
        self.stride = np.zeros(n_envs, dtype=np.int64)

    def reset(self, ids: np.ndarray) -> None:
        self.credit[ids] = 0.0
        self.absorbed[ids] = 0.0
        self.stride[ids] = 0

    def set_controls(
        self,
        ctrl: np.ndarray,
        velocity: np.ndarray,
        acceleration: np.ndarray,
        body_mass: np.ndarray,
        damping: np.ndarray,
        limit: np.ndarray,
        drives_full: np.ndarray,
    ) -> None:
        """Write the tick's arm controls into ``ctrl`` ``(N, n, nu)`` from the planned pelvis
        velocity and acceleration ``(N, n)`` (m/s, m/s^2), per env the body mass (kg), the
        brake's damping (N s/m), the force limit (N) and whether every drive has its full
        current (``drives_full``, bool: a derated exoskeleton gets no push)."""
        c = self.columns
        planned_speed = np.maximum(velocity, 0.0)  # >= 0: the brake never pushes
        ctrl[:, :, c.brake_ctrl] = damping[:, None] * planned_speed
        ctrl[:, :, c.hold_ctrl] = 0.0  # towards rest
        steady = np.clip(body_mass[:, None] * acceleration, -limit[:, None], limit[:, None])
        push = np.maximum(steady, 0.0)
        cost = (push * planned_speed).sum(1) * self.physics_dt  # J, at the planned speed
        affordable = np.where(drives_full, np.maximum(self.credit, 0.0), 0.0)
        scale = np.where(cost > affordable, affordable / np.where(cost > 0.0, cost, 1.0), 1.0)
        ctrl[:, :, c.steady_ctrl] = push * scale[:, None]

    def after_tick(self, sensors: np.ndarray, stride: np.ndarray) -> np.ndarray:
        """The arms' work this tick (J, ``(N,)``) from the recorded ``sensors`` ``(N, n, ...)``;
        updates the credit, and at a new stride (``stride``, ``(N,)``) caps it."""
        c = self.columns
        force = sensors[:, :, c.force_sensors].sum(axis=2)
        power = force * sensors[:, :, c.speed_sensor]  # W
        work = power.sum(1) * self.physics_dt
        self.absorbed -= np.minimum(power, 0.0).sum(1) * self.physics_dt
        self.credit -= work
        new = stride != self.stride
        if np.count_nonzero(new):  # a stride's credit carries into the next one only
            self.credit = np.where(new, np.minimum(self.credit, self.absorbed), self.credit)
            self.absorbed = np.where(new, 0.0, self.absorbed)
            self.stride = np.where(new, stride, self.stride)
        return work


def bind_arms(physics: BatchPhysics, n_envs: int, physics_dt: float) -> Arms | None:
    """The arms of a batch of ``physics``, or None if its model has none."""
    columns = ArmColumns.from_model(physics.model)
    return None if columns is None else Arms(columns, n_envs, physics_dt)
