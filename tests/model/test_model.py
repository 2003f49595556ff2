"""Tests of exoped_env.model.spec: anthropometry, geometry, signs, contacts and standing physics."""

from __future__ import annotations

import itertools
import math
import types

import mujoco
import numpy as np
import pytest

from exoped_env.core.body import PilotParams, leg_lengths
from exoped_env.core.drive_data import JOINT_NAMES, DriveParams
from exoped_env.model.exo import ExoParams, JointLimits
from exoped_env.model.index import ModelIndex, standing_qpos
from exoped_env.model.spec import build_model, build_spec


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model(n_obstacles=2)


@pytest.fixture(scope="module")
def index(model) -> ModelIndex:
    return ModelIndex.from_model(model)


def _kinematics(model, qpos) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    return data


# --- anthropometry and masses --------------------------------------------------------------


def test_segments_are_winters_fractions():
    # products and sums of the table's fractions: round-off, far inside pytest.approx's 1e-6
    pilot = PilotParams(height=1.80, mass=80.0)
    assert pilot.thigh_length == pytest.approx(0.245 * 1.80)
    assert pilot.shank_length == pytest.approx(0.246 * 1.80)
    assert pilot.foot_length == pytest.approx(0.152 * 1.80)
    assert pilot.ankle_height == pytest.approx(0.039 * 1.80)
    assert pilot.thigh_mass == pytest.approx(0.100 * 80)
    assert pilot.shank_mass == pytest.approx(0.0465 * 80)
    assert pilot.foot_mass == pytest.approx(0.0145 * 80)
    assert pilot.hat_mass == pytest.approx(0.678 * 80)
    # the segments add up to the whole body, and the standing hip is at 0.530 H (Fig. 4.1)
    legs = pilot.thigh_mass + pilot.shank_mass + pilot.foot_mass
    assert pilot.hat_mass + 2 * legs == pytest.approx(80.0)
    assert sum(leg_lengths(pilot)) == pytest.approx(0.530 * 1.80)


def test_total_mass_is_pilot_plus_exo():
    pilot, exo = PilotParams(height=1.6, mass=60.0), ExoParams(pelvis_mass=10.0)
    model = build_model(pilot=pilot, exo=exo, n_obstacles=1)
    assert model.body_mass.sum() == pytest.approx(60.0 + exo.total_mass)
    assert ExoParams().total_mass == pytest.approx(20.0)


def test_leg_lengths_in_the_compiled_model(model, index):
    lengths = leg_lengths(PilotParams())
    data = _kinematics(model, standing_qpos(model))  # MuJoCo's positions: round-off of ~1 m
    for leg in range(2):
        hip, knee, ankle, heel = (
            data.site_xpos[s[leg]]
            for s in (index.hip_sites, index.knee_sites, index.ankle_sites, index.heel_sites)
        )
        assert np.linalg.norm(knee - hip) == pytest.approx(lengths.thigh)
        assert np.linalg.norm(ankle - knee) == pytest.approx(lengths.shank)
        assert ankle[2] - heel[2] == pytest.approx(lengths.ankle_height)
    assert (index.thigh_length, index.shank_length, index.ankle_height) == pytest.approx(lengths)


# --- signs and forward kinematics ----------------------------------------------------------


def _ankle_from_hip(model, index, leg: int, hip: float, knee: float) -> np.ndarray:
    qpos = standing_qpos(model)
    qpos[index.joint_qpos[2 * leg]] = hip
    qpos[index.joint_qpos[2 * leg + 1]] = knee
    data = _kinematics(model, qpos)
    rel = data.site_xpos[index.ankle_sites[leg]] - data.site_xpos[index.hip_sites[leg]]
    return rel[[0, 2]]  # (x, z)


def test_positive_hip_moves_the_foot_forward(model, index):
    x, z = _ankle_from_hip(model, index, leg=0, hip=0.3, knee=0.0)
    assert x > 0.1 and z < 0.0


def test_negative_knee_bends_backwards(model, index):
    qpos = standing_qpos(model)
    qpos[index.joint_qpos[1]] = -0.5  # right knee
    data = _kinematics(model, qpos)
    knee = data.site_xpos[index.knee_sites[0]]
    ankle = data.site_xpos[index.ankle_sites[0]]
    assert ankle[0] < knee[0] - 0.1  # shank points down and back


def test_forward_kinematics_matches_eq_1(model, index):
    l_t, l_s, _ = leg_lengths(PilotParams())
    rng = np.random.default_rng(1)
    for _ in range(20):
        for leg in range(2):
            hip = rng.uniform(*JointLimits().hip)
            knee = rng.uniform(*JointLimits().knee)
            x = l_t * math.sin(hip) + l_s * math.sin(hip + knee)  # eq. (1)
            y = -l_t * math.cos(hip) - l_s * math.cos(hip + knee)
            # MuJoCo's quaternion chain against eq. (1): round-off of ~1 m positions
            np.testing.assert_allclose(
                _ankle_from_hip(model, index, leg, hip, knee), [x, y], atol=1e-12
            )


# --- drives and joint ranges ---------------------------------------------------------------


def test_drives_are_dcmotors_with_the_rotor_as_armature_and_the_peak_current_limit(model, index):
    # compiled copies and products of the drive's numbers: round-off, inside rtol=1e-7
    drive = DriveParams()
    a = index.actuators
    assert (model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_DCMOTOR).all()
    np.testing.assert_allclose(model.actuator_gear[a, 0], 135.0)
    np.testing.assert_allclose(model.actuator_armature[a] * 135.0**2, drive.reflected_inertia)
    np.testing.assert_allclose(model.dof_armature[index.joint_qvel], 0.0)  # not twice
    assert drive.reflected_inertia == pytest.approx(5.58, abs=0.01)  # to its printed digits
    np.testing.assert_allclose(index.torque_limit, drive.peak_torque)
    np.testing.assert_array_equal(model.actuator_ctrlnum[a], 2)  # position, velocity setpoints
    n = model.actuator_gear.shape[0]
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(n)]
    assert names == [*JOINT_NAMES, "arm_brake", "arm_steady"] or names == list(JOINT_NAMES)


def test_joint_ranges_are_the_documented_radians(model, index):
    hip = [math.radians(-30), math.radians(100)]
    knee = [math.radians(-110), 0.0]
    np.testing.assert_allclose(index.joint_range, [hip, knee, hip, knee])
    for name in ("ankle_r", "ankle_l"):
        np.testing.assert_allclose(model.joint(name).range, np.radians([-30, 30]))
    for name in (*JOINT_NAMES, "ankle_r", "ankle_l"):
        assert model.joint(name).limited[0] == 1


def test_passive_ankles_and_torso_support():
    model = build_model(ankle_stiffness=500.0, ankle_damping=7.0, support_stiffness=1234.0)
    for name in ("ankle_r", "ankle_l"):
        assert model.joint(name).stiffness[0] == 500.0
        assert model.dof_damping[model.joint(name).dofadr[0]] == 7.0
    assert model.joint("root_pitch").stiffness[0] == 1234.0
    free = build_model(torso_support=False)
    assert free.joint("root_pitch").stiffness[0] == 0.0
    assert free.dof_damping[free.joint("root_pitch").dofadr[0]] == 0.0


def test_physics_settings():
    model = build_model(physics_dt=0.002)
    assert model.opt.timestep == 0.002
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"physics_dt": -0.001}, "physics_dt"),
        ({"ankle_stiffness": -1.0}, "ankle_stiffness"),
        ({"n_obstacles": -1}, "n_obstacles"),
        ({"obstacle_max_height": 0.0}, "obstacle_max_height"),
        ({"friction": float("nan")}, "friction"),
    ],
)
def test_build_model_validation_names_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        build_model(**kwargs)


def test_params_validation_names_the_parameter():
    with pytest.raises(ValueError, match="height"):
        PilotParams(height=0.0)
    with pytest.raises(ValueError, match="thigh_com_fraction"):
        ExoParams(thigh_com_fraction=1.5)
    for sole in (0.2, 1.0):  # the sole must end ahead of the ankle and short of the toe tip
        with pytest.raises(ValueError, match="sole_fraction"):
            ExoParams(sole_fraction=sole)
    with pytest.raises(ValueError, match="knee"):
        JointLimits(knee=(0.0, -1.0))


# --- standing state and contacts -----------------------------------------------------------


def test_standing_qpos_feet_together_on_the_floor(model, index):
    qpos = standing_qpos(model)
    np.testing.assert_array_equal(qpos[index.joint_qpos], 0.0)
    data = _kinematics(model, qpos)
    ankles = data.site_xpos[index.ankle_sites]  # here and below: round-off of ~1 m positions
    np.testing.assert_allclose(ankles[:, 0], 0.0, atol=1e-12)  # right ankle at x = 0, feet level
    np.testing.assert_allclose(ankles[:, 2], index.ankle_height)
    soles = data.site_xpos[np.concatenate([index.heel_sites, index.toe_sites])]
    np.testing.assert_allclose(soles[:, 2], 0.0, atol=1e-12)
    assert qpos[index.root_qpos[1]] == pytest.approx(sum(leg_lengths()))


def _collidable_pairs(model) -> set[frozenset[str]]:
    pairs = set()
    for g1, g2 in itertools.combinations(range(model.ngeom), 2):
        if (model.geom_contype[g1] & model.geom_conaffinity[g2]) or (
            model.geom_contype[g2] & model.geom_conaffinity[g1]
        ):
            n1 = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g1)
            n2 = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g2)
            pairs.add(frozenset((n1, n2)))
    return pairs


def test_only_sole_floor_and_leg_obstacle_pairs_can_collide(model):
    expected = {frozenset(("floor", f"foot_{s}")) for s in "rl"}
    parts = [f"{part}_{s}" for part in ("foot", "toes", "shank") for s in "rl"]
    for i, part in itertools.product(range(2), parts):
        expected.add(frozenset((f"obstacle_{i}", part)))
    assert _collidable_pairs(model) == expected


def test_sole_runs_from_heel_to_ball_and_the_toes_lie_beyond(model, index):
    pilot, exo = PilotParams(), ExoParams()
    length = pilot.foot_length
    data = _kinematics(model, standing_qpos(model))
    for leg in range(2):
        ankle_x = data.site_xpos[index.ankle_sites[leg], 0]
        heel, ball, toe = (
            data.site_xpos[s[leg], 0] - ankle_x
            for s in (index.heel_sites, index.ball_sites, index.toe_sites)
        )
        # hand-checkable: 0.25 of 0.266 m behind, 0.475 of it (0.126 m) and 0.75 of it ahead;
        # MuJoCo's positions round off at ~1e-16 m
        assert heel == pytest.approx(-0.25 * 0.152 * 1.75)
        assert ball == pytest.approx(0.475 * 0.152 * 1.75)
        assert toe == pytest.approx((1.0 - exo.heel_fraction) * length)
        for geom, (front, back) in (
            (index.foot_geoms[leg], (ball, heel)),
            (index.toe_geoms[leg], (toe, ball)),
        ):
            centre = data.geom_xpos[geom, 0] - ankle_x
            half = model.geom_size[geom, 0]
            assert (centre + half, centre - half) == pytest.approx((front, back))
            bottom = data.geom_xpos[geom, 2] - model.geom_size[geom, 2]
            assert bottom == pytest.approx(0.0, abs=1e-12)  # both on the sole plane
    # the foot's mass and inertia are those of the whole foot, toes included
    foot = model.body("foot_r")
    assert foot.mass[0] == pytest.approx(pilot.foot_mass + exo.foot_mass)
    assert foot.ipos[0] == pytest.approx((0.5 - exo.heel_fraction) * length)


def test_toes_tilted_into_the_floor_carry_no_load(index):
    """A foot hanging toe-down below the floor plane (as in early swing) touches nothing."""
    model = build_model()
    data = mujoco.MjData(model)
    data.qpos[:] = standing_qpos(model)
    # raise the body 6 cm and pitch the right foot 25 deg toe-down: the toe tip, 0.20 m ahead of
    # the ankle, dips 1.8 cm below the floor while the ball, 0.126 m ahead, is 1.3 cm above it
    data.qpos[index.root_qpos[1]] += 0.06
    data.qpos[index.ankle_qpos[0]] = math.radians(-25.0)
    mujoco.mj_forward(model, data)
    # the figures above, to their mm
    assert data.site_xpos[index.toe_sites[0], 2] == pytest.approx(-0.018, abs=0.001)
    assert data.site_xpos[index.ball_sites[0], 2] == pytest.approx(0.013, abs=0.001)
    touching = {int(g) for c in data.contact[: data.ncon] for g in (c.geom1, c.geom2)}
    assert int(index.foot_geoms[0]) not in touching
    assert int(index.toe_geoms[0]) not in touching


def test_obstacle_protrudes_its_height_and_stops_the_foot(model, index):
    height = 0.05
    data = mujoco.MjData(model)
    data.qpos[:] = standing_qpos(model)
    # obstacle 0 (0.05-0.15 m) overlapping the right sole's front and toes, obstacle 1 in the
    # open, obstacles parked by default
    np.testing.assert_allclose(data.mocap_pos[index.obstacle_mocap[0]], index.obstacle_park_pos)
    data.mocap_pos[index.obstacle_mocap[0]] = index.obstacle_pos(x=0.10, height=height)
    data.mocap_pos[index.obstacle_mocap[1]] = index.obstacle_pos(x=1.0, height=height)
    mujoco.mj_forward(model, data)
    for i in range(2):
        geom = index.obstacle_geoms[i]
        top = data.geom_xpos[geom, 2] + model.geom_size[geom, 2]
        bottom = data.geom_xpos[geom, 2] - model.geom_size[geom, 2]
        assert top == pytest.approx(height)
        assert bottom < 0.0  # buried below the floor ...
    pairs = {frozenset((int(c.geom1), int(c.geom2))) for c in data.contact[: data.ncon]}
    # ... without touching it, while the right foot that overlaps it does
    assert frozenset((index.floor_geom, int(index.obstacle_geoms[1]))) not in pairs
    assert frozenset((int(index.foot_geoms[0]), int(index.obstacle_geoms[0]))) in pairs
    assert frozenset((int(index.toe_geoms[0]), int(index.obstacle_geoms[0]))) in pairs
    with pytest.raises(ValueError, match="obstacle height"):
        index.obstacle_pos(x=0.0, height=1.0)


# --- physics: standing and swing tracking --------------------------------------------------


def _set_setpoints(model, index, data, ref, ref_vel) -> None:
    """The dcmotors' (position, velocity) setpoints: gear x the joint reference and its rate."""
    adr = model.actuator_ctrladr[index.actuators]
    gear = model.actuator_gear[index.actuators, 0]
    data.ctrl[adr] = gear * ref
    data.ctrl[adr + 1] = gear * ref_vel


def _joint_torque(model, index, data) -> np.ndarray:
    return data.actuator_force[index.actuators] * model.actuator_gear[index.actuators, 0]


def _hold_standing(model, seconds: float) -> dict[str, float]:
    """Hold the standing pose with the drives' PID (zero references) from standing_qpos."""
    index = ModelIndex.from_model(model)
    data = mujoco.MjData(model)
    data.qpos[:] = standing_qpos(model)
    zero = np.zeros(4)
    _set_setpoints(model, index, data, zero, zero)
    hip_z0 = data.qpos[index.root_qpos[1]]
    soles = np.concatenate([index.heel_sites, index.toe_sites])
    worst = {"hip_drop": 0.0, "sole_lift": 0.0, "torque": 0.0, "pitch": 0.0, "no_contact": 0}
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
        worst["hip_drop"] = max(worst["hip_drop"], abs(hip_z0 - data.qpos[index.root_qpos[1]]))
        worst["sole_lift"] = max(worst["sole_lift"], data.site_xpos[soles, 2].max())
        worst["torque"] = max(worst["torque"], np.abs(_joint_torque(model, index, data)).max())
        worst["pitch"] = max(worst["pitch"], abs(data.qpos[index.root_qpos[2]]))
        touching = {int(c.geom1) for c in data.contact[: data.ncon]} | {
            int(c.geom2) for c in data.contact[: data.ncon]
        }
        worst["no_contact"] += not set(index.foot_geoms.tolist()) <= touching
    worst["finite"] = bool(np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all())
    worst["drift_x"] = abs(data.qpos[index.root_qpos[0]])
    worst["limit"] = float(index.torque_limit.min())
    return worst


@pytest.mark.parametrize("torso_support", [True, False])
def test_stands_for_3_s(torso_support):
    worst = _hold_standing(build_model(torso_support=torso_support), seconds=3.0)
    print(f"\nstanding, support={torso_support}: {worst}")
    assert worst["finite"]
    assert worst["hip_drop"] < 0.02  # m
    assert worst["drift_x"] < 0.02  # m
    assert worst["pitch"] < math.radians(2.0)
    assert worst["sole_lift"] < 0.003  # m: heels and toes stay down
    assert worst["no_contact"] <= 1  # only the first step, before contact is detected
    assert worst["torque"] <= worst["limit"] + 1e-9  # clamped: force * gear rounds by ~1e-14


def _hung_model() -> mujoco.MjModel:
    """The torso welded to the world 0.3 m up (no root joints): the legs swing freely."""
    spec = build_spec()
    for name in ("root_x", "root_z", "root_pitch"):
        spec.delete(spec.joint(name))
    torso = spec.body("torso")
    torso.pos = np.asarray(torso.pos) + np.array([0.0, 0.0, 0.3])
    return spec.compile()


def test_swing_leg_tracks_a_sinusoid():
    model = _hung_model()
    qadr = np.array([model.joint(n).qposadr[0] for n in JOINT_NAMES])
    data = mujoco.MjData(model)
    actuators = np.array([model.actuator(n).id for n in JOINT_NAMES])
    index = types.SimpleNamespace(actuators=actuators)
    omega = 2 * math.pi * 0.5  # rad/s: one 2 s swing cycle
    amplitude = np.array([0.4, -0.5, 0.0, 0.0])  # rad: hip 0..46 deg, knee 0..-57 deg
    errors, peak_torque = [], 0.0
    for k in range(round(4.0 / model.opt.timestep)):
        t = k * model.opt.timestep
        ref = amplitude * (1 - math.cos(omega * t))
        ref_vel = amplitude * omega * math.sin(omega * t)
        _set_setpoints(model, index, data, ref, ref_vel)
        mujoco.mj_step(model, data)
        if t >= 1.0:
            errors.append(ref - data.qpos[qadr])
        peak_torque = max(peak_torque, np.abs(_joint_torque(model, index, data)).max())
    rms = np.degrees(np.sqrt(np.mean(np.square(errors), axis=0)))
    print(f"\nswing tracking RMS error (deg) {np.round(rms, 3)}, peak torque {peak_torque:.1f} N m")
    assert rms[0] < 1.0 and rms[1] < 1.0
    assert np.all(rms[2:] < 0.1)  # the left leg holds still
    assert peak_torque < DriveParams().peak_torque  # never at the current limit


def test_dcmotor_runs_the_joint_pid_inside_mj_step_up_to_the_current_limit():
    # At the ambient (= the reference temperature) and with the integral at 0, the drive's
    # torque is the joint-space PD law kp (ref - q) + kd (ref_vel - qd), clipped at the peak
    # torque, as long as the voltage clamp does not bind.
    drive = DriveParams()
    model = build_model(pid_gains=(4000.0, 4000.0, 400.0))
    index = ModelIndex.from_model(model)
    data = mujoco.MjData(model)
    data.qpos[:] = standing_qpos(model)
    data.qpos[index.joint_qpos] = [0.1, -0.2, 0.05, -0.1]
    data.qvel[index.joint_qvel] = [0.1, -0.1, 0.05, 0.0]
    ref, ref_vel = np.array([0.11, -0.21, 0.5, -0.1]), np.array([0.1, 0.0, 0.0, 0.0])
    _set_setpoints(model, index, data, ref, ref_vel)
    mujoco.mj_forward(model, data)
    q, qd = data.qpos[index.joint_qpos], data.qvel[index.joint_qvel]
    law = 4000.0 * (ref - q) + 400.0 * (ref_vel - qd)
    expected = np.clip(law, -drive.peak_torque, drive.peak_torque)
    # MuJoCo's motor-side PD (gains / gear^2, setpoints x gear): round-off of ~100 N m
    np.testing.assert_allclose(_joint_torque(model, index, data), expected, rtol=1e-9, atol=1e-9)
    assert abs(law[2]) > drive.peak_torque  # the case includes the current limit
    with pytest.raises(ValueError, match="kp"):
        build_model(pid_gains=(-1.0, 0.0, 400.0))
