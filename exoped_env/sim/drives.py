"""The four drives of N envs in the tick: setpoints in, heat, derating and audit out.

MuJoCo's ``dcmotor`` actuators run the driver's PID, its voltage clamp and current limit and
the winding's heating inside ``mj_step`` (``exoped_env.model.drives``). What MuJoCo does not
model runs here, once per control tick, on ``(N, ...)`` arrays: the housing's slower thermal
node and its heat back into the winding, the heat MuJoCo's winding node counted beyond the
driver's current limit, the driver's derating of that limit as the winding heats, and what
the tick asked of the hardware (current, electrical power, time at a limit).
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from exoped_env.core.actuators import HousingNode, derated_torque_limit, winding_resistance
from exoped_env.core.drive_data import DriveParams
from exoped_env.model.index import ModelIndex
from exoped_env.sim.physics import BatchPhysics

_AT_LIMIT = 1.0 - 1e-6  # a torque this close to a limit counts as at the limit


class DCMotorArrays(NamedTuple):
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
    def from_model(cls, model: mujoco.MjModel, index: ModelIndex) -> DCMotorArrays:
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


def temperature_columns(model: mujoco.MjModel, index: ModelIndex) -> np.ndarray:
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


class DriveTick(NamedTuple):
    """What the drives did in one control tick, per env (see the env's Info section)."""

    audit: dict[str, np.ndarray]  # electrical_power, joint_torque_sq, torque_at_limit, ...
    current: np.ndarray  # A, motor current, (N, n_substeps, 4)
    rise: np.ndarray  # K, winding rise above ambient at each substep, (N, n_substeps, 4)
    winding_rise: np.ndarray  # K, winding rise above ambient after the tick, (N, 4)
    winding: np.ndarray  # deg C, winding temperature after the tick, (N, 4)


class Drives:
    """The numpy side of the drives of N envs stepped by ``physics`` (one model's drives).

    ``housing_rise`` (K above ambient) and ``torque_limit`` (N m, joint side, after derating)
    are ``(N, 4)`` per-env state in joint order; ``ROW_STATE`` names them for a caller that
    saves and restores rows.
    """

    ROW_STATE = ("housing_rise", "torque_limit")

    def __init__(
        self,
        physics: BatchPhysics,
        index: ModelIndex,
        drive: DriveParams,
        *,
        dt: float,
        ambient: float,
        full_limits: bool,
    ) -> None:
        model, n = physics.model, physics.n_envs
        self.physics, self.index, self.drive = physics, index, drive
        self.dt, self.physics_dt = dt, physics.model.opt.timestep
        self.n_substeps = physics.n_substeps
        self.ambient = ambient
        self.full_limits = full_limits  # voltage clamp and derating; else the peak limit only
        self.housing = HousingNode(drive, dt)
        self.housing_rise = np.zeros((n, 4))
        self.torque_limit = np.full((n, 4), drive.peak_torque)
        self.temperature_act = temperature_columns(model, index)
        has_integral = bool((model.actuator_gainprm[index.actuators, 5] > 0).all())
        self._integral_act = self.temperature_act - 1 if has_integral else None
        self._dc = DCMotorArrays.from_model(model, index)
        self._ctrl_pos = model.actuator_ctrladr[index.actuators]
        self._gear = index.gear.copy()

    def set_setpoints(self, ctrl: np.ndarray, reference: np.ndarray, velocity: np.ndarray) -> None:
        """Write the joint setpoints (rad, rad/s; (N, n, 4)) into ``ctrl`` on the motor side."""
        ctrl[:, :, self._ctrl_pos] = reference * self._gear
        ctrl[:, :, self._ctrl_pos + 1] = velocity * self._gear

    def reset(self, ids: np.ndarray) -> None:
        """Cold drives at the peak limit for envs ``ids``."""
        self.housing_rise[ids] = 0.0
        self.torque_limit[ids] = self.drive.peak_torque
        self.write_torque_limit()

    def winding_rise(self) -> np.ndarray:
        """The windings' rise above ambient now (K, (N, 4), a copy), as the simulations hold it."""
        return self.physics.act[:, self.temperature_act]

    def write_torque_limit(self) -> None:
        """Put ``torque_limit`` into the simulations' force ranges (motor side)."""
        limit = self.torque_limit / self._gear
        acts = self.index.actuators
        self.physics.forcerange[:, acts, 0] = -limit
        self.physics.forcerange[:, acts, 1] = limit

    def after_tick(
        self,
        ctrl: np.ndarray,
        act_before: np.ndarray,
        act: np.ndarray,
        q: np.ndarray,
        qd: np.ndarray,
        tau: np.ndarray,
    ) -> DriveTick:
        """Account the tick's heat and derate: ``act`` is the recorded activations (N, n, na)
        after each substep, ``act_before`` those the tick started from, ``q``, ``qd``, ``tau``
        the joints' sensors (N, n, 4). Updates the simulations' winding rise."""
        # MuJoCo integrated the winding node; the housing node and its feedback, and the heat
        # of current the driver's limit did not let through, are accounted here
        rise = act[:, :, self.temperature_act]  # (N, n, 4) K above ambient
        self.housing_rise, feedback = self.housing.step(
            self.housing_rise, rise.sum(axis=1) / self.n_substeps
        )
        audit, current, limited = self._audit(tau, qd, rise)
        if limited.any():
            # the activations each substep started from (MuJoCo's drive computed with those)
            act_start = np.concatenate([act_before[:, None], act[:, :-1]], axis=1)
            excess = self._unlimited_heat(
                ctrl, act_start, q, qd, tau, act_start[:, :, self.temperature_act]
            )
            feedback = feedback - np.where(limited, excess, 0.0)
        live = self.physics.act
        live[:, self.temperature_act] += feedback
        winding_rise = live[:, self.temperature_act]  # K, (N, 4), a copy
        winding = self.ambient + winding_rise  # deg C
        if self.full_limits:
            self.torque_limit = derated_torque_limit(winding, self.drive)
            self.write_torque_limit()
        return DriveTick(audit, current, rise, winding_rise, winding)

    def _audit(
        self, tau: np.ndarray, qd: np.ndarray, rise: np.ndarray
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
        """What the tick asked of the drives per env; the motor current; whether each drive
        reached its current limit in the tick ((N, 4))."""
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
        if self.full_limits:
            line = (r * eta * kt) * (drive.supply_voltage - kt * r * np.abs(qd)) / resistance
            along = tau * qd > 0.0
            at_voltage = along & (np.abs(tau) >= np.maximum(line, 0.0) * _AT_LIMIT)
        else:
            at_voltage = np.zeros_like(at_current)
        n = self.n_substeps
        audit = {
            "electrical_power": np.maximum(power, 0.0).sum(axis=2).sum(axis=1) / n,
            "joint_torque_sq": (tau * tau).sum(axis=1) / n,
            "torque_at_limit": (at_current | at_voltage).sum(axis=1) / n,
            "max_joint_speed": np.abs(qd).max(axis=1),
        }
        return audit, current, at_current.any(axis=1)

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
