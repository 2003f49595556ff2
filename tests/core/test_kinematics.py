"""Tests for exoped_env.core.kinematics: eqs. (1)-(3) of Kazemi & Ozgoli, hip sign corrected."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exoped_env.core.kinematics import FULL_EXTENSION_TOL, forward, inverse, jacobian

# Thigh and shank of a 1.75 m person (0.245 and 0.246 of the height), equal segments,
# and strongly unequal ones either way round.
LEGS = [(0.42875, 0.4305), (0.4, 0.4), (0.5, 0.3), (0.3, 0.5)]
LEG_IDS = ["exoped", "equal", "long-thigh", "long-shank"]
KNEE_MIN = -(np.pi - 0.05)  # rad, most flexed knee of the tested workspace
EPS = np.finfo(float).eps


def _eq3_corrected(x, y, lt, ls):
    """Eq. (3) as printed, with the hip sign corrected (NOTES.md), for y < 0 inside reach."""
    r = np.hypot(x, y)
    a = np.arccos((r**2 + lt**2 - ls**2) / (2 * lt * r))
    b = np.arccos((r**2 + ls**2 - lt**2) / (2 * ls * r))
    return np.arctan(-x / y) + a, -a - b


def _near_straight_bound(lt, ls, ulps=4):
    """Knee angle (rad) of a target ``ulps`` relative round-off short of full extension.

    A distance d short of reach gives |knee| ~ sqrt(2 d (lT + lS) / (lT lS)).
    """
    reach = lt + ls
    return np.sqrt(2 * ulps * EPS * reach * reach / (lt * ls))


def _wrapped(angle):
    """Angle difference wrapped into (-pi, pi]."""
    return np.angle(np.exp(1j * angle))


# --- hand-checked numbers ---------------------------------------------------------------
# Away from the straight and the folded knee acos is well-conditioned: angles and positions
# round off at ~1e-16 (rad, m); the tolerances below leave a factor of 10 or more.


@pytest.mark.parametrize(("lt", "ls"), LEGS, ids=LEG_IDS)
def test_straight_leg_down(lt, ls):
    assert forward(0.0, 0.0, lt, ls) == pytest.approx((0.0, -(lt + ls)), abs=1e-15)
    q = inverse(0.0, -(lt + ls), lt, ls)
    assert (q.hip, q.knee) == (0.0, 0.0)
    assert not q.clamped
    assert q.excess == 0.0


@pytest.mark.parametrize(("lt", "ls"), LEGS, ids=LEG_IDS)
def test_knee_at_right_angle(lt, ls):
    # Thigh straight down, shank pointing backward: ankle at (-lS, -lT).
    assert forward(0.0, -np.pi / 2, lt, ls) == pytest.approx((-ls, -lt), abs=1e-15)
    q = inverse(-ls, -lt, lt, ls)
    assert (q.hip, q.knee) == pytest.approx((0.0, -np.pi / 2), abs=1e-12)
    # Thigh horizontal forward, shank straight down: ankle at (lT, -lS).
    assert forward(np.pi / 2, -np.pi / 2, lt, ls) == pytest.approx((lt, -ls), abs=1e-15)
    q = inverse(lt, -ls, lt, ls)
    assert (q.hip, q.knee) == pytest.approx((np.pi / 2, -np.pi / 2), abs=1e-12)
    assert not q.clamped


def test_three_four_five_triangle():
    # lT = 0.3, lS = 0.4, ankle 0.5 m straight below the hip: right angle at the knee,
    # the thigh leans forward by acos(0.3 / 0.5) from the vertical.
    q = inverse(0.0, -0.5, 0.3, 0.4)
    assert q.knee == pytest.approx(-np.pi / 2, abs=1e-14)
    assert q.hip == pytest.approx(np.arccos(0.6), abs=1e-14)
    assert forward(np.arccos(0.6), -np.pi / 2, 0.3, 0.4) == pytest.approx((0.0, -0.5), abs=1e-15)


@pytest.mark.parametrize(("lt", "ls"), LEGS, ids=LEG_IDS)
def test_foot_forward_at_hip_height_straight(lt, ls):
    assert forward(np.pi / 2, 0.0, lt, ls) == pytest.approx((lt + ls, 0.0), abs=1e-15)
    q = inverse(lt + ls, 0.0, lt, ls)
    assert (q.hip, q.knee) == pytest.approx((np.pi / 2, 0.0), abs=1e-15)
    assert not q.clamped


def test_foot_forward_at_hip_height_bent():
    # Equal segments l, ankle at (l, 0): an equilateral triangle, hip 90 + 60 degrees,
    # knee flexed by 120 degrees.
    q = inverse(0.4, 0.0, 0.4, 0.4)
    assert (q.hip, q.knee) == pytest.approx((5 * np.pi / 6, -2 * np.pi / 3), abs=1e-14)


def test_agrees_with_printed_eq3_with_corrected_hip_sign():
    rng = np.random.default_rng(3)
    for lt, ls in LEGS:
        inner, reach = abs(lt - ls), lt + ls
        r = rng.uniform(inner + 1e-3, reach - 1e-3, 500)
        ray = rng.uniform(-1.5, 1.5, 500)  # below the hip, where atan(-X/Y) is the ray
        x, y = r * np.sin(ray), -r * np.cos(ray)
        hip, knee = _eq3_corrected(x, y, lt, ls)
        q = inverse(x, y, lt, ls)
        # Printed eq. (3): acos of A, B within ~1e-3 of +-1 (r >= 1e-3 m inside): ~1e-14 rad.
        np.testing.assert_allclose(_wrapped(q.hip - hip), 0.0, rtol=0, atol=1e-9)
        np.testing.assert_allclose(q.knee, knee, rtol=0, atol=1e-9)


def test_printed_hip_sign_fails_the_round_trip():
    """Documents the erratum: eq. (3)'s printed minus sign does not invert eq. (1)."""
    lt, ls = LEGS[0]
    p = forward(0.3, -1.0, lt, ls)
    hip_corrected, _ = _eq3_corrected(p.x, p.y, lt, ls)
    r = np.hypot(p.x, p.y)
    hip_printed = np.arctan(-p.x / p.y) - np.arccos((r**2 + lt**2 - ls**2) / (2 * lt * r))
    assert hip_corrected == pytest.approx(0.3, abs=1e-12)
    assert abs(hip_printed - 0.3) > 0.1


# --- round trips ------------------------------------------------------------------------


@pytest.mark.parametrize(("lt", "ls"), LEGS, ids=LEG_IDS)
def test_ik_of_fk_returns_the_angles(lt, ls):
    hip, knee = np.meshgrid(
        np.linspace(-np.pi / 2, np.pi / 2, 181),
        np.concatenate([np.linspace(KNEE_MIN, -1e-5, 300), -np.logspace(-5, -3, 20)]),
    )
    p = forward(hip, knee, lt, ls)
    q = inverse(p.x, p.y, lt, ls)
    # |knee| >= 1e-5: a reach error dr of a few ulp moves the knee by ~(lT + lS) dr /
    # (lT lS |knee|) <= 2e-10 rad (Notes of inverse).
    np.testing.assert_allclose(q.hip, hip, rtol=0, atol=1e-9)
    np.testing.assert_allclose(q.knee, knee, rtol=0, atol=1e-9)
    assert not q.clamped.any()


@pytest.mark.parametrize(("lt", "ls"), LEGS, ids=LEG_IDS)
def test_ik_of_fk_near_straight_knee(lt, ls):
    """Within 1e-5 rad of the straight knee the position no longer fixes the knee to
    1e-9 rad in float64 (|knee| ~ sqrt(distance short of full reach)); the round trip
    holds to that bound in angle and to round-off in position."""
    hip, knee = np.meshgrid(
        np.linspace(-np.pi / 2, np.pi / 2, 181),
        np.concatenate([[0.0, -0.0], -np.logspace(-12, -5, 30)]),
    )
    p = forward(hip, knee, lt, ls)
    q = inverse(p.x, p.y, lt, ls)
    bound = _near_straight_bound(lt, ls)
    np.testing.assert_allclose(q.knee, knee, rtol=0, atol=bound)
    np.testing.assert_allclose(q.hip, hip, rtol=0, atol=bound)
    assert not q.clamped.any()
    assert np.all(q.knee <= 0.0)
    back = forward(q.hip, q.knee, lt, ls)
    # The angles are exact for a target a few ulp away: 1e-15 m is ~9 ulp of the reach.
    np.testing.assert_allclose(back.x, p.x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(back.y, p.y, rtol=0, atol=1e-15)


@settings(max_examples=300, deadline=None)
@given(
    hip=st.floats(-np.pi / 2, np.pi / 2),
    knee=st.floats(KNEE_MIN, -1e-5),
    lt=st.floats(0.1, 1.0),
    ratio=st.sampled_from([1.0, 0.5, 0.9, 1.004, 1.5, 2.0]),
)
def test_ik_of_fk_property(hip, knee, lt, ratio):
    ls = lt * ratio
    p = forward(hip, knee, lt, ls)
    q = inverse(p.x, p.y, lt, ls)
    # As above, scale-free: (lT + lS)^2 / (lT lS) <= 4.5 gives <= 4.5 eps / 1e-5 ~ 1e-10 rad/ulp.
    assert q.hip == pytest.approx(hip, abs=1e-9)
    assert q.knee == pytest.approx(knee, abs=1e-9)
    assert not q.clamped


@pytest.mark.parametrize(("lt", "ls"), LEGS, ids=LEG_IDS)
def test_fk_of_ik_inside_the_annulus(lt, ls):
    rng = np.random.default_rng(7)
    inner, reach = abs(lt - ls), lt + ls
    r = np.concatenate([[inner, reach], rng.uniform(inner, reach, 5000)])
    ray = rng.uniform(-np.pi, np.pi, r.size)
    x, y = r * np.sin(ray), -r * np.cos(ray)
    q = inverse(x, y, lt, ls)
    assert not q.clamped.any()
    np.testing.assert_array_equal(q.excess[2:], 0.0)
    assert np.all((q.knee <= 0) & (q.knee >= -np.pi))
    assert np.all((q.hip > -np.pi) & (q.hip <= np.pi))
    p = forward(q.hip, q.knee, lt, ls)
    # Position is well-conditioned even where the angles are not: round-off ~1e-16 m.
    np.testing.assert_allclose(p.x, x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(p.y, y, rtol=0, atol=1e-12)


# --- clamping ---------------------------------------------------------------------------


@pytest.mark.parametrize(("lt", "ls"), LEGS, ids=LEG_IDS)
def test_just_beyond_reach_is_clamped_onto_the_ray(lt, ls):
    reach = lt + ls
    ray = np.linspace(-np.pi, np.pi, 73)
    r = reach * (1 + 1e-6)
    x, y = r * np.sin(ray), -r * np.cos(ray)
    q = inverse(x, y, lt, ls)
    assert q.clamped.all()
    # excess = r - reach cancels: ~1e-16 m of round-off in 1e-6 reach, ~3e-10 relative.
    np.testing.assert_allclose(q.excess, reach * 1e-6, rtol=1e-6)
    np.testing.assert_array_equal(q.knee, 0.0)
    p = forward(q.hip, q.knee, lt, ls)
    np.testing.assert_allclose(p.x, x / (1 + 1e-6), rtol=0, atol=1e-12)
    np.testing.assert_allclose(p.y, y / (1 + 1e-6), rtol=0, atol=1e-12)


@pytest.mark.parametrize(("lt", "ls"), LEGS, ids=LEG_IDS)
def test_exact_full_extension_with_round_off_is_not_clamped(lt, ls):
    """The planner ends every stride with the knee straight: r == lT + lS +- round-off."""
    reach = lt + ls
    ray = np.linspace(-np.pi / 2, np.pi / 2, 91)
    ulps = np.arange(-8, 9)[:, None]  # relative round-off of up to 8 eps either way
    r = reach * (1 + ulps * EPS)
    x, y = r * np.sin(ray), -r * np.cos(ray)
    q = inverse(x, y, lt, ls)
    assert not q.clamped.any()
    assert np.isfinite(q.hip).all() and np.isfinite(q.knee).all()
    assert np.abs(q.excess).max() < 1e-14
    beyond = q.excess > 0
    assert beyond.sum() > ray.size  # the round-off did reach past full extension
    np.testing.assert_array_equal(q.knee[beyond], 0.0)  # there: exactly straight
    assert np.abs(q.knee).max() < _near_straight_bound(lt, ls, ulps=16)
    # The straight legs from eq. (1) come back straight or within the round-off bound.
    p = forward(ray, 0.0, lt, ls)
    q = inverse(p.x, p.y, lt, ls)
    assert not q.clamped.any()
    assert np.abs(q.knee).max() < _near_straight_bound(lt, ls)


def test_tolerance_separates_round_off_from_clamping():
    lt, ls = LEGS[0]
    reach = lt + ls
    inside = inverse(0.0, -(reach + 0.5 * FULL_EXTENSION_TOL), lt, ls)
    outside = inverse(0.0, -(reach + 2 * FULL_EXTENSION_TOL), lt, ls)
    assert not inside.clamped and outside.clamped
    assert inside.knee == 0.0 and outside.knee == 0.0
    # excess = r - reach cancels: ulp(r) ~ 1e-16 m of 5e-10 m, 2e-7 relative.
    assert inside.excess == pytest.approx(0.5 * FULL_EXTENSION_TOL, rel=1e-6)
    assert not inverse(0.0, -(reach + 2e-9), lt, ls, tol=1e-8).clamped


@pytest.mark.parametrize(("lt", "ls"), [(0.5, 0.3), (0.3, 0.5)], ids=LEG_IDS[2:])
def test_too_close_is_clamped_to_the_folded_leg(lt, ls):
    inner = abs(lt - ls)
    ray = np.linspace(-np.pi, np.pi, 73)
    r = 0.5 * inner
    x, y = r * np.sin(ray), -r * np.cos(ray)
    q = inverse(x, y, lt, ls)
    assert q.clamped.all()
    # Folded: excess r - inner and positions round off at ~1e-16 m, the knee is pi exactly.
    np.testing.assert_allclose(q.excess, -0.5 * inner, rtol=1e-12)
    np.testing.assert_allclose(q.knee, -np.pi, rtol=0, atol=1e-15)
    p = forward(q.hip, q.knee, lt, ls)
    np.testing.assert_allclose(p.x, 2 * x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(p.y, 2 * y, rtol=0, atol=1e-12)
    # Just inside the inner boundary, within the tolerance: folded, not flagged.
    q = inverse(0.0, -(inner - 0.5 * FULL_EXTENSION_TOL), lt, ls)
    assert not q.clamped
    assert q.knee == -np.pi


@pytest.mark.parametrize(("lt", "ls"), LEGS, ids=LEG_IDS)
@pytest.mark.parametrize(("x", "y"), [(0.0, 0.0), (-0.0, 0.0), (0.0, -0.0), (-0.0, -0.0)])
def test_target_at_the_hip_is_straight_down(lt, ls, x, y):
    inner = abs(lt - ls)
    q = inverse(x, y, lt, ls)
    assert q.knee == -np.pi
    assert bool(q.clamped) == (inner > 0)
    assert q.excess == -inner
    p = forward(q.hip, q.knee, lt, ls)
    assert (p.x, p.y) == pytest.approx((0.0, -inner), abs=1e-15)  # along "straight down"
    assert q.hip == (0.0 if lt >= ls else np.pi)  # thigh down, or up when it is shorter


@pytest.mark.parametrize("x", [0.0, -0.0, -1e-300, -1e-17])
def test_leg_straight_up_has_hip_pi(x):
    """atan2 gives -pi for x = -0 or a tiny x < 0 above the hip; the hip is kept in (-pi, pi]."""
    q = inverse(x, 1.0, 0.4, 0.4)
    assert q.hip == np.pi
    assert q.knee == 0.0


@settings(max_examples=300, deadline=None)
@given(
    x=st.floats(-1e100, 1e100),  # m; far beyond any leg, short of overflow in hypot
    y=st.floats(-1e100, 1e100),
    lt=st.floats(1e-3, 10.0),
    ls=st.floats(1e-3, 10.0),
)
def test_never_nan_and_flags_match_the_annulus(x, y, lt, ls):
    q = inverse(x, y, lt, ls)
    assert np.isfinite(q.hip) and np.isfinite(q.knee)
    assert -np.pi <= q.knee <= 0.0
    assert -np.pi < q.hip <= np.pi
    r, reach, inner = np.hypot(x, y), lt + ls, abs(lt - ls)
    expected = r - reach if r > reach else (r - inner if r < inner else 0.0)
    assert q.excess == expected
    assert bool(q.clamped) == (abs(expected) > FULL_EXTENSION_TOL)


# --- shapes and broadcasting ------------------------------------------------------------


def test_scalar_inputs_give_scalars():
    q = inverse(0.1, -0.7, 0.42875, 0.4305)
    assert all(np.ndim(v) == 0 for v in q)
    assert isinstance(q.clamped, np.bool_)
    p = forward(0.1, -0.2, 0.42875, 0.4305)
    assert np.ndim(p.x) == 0 and np.ndim(p.y) == 0
    assert jacobian(0.1, -0.2, 0.42875, 0.4305).shape == (2, 2)


def test_broadcasting_substeps_by_legs():
    rng = np.random.default_rng(1)
    thigh = np.array([0.42875, 0.40])  # per leg
    shank = 0.4305
    hip = rng.uniform(-1, 1, (20, 2))
    knee = rng.uniform(-2, 0, (20, 1))  # broadcasts over the legs
    p = forward(hip, knee, thigh, shank)
    assert p.x.shape == p.y.shape == (20, 2)
    q = inverse(p.x, p.y, thigh, shank)
    assert all(np.shape(v) == (20, 2) for v in q)
    # |knee| >= 0.25 rad here: well-conditioned, round-off ~1e-15 rad.
    np.testing.assert_allclose(q.hip, hip, atol=1e-9)
    np.testing.assert_allclose(q.knee, np.broadcast_to(knee, (20, 2)), atol=1e-9)
    # Each element equals its own scalar call.
    for i, j in [(0, 0), (7, 1), (19, 1)]:
        qs = inverse(float(p.x[i, j]), float(p.y[i, j]), float(thigh[j]), shank)
        assert (qs.hip, qs.knee) == (q.hip[i, j], q.knee[i, j])
    assert jacobian(hip, knee, thigh, shank).shape == (20, 2, 2, 2)
    assert inverse(np.zeros(5), -0.5, 0.42875, 0.4305).hip.shape == (5,)


def test_integer_and_list_inputs():
    q = inverse([0, 1], [-1, 0], 1, 1)  # equilateral triangles: 60 degrees at the hip
    # A few ulp of angles up to 2.6 rad (ulp 4.4e-16).
    np.testing.assert_allclose(q.hip, [np.pi / 3, np.pi / 2 + np.pi / 3], atol=1e-15)
    np.testing.assert_allclose(q.knee, [-2 * np.pi / 3, -2 * np.pi / 3], atol=1e-15)


# --- Jacobian ---------------------------------------------------------------------------


@pytest.mark.parametrize(("lt", "ls"), LEGS, ids=LEG_IDS)
def test_jacobian_matches_finite_differences(lt, ls):
    rng = np.random.default_rng(5)
    hip = rng.uniform(-np.pi / 2, np.pi / 2, 50)
    knee = rng.uniform(KNEE_MIN, 0, 50)
    jac = jacobian(hip, knee, lt, ls)
    h = 1e-6  # central differences: truncation ~h^2 ~ 1e-12, round-off ~eps / h ~ 1e-10 m/rad
    d_hip = np.stack(forward(hip + h, knee, lt, ls)) - np.stack(forward(hip - h, knee, lt, ls))
    d_knee = np.stack(forward(hip, knee + h, lt, ls)) - np.stack(forward(hip, knee - h, lt, ls))
    np.testing.assert_allclose(jac[:, :, 0], d_hip.T / (2 * h), atol=1e-8)
    np.testing.assert_allclose(jac[:, :, 1], d_knee.T / (2 * h), atol=1e-8)
    # LAPACK's 2x2 determinant of entries <= 0.86 m: a few ulp, on any kernel.
    np.testing.assert_allclose(np.linalg.det(jac), lt * ls * np.sin(knee), atol=1e-14)


def test_jacobian_straight_leg_is_singular():
    jac = jacobian(0.0, 0.0, 0.42875, 0.4305)
    np.testing.assert_allclose(jac, [[0.42875 + 0.4305, 0.4305], [0.0, 0.0]], atol=1e-16)
    assert np.linalg.det(jac) == 0.0


# --- invalid input ----------------------------------------------------------------------


@pytest.mark.parametrize("bad", [-0.4, 0.0, np.inf, np.nan, [0.4, -0.1], "long"])
@pytest.mark.parametrize("name", ["thigh", "shank"])
def test_bad_lengths_raise(name, bad):
    lengths = {"thigh": 0.42875, "shank": 0.4305, name: bad}
    expected = rf"{name} must be (numbers \()?> 0 m\)?, got"
    with pytest.raises(ValueError, match=expected):
        inverse(0.0, -0.5, **lengths)
    with pytest.raises(ValueError, match=expected):
        forward(0.0, 0.0, **lengths)
    with pytest.raises(ValueError, match=expected):
        jacobian(0.0, 0.0, **lengths)


def test_bad_length_message_shows_the_value():
    with pytest.raises(ValueError, match=r"^thigh must be > 0 m, got -0\.4$"):
        inverse(0.0, -0.5, -0.4, 0.4305)
    with pytest.raises(ValueError, match=r"got -0\.1 at index \(1,\)$"):
        inverse(0.0, -0.5, 0.4, np.array([0.4, -0.1]))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, [0.0, np.nan], None])
def test_non_finite_inputs_raise(bad):
    lengths = {"thigh": 0.42875, "shank": 0.4305}
    with pytest.raises(ValueError, match="^x must be finite"):
        inverse(bad, -0.5, **lengths)
    with pytest.raises(ValueError, match="^y must be finite"):
        inverse(0.0, bad, **lengths)
    for func in (forward, jacobian):
        with pytest.raises(ValueError, match="^hip must be finite"):
            func(bad, 0.0, **lengths)
        with pytest.raises(ValueError, match="^knee must be finite"):
            func(0.0, bad, **lengths)
