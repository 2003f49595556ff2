"""Drives (exoped_env.sim.drives): setpoints in, housing heat, derating and audit out.

The drive (exoped_env.core.drive_data): gear 135, efficiency 0.75, k_t 0.10575 N m/A,
R 0.81675 Ohm at 25 deg C, 36 V; peak 179.82 N m, continuous 44.955 N m at the joint;
winding R1 2.99 K/W, tau_w 52.6 s; housing R2 1.89 K/W, motor time constant 281 s; derating
from peak at 100 deg C to continuous at 115 deg C to 0 at 125 deg C.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sim_cases as cases
from sim_cases import N_SUBSTEPS

from exoped_env.core.actuators import electrical_power, motor_current
from exoped_env.core.drive_data import DriveParams
from exoped_env.model.spec import build_model
from exoped_env.sim.drives import DCMotorArrays, Drives, temperature_columns
from exoped_env.sim.physics import BatchPhysics

DRIVE = DriveParams()
TICK = 0.02  # s
AMBIENT = 25.0  # deg C
PEAK = 179.82  # N m


def _drives(n: int, full_limits: bool = True, model=None):
    m = cases.model() if model is None else model
    qpos, qvel = cases.states(m, n)
    physics = BatchPhysics(m, n, N_SUBSTEPS, nthread=2)
    physics.reset(np.arange(n), qpos, qvel)
    physics.batch.forward()
    drives = Drives(
        physics, cases.index(m), DRIVE, dt=TICK, ambient=AMBIENT, full_limits=full_limits
    )
    drives.reset(np.arange(n))
    return drives, physics


def _after_tick(drives: Drives, tau=0.0, qd=0.0, rise=0.0):
    """after_tick on made-up records: joint torque ``tau`` (N m), speed ``qd`` (rad/s) and
    winding rise ``rise`` (K) held over the tick, joints at 0, setpoints 0."""
    physics = drives.physics
    n, m = physics.n_envs, physics.model
    shape = (n, N_SUBSTEPS, 4)
    act = np.zeros((n, N_SUBSTEPS, m.na))
    act[:, :, drives.temperature_act] = np.broadcast_to(rise, shape)
    return drives.after_tick(
        np.zeros((n, N_SUBSTEPS, m.nu)),
        act[:, 0],
        act,
        np.zeros(shape),
        np.broadcast_to(np.asarray(qd, dtype=float), shape).copy(),
        np.broadcast_to(np.asarray(tau, dtype=float), shape).copy(),
    )


def test_temperature_columns_are_the_last_activation_of_each_drive():
    for model in (cases.model(), build_model(pid_gains=(4000.0, 0.0, 400.0))):
        index = cases.index(model)
        acts = index.actuators
        expected = model.actuator_actadr[acts] + model.actuator_actnum[acts] - 1
        np.testing.assert_array_equal(temperature_columns(model, index), expected)
    # with an integral (ki > 0) each drive has two activations: integral, temperature
    assert temperature_columns(cases.model(), cases.index(cases.model())).tolist() == [1, 3, 5, 7]


def test_the_dcmotor_arrays_are_the_drive_seen_from_the_motor():
    m = cases.model()
    dc = DCMotorArrays.from_model(m, cases.index(m))
    np.testing.assert_allclose(dc.k, 0.10575)
    np.testing.assert_allclose(dc.resistance, 0.81675 / 0.75)  # R / eta
    np.testing.assert_allclose(dc.kp, 4000.0 / 135.0**2)  # joint-side gains / gear^2
    np.testing.assert_allclose(dc.ki, 4000.0 / 135.0**2)
    np.testing.assert_allclose(dc.kd, 400.0 / 135.0**2)
    np.testing.assert_allclose(dc.capacitance, 52.6 / 2.99 * 0.75)  # C_w eta, J/K
    np.testing.assert_allclose(dc.alpha, 0.00393)
    np.testing.assert_allclose(dc.t_ref, 25.0)
    assert dc.vmax == 36.0


def test_setpoints_are_written_on_the_motor_side_of_each_drive():
    drives, physics = _drives(2)
    ctrl = np.full((2, N_SUBSTEPS, physics.model.nu), 7.0)
    reference = np.broadcast_to([0.1, -0.2, 0.3, -0.4], (2, N_SUBSTEPS, 4))
    velocity = np.broadcast_to([-0.2, 0.0, 1.0, 2.0], (2, N_SUBSTEPS, 4))
    drives.set_setpoints(ctrl, reference, velocity)
    # ctrl per drive: (motor angle, motor speed) = 135 x (joint reference, joint rate)
    np.testing.assert_allclose(
        ctrl[0, 0], [13.5, -27.0, -27.0, 0.0, 40.5, 135.0, -54.0, 270.0], rtol=1e-15
    )
    np.testing.assert_array_equal(ctrl[1], ctrl[0])


def test_write_torque_limit_puts_each_envs_limits_into_its_force_ranges():
    drives, physics = _drives(2)
    np.testing.assert_allclose(physics.forcerange[:, :4], [[[-1.332, 1.332]] * 4] * 2)
    drives.torque_limit = np.array([[135.0, 67.5, 13.5, 0.0], [PEAK] * 4])
    drives.write_torque_limit()
    expected = [[-1.0, 1.0], [-0.5, 0.5], [-0.1, 0.1], [0.0, 0.0]]  # N m, motor side
    np.testing.assert_allclose(physics.forcerange[0, :4], expected, rtol=1e-15)
    np.testing.assert_allclose(physics.forcerange[1, :4], [[-1.332, 1.332]] * 4)
    np.testing.assert_allclose(physics.get_model(0).actuator_forcerange[:4], expected)
    drives.housing_rise[...] = 3.0  # K
    drives.reset(np.array([0]))  # cold at the peak limit; env 1 as it was
    np.testing.assert_array_equal(drives.torque_limit, PEAK)
    np.testing.assert_array_equal(drives.housing_rise, [[0.0] * 4, [3.0] * 4])
    np.testing.assert_allclose(physics.forcerange[0, :4], [[-1.332, 1.332]] * 4)


def test_the_simulation_holds_the_torque_to_the_limit_written():
    drives, physics = _drives(2)
    index = drives.index
    drives.torque_limit = np.array([[13.5] * 4, [PEAK] * 4])  # N m; env 1 at the peak
    drives.write_torque_limit()
    ctrl = physics.control_buffer()
    ctrl[...] = 0.0
    reference = physics.qpos[:, None, index.joint_qpos] + np.array([0.3, -0.3, 0.3, -0.3])
    drives.set_setpoints(
        ctrl, np.broadcast_to(reference, (2, N_SUBSTEPS, 4)), np.zeros((2, N_SUBSTEPS, 4))
    )
    record = physics.tick(ctrl)
    tau = np.abs(record.sensordata[:, :, index.torque_sensors])
    assert tau[0].max() == pytest.approx(13.5, rel=1e-9)  # at the limit, not beyond
    assert tau[1].max() > 50.0  # the same step without the lowered limit


def test_the_housing_follows_its_closed_form_over_ticks():
    # the winding's rise w held: C_h h' = (w - h) / R1 - h / R2 integrated exactly per tick,
    # h_k = g w (1 - d^k), g = R2 / (R1 + R2), d = exp(-(1/R1 + 1/R2) dt / C_h), C_h = 281 / R2;
    # the winding gets dt h_{k-1} / tau_w back at every tick
    drives, physics = _drives(2)
    w = np.array([[50.0] * 4, [20.0, 30.0, 40.0, 50.0]])  # K
    physics.act[...] = 0.0
    ticks = 3000  # 60 s
    for _ in range(ticks):
        _after_tick(drives, rise=w[:, None, :])
    g = 1.89 / (2.99 + 1.89)
    d = math.exp(-(1.0 / 2.99 + 1.0 / 1.89) * TICK / (281.0 / 1.89))
    np.testing.assert_allclose(drives.housing_rise, g * w * (1.0 - d**ticks), rtol=1e-9)
    fed_back = TICK / 52.6 * g * w * (ticks - (1.0 - d**ticks) / (1.0 - d))
    np.testing.assert_allclose(physics.act[:, drives.temperature_act], fed_back, rtol=1e-9)
    # K: g w (1 - d^k) = 19.365 x (1 - e^-0.3485)
    assert drives.housing_rise[0, 0] == pytest.approx(5.698, abs=1e-3)
    np.testing.assert_array_equal(drives.torque_limit, PEAK)  # still cool


@pytest.mark.parametrize("full_limits", [True, False])
def test_derating_lowers_the_torque_limit_as_the_winding_heats(full_limits):
    drives, physics = _drives(1, full_limits=full_limits)
    winding = [25.0, 100.0, 107.5, 115.0, 120.0, 125.0, 130.0]  # deg C
    limits = [PEAK, PEAK, (PEAK + 44.955) / 2, 44.955, 44.955 / 2, 0.0, 0.0]  # N m
    for temperature, limit in zip(winding, limits, strict=True):
        physics.act[:, drives.temperature_act] = temperature - AMBIENT
        result = _after_tick(drives)  # no housing heat: the winding stays where it is
        np.testing.assert_allclose(result.winding, temperature, rtol=1e-15)
        expected = limit if full_limits else PEAK
        np.testing.assert_allclose(drives.torque_limit, expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(
            physics.forcerange[0, :4, 1], expected / 135.0, rtol=1e-12, atol=1e-12
        )
        np.testing.assert_allclose(physics.forcerange[0, :4, 0], -expected / 135.0, atol=1e-12)


def test_the_audit_in_hand_checkable_numbers():
    drives, _ = _drives(1)
    # 10 N m held at rest: I = 10 / (135 x 0.75 x 0.10575) = 0.93399 A per drive
    result = _after_tick(drives, tau=10.0)
    current = 10.0 / (135.0 * 0.75 * 0.10575)
    np.testing.assert_allclose(result.current, current, rtol=1e-12)
    np.testing.assert_allclose(result.audit["electrical_power"], [4 * 0.81675 * current**2])
    np.testing.assert_allclose(result.audit["joint_torque_sq"], [[100.0] * 4])
    np.testing.assert_array_equal(result.audit["torque_at_limit"], [[0.0] * 4])
    np.testing.assert_array_equal(result.audit["max_joint_speed"], [[0.0] * 4])
    # driving at 2 rad/s: the same current and power as the core's formulas
    result = _after_tick(drives, tau=[50.0, -50.0, 50.0, 0.0], qd=[2.0, -2.0, 2.0, 0.0])
    np.testing.assert_allclose(result.current[0, 0], motor_current([50, -50, 50, 0], [2, -2, 2, 0]))
    power = electrical_power(np.array([50.0, -50.0, 50.0, 0.0]), np.array([2.0, -2.0, 2.0, 0.0]))
    np.testing.assert_allclose(result.audit["electrical_power"], [power.sum()], rtol=1e-12)
    np.testing.assert_array_equal(result.audit["max_joint_speed"], [[2.0, 2.0, 2.0, 0.0]])
    # at 2 rad/s the speed-torque line allows (135 x 0.75 k_t)(36 - 135 k_t x 2) / R = 97.6 N m
    # along the motion; against it (braking) only the peak limit
    line = 135 * 0.75 * 0.10575 * (36.0 - 0.10575 * 135 * 2.0) / 0.81675
    assert line == pytest.approx(97.63, abs=0.01)
    result = _after_tick(drives, tau=[98.0, 97.0, -98.0, PEAK], qd=[2.0, 2.0, 2.0, 0.0])
    np.testing.assert_array_equal(result.audit["torque_at_limit"], [[1.0, 0.0, 0.0, 1.0]])
    # beyond the no-load speed (2.52 rad/s) the line allows nothing along the motion; no
    # torque, or braking, is not at the line
    result = _after_tick(drives, tau=[0.0, -50.0, 50.0, 0.0], qd=[3.0, 3.0, 3.0, 0.0])
    np.testing.assert_array_equal(result.audit["torque_at_limit"], [[0.0, 0.0, 1.0, 0.0]])


def test_heat_beyond_the_current_limit_is_taken_back_only_where_a_drive_hit_it():
    # a drive at its current limit: MuJoCo's winding heated with the current its voltage
    # drove; the driver let only the limited current through, so after_tick cools the winding
    # by the difference; a drive below the limit keeps MuJoCo's heat
    drives, physics = _drives(1)
    m, n = physics.model, N_SUBSTEPS
    physics.act[...] = 0.0
    ctrl = np.zeros((1, n, m.nu))
    ctrl[:, :, m.actuator_ctrladr[drives.index.actuators]] = 0.1 * 135.0  # 0.1 rad ahead
    tau = np.broadcast_to([PEAK, 10.0, PEAK, 10.0], (1, n, 4)).copy()
    act = np.zeros((1, n, m.na))
    result = drives.after_tick(ctrl, act[:, 0], act, np.zeros((1, n, 4)), np.zeros((1, n, 4)), tau)
    cooled = physics.act[0, drives.temperature_act]
    assert cooled[0] < 0.0 and cooled[2] < 0.0 and cooled[0] == cooled[2]
    np.testing.assert_array_equal(cooled[[1, 3]], 0.0)
    # the PID's voltage at rest: (R / k) kp_m 13.5 rad = 30.5 V (below 36 V) drives 28.0 A;
    # the limit lets 179.82 / (135 k) = 12.6 A through: R (28.0^2 - 12.6^2) dt / C per step
    dc = DCMotorArrays.from_model(m, drives.index)
    voltage = min(dc.kp[0] * 13.5 * dc.resistance[0] / dc.k[0], 36.0)
    driven, limited = voltage / dc.resistance[0], PEAK / (135.0 * dc.k[0])
    excess = dc.resistance[0] * (driven**2 - limited**2) * n * 0.001 / dc.capacitance[0]
    assert cooled[0] == pytest.approx(-excess, rel=1e-12)
    assert result.winding[0, 0] == pytest.approx(AMBIENT - excess, rel=1e-12)
