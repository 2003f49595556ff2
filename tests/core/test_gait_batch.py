"""Batched walking pattern generator: bit-identity across batch sizes, agreement with the
generator before it was batched, the N = 1 face, resets, shapes and input checks."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exoped_env.core import kinematics
from exoped_env.core.gait import GaitGenerator
from exoped_env.core.gait_batch import BatchGaitGenerator
from exoped_env.core.gait_params import PARAM_RANGES, GaitParams
from exoped_env.core.gait_sample import LEFT, RIGHT, BatchGaitSample

THIGH, SHANK = 0.42875, 0.4305  # m
DT, SUBSTEPS = 0.001, 20  # s, physics steps per control tick
STATE_PROPERTIES = ("time", "swing", "stride", "stride_start", "stride_end", "state")


def random_schedule(seed: int, ticks: int, n_envs: int) -> np.ndarray:
    """Gait parameters ``(3, ticks, N)``: new random values on about half the ticks, held on
    the others, and one step time in five cut to 0.1-0.6 s (stride ends clamped, landings
    locked)."""
    rng = np.random.default_rng(seed)
    shape = (ticks, n_envs)
    values = np.empty((3,) + shape)
    values[0] = rng.uniform(0.0, 1.0, shape)
    values[1] = rng.uniform(0.0, 0.3, shape)
    values[2] = np.where(
        rng.random(shape) < 0.2, rng.uniform(0.1, 0.6, shape), rng.uniform(0.4, 3.0, shape)
    )
    hold = rng.random(shape) < 0.5
    for tick in range(1, ticks):
        values[:, tick] = np.where(hold[tick], values[:, tick - 1], values[:, tick])
    return values


def bits(array: np.ndarray) -> bytes:
    """The bytes of an array: equal bytes are equal bits (-0.0 and 0.0 differ, NaN equals NaN)."""
    return np.ascontiguousarray(array).tobytes()


def assert_same_bits(
    batch: BatchGaitSample, row: int, other: BatchGaitSample, other_row: int = 0
) -> None:
    for name, field, one in zip(BatchGaitSample._fields, batch, other, strict=True):
        assert field.dtype == one.dtype and field[row].shape == one[other_row].shape, name
        assert bits(field[row]) == bits(one[other_row]), f"{name} differs in env {row}"


def assert_same_state_bits(batch: BatchGaitGenerator, row: int, one: BatchGaitGenerator) -> None:
    for name in STATE_PROPERTIES:
        assert bits(getattr(batch, name)[row]) == bits(getattr(one, name)[0]), name
    assert bits(batch.joint_angles()[row]) == bits(one.joint_angles()[0])


# ------------------------------------------------------------------ bit-identity across N


@pytest.mark.parametrize("peak_mode", ["exact", "paper"])
@pytest.mark.parametrize("n_envs", [1, 3, 8, 33])
@pytest.mark.parametrize(("dt", "substeps", "ticks"), [(DT, SUBSTEPS, 90), (0.05, 20, 12)])
def test_env_of_a_batch_gives_the_bits_of_a_batch_of_one(peak_mode, n_envs, dt, substeps, ticks):
    """Env i of a batch of N plans exactly what a batch of one fed env i's inputs plans.

    Random legs per env, new parameters most ticks (with cuts that clamp and lock), resets of
    a few envs on the way; a tick of 1 s (dt = 0.05 s) holds several stride ends per env.
    """
    rng = np.random.default_rng(n_envs)
    thigh, shank = rng.uniform(0.35, 0.5, (2, n_envs))
    schedule = random_schedule(100 + n_envs, ticks, n_envs)
    batch = BatchGaitGenerator(thigh, shank, n_envs, peak_mode=peak_mode)
    singles = [
        BatchGaitGenerator(thigh[i], shank[i], 1, peak_mode=peak_mode) for i in range(n_envs)
    ]
    seen = dict.fromkeys(("locked", "clamped", "unreachable", "stride end inside a tick"), False)
    most_segments = 1
    for tick in range(ticks):
        if tick == ticks // 2:  # reset every third env, the others walk on
            ids = np.arange(0, n_envs, 3)
            batch.reset(ids)
            for i in ids:
                singles[i].reset()
        ls, hs, ts = schedule[:, tick]
        out = batch.plan(dt, substeps, ls, hs, ts)
        for i, single in enumerate(singles):
            one = single.plan(dt, substeps, ls[i : i + 1], hs[i : i + 1], ts[i : i + 1])
            assert_same_bits(out, i, one)
            assert_same_state_bits(batch, i, single)
        seen["locked"] |= bool(out.locked.any())
        seen["clamped"] |= bool(out.step_time_clamped.any())
        seen["unreachable"] |= bool(out.clearance_unreachable.any())
        changes = np.diff(out.stride, axis=1) != 0
        seen["stride end inside a tick"] |= bool(changes.any())
        most_segments = max(most_segments, 1 + int(changes.sum(axis=1).max()))
    if n_envs >= 8:  # enough envs to have met every event
        if peak_mode == "paper":
            seen.pop("unreachable")  # eq. (20, k) never flags it
        assert all(seen.values()), seen
        if dt > DT:
            assert most_segments >= 3  # the segment loop ran three times or more in a tick


_PARAMETER = st.tuples(
    *(st.floats(low, high, allow_nan=False) for low, high in PARAM_RANGES.values())
)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    schedule=st.lists(st.lists(_PARAMETER, min_size=3, max_size=3), min_size=1, max_size=12),
    dt=st.sampled_from([0.0005, 0.001, 0.004, 0.02]),
    substeps=st.integers(1, 25),
    peak_mode=st.sampled_from(["exact", "paper"]),
)
def test_bit_identity_holds_for_any_parameters(schedule, dt, substeps, peak_mode):
    """Any in-range parameters, tick lengths and sample counts: batch of 3 == three of one."""
    legs = np.array([[0.43, 0.43], [0.3, 0.45], [0.5, 0.38]])
    batch = BatchGaitGenerator(legs[:, 0], legs[:, 1], 3, peak_mode=peak_mode)
    singles = [BatchGaitGenerator(*leg, 1, peak_mode=peak_mode) for leg in legs]
    for tick in schedule:
        values = np.array(tick).T  # (3 parameters, 3 envs)
        out = batch.plan(dt, substeps, *values)
        for i, single in enumerate(singles):
            assert_same_bits(out, i, single.plan(dt, substeps, *values[:, i : i + 1]))


# ------------------------------------------------------------------ agreement


def test_the_single_generator_is_the_batch_of_one():
    """GaitGenerator gives, field by field and bit for bit, env i of a batch."""
    schedule = random_schedule(3, 120, 4)
    batch = BatchGaitGenerator(THIGH, SHANK, 4)
    singles = [GaitGenerator(THIGH, SHANK) for _ in range(4)]
    for tick in range(120):
        out = batch.plan(DT, SUBSTEPS, *schedule[:, tick])
        for i, single in enumerate(singles):
            sample = single.plan(DT, SUBSTEPS, GaitParams(*schedule[:, tick, i]))
            for name, field, one in zip(BatchGaitSample._fields, out, sample, strict=True):
                assert bits(field[i]) == bits(one), name
            assert single.time == batch.time[i] and single.swing == batch.swing[i]
            assert single.stride == batch.stride[i]
            assert single.stride_start == batch.stride_start[i]
            end = batch.stride_end[i]  # NaN until the new stride is planned
            assert single.stride_end == end if single.stride_end is not None else np.isnan(end)
            assert bits(single.state) == bits(batch.state[i])
            assert bits(single.joint_angles()) == bits(batch.joint_angles()[i])


# Outputs of the scalar generator that preceded the batched one, with random_schedule(7, 150, 2)
# and these legs, dt = 0.001 s, 20 samples a tick: the last planned state, sums over the run's
# 3000 samples and counts of flagged samples. Differences are round-off (the polynomials are
# now evaluated by Horner steps and kept while a plan is), within 1e-13 m per sample.
REFERENCE_LEGS = ((0.42875, 0.4305), (0.37, 0.41))
REFERENCE = {
    ("exact", 0): {
        "stride": 6,
        "counts": {"locked": 1090, "clamped": 80, "unreachable": 1509, "left": 892},
        "position": [0.906585171865167, 0.840381902706572, 0.7176007432772117,
                     0.006258026600883672, 1.0955696004531228, 0.0],
        "velocity": [0.5936512193452861, 0.17126614465383624, 1.187302438690572,
                     0.13515850110054792, 0.0, 0.0],
        "position_sum": [1008.3645543740249, 2566.553919999418, 931.748974252289,
                         237.62693237871167, 1084.9801344957516, 36.69410909056959],
        "velocity_sum": [906.8823096981498, -18.782388162578453, 718.1950157148324,
                         6.325749733654225, 1095.5696036814663, -7.174201437991226e-05],
    },
    ("exact", 1): {
        "stride": 7,
        "counts": {"locked": 1276, "clamped": 100, "unreachable": 720, "left": 1486},
        "position": [2.2309622307469716, 0.7806409957110234, 2.2473681953999014, 0.0,
                     2.2145562660940405, 0.20573438667759752],
        "velocity": [1.2452249298913383, 0.008336489916970273, 0.0, 0.0, 2.4904498597826845,
                     0.1663772466006128],
        "position_sum": [3269.6214432492816, 2303.0847949723066, 3441.9177010370554,
                         117.66900502105163, 3097.3251854613604, 136.5930671026624],
        "velocity_sum": [2231.5851992614357, 0.6450834615579569, 2247.368203336936,
                         -4.7484984125730975e-05, 2215.802195185946, 205.81712649278882],
    },
    ("paper", 0): {
        "stride": 6,
        "counts": {"locked": 1090, "clamped": 80, "unreachable": 0, "left": 892},
        "position": [0.906585171865167, 0.8413087914591006, 0.7176007432772117,
                     0.006541822007181967, 1.0955696004531228, 0.0],
        "velocity": [0.5936512193452861, 0.18888009974131723, 1.187302438690572,
                     0.13798432949667316, 0.0, 0.0],
        "position_sum": [1008.3645543740249, 2556.6253113616576, 931.748974252289,
                         233.4253569568408, 1084.9801344957516, 7.980232628991015],
        "velocity_sum": [906.8823096981498, -17.84667555176411, 718.1950157148324,
                         6.610959992487594, 1095.5696036814663, -4.961752979615287e-06],
    },
    ("paper", 1): {
        "stride": 7,
        "counts": {"locked": 1276, "clamped": 100, "unreachable": 0, "left": 1486},
        "position": [2.2309622307469716, 0.7709942053777903, 2.2473681953999014, 0.0,
                     2.2145562660940405, 0.2590906950954003],
        "velocity": [1.2452249298913383, -0.034290448039876575, 0.0, 0.0, 2.4904498597826845,
                     -0.08900035914346674],
        "position_sum": [3269.6214432492816, 2293.7890305875126, 3441.9177010370554,
                         51.500212197263586, 3097.3251854613604, 62.03677740316027],
        "velocity_sum": [2231.5851992614357, -9.022998017547927, 2247.368203336936,
                         -3.85585482914744e-05, 2215.802195185946, 259.04528887203446],
    },
}  # fmt: skip


@pytest.mark.parametrize("peak_mode", ["exact", "paper"])
def test_agrees_with_the_generator_before_batching(peak_mode):
    """Random parameters every tick, cuts, clamps and locks: round-off from the old numbers."""
    legs = np.array(REFERENCE_LEGS)
    schedule = random_schedule(7, 150, 2)
    batch = BatchGaitGenerator(legs[:, 0], legs[:, 1], 2, peak_mode=peak_mode)
    ticks = [batch.plan(DT, SUBSTEPS, *schedule[:, tick]) for tick in range(150)]
    run = BatchGaitSample(*(np.concatenate(field, axis=1) for field in zip(*ticks, strict=True)))
    for env in range(2):
        expected = REFERENCE[(peak_mode, env)]
        assert batch.stride[env] == expected["stride"]
        counts = {
            "locked": run.locked[env].sum(),
            "clamped": run.step_time_clamped[env].sum(),
            "unreachable": run.clearance_unreachable[env].sum(),
            "left": (run.swing[env] == LEFT).sum(),
        }
        assert counts == expected["counts"]
        # round-off against the old numbers: ~1e-15 per O(1) value (velocities carry 1 / T),
        # summed over 3000 samples; measured below 2e-4 of each atol
        np.testing.assert_allclose(batch.state[env, :, 0], expected["position"], rtol=0, atol=1e-11)
        np.testing.assert_allclose(batch.state[env, :, 1], expected["velocity"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            run.position[env].sum(0), expected["position_sum"], rtol=0, atol=1e-8
        )
        np.testing.assert_allclose(
            run.velocity[env].sum(0), expected["velocity_sum"], rtol=0, atol=1e-7
        )


# ------------------------------------------------------------------ resets and legs


def test_reset_of_some_envs_leaves_the_others_walking():
    schedule = random_schedule(11, 80, 4)
    batch, twin = BatchGaitGenerator(THIGH, SHANK, 4), BatchGaitGenerator(THIGH, SHANK, 4)
    for tick in range(40):
        batch.plan(DT, SUBSTEPS, *schedule[:, tick])
        twin.plan(DT, SUBSTEPS, *schedule[:, tick])
    batch.reset([1, 3])
    twin.reset(np.array([False, True, False, True]))  # the same envs, as a mask
    fresh = BatchGaitGenerator(THIGH, SHANK, 1)
    for i in (1, 3):
        assert_same_state_bits(batch, i, fresh)
        assert batch.stride[i] == 0 and batch.swing[i] == RIGHT and math.isnan(batch.stride_end[i])
    assert (batch.stride[[0, 2]] > 0).all()
    for tick in range(40, 80):
        out = batch.plan(DT, SUBSTEPS, *schedule[:, tick])
        assert_same_bits(out, 0, twin.plan(DT, SUBSTEPS, *schedule[:, tick]), 0)
        one = fresh.plan(DT, SUBSTEPS, *schedule[:, tick, 1:2])
        assert_same_bits(out, 1, one)  # env 1 walks as if new


def test_envs_with_legs_of_their_own():
    """Each env stands at its own leg length and its joints reach its own planned ankles."""
    thigh, shank = np.array([0.36, 0.43, 0.5]), np.array([0.38, 0.43, 0.47])
    batch = BatchGaitGenerator(thigh, shank, 3)
    np.testing.assert_array_equal(batch.state[:, 1, 0], thigh + shank)
    # straight legs: a reach within a few ulp of lT + lS gives a knee of up to
    # sqrt(2 dr (lT + lS) / (lT lS)) <= 7e-8 rad for dr = 4 ulp (Notes of kinematics.inverse)
    np.testing.assert_allclose(batch.joint_angles(), 0.0, atol=1e-7)
    schedule = random_schedule(5, 60, 3)
    for tick in range(60):
        out = batch.plan(DT, SUBSTEPS, *schedule[:, tick])
    for env in range(3):
        for leg, (hip, knee) in enumerate(((0, 1), (2, 3))):
            ankle = kinematics.forward(
                out.joints[env, :, hip], out.joints[env, :, knee], thigh[env], shank[env]
            )
            reached = ~out.ik_clamped[env, :, leg]
            x = out.position[env, :, 2 + 2 * leg] - out.position[env, :, 0]
            y = out.position[env, :, 3 + 2 * leg] - out.position[env, :, 1]
            # unflagged targets lie at most FULL_EXTENSION_TOL outside the annulus, then round-off
            tol = kinematics.FULL_EXTENSION_TOL
            np.testing.assert_allclose(ankle.x[reached], x[reached], rtol=0, atol=tol)
            np.testing.assert_allclose(ankle.y[reached], y[reached], rtol=0, atol=tol)


# ------------------------------------------------------------------ shapes and inputs


def test_shapes_dtypes_and_state_before_planning():
    batch = BatchGaitGenerator(THIGH, SHANK, 3)
    assert np.isnan(batch.stride_end).all()
    assert batch.state.shape == (3, 6, 3) and batch.joint_angles().shape == (3, 4)
    out = batch.plan(DT, 7, np.full(3, 0.6), np.full(3, 0.1), np.full(3, 1.2))
    shapes = {
        "time": (3, 7), "position": (3, 7, 6), "velocity": (3, 7, 6),
        "acceleration": (3, 7, 6), "jerk": (3, 7, 6), "joints": (3, 7, 4), "swing": (3, 7),
        "phase": (3, 7), "stride": (3, 7), "ik_clamped": (3, 7, 2), "ik_excess": (3, 7, 2),
        "step_time_clamped": (3, 7), "locked": (3, 7), "clearance_unreachable": (3, 7),
    }  # fmt: skip
    assert {name: field.shape for name, field in zip(out._fields, out, strict=True)} == shapes
    assert out.swing.dtype == np.int8 and out.stride.dtype == np.int64
    assert out.locked.dtype == bool and out.ik_clamped.dtype == bool
    # sample times and the phase (t - t0) * (1 / (t_end - t0)), rounded twice: a few ulp
    np.testing.assert_allclose(out.time, np.tile(DT * np.arange(1, 8), (3, 1)), rtol=1e-15)
    np.testing.assert_allclose(batch.stride_end, 1.2)
    np.testing.assert_allclose(out.phase[:, -1], batch.time / 1.2, rtol=1e-15)


def test_checked_parameters_broadcast_and_plan_as_unchecked_ones():
    batch, twin = BatchGaitGenerator(THIGH, SHANK, 3), BatchGaitGenerator(THIGH, SHANK, 3)
    ls, hs, ts = batch.check_params(0.6, [0.1, 0.12, 0.0], np.float64(1.5))
    np.testing.assert_array_equal(ls, [0.6, 0.6, 0.6])
    assert ts.shape == (3,) and ts.dtype == float
    checked = batch.plan_checked(DT, SUBSTEPS, 0.6, [0.1, 0.12, 0.0], 1.5)
    unchecked = twin.plan(DT, SUBSTEPS, ls, hs, ts)
    for field, same in zip(checked, unchecked, strict=True):
        assert bits(field) == bits(same)


BAD_PARAMETERS = [
    ((-0.1, 0.1, 1.0), r"step_length must be in \[0, 1.2\] m, got -0.1"),
    ((0.6, [0.1, 0.4], 1.0), r"clearance must be in \[0, 0.3\] m, got 0.4 for env 1"),
    ((0.6, 0.1, [1.0, np.nan]), r"step_time must be in \[0.1, 10\] s, got nan for env 1"),
    ((0.6, 0.1, [1.0, 1.0, 1.0]), r"step_time must be a number or an array of shape \(2,\)"),
    ((0.6, "high", 1.0), "clearance must be numbers"),
]


@pytest.mark.parametrize(("values", "message"), BAD_PARAMETERS)
def test_checked_parameters_name_the_parameter_range_and_env(values, message):
    with pytest.raises(ValueError, match=message):
        BatchGaitGenerator(THIGH, SHANK, 2).check_params(*values)


def test_invalid_construction_and_calls_name_the_argument():
    with pytest.raises(ValueError, match=r"thigh must be a number or an array of shape \(3,\)"):
        BatchGaitGenerator(np.ones(2), SHANK, 3)
    with pytest.raises(ValueError, match="shank must be > 0 m, got -0.4 for env 1"):
        BatchGaitGenerator(THIGH, [0.4, -0.4], 2)
    with pytest.raises(ValueError, match="thigh must be > 0 m, got nan"):
        BatchGaitGenerator(np.nan, SHANK, 2)
    for bad in (0, 2.0, True):
        with pytest.raises(ValueError, match="n_envs must be an integer >= 1"):
            BatchGaitGenerator(THIGH, SHANK, bad)
    with pytest.raises(ValueError, match="peak_mode"):
        BatchGaitGenerator(THIGH, SHANK, 2, peak_mode="approx")
    with pytest.raises(ValueError, match=r"min_remaining must be in \[0.05, 1\] s"):
        BatchGaitGenerator(THIGH, SHANK, 2, min_remaining=2.0)
    batch = BatchGaitGenerator(THIGH, SHANK, 2)
    with pytest.raises(ValueError, match=r"ids must lie in \[0, 1\]"):
        batch.reset([2])
    with pytest.raises(ValueError, match=r"ids as a mask must have shape \(2,\)"):
        batch.reset(np.array([True, False, True]))
    with pytest.raises(ValueError, match="ids must be env indices"):
        batch.reset([0.5])
    params = np.full(2, 0.6), np.full(2, 0.1), np.full(2, 1.0)
    with pytest.raises(ValueError, match="dt must be > 0 s"):
        batch.plan(0.0, SUBSTEPS, *params)
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        batch.plan(DT, 0, *params)
