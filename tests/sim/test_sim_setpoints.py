"""Setpoints (exoped_env.sim.setpoints): actions -> gait parameters -> clamped joint references.

The default action map: Ls in [0, 0.9] m (times the pilot's scale), Hs in [0.02, 0.2] m, ts in
[0.7, 4] s; the zero action is the middle of each range, (0.45 m, 0.11 m, 2.35 s).
"""

from __future__ import annotations

import numpy as np
import pytest
import sim_cases as cases
from sim_cases import N_SUBSTEPS

from exoped_env.core.actions import ActionMap
from exoped_env.core.gait_batch import BatchGaitGenerator
from exoped_env.sim.setpoints import Setpoints
from exoped_env.sim.strides import stride_starts

DT = 0.001  # s, physics step
TICK = N_SUBSTEPS * DT  # s


def _parts(n: int, scale=None, joint_range=None, per_stride: bool = False):
    index = cases.index(cases.model())
    scale = np.ones(n) if scale is None else np.asarray(scale, dtype=float)
    gait = BatchGaitGenerator(index.thigh_length, index.shank_length, n)
    joint_range = index.joint_range if joint_range is None else joint_range
    setpoints = Setpoints(ActionMap(), joint_range, DT, N_SUBSTEPS, scale, per_stride=per_stride)
    setpoints.reset(np.arange(n), gait, scale)
    return setpoints, gait, scale


def test_the_zero_action_is_the_middle_of_the_ranges_with_the_step_scaled_per_pilot():
    setpoints, _, _ = _parts(2, scale=[1.0, 1.2])
    np.testing.assert_allclose(setpoints.params, [[0.45, 0.11, 2.35], [0.54, 0.11, 2.35]])
    np.testing.assert_allclose(setpoints.gait_action(np.array([1.0, 1.2])), 0.0, atol=1e-15)


def test_joints_clip_to_the_model_limits():
    setpoints, _, _ = _parts(1)
    # hips [-30, 100] deg, knees [-110, 0] deg (rad)
    clipped = setpoints.clip_joints(np.array([[2.0, 0.1, -1.0, -3.0], [0.3, -0.5, 0.2, -1.0]]))
    hip, knee = (-np.pi / 6, np.deg2rad(100.0)), (np.deg2rad(-110.0), 0.0)
    np.testing.assert_allclose(clipped[0], [hip[1], knee[1], hip[0], knee[0]])
    np.testing.assert_array_equal(clipped[1], [0.3, -0.5, 0.2, -1.0])  # inside: unchanged


def test_references_are_the_planned_joints_clamped_and_clipping_is_reported():
    index = cases.index(cases.model())
    narrow = index.joint_range.copy()
    narrow[[0, 2], 1] = 0.1  # rad: hips may not flex past 0.1 rad
    for joint_range, clipped in ((index.joint_range, False), (narrow, True)):
        setpoints, gait, _ = _parts(1, joint_range=joint_range)
        seen = False
        for _ in range(60):  # long fast steps: the swing hip flexes far past 0.1 rad
            plan = setpoints.plan(gait, np.array([[1.0, 0.0, -1.0]]), np.ones(1))
            joints = plan.samples["joints"]
            expected = np.minimum(np.maximum(joints, joint_range[:, 0]), joint_range[:, 1])
            np.testing.assert_array_equal(plan.reference, expected)
            info = plan.info(plan.reference)
            assert info["reference_clipped"][0] == bool((plan.reference != joints).any())
            seen |= bool(info["reference_clipped"][0])
        assert seen == clipped
    assert plan.reference[..., [0, 2]].max() == 0.1


def test_reference_rates_are_differences_over_the_physics_step_across_ticks():
    setpoints, gait, scale = _parts(2)
    standing = setpoints.clip_joints(gait.joint_angles())
    np.testing.assert_array_equal(setpoints.last_reference, standing)
    previous = standing
    for _ in range(30):
        plan = setpoints.plan(gait, np.array([[0.5, 0.0, -0.5], [-0.5, 0.5, 0.0]]), scale)
        ref = plan.reference
        assert ref.shape == (2, N_SUBSTEPS, 4)
        chained = np.concatenate([previous[:, None], ref], axis=1)
        np.testing.assert_allclose(
            plan.reference_velocity, np.diff(chained, axis=1) / DT, rtol=1e-12
        )
        previous = ref[:, -1]
        np.testing.assert_array_equal(setpoints.last_reference, previous)
    assert np.abs(plan.reference_velocity).max() > 0.1  # rad/s: the legs move


def test_every_tick_puts_its_action_in_force_by_default():
    setpoints, gait, scale = _parts(1)
    for a in ([0.0, 0.0, -1.0], [1.0, -1.0, 1.0], [-1.0, 1.0, 0.0]):
        plan = setpoints.plan(gait, np.array([a]), scale)
        expected = ActionMap().to_values(np.array(a))
        np.testing.assert_allclose(plan.values[0], expected, rtol=1e-15)
        np.testing.assert_array_equal(setpoints.params, plan.values)


def test_per_stride_holds_the_parameters_until_a_stride_starts():
    # the first tick's action asks for 0.7 s steps: stride 0 ends at the end of tick 34
    # (35 ticks of 20 ms), and the action of tick 35 is the first put in force after it
    setpoints, gait, scale = _parts(2, per_stride=True)
    starts = []
    swing = gait.swing
    stride_start = np.ones(2, dtype=bool)  # as after a reset
    for tick in range(80):
        sign = 1.0 if tick % 2 else -1.0
        actions = np.array([[0.0, 0.0, -1.0]] * 2)
        if tick > 0:  # another action at every tick after the first
            actions = np.array([[0.5, 0.5, -1.0], [0.5 * sign, 0.5, -0.9]])
        before = setpoints.params.copy()
        plan = setpoints.plan(gait, actions, scale, stride_start=stride_start)
        # only a stride's first tick takes its action
        expected = np.where(stride_start[:, None], ActionMap().map_batch(actions)[0], before)
        np.testing.assert_array_equal(setpoints.params, expected, err_msg=f"tick {tick}")
        np.testing.assert_array_equal(plan.values, expected)
        starts += [(tick, env) for env in np.flatnonzero(stride_start).tolist()]
        stride_start = stride_starts(gait.swing, swing)  # the swing leg, as observed
        swing = gait.swing
    assert starts[:4] == [(0, 0), (0, 1), (35, 0), (35, 1)]
    assert round(35 * TICK, 9) == 0.7
    # env 0 kept 0.7 s steps: strides start every 35 ticks; env 1's are longer (0.865 s)
    assert [t for t, env in starts if env == 0] == [0, 35, 70]
    assert [t for t, env in starts if env == 1][2] > 70


def test_without_stride_starts_per_stride_takes_every_action():
    setpoints, gait, scale = _parts(1, per_stride=True)
    plan = setpoints.plan(gait, np.array([[1.0, 1.0, 1.0]]), scale)
    np.testing.assert_allclose(plan.values[0], [0.9, 0.2, 4.0])


def test_hold_keeps_those_envs_parameters_whatever_their_action():
    setpoints, gait, scale = _parts(2)
    start = setpoints.params.copy()
    plan = setpoints.plan(
        gait, np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]), scale, np.array([True, False])
    )
    np.testing.assert_array_equal(plan.values[0], start[0])
    np.testing.assert_allclose(plan.values[1], [0.9, 0.2, 4.0])


def test_reset_stands_the_envs_given_with_the_zero_actions_parameters():
    setpoints, gait, scale = _parts(2, per_stride=True)
    for _ in range(40):
        setpoints.plan(gait, np.array([[1.0, 0.0, -1.0], [1.0, 0.0, -1.0]]), scale)
    moved = setpoints.last_reference[1].copy()
    setpoints.reset(np.array([0]), gait, scale)
    np.testing.assert_allclose(setpoints.params[0], [0.45, 0.11, 2.35])
    np.testing.assert_allclose(setpoints.params[1], [0.9, 0.11, 0.7])
    assert gait.time[0] == 0.0 and gait.time[1] == pytest.approx(40 * TICK)
    np.testing.assert_array_equal(
        setpoints.last_reference[0], setpoints.clip_joints(gait.joint_angles())[0]
    )
    np.testing.assert_array_equal(setpoints.last_reference[1], moved)


def test_plan_info_reports_the_tick_in_hand_checkable_numbers():
    setpoints, gait, scale = _parts(1)
    plan = setpoints.plan(gait, np.array([[2.0, 0.0, -1.0]]), scale)  # Ls clipped to +1
    info = plan.info(plan.reference - 0.01)  # every joint 0.01 rad behind its reference
    assert info["action_clipped"].tolist() == [True]
    np.testing.assert_allclose(info["step_length"], [0.9])
    np.testing.assert_allclose(info["clearance"], [0.11])
    np.testing.assert_allclose(info["step_time"], [0.7])
    np.testing.assert_allclose(info["tracking_error"], [0.01], rtol=1e-9)
    jerk = plan.samples["jerk"][0]
    np.testing.assert_allclose(info["jerk_sq"], [(jerk**2).sum() / N_SUBSTEPS], rtol=1e-12)
    assert info["stride"].tolist() == [0]


def test_bad_actions_raise_naming_the_shape_or_the_row():
    setpoints, gait, scale = _parts(2)
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 3\).*got \(3,\)"):
        setpoints.plan(gait, np.zeros(3), scale)
    actions = np.zeros((2, 3))
    actions[1, 0] = np.inf
    with pytest.raises(ValueError, match="action of env 1 must be finite"):
        setpoints.plan(gait, actions, scale)
