"""Tests of exoped_env.core.actuators: drive numbers, current and power, heating and derating."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from exoped_env.core.actuators import (
    HousingNode,
    copper_loss,
    derated_torque_limit,
    electrical_power,
    motor_current,
    thermal_step_response,
    torque_limits,
)
from exoped_env.core.drive_data import DriveParams, MotorParams

DRIVE = DriveParams()
KT = DRIVE.motor.torque_constant
R = DRIVE.motor.terminal_resistance


# --- drive parameters: hand-checkable numbers ---------------------------------------------
# The module's formulas in another order: equal to round-off (~1e-16 relative), far inside
# pytest.approx's rel=1e-6 and assert_allclose's rtol=1e-7 here and below.


def test_reflected_inertia_is_rotor_inertia_times_ratio_squared():
    # 3060 g cm^2 = 3.06e-4 kg m^2; x 135^2 = 18225 -> 5.577 kg m^2
    assert DRIVE.reflected_inertia == pytest.approx(3.06e-4 * 135**2)
    assert DRIVE.reflected_inertia == pytest.approx(5.58, abs=0.01)  # to its printed digits


def test_joint_torque_limits():
    # 0.444 N m x 135 x 0.75 = 44.955 N m continuous, x 4 = 179.82 N m peak
    assert DRIVE.continuous_torque == pytest.approx(44.955)
    assert DRIVE.peak_torque == pytest.approx(179.82)


def test_max_joint_speed_is_no_load_speed_through_the_gear():
    assert DRIVE.max_joint_speed == pytest.approx(3190 * 2 * math.pi / 60 / 135)  # 2.47 rad/s


def test_36v_winding_keeps_the_motor_constant_of_the_24v_winding():
    motor = MotorParams()
    assert motor.motor_constant == pytest.approx(0.0705 / math.sqrt(0.363))
    # stall torque at the nominal voltage, k_t U / R, is the 24 V winding's 0.0705 * 24 / 0.363
    assert motor.torque_constant * 36 / motor.terminal_resistance == pytest.approx(
        0.0705 * 24 / 0.363
    )


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"gear_efficiency": 1.5}, "gear_efficiency"),
        ({"gear_ratio": -135.0}, "gear_ratio"),
        ({"peak_current_ratio": 0.5}, "peak_current_ratio"),
    ],
)
def test_drive_params_validation_names_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        DriveParams(**kwargs)


def test_motor_params_validation_names_the_parameter():
    with pytest.raises(ValueError, match="rotor_inertia"):
        MotorParams(rotor_inertia=0.0)


# --- current and power ---------------------------------------------------------------------


def test_current_at_rest_and_driving_uses_efficiency_against_the_motor():
    tau = 10.0
    expected = tau / (135 * 0.75 * KT)
    assert motor_current(tau) == pytest.approx(expected)
    assert motor_current(tau, 1.0) == pytest.approx(expected)
    assert motor_current(-tau, -1.0) == pytest.approx(-expected)


def test_current_when_back_driven_uses_efficiency_for_the_motor():
    assert motor_current(10.0, -1.0) == pytest.approx(10.0 * 0.75 / (135 * KT))


def test_power_is_copper_loss_plus_mechanical_over_efficiency():
    tau, vel = 20.0, 1.0
    current = tau / (135 * 0.75 * KT)
    assert electrical_power(tau, vel) == pytest.approx(R * current**2 + tau * vel / 0.75)
    assert copper_loss(tau, vel) == pytest.approx(R * current**2)
    # holding still costs copper loss only
    assert electrical_power(tau, 0.0) == pytest.approx(R * current**2)


def test_power_regenerates_when_back_driven():
    tau, vel = 20.0, -1.0
    current = tau * 0.75 / (135 * KT)
    expected = R * current**2 + tau * vel * 0.75
    assert electrical_power(tau, vel) == pytest.approx(expected)
    assert expected < 0.0


def test_power_is_vectorised_per_joint():
    rng = np.random.default_rng(0)
    tau = rng.uniform(-150, 150, size=(50, 4))
    vel = rng.uniform(-2, 2, size=(50, 4))
    power = electrical_power(tau, vel)
    assert power.shape == (50, 4)
    scalar = [electrical_power(t, v) for t, v in zip(tau.ravel(), vel.ravel(), strict=True)]
    np.testing.assert_array_equal(power.ravel(), scalar)  # elementwise: the same bits
    assert np.all(copper_loss(tau, vel) >= 0.0)


def test_speed_torque_line_from_the_winding():
    # stall: 135 x 0.75 x k_t x 36 V / R; slope 135^2 x 0.75 x k_t^2 / R
    assert DRIVE.stall_torque == pytest.approx(135 * 0.75 * KT * 36 / R)
    assert DRIVE.torque_speed_slope == pytest.approx(135**2 * 0.75 * KT**2 / R)
    # the line reaches zero at the ideal no-load joint speed U / (k_t ratio), ~ the catalogue's
    ideal_no_load = 36 / (KT * 135)
    assert DRIVE.stall_torque / DRIVE.torque_speed_slope == pytest.approx(ideal_no_load)
    # the catalogue's no-load speed is measured, with friction: 2 % below the ideal
    assert ideal_no_load == pytest.approx(DRIVE.max_joint_speed, rel=0.03)


def test_torque_limits_along_and_against_the_motion():
    peak = DRIVE.peak_torque
    vel = np.array([0.0, 1.0, 2.0, 3.0, -2.0])
    lower, upper = torque_limits(vel)
    at_2 = DRIVE.stall_torque - 2.0 * DRIVE.torque_speed_slope
    assert 0.0 < at_2 < peak
    np.testing.assert_allclose(upper, [peak, peak, at_2, 0.0, peak])
    np.testing.assert_allclose(lower, [-peak, -peak, -peak, -peak, -at_2])


# --- MuJoCo's dcmotor settings -------------------------------------------------------------


def test_dcmotor_settings_are_the_drive_seen_from_the_motor():
    st = DRIVE.dcmotor(kp=4000.0, ki=2000.0, kd=400.0)
    assert st.gear == 135.0
    assert st.resistance == pytest.approx(R / 0.75)  # gear efficiency folded into R
    assert st.controller[:3] == pytest.approx((4000 / 135**2, 2000 / 135**2, 400 / 135**2))
    assert st.controller[4] == pytest.approx(135 * DRIVE.peak_torque / 2000.0)  # Imax
    assert st.controller[5] == 36.0  # Vmax: the supply
    assert st.torque_limit * st.gear == pytest.approx(DRIVE.peak_torque)
    # the stall torque and the speed-torque slope of the folded model are the drive's
    assert st.gear * KT * 36.0 / st.resistance == pytest.approx(DRIVE.stall_torque)
    assert st.gear**2 * KT**2 / st.resistance == pytest.approx(DRIVE.torque_speed_slope)
    assert DRIVE.dcmotor(voltage_limited=False).controller[5] == 0.0


@pytest.mark.parametrize(
    ("kwargs", "name"), [({"kp": -1.0}, "kp"), ({"ambient": 300.0}, "ambient")]
)
def test_dcmotor_settings_check_their_inputs(kwargs, name):
    with pytest.raises(ValueError, match=name):
        DRIVE.dcmotor(**kwargs)


def test_derating_is_peak_then_continuous_then_zero():
    limit = derated_torque_limit([25.0, 100.0, 107.5, 115.0, 120.0, 125.0, 140.0], DRIVE)
    expected = [179.82, 179.82, (179.82 + 44.955) / 2, 44.955, 44.955 / 2, 0.0, 0.0]
    np.testing.assert_allclose(limit, expected)


def test_housing_node_settles_on_the_resistor_divider():
    node = HousingNode(DRIVE, dt=1.0)
    h = np.zeros(4)
    for _ in range(20000):
        h, _ = node.step(h, np.full(4, 48.8))
    # h = w R2 / (R1 + R2) at equilibrium: 20000 s is 116 housing time constants (172 s);
    # the fixed point rounds to ~eps / (1 - decay) ~ 4e-14 relative
    np.testing.assert_allclose(h, 48.8 * 1.89 / (2.99 + 1.89), rtol=1e-9)


def _locked_motor(drive: DriveParams) -> mujoco.MjModel:
    """One drive on a very heavy hinge, commanded by torque feedforward (input "ff")."""
    st = drive.dcmotor(kp=0.0, ki=0.0, kd=0.0)
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="load")
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0], mass=1.0)
    body.add_joint(name="j", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0], armature=1e9)
    spec.option.timestep = 0.001
    act = spec.add_actuator(name="m", target="j", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_dcmotor(
        motorconst=[st.motorconst, 0.0],
        resistance=st.resistance,
        saturation=[st.torque_limit, 0.0, 0.0],
        controller=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        thermal=list(st.thermal),
        ctrlspec=4,  # ff
    )
    act.gear[0] = st.gear
    return spec.compile()


def test_winding_follows_the_closed_form_step_response_and_cools_back():
    # A constant current through a winding of constant resistance (tempcoef 0) is a constant
    # copper loss; MuJoCo integrates the winding node, HousingNode the housing once per
    # 20 ms tick. MuJoCo integrates act with Euler steps of 1 ms (relative error ~ dt / 2
    # tau_w = 1e-5) and the housing coupling is split per tick (error ~ tick / tau_w of the
    # housing's share, < 1e-3 of the rise): 0.5 % of the rise is a safe tolerance.
    drive = DriveParams(motor=MotorParams(resistance_tempcoef=0.0))
    model = _locked_motor(drive)
    data = mujoco.MjData(model)
    st = drive.dcmotor()
    torque = 0.5  # N m at the motor, below its limit
    data.ctrl[0] = torque
    node = HousingNode(drive, 0.02)
    housing = np.zeros(1)
    times, rises = [], []
    for tick in range(1, 3001):  # 60 s
        w = []
        for _ in range(20):
            mujoco.mj_step(model, data)
            w.append(data.act[0])
        housing, feedback = node.step(housing, np.array([np.mean(w)]))
        data.act[0] += feedback[0]
        times.append(tick * 0.02)
        rises.append(data.act[0])
    current = torque / st.motorconst  # model-side current; the real loss is R' i'^2 / eta
    loss = st.resistance * current**2 / drive.gear_efficiency
    expected, _ = thermal_step_response(loss, np.array(times), drive)
    np.testing.assert_allclose(rises, expected, atol=0.005 * expected[-1])
    assert expected[-1] > 20.0  # a real rise, not a trivial agreement
    data.ctrl[0] = 0.0
    for _ in range(20 * 500):  # 10 s without current: cools towards the ambient
        mujoco.mj_step(model, data)
    assert 0.0 < data.act[0] < 0.9 * rises[-1]
