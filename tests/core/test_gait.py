"""Walking pattern generator (Section III-C): boundary conditions, strides, clearance, C2."""

import math

import numpy as np
import pytest

from exoped_env.core import kinematics, planner
from exoped_env.core.experiments import EXPERIMENT_1, EXPERIMENT_1_DURATION, params_at
from exoped_env.core.gait import GaitGenerator
from exoped_env.core.gait_params import GaitParams
from exoped_env.core.gait_sample import LEFT, RIGHT
from exoped_env.core.stride import hip_drop

THIGH, SHANK = 0.42875, 0.4305  # m: 0.245 and 0.246 of 1.75 m (Winter)
LEG = THIGH + SHANK
DT = 0.001  # s


def run(gen: GaitGenerator, params: GaitParams, duration: float, dt: float = DT):
    return [gen.step(dt, params) for _ in range(int(round(duration / dt)))]


def test_starts_standing_feet_together_right_leg_first():
    gen = GaitGenerator(THIGH, SHANK)
    state = gen.state
    np.testing.assert_array_equal(state[:, 0], [0.0, LEG, 0.0, 0.0, 0.0, 0.0])
    assert gen.swing == RIGHT
    sample = gen.step(DT, GaitParams(0.6, 0.1, 2.0))
    assert sample.swing == RIGHT and sample.stride == 0
    assert sample.position[2] > 0.0 and sample.position[4] == 0.0  # right moves, left stays


def test_experiment1_ends_feet_and_hip_at_0p9():
    gen = GaitGenerator(THIGH, SHANK)
    samples = [
        gen.step(DT, params_at(EXPERIMENT_1, i * DT))
        for i in range(int(round(EXPERIMENT_1_DURATION / DT)))
    ]
    end = samples[-1]
    np.testing.assert_allclose(end.position[[0, 2, 4]], 0.9, atol=1e-9)
    np.testing.assert_allclose(end.position[[1, 3, 5]], [LEG, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(end.velocity, 0.0, atol=1e-9)
    # strides R, L, R, L ending at 2, 6, 10, 12 s
    swings = np.array([s.swing for s in samples])
    strides = np.array([s.stride for s in samples])
    times = np.array([s.time for s in samples])
    for index, (swing, t_start, t_end) in enumerate(
        [(RIGHT, 0, 2), (LEFT, 2, 6), (RIGHT, 6, 10), (LEFT, 10, 12)]
    ):
        inside = (times > t_start + 1e-6) & (times < t_end - 1e-6)
        assert (strides[inside] == index).all()
        assert (swings[inside] == swing).all()
    # after the first half step: right foot 0.3 ahead, hip at 0.15, hip lowered by Delta_h
    at2 = samples[int(round(2.0 / DT)) - 1]
    np.testing.assert_allclose(at2.position[[0, 2, 4]], [0.15, 0.3, 0.0], atol=1e-9)
    np.testing.assert_allclose(at2.position[1], LEG - hip_drop(0.6, LEG), atol=1e-9)
    # knees straight at every stride end (constraint 21)
    np.testing.assert_allclose(at2.joints[[1, 3]], 0.0, atol=1e-6)


def test_hip_drop_eq22():
    assert hip_drop(0.0, LEG) == 0.0
    assert math.isclose(hip_drop(0.6, LEG), LEG - math.sqrt(LEG**2 - 0.15**2))


@pytest.mark.parametrize("clearance", [0.05, 0.1, 0.2])
@pytest.mark.parametrize("step_time", [1.0, 2.0, 4.0])
def test_exact_clearance_peaks_at_hs(clearance, step_time):
    gen = GaitGenerator(THIGH, SHANK, peak_mode="exact")
    params = GaitParams(0.6, clearance, step_time)
    samples = run(gen, params, 3 * step_time)
    for stride in range(3):
        swing_col = 3 if stride % 2 == 0 else 5
        heights = [s.position[swing_col] for s in samples if s.stride == stride]
        assert max(heights) == pytest.approx(clearance, rel=0.01)


def test_paper_clearance_overshoots_as_printed():
    gen = GaitGenerator(THIGH, SHANK, peak_mode="paper")
    samples = run(gen, GaitParams(0.6, 0.1, 2.0), 2.0)
    peak = max(s.position[3] for s in samples)
    assert peak == pytest.approx(1.094 * 0.1, rel=0.005)  # eq. (20, k) is approximate


@pytest.mark.parametrize("change_time", [0.2, 0.5, 0.8])
@pytest.mark.parametrize("new_clearance", [0.05, 0.15])
def test_clearance_change_before_peak_still_peaks_at_new_hs(change_time, new_clearance):
    step_time = 2.0
    gen = GaitGenerator(THIGH, SHANK)
    before, after = GaitParams(0.6, 0.1, step_time), GaitParams(0.6, new_clearance, step_time)
    run(gen, before, change_time)
    ankle_at_change = gen.state[3]
    samples = run(gen, after, step_time - change_time)
    rest = np.array([s.position[3] for s in samples])
    if not samples[0].clearance_unreachable:
        assert rest.max() == pytest.approx(new_clearance, rel=0.01)
    else:
        # Unreachable only when the ankle rises too fast to stop below the new Hs without
        # pulling it down (k > 0 is never used): then the rest is the k = 0 trajectory.
        assert new_clearance < 0.1
        k0 = planner.ty_trajectory(
            ankle_at_change, 0.0, 0.0, step_time - change_time, np.linspace(0, 1.8, 1801)
        )
        assert rest.max() == pytest.approx(k0[:, 0].max(), rel=1e-3)
        assert rest.max() > new_clearance


def test_clearance_change_after_peak_keeps_descending():
    gen = GaitGenerator(THIGH, SHANK)
    samples = run(gen, GaitParams(0.6, 0.1, 2.0), 1.3) + run(gen, GaitParams(0.6, 0.2, 2.0), 0.7)
    heights = np.array([s.position[3] for s in samples])
    assert heights[1300:].max() <= heights[1299] + 1e-12


def test_step_time_cut_is_clamped_to_min_remaining_and_kept():
    gen = GaitGenerator(THIGH, SHANK, min_remaining=0.2)
    run(gen, GaitParams(0.6, 0.1, 4.0), 1.0)
    sample = gen.step(DT, GaitParams(0.6, 0.1, 0.5))  # t0 + ts = 0.5 s < now = 1.0 s
    assert sample.step_time_clamped
    assert gen.stride_end == pytest.approx(1.0 + 0.2)
    # further cuts do not push the committed end back
    samples = run(gen, GaitParams(0.6, 0.1, 0.5), 0.3)
    assert gen.stride == 1
    ended = [s for s in samples if s.stride == 0][-1]
    assert ended.time <= 1.2 + 1e-9
    np.testing.assert_allclose(ended.position[[0, 2]], [0.15, 0.3], atol=1e-9)


def test_step_time_increase_extends_the_stride():
    gen = GaitGenerator(THIGH, SHANK)
    run(gen, GaitParams(0.6, 0.1, 1.0), 0.5)
    gen.step(DT, GaitParams(0.6, 0.1, 3.0))
    assert gen.stride_end == pytest.approx(3.0)


def test_zero_step_length_brings_feet_together():
    gen = GaitGenerator(THIGH, SHANK)
    run(gen, GaitParams(0.6, 0.1, 1.0), 1.0)  # right half step: right at 0.3
    samples = run(gen, GaitParams(0.0, 0.1, 1.0), 1.0)  # left joins the right foot
    end = samples[-1]
    np.testing.assert_allclose(end.position[[0, 2, 4]], 0.3, atol=1e-9)
    np.testing.assert_allclose(end.position[1], LEG, atol=1e-9)


def _ik_tolerance(position_error: float, shortest_reach: float) -> tuple[float, float]:
    """Bounds (hip, knee) in rad on how far IK moves when hip and ankles move by at most
    ``position_error`` (m), for reaches of at least ``shortest_reach`` (m).

    The reach r of the leg moves by at most dr = 2 sqrt(2) position_error (hip and ankle). The
    knee satisfies sin^2(flexion / 2) = (LEG^2 - r^2) / (4 l_T l_S), and asin(sqrt(u)) moves by
    at most (pi / 2) sqrt(du): |d knee| <= pi sqrt(LEG dr / (2 l_T l_S)), the Hoelder-1/2
    sensitivity of the straight knee. The hip is the ray's angle (moves by <= dr / r) plus
    acos(A), A = (r^2 + l_T^2 - l_S^2) / (2 l_T r), |dA/dr| <= (1 + |l_S^2 - l_T^2| / r^2) /
    (2 l_T), and acos moves by at most (pi / sqrt 2) sqrt(dA).
    """
    dr = 2.0 * math.sqrt(2.0) * position_error
    knee = math.pi * math.sqrt(LEG * dr / (2.0 * THIGH * SHANK))
    slope = (1.0 + abs(SHANK**2 - THIGH**2) / shortest_reach**2) / (2.0 * THIGH)
    hip = dr / shortest_reach + math.pi / math.sqrt(2.0) * math.sqrt(slope * dr)
    return hip, knee


def test_plan_batch_equals_single_steps():
    # The same mathematics by two routes: one polynomial at 20 offsets (plan) and 20 steps,
    # each re-planning from the state reached (Bellman). Each re-plan rounds the polynomial's
    # O(1 m) coefficients afresh, so positions agree to ~1e3 ulps; velocity and acceleration
    # are d/dtau over T and T^2 (T >= the 20 ms floor near a stride's end), hence 1e-9.
    rng = np.random.default_rng(3)
    single, batch = GaitGenerator(THIGH, SHANK), GaitGenerator(THIGH, SHANK)
    position_atol = 1e-12  # m
    for _ in range(150):
        params = GaitParams(rng.uniform(0, 0.8), rng.uniform(0.02, 0.2), rng.uniform(0.6, 3.0))
        ones = [single.step(DT, params) for _ in range(20)]
        many = batch.plan(DT, 20, params)
        expected = {name: np.stack([getattr(s, name) for s in ones]) for name in ones[0]._fields}
        np.testing.assert_allclose(many.position, expected["position"], atol=position_atol)
        for name in ("velocity", "acceleration"):
            np.testing.assert_allclose(getattr(many, name), expected[name], atol=1e-9, err_msg=name)
        for name in ("swing", "stride"):
            np.testing.assert_array_equal(getattr(many, name), expected[name], err_msg=name)
        # sample times by one product (plan) or a running sum of dt (steps): ~1e-12 s apart
        np.testing.assert_allclose(many.phase, expected["phase"], atol=1e-9)
        # Joints through IK, which is ill-conditioned at the straight knee (every stride ends
        # there): bounded by its conditioning; forward kinematics is well-conditioned, and the
        # two joint sets put the ankles at the same place.
        hips, ankles = many.position[:, 0:2], many.position[:, 2:6].reshape(-1, 2, 2)
        shortest = np.hypot(*(ankles - hips[:, None]).transpose(2, 0, 1)).min()
        hip_tol, knee_tol = _ik_tolerance(position_atol, shortest)
        joints, joints_expected = many.joints, expected["joints"]
        np.testing.assert_allclose(joints[:, 0::2], joints_expected[:, 0::2], atol=hip_tol)
        np.testing.assert_allclose(joints[:, 1::2], joints_expected[:, 1::2], atol=knee_tol)
        for leg in (0, 1):
            ankle, ankle_expected = (
                np.stack(kinematics.forward(a[:, 2 * leg], a[:, 2 * leg + 1], THIGH, SHANK), -1)
                for a in (joints, joints_expected)
            )
            np.testing.assert_allclose(ankle, ankle_expected, atol=2 * position_atol)


def _random_schedule_run(dt: float, seed: int, ticks: int = 300, tick: float = 0.02):
    """Drive a generator with new random parameters every control tick, ``tick / dt`` steps each."""
    rng = np.random.default_rng(seed)
    gen = GaitGenerator(THIGH, SHANK)
    steps = int(round(tick / dt))
    accelerations = [gen.state[:, 2]]
    for _ in range(ticks):
        params = GaitParams(
            rng.uniform(0, 1.0), rng.uniform(0, 0.3), float(rng.choice([0.1, 0.6, 2.0, 10.0]))
        )
        batch = gen.plan(dt, steps, params)
        for name in ("position", "velocity", "acceleration", "joints"):
            assert np.isfinite(getattr(batch, name)).all(), name
        accelerations.extend(batch.acceleration)
    return np.array(accelerations)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_changes_every_tick_keep_c2_and_finite(seed):
    # C2: the acceleration only moves by the integral of a finite jerk, so the largest jump
    # per step shrinks in proportion to the step. A planner whose acceleration jumped when
    # the parameters change (C1 only) would show the same jump at any step size.
    coarse, fine = 1e-3, 1.25e-4
    jump_coarse = np.abs(np.diff(_random_schedule_run(coarse, seed), axis=0)).max()
    fine_acc = _random_schedule_run(fine, seed)
    jump_fine = np.abs(np.diff(fine_acc, axis=0)).max()
    ratio = jump_coarse / jump_fine
    assert ratio > 0.5 * coarse / fine
    # the coarse jumps stay within max|jerk| * dt, with max|jerk| measured on the fine run
    max_jerk = jump_fine / fine
    assert jump_coarse <= 1.1 * max_jerk * coarse


def test_invalid_input_names_the_parameter():
    with pytest.raises(ValueError, match="step_time"):
        GaitParams(0.6, 0.1, 0.0)
    with pytest.raises(ValueError, match="step_time"):
        GaitParams(0.6, 0.1, -1.0)
    with pytest.raises(ValueError, match="step_length"):
        GaitParams(-0.1, 0.1, 1.0)
    with pytest.raises(ValueError, match="clearance"):
        GaitParams(0.6, -0.01, 1.0)
    with pytest.raises(ValueError, match="clearance"):
        GaitParams(0.6, float("nan"), 1.0)
    with pytest.raises(ValueError, match="step_length"):
        GaitParams(float("inf"), 0.1, 1.0)
    gen = GaitGenerator(THIGH, SHANK)
    with pytest.raises(ValueError, match="dt"):
        gen.step(0.0, GaitParams(0.6, 0.1, 1.0))
    with pytest.raises(ValueError, match="dt"):
        gen.step(float("nan"), GaitParams(0.6, 0.1, 1.0))
    with pytest.raises(ValueError, match="thigh"):
        GaitGenerator(-0.4, SHANK)
    with pytest.raises(ValueError, match="peak_mode"):
        GaitGenerator(THIGH, SHANK, peak_mode="approx")


def test_landing_is_committed_min_remaining_before_the_stride_end():
    gen = GaitGenerator(THIGH, SHANK, min_remaining=0.2)
    run(gen, GaitParams(0.6, 0.1, 1.2005), 1.1)  # 0.1005 s left: inside the commit window
    before = gen.state
    sample = gen.step(DT, GaitParams(0.0, 0.1, 1.2005))  # Ls 0.6 -> 0 just before landing
    assert sample.locked
    # the swing ankle keeps heading for 0.3 m instead of jumping back towards 0 m
    assert abs(sample.position[2] - before[2, 0]) < 0.01
    rest = run(gen, GaitParams(0.0, 0.1, 0.5), 0.1)
    ended = [s for s in rest if s.stride == 0][-1]
    assert ended.time == pytest.approx(1.2005, abs=2e-3)
    np.testing.assert_allclose(ended.position[[0, 2]], [0.15, 0.3], atol=1e-9)
    assert not rest[-1].locked  # the next stride takes the new parameters
    with pytest.raises(ValueError, match="min_remaining"):
        GaitGenerator(THIGH, SHANK, min_remaining=1e-3)
