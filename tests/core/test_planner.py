"""Tests for exoped_env.core.planner: T_x and T_y of Kazemi & Ozgoli, eqs. (4)-(21)."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import Polynomial

from exoped_env.core import peak, planner, planner_batch
from exoped_env.core.peak import PeakWeight, peak_weight, peak_weight_from_state
from exoped_env.core.planner import tx_jerk, tx_step, tx_trajectory, ty_jerk, ty_step, ty_trajectory

FIVE_8_FACTORIAL = 5 * math.factorial(8)  # 201600, eqs. (20, k) and (21)


# ----------------------------------------------------------------------------- helpers


def _plan(state, final, remaining, bump=0.0):
    """Planned polynomial in tau = t / T, solved from its six boundary conditions.

    Independent of the module's Hermite basis: ``bump`` is the tau^6 coefficient
    (k T^6 / 1440 for T_y, 0 for T_x) and c0..c5 come from a linear solve.
    """
    x0, v0, a0 = (float(c) for c in state)
    xf, vf, af = (float(c) for c in final)
    T = float(remaining)
    lhs = np.array(
        [
            [1, 0, 0, 0, 0, 0],
            [0, 1, 0, 0, 0, 0],
            [0, 0, 2, 0, 0, 0],
            [1, 1, 1, 1, 1, 1],
            [0, 1, 2, 3, 4, 5],
            [0, 0, 2, 6, 12, 20],
        ],
        dtype=float,
    )
    rhs = [x0, v0 * T, a0 * T * T, xf - bump, vf * T - 6 * bump, af * T * T - 30 * bump]
    return Polynomial(np.append(np.linalg.solve(lhs, rhs), bump))


def _max_rates(plan, remaining, horizon, samples=65):
    """max |velocity|, |acceleration|, |jerk| of ``plan`` over [0, horizon] (s)."""
    tau = np.linspace(0.0, horizon / remaining, samples)
    return np.array(
        [np.abs(plan.deriv(n)(tau)).max() / remaining**n for n in (1, 2, 3)],
    )


def _assert_step_within_rates(before, after, plan, remaining, dt):
    """Each of x, v, a moves by at most (max of its derivative over the step) * step time."""
    horizon = min(dt, remaining)
    bound = _max_rates(plan, remaining, horizon) * horizon
    change = np.abs(np.asarray(after) - np.asarray(before))
    # slack: the 65-sample max vs the true one, round-off of the state and of _plan's solve
    slack = 1e-6 * bound + 1e-9 * np.maximum(np.abs(before), np.abs(after)) + 1e-12
    assert np.all(change <= bound + slack), (change, bound)


def _dense_peak(state, y_final, k, remaining, samples=20001):
    """Maximum of y over [0, remaining]: dense samples, then a parabola through the best three.

    Independent of the module's peak search; works on batches.
    """
    t = np.linspace(0.0, 1.0, samples).reshape((-1,) + (1,) * np.ndim(remaining))
    y = ty_trajectory(state, y_final, k, remaining, t * remaining)[..., 0]
    best = y.argmax(0)
    inside = (best > 0) & (best < samples - 1)
    index = np.clip(best, 1, samples - 2)[None]
    left, mid, right = (np.take_along_axis(y, index + d, 0)[0] for d in (-1, 0, 1))
    curvature = 2 * mid - left - right
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = mid + (right - left) ** 2 / (8 * curvature)
    vertex = np.where(inside & (curvature > 0), vertex, mid)
    return np.maximum(y.max(0), vertex)


def _eq6_open_loop(state, target, remaining, s):
    """Lemma 1 integrated: v_x(s) = a s^2 - b s + c with a, b, c of eq. (6), exactly."""
    x0, v0, a0 = (Fraction(float(c)) for c in state)
    xf, vf, af = (Fraction(float(c)) for c in target)
    T, s = Fraction(float(remaining)), Fraction(float(s))
    a = 360 * (xf - x0) / T**5 - 180 * (vf + v0) / T**4 + 30 * (af - a0) / T**3
    b = 360 * (xf - x0) / T**4 - 24 * (7 * vf + 8 * v0) / T**3 + 12 * (2 * af - 3 * a0) / T**2
    c = 60 * (xf - x0) / T**3 - 12 * (2 * vf + 3 * v0) / T**2 + 3 * (af - 3 * a0) / T
    x = x0 + v0 * s + a0 * s**2 / 2 + c * s**3 / 6 - b * s**4 / 24 + a * s**5 / 60
    v = v0 + a0 * s + c * s**2 / 2 - b * s**3 / 6 + a * s**4 / 12
    acc = a0 + c * s - b * s**2 / 2 + a * s**3 / 3
    return np.array([float(x), float(v), float(acc)])


def _eq15_open_loop(state, y_final, k, remaining, s):
    """Lemma 2 integrated: v_y(s) = k s^3/12 - a s^2 + b s - c with eq. (15), exactly."""
    y0, v0, a0 = (Fraction(float(c)) for c in state)
    yf, k = Fraction(float(y_final)), Fraction(float(k))
    T, s = Fraction(float(remaining)), Fraction(float(s))
    a = 360 * (y0 - yf) / T**5 + 180 * v0 / T**4 + 30 * a0 / T**3 + k * T / 8
    b = 360 * (y0 - yf) / T**4 + 192 * v0 / T**3 + 36 * a0 / T**2 + k * T**2 / 20
    c = 60 * (y0 - yf) / T**3 + 36 * v0 / T**2 + 9 * a0 / T + k * T**3 / 240
    y = y0 + v0 * s + a0 * s**2 / 2 - c * s**3 / 6 + b * s**4 / 24 - a * s**5 / 60
    y += k * s**6 / 1440
    v = v0 + a0 * s - c * s**2 / 2 + b * s**3 / 6 - a * s**4 / 12 + k * s**5 / 240
    acc = a0 - c * s + b * s**2 / 2 - a * s**3 / 3 + k * s**4 / 48
    return np.array([float(y), float(v), float(acc)])


def _gauss_integral(values_at, remaining, nodes=8):
    """Integral over [0, remaining] of the position, exact for polynomials of degree < 16."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    t = 0.5 * remaining * (x + 1.0)
    return 0.5 * remaining * np.dot(w, values_at(t)[..., 0])


# ------------------------------------------------------------------- closed forms (Fig. 10)


def test_fig10_closed_loop_lands_on_target():
    """Fig. 10: [0 0 0] to [2 1 1] at t_f = 5, re-planned every 1 ms."""
    dt, target, state = 0.001, np.array([2.0, 1.0, 1.0]), np.zeros(3)
    for i in range(5000):
        state = tx_step(state, target, 5.0 - i * dt, dt)
    # Re-planned every tick: the last plan lands on the target to round-off of an O(1) state.
    np.testing.assert_allclose(state, target, rtol=0, atol=1e-9)


def test_tx_closed_loop_equals_lemma1_open_loop():
    """Fixed parameters: stepping eq. (10) reproduces eq. (6) integrated (Bellman)."""
    rng = np.random.default_rng(1)
    start, target, dt, T = rng.normal(size=3), rng.normal(size=3), 0.002, 1.3
    state = start
    # 600 re-plans of an O(10) state, each rounding at ~1e-15; one evaluation: ~1e-14.
    for i in range(1, 600):
        state = tx_step(state, target, T - (i - 1) * dt, dt)
        open_loop = _eq6_open_loop(start, target, T, i * dt)
        np.testing.assert_allclose(state, open_loop, rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            tx_trajectory(start, target, T, i * dt), open_loop, rtol=0, atol=1e-12
        )


def test_ty_closed_loop_equals_lemma2_open_loop():
    """Fixed parameters: stepping eq. (18) reproduces eq. (15) integrated (Bellman)."""
    rng = np.random.default_rng(2)
    start, y_final, k, dt, T = rng.normal(size=3), 0.3, -2500.0, 0.002, 0.9
    state = start
    # 450 re-plans of an O(10) state, each rounding at ~1e-15.
    for i in range(1, 450):
        state = ty_step(state, y_final, k, T - (i - 1) * dt, dt)
        open_loop = _eq15_open_loop(start, y_final, k, T, i * dt)
        np.testing.assert_allclose(state, open_loop, rtol=0, atol=1e-9)
    end = ty_step(state, y_final, k, T - 449 * dt, 2 * dt)  # remaining <= dt: lands
    np.testing.assert_array_equal(end, [y_final, 0.0, 0.0])


@pytest.mark.parametrize("remaining", [1e-9, 1e-3, 1.0, 100.0])
def test_tx_trajectory_accurate_for_tiny_and_large_remaining(remaining):
    """The normalised-time form matches exact rational arithmetic of eq. (6).

    Inputs are O(1) in the natural units (m, m/T, m/T^2); so must the errors be: Hermite
    coefficients up to 15 summed twice (combine, Horner) give up to ~250 eps, below 1e-13.
    """
    rng = np.random.default_rng(3)
    natural = np.array([1.0, 1.0 / remaining, 1.0 / remaining**2])
    start, target = rng.normal(size=3) * natural, rng.normal(size=3) * natural
    for fraction in (0.0, 0.1, 0.5, 0.97):
        exact = _eq6_open_loop(start, target, remaining, fraction * remaining)
        got = tx_trajectory(start, target, remaining, fraction * remaining)
        assert np.all(np.abs(got - exact) / natural < 1e-13), (got - exact) / natural


@pytest.mark.parametrize("remaining", [1e-9, 0.5, 100.0])
def test_ty_trajectory_accurate_for_tiny_and_large_remaining(remaining):
    # As for T_x: ~1e2 eps in natural units.
    rng = np.random.default_rng(4)
    natural = np.array([1.0, 1.0 / remaining, 1.0 / remaining**2])
    start, k = rng.normal(size=3) * natural, -1e3 / remaining**6
    for fraction in (0.0, 0.3, 0.5, 0.99):
        exact = _eq15_open_loop(start, 0.2, k, remaining, fraction * remaining)
        got = ty_trajectory(start, 0.2, k, remaining, fraction * remaining)
        assert np.all(np.abs(got - exact) / natural < 1e-13), (got - exact) / natural


def test_boundary_values_exact():
    """t = 0 gives the current state; t >= remaining gives exactly the target."""
    state, target, T = np.array([0.3, -1.2, 4.0]), np.array([2.0, 1.0, 1.0]), 0.7
    # (v0 T) / T and (a0 T^2) / T^2 come back to a few ulp
    np.testing.assert_allclose(tx_trajectory(state, target, T, 0.0), state, rtol=1e-15)
    for t in (T, T + 1e-12, 3.0):
        np.testing.assert_array_equal(tx_trajectory(state, target, T, t), target)
        np.testing.assert_array_equal(ty_trajectory(state, 0.5, -7.0, T, t), [0.5, 0, 0])
    np.testing.assert_array_equal(tx_step(state, target, 0.0005, 0.001), target)
    np.testing.assert_array_equal(tx_step(state, target, 0.0, 0.001), target)
    np.testing.assert_array_equal(ty_step(state, 0.5, -7.0, 0.001, 0.001), [0.5, 0, 0])


# ------------------------------------------------------------ feedback laws (eq. 10, 18)


def test_initial_jerk_of_the_polynomials_is_eq10_and_eq18():
    """Fit the module's trajectories with a sextic in tau; y'''(0) / T^3 is the printed law."""
    rng = np.random.default_rng(5)
    tau = np.linspace(0.0, 1.0, 15)
    for _ in range(20):
        state, target, T = rng.normal(size=3), rng.normal(size=3), rng.uniform(0.2, 3.0)
        k, y_final = -rng.uniform(0.0, 1e3), rng.normal()
        x = tx_trajectory(state, target, T, tau * T)[:, 0]
        y = ty_trajectory(state, y_final, k, T, tau * T)[:, 0]
        for positions, law in ((x, tx_jerk(state, target, T)), (y, ty_jerk(state, y_final, k, T))):
            fit = Polynomial.fit(tau, positions, 6, domain=[0, 1], window=[0, 1])
            # least squares (LAPACK, cond ~2e4), differentiated thrice: ~1e-12 relative
            assert fit.deriv(3)(0.0) / T**3 == pytest.approx(law, rel=1e-7, abs=1e-7)


def test_pontryagin_solution_matches_printed_formulas_and_module():
    """Solve (9) and (17) with sympy; compare with eqs. (6), (10), (15), (18), (21)."""
    sp = pytest.importorskip("sympy")
    s, T, k = sp.symbols("s T k", positive=True)
    x0, v0, a0, xf, vf, af = sp.symbols("x0 v0 a0 x_f v_f a_f", real=True)
    alpha = sp.symbols("alpha1:4", real=True)
    # (17): p1' = -k, p2' = -p1, p3' = -p2, u = -p3/2; k = 0 gives (9).
    p1 = -k * s + alpha[0]
    p2 = alpha[1] - sp.integrate(p1, (s, 0, s))
    p3 = alpha[2] - sp.integrate(p2, (s, 0, s))
    u = -p3 / 2

    def optimum(weight, final):
        jerk = u.subs(k, weight)
        acc = a0 + sp.integrate(jerk, (s, 0, s))
        vel = v0 + sp.integrate(acc, (s, 0, s))
        pos = x0 + sp.integrate(vel, (s, 0, s))
        ends = [sp.Eq(f.subs(s, T), g) for f, g in zip((pos, vel, acc), final, strict=True)]
        solution = sp.solve(ends, alpha, dict=True)[0]
        return [sp.expand(e.subs(solution)) for e in (jerk, pos, vel, acc)]

    jerk_x, pos_x, vel_x, acc_x = optimum(0, (xf, vf, af))
    a = 360 * (xf - x0) / T**5 - 180 * (vf + v0) / T**4 + 30 * (af - a0) / T**3
    b = 360 * (xf - x0) / T**4 - 24 * (7 * vf + 8 * v0) / T**3 + 12 * (2 * af - 3 * a0) / T**2
    c = 60 * (xf - x0) / T**3 - 12 * (2 * vf + 3 * v0) / T**2 + 3 * (af - 3 * a0) / T
    assert sp.simplify(jerk_x - (a * s**2 - b * s + c)) == 0  # eq. (6)
    eq10 = 60 * (xf - x0) / T**3 - 12 * (2 * vf + 3 * v0) / T**2 + 3 * (af - 3 * a0) / T
    assert sp.simplify(jerk_x.subs(s, 0) - eq10) == 0  # eq. (10) = (6) at t0 = t

    jerk_y, pos_y, vel_y, acc_y = optimum(k, (xf, 0, 0))
    a = 360 * (x0 - xf) / T**5 + 180 * v0 / T**4 + 30 * a0 / T**3 + k * T / 8
    b = 360 * (x0 - xf) / T**4 + 192 * v0 / T**3 + 36 * a0 / T**2 + k * T**2 / 20
    c = 60 * (x0 - xf) / T**3 + 36 * v0 / T**2 + 9 * a0 / T + k * T**3 / 240
    assert sp.simplify(jerk_y - (k * s**3 / 12 - a * s**2 + b * s - c)) == 0  # eq. (15)
    eq18 = 60 * (xf - x0) / T**3 - 36 * v0 / T**2 - 9 * a0 / T - k * T**3 / 240
    assert sp.simplify(jerk_y.subs(s, 0) - eq18) == 0  # eq. (18)
    assert sp.Poly(pos_y, s).coeff_monomial(s**6) == k / 1440
    area = sp.integrate(pos_y, (s, 0, T)) - sp.integrate(pos_y.subs(k, 0), (s, 0, T))
    assert sp.simplify(area + k * T**7 / FIVE_8_FACTORIAL) == 0  # eq. (21)

    values = {x0: 0.3, v0: -0.8, a0: 2.5, xf: 1.1, vf: 0.4, af: -1.5, T: 0.8, k: -900.0}
    for offset in (0.0, 0.2, 0.55):
        point = {**values, s: offset}
        x_ref = [float(e.subs(point)) for e in (pos_x, vel_x, acc_x)]
        y_ref = [float(e.subs(point)) for e in (pos_y, vel_y, acc_y)]
        state, target = [0.3, -0.8, 2.5], [1.1, 0.4, -1.5]
        # exact expressions against round-off of values up to O(100): ~1e-14
        np.testing.assert_allclose(tx_trajectory(state, target, 0.8, offset), x_ref, atol=1e-12)
        np.testing.assert_allclose(
            ty_trajectory(state, 1.1, -900.0, 0.8, offset), y_ref, atol=1e-11
        )


# ---------------------------------------------------------- changing parameters (Fig. 11)


def test_fig11_changing_target_and_final_time_is_continuous():
    """Fig. 11: target [2 1 1] -> [1 -0.5 -1] at t = 2, t_f 5 -> 4 at t = 3."""
    dt, state = 0.001, np.zeros(3)
    acc_jumps_at_changes = []
    for i in range(4000):
        target = np.array([2.0, 1.0, 1.0]) if i < 2000 else np.array([1.0, -0.5, -1.0])
        remaining = (5.0 if i < 3000 else 4.0) - i * dt
        plan = _plan(state, target, remaining)
        if remaining > 0.01:  # u of eq. (10) is the plan's initial jerk
            # c3 of _plan's 6x6 solve (LAPACK, cond 8e2): ~1e-13 of the boundary values
            assert plan.deriv(3)(0.0) / remaining**3 == pytest.approx(
                tx_jerk(state, target, remaining), rel=1e-9, abs=1e-9
            )
        new = tx_step(state, target, remaining, dt)
        _assert_step_within_rates(state, new, plan, remaining, dt)
        if i in (2000, 3000):
            acc_jumps_at_changes.append(abs(new[2] - state[2]))
        state = new
    # the last tick lands (remaining <= dt) or re-plans to round-off of an O(1) state
    np.testing.assert_allclose(state, [1.0, -0.5, -1.0], rtol=0, atol=1e-9)
    assert max(acc_jumps_at_changes) < 0.05  # a zero-order planner would jump by O(1)


def _random_walk(rng, step, start, make_target, ticks=3000):
    """Closed loop under a random parameter change every tick, with t_f shrinking to ~0.

    Yields (state, new_state, target, remaining, dt) per tick.
    """
    state, remaining = start, rng.uniform(0.5, 2.0)
    target = make_target(None)
    for _ in range(ticks):
        target = make_target(target)
        remaining = max(remaining + rng.normal(0.0, 0.2) * min(remaining, 0.01), 0.0)
        if 1e-11 < remaining < 5e-3:
            dt = remaining * rng.uniform(0.05, 0.95)  # approach t_f geometrically
        else:
            dt = 1e-3
        new = step(state, target, remaining, dt)
        yield state, new, target, remaining, dt
        state, remaining = new, remaining - dt
        if remaining <= 0.0:
            return


@pytest.mark.parametrize("seed", range(4))
def test_tx_random_changes_every_tick_stay_continuous_and_finite(seed):
    rng = np.random.default_rng(seed)

    def make_target(previous):
        return rng.normal(size=3) if previous is None else previous + rng.normal(0, 0.05, 3)

    smallest, ticks = np.inf, 0
    for state, new, target, remaining, dt in _random_walk(
        rng, tx_step, rng.normal(size=3), make_target
    ):
        assert np.all(np.isfinite(new))
        if remaining > 0.0:
            _assert_step_within_rates(state, new, _plan(state, target, remaining), remaining, dt)
        if remaining <= dt:
            np.testing.assert_array_equal(new, target)
        smallest, ticks = min(smallest, remaining), ticks + 1
    assert ticks > 50 and smallest < 1e-6  # the walk did reach tiny remaining times


@pytest.mark.parametrize("seed", range(4))
def test_ty_random_changes_every_tick_stay_continuous_and_finite(seed):
    rng = np.random.default_rng(100 + seed)

    def make_target(previous):
        y_final = rng.normal() if previous is None else previous[0] + rng.normal(0, 0.02)
        return y_final, -rng.uniform(0.0, 2e3)  # (y_final, k)

    def step(state, target, remaining, dt):
        return ty_step(state, *target, remaining, dt)

    smallest, ticks = np.inf, 0
    for state, new, (y_final, k), remaining, dt in _random_walk(
        rng, step, rng.normal(size=3), make_target
    ):
        assert np.all(np.isfinite(new))
        if remaining > 0.0:
            plan = _plan(state, (y_final, 0, 0), remaining, k * remaining**6 / 1440)
            _assert_step_within_rates(state, new, plan, remaining, dt)
        if remaining <= dt:
            np.testing.assert_array_equal(new, [y_final, 0.0, 0.0])
        smallest, ticks = min(smallest, remaining), ticks + 1
    assert ticks > 50 and smallest < 1e-6


# -------------------------------------------------------------- peak weight (eq. 20, 21)


@pytest.mark.parametrize("duration", [0.5, 1.2, 4.0])
def test_eq20_paper_overshoots_symmetric_step_by_9_4_percent(duration):
    """NOTES: with y0 = y_f = 0 the printed k gives a peak of 70/64 Hs = 1.094 Hs."""
    hs = 0.1
    k = peak_weight(duration, 0.0, hs, 0.0, method="paper")
    assert k == pytest.approx(-FIVE_8_FACTORIAL * hs / (2 * duration**6))
    # dense samples (spacing 5e-5 T) and a parabola through the top three: ~1e-13
    assert _dense_peak([0, 0, 0], 0.0, k, duration) / hs == pytest.approx(70 / 64, rel=1e-9)


def test_eq20_paper_undershoots_asymmetric_step():
    """NOTES: y0 = 0, yp = 0.1, yf = 0.09 peaks at about 0.0902 (10 % too low)."""
    k = peak_weight(1.0, 0.0, 0.1, 0.09, method="paper")
    assert k == pytest.approx(-FIVE_8_FACTORIAL * 0.001 / 0.11)
    assert _dense_peak([0, 0, 0], 0.09, k, 1.0) == pytest.approx(0.0902, abs=1e-4)  # NOTES' digits


def test_peak_weight_zero_over_zero_gives_zero():
    """(20, k) is 0/0 for the stance ankle (y_peak = y0 = y_final)."""
    for method in ("paper", "exact"):
        k = peak_weight(np.array([1.0, 2.0]), 0.05, 0.05, 0.05, method=method)
        np.testing.assert_array_equal(k, [0.0, 0.0])


@settings(max_examples=60, deadline=None)
@given(
    duration=st.floats(0.05, 20.0),
    y0=st.floats(-1.0, 1.0),
    offset=st.floats(-1.0, 1.0),
    rise=st.floats(1e-3, 1.0),
)
def test_peak_weight_exact_hits_the_peak(duration, y0, offset, rise):
    """From rest at y0 the trajectory peaks at y_peak within 0.1 %."""
    y_final = y0 + offset
    y_peak = max(y0, y_final) + rise
    k = peak_weight(duration, y0, y_peak, y_final)
    assert k < 0
    peak = _dense_peak([y0, 0, 0], y_final, k, duration)
    assert abs(peak - y_peak) <= 1e-3 * (y_peak - min(y0, y_final))


def test_peak_weight_exact_vectorised_and_no_bump_cases():
    rng = np.random.default_rng(6)
    n = 50
    duration = rng.uniform(0.3, 5.0, n)
    y0 = rng.uniform(-0.2, 0.2, n)
    y_final = rng.uniform(-0.2, 0.2, n)
    y_peak = np.maximum(y0, y_final) + rng.uniform(-0.05, 0.3, n)
    k = peak_weight(duration, y0, y_peak, y_final)
    assert k.shape == (n,)
    state = np.stack([y0, np.zeros(n), np.zeros(n)], -1)
    peak = _dense_peak(state, y_final, k, duration)
    needs_bump = y_peak > np.maximum(y0, y_final)
    assert needs_bump.sum() > 30 and (~needs_bump).sum() > 3
    scale = y_peak - np.minimum(y0, y_final)
    # the search's accepted peak error, 0.1 % (peak._PEAK_RTOL)
    np.testing.assert_array_less(np.abs(peak - y_peak)[needs_bump], 1e-3 * scale[needs_bump])
    np.testing.assert_array_equal(k[~needs_bump], 0.0)  # no bump needed: k = 0
    # One mechanism: the exact method is peak_weight_from_state from rest.
    np.testing.assert_array_equal(k, peak_weight_from_state(state, y_peak, y_final, duration).k)


def test_peak_weight_exact_is_zero_when_the_peak_is_an_end_point():
    """y_peak = max(y0, y_final): the plain quintic already peaks there, k = 0 exactly."""
    rng = np.random.default_rng(10)
    y0, y_final = rng.uniform(-1.0, 1.0, (2, 500))
    k = peak_weight(rng.uniform(0.1, 5.0, 500), y0, np.maximum(y0, y_final), y_final)
    np.testing.assert_array_equal(k, 0.0)


def test_peak_weight_exact_beats_paper_on_gait_cases():
    """Swing ankle, hip (Table 2, l = 0.86, Ls = 0.6) and the NOTES asymmetric case."""
    l_leg, ls = 0.86, 0.6
    delta_h = l_leg - math.sqrt(l_leg**2 - (ls / 4) ** 2)  # eq. (22)
    cases = [(0.0, 0.1, 0.0), (l_leg - delta_h, l_leg, l_leg - delta_h), (0.0, 0.1, 0.09)]
    for y0, y_peak, y_final in cases:
        errors = {}
        for method in ("paper", "exact"):
            k = peak_weight(1.2, y0, y_peak, y_final, method=method)
            errors[method] = abs(_dense_peak([y0, 0, 0], y_final, k, 1.2) - y_peak)
        assert errors["exact"] <= 1e-3 * (y_peak - min(y0, y_final)) < errors["paper"]


def _mid_swing_states(rng, n):
    """States part-way through swings planned with the exact k, and their stride data."""
    duration = rng.uniform(0.6, 3.0, n)
    y_peak = rng.uniform(0.05, 0.2, n)
    y_final = rng.uniform(-0.02, 0.04, n)
    k = peak_weight(duration, 0.0, y_peak, y_final)
    elapsed = duration * rng.uniform(0.05, 0.9, n)
    state = ty_trajectory(np.zeros(3), y_final, k, duration, elapsed)
    return state, y_final, k, duration - elapsed


def test_peak_weight_from_state_mid_swing_hits_new_peak():
    rng = np.random.default_rng(7)
    state, y_final, _, remaining = _mid_swing_states(rng, 60)
    without = _dense_peak(state, y_final, 0.0, remaining)  # peak with k = 0
    new_peak = np.maximum(without, y_final) + rng.uniform(0.0, 0.15, without.shape)
    result = peak_weight_from_state(state, new_peak, y_final, remaining)
    assert isinstance(result, PeakWeight) and result.k.shape == (60,)
    assert result.reachable.all() and np.all(result.k <= 0)
    peak = _dense_peak(state, y_final, result.k, remaining)
    scale = new_peak - np.minimum(state[:, 0], y_final)
    # the search's accepted peak error, 0.1 % (peak._PEAK_RTOL)
    np.testing.assert_array_less(np.abs(peak - new_peak), 1e-3 * scale)


def test_peak_weight_from_state_keeps_the_current_plan():
    """Re-solving mid-swing for the same peak returns the k already in use."""
    rng = np.random.default_rng(8)
    state, y_final, k, remaining = _mid_swing_states(rng, 40)
    peak_left = _dense_peak(state, y_final, k, remaining)
    before_peak = peak_left > state[:, 0] + 1e-4  # the bump is still ahead
    result = peak_weight_from_state(state, peak_left, y_final, remaining)
    # the solved k is stationary in the peak time (grid and a Newton step): 7e-7 measured
    np.testing.assert_allclose(result.k[before_peak], k[before_peak], rtol=1e-5)


def test_peak_weight_from_state_flags_unreachable_peaks():
    states = np.array(
        [
            [0.15, 0.0, 0.0],  # already above y_peak = 0.1
            [0.05, 1.0, 0.0],  # moving up too fast to stop below 0.1
            [0.08, 0.0, 20.0],  # accelerating up hard
            [0.1, -0.2, 0.0],  # at y_peak, moving down: k = 0 is exact
            [0.02, 0.0, 0.0],  # a bump is needed
        ]
    )
    result = peak_weight_from_state(states, 0.1, 0.0, 0.4)
    np.testing.assert_array_equal(result.reachable, [False, False, False, True, True])
    np.testing.assert_array_equal(result.k[:4], 0.0)
    assert result.k[4] < 0
    assert _dense_peak(states[1], 0.0, 0.0, 0.4) > 0.1  # unreachable indeed
    assert _dense_peak(states[4], 0.0, result.k[4], 0.4) == pytest.approx(0.1, rel=1e-3)  # 0.1 %


@pytest.mark.parametrize("start", [[0.0, 0.0, 0.0], [0.03, 0.4, -2.0]])
def test_eq21_integral_identity(start):
    """The integral of y over the stride changes by exactly -k T^7 / (5 * 8!)."""
    T, y_final, k = 1.7, 0.02, -850.0

    def area(weight):
        return _gauss_integral(lambda t: ty_trajectory(start, y_final, weight, T, t), T)

    # 8-node Gauss (nodes from an eigensolve, a BLAS dot) of a sextic whose tau^6 term is
    # k T^6 / 1440 ~ 14 m: round-off ~1e-14 m s against the 0.17 m s difference
    assert area(k) - area(0.0) == pytest.approx(-k * T**7 / FIVE_8_FACTORIAL, rel=1e-12)


# --------------------------------------------------------------------- shapes and errors


def test_vectorised_shapes():
    rng = np.random.default_rng(9)
    state, target, remaining = rng.normal(size=(6, 3)), rng.normal(size=(6, 3)), rng.random(6)
    t = np.linspace(0.0, 0.02, 20)[:, None]
    out = tx_trajectory(state, target, remaining, t)
    assert out.shape == (20, 6, 3)
    one = tx_trajectory(state[2], target[2], remaining[2], t[7, 0])
    np.testing.assert_array_equal(out[7, 2], one)  # elementwise: the same bits
    assert ty_trajectory(state, 0.1, -5.0, remaining, t).shape == (20, 6, 3)
    assert tx_step(state, target[0], remaining, 0.001).shape == (6, 3)
    assert ty_step(state, rng.random(6), -5.0, remaining, 0.001).shape == (6, 3)
    assert tx_jerk(state, target, remaining + 0.1).shape == (6,)
    assert ty_jerk(state, 0.0, 0.0, remaining + 0.1).shape == (6,)

    scalar = tx_step([0, 0, 0], [2, 1, 1], 5.0, 0.001)
    assert isinstance(scalar, np.ndarray) and scalar.shape == (3,) and scalar.dtype == float
    assert ty_trajectory([0, 0, 0], 1.0, 0.0, 5.0, 1.0).shape == (3,)
    assert np.shape(peak_weight(1.0, 0.0, 0.1, 0.0)) == ()
    assert np.shape(peak_weight_from_state([0, 0, 0], 0.1, 0.0, 1.0).k) == ()
    assert peak_weight(np.ones((2, 3)), 0.0, 0.1, np.zeros(3)).shape == (2, 3)


BAD_INPUTS = [
    (tx_step, ([0, 0, 0], [2, 1, 1], 5.0, -0.5), "dt must be > 0 s, got -0.5"),
    (tx_step, ([0, 0, 0], [2, 1, 1], 5.0, 0.0), "dt must be > 0 s"),
    (tx_step, ([0, np.nan, 0], [2, 1, 1], 5.0, 0.1), "state must be finite"),
    (tx_step, ([0, 0, 0], [2, np.inf, 1], 5.0, 0.1), "target must be finite"),
    (tx_step, ([0, 0], [2, 1, 1], 5.0, 0.1), "state must have a last axis of length 3"),
    (tx_step, ([0, 0, 0], [2, 1, 1], [1.0, -1.0], 0.1), "remaining must be >= 0"),
    (tx_trajectory, ([0, 0, 0], [2, 1, 1], np.nan, 0.1), "remaining must be >= 0 s"),
    (tx_trajectory, ([0, 0, 0], [2, 1, 1], 1.0, [0.1, -0.1]), "t must be >= 0"),
    (ty_step, ([0, 0, 0], np.nan, -1.0, 1.0, 0.1), "y_final must be finite"),
    (ty_step, ([0, 0, 0], 0.0, np.inf, 1.0, 0.1), "k must be finite"),
    (ty_trajectory, ([0, 0, 0], 0.0, -1.0, 1.0, np.inf), "t must be >= 0"),
    (tx_jerk, ([0, 0, 0], [2, 1, 1], 0.0), "remaining must be > 0 s"),
    (ty_jerk, ([0, 0, 0], 0.0, 0.0, -1.0), "remaining must be > 0 s"),
    (peak_weight, (0.0, 0.0, 0.1, 0.0), "duration must be > 0 s, got 0.0"),
    (peak_weight, (1.0, np.nan, 0.1, 0.0), "y0 must be finite"),
    (peak_weight, (1.0, 0.0, np.inf, 0.0), "y_peak must be finite"),
    (peak_weight, (1.0, 0.0, 0.1, 0.0, "trapezoid"), "method must be 'exact' or 'paper'"),
    (peak_weight_from_state, ([0, 0, 0], 0.1, 0.0, -0.1), "remaining must be >= 0 s"),
    (peak_weight_from_state, ([0, 0, 0], 0.1, np.nan, 1.0), "y_final must be finite"),
]


@pytest.mark.parametrize(
    ("function", "args", "message"), BAD_INPUTS, ids=[m.split()[0] for *_, m in BAD_INPUTS]
)
def test_invalid_input_raises_value_error_naming_the_parameter(function, args, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        function(*args)


def test_error_message_locates_bad_element():
    with pytest.raises(ValueError, match=r"got -0.2 at index \(1,\)"):
        tx_step([0, 0, 0], [2, 1, 1], [1.0, -0.2, 3.0], 0.1)


def test_fused_trajectory_is_tx_with_k0_and_ty_with_rest_target():
    rng = np.random.default_rng(11)
    state = rng.normal(size=(6, 3))
    target = rng.normal(size=(6, 3))
    target[3:, 1:] = 0.0  # the y rows: final velocity and acceleration zero
    k = np.concatenate([np.zeros(3), rng.uniform(-500.0, 0.0, 3)])
    remaining = 0.7
    t = np.linspace(0.0, 0.8, 9)[:, None]
    fused = planner.trajectory(state, target, k, remaining, t)
    # the same boundary values through the same _evaluate: the same bits
    np.testing.assert_array_equal(
        fused[:, :3], planner.tx_trajectory(state[:3], target[:3], remaining, t)
    )
    np.testing.assert_array_equal(
        fused[:, 3:], planner.ty_trajectory(state[3:], target[3:, 0], k[3:], remaining, t)
    )
    with pytest.raises(ValueError, match="k"):
        planner.trajectory(state, target, np.full(6, np.nan), remaining, t)


# ------------------------------------------------------------------- batched, row by row


def _batch_inputs(rng, rows, m=6, n=20):
    state = rng.normal(size=(3, rows, m))
    final = rng.normal(size=(rows, m))
    k = np.where(rng.random((rows, m)) < 0.5, 0.0, rng.uniform(-2e3, 0.0, (rows, m)))
    remaining = rng.uniform(0.01, 3.0, rows)
    t = np.sort(rng.uniform(0.0, 3.5, (n, rows)), axis=0)  # some past t_f
    return state, final, k, remaining, t


def test_batched_trajectory_is_the_fused_trajectory():
    """trajectory_batch: the polynomials of trajectory() towards a target at rest."""
    state, final, k, remaining, t = _batch_inputs(np.random.default_rng(12), 9)
    out = planner_batch.trajectory_batch(state, final, k, remaining, t)  # (n, 3, rows, m)
    target = np.stack([final, np.zeros_like(final), np.zeros_like(final)], -1)
    for row in range(9):
        expected = planner.trajectory(
            state[:, row].T, target[row], k[row], remaining[row], t[:, row, None]
        )  # (n, m, 3)
        scale = 1.0 + np.abs(expected).max(axis=0)  # per coordinate and derivative
        # planner_batch's own evaluation of the same polynomials: round-off of that scale
        error = np.abs(out[:, :, row].transpose(0, 2, 1) - expected)
        assert (error <= 1e-12 * scale).all(), error.max()
        late = t[:, row] >= remaining[row]
        np.testing.assert_array_equal(
            out[late, 0, row], np.broadcast_to(final[row], (late.sum(), 6))
        )
        np.testing.assert_array_equal(out[late, 1:, row], 0.0)


def test_batched_planner_rows_do_not_depend_on_the_other_rows():
    """A row gives the same bits alone, in a small batch and in a large one."""
    rng = np.random.default_rng(13)
    state, final, k, remaining, t = _batch_inputs(rng, 37)
    whole = planner_batch.trajectory_batch(state, final, k, remaining, t)
    for rows in (slice(5, 6), slice(3, 11), slice(20, 37)):
        part = planner_batch.trajectory_batch(
            state[:, rows], final[rows], k[rows], remaining[rows], t[:, rows]
        )
        assert (
            np.ascontiguousarray(part).tobytes()
            == np.ascontiguousarray(whole[:, :, rows]).tobytes()
        )
    y = rng.uniform(-0.1, 0.3, (37, 3))
    velocity, acceleration = rng.uniform(-1.0, 1.0, (2, 37, 3))
    y_peak = np.maximum(y, 0.0) + rng.uniform(-0.02, 0.2, (37, 3))
    y_final = rng.uniform(-0.05, 0.05, (37, 3))
    span = rng.uniform(0.05, 3.0, (37, 3))
    k_all, reach_all = peak.peak_weight_batch(y, velocity, acceleration, y_peak, y_final, span)
    assert (k_all < 0).sum() > 20 and (~reach_all).sum() > 3
    for rows in (slice(5, 6), slice(3, 11), slice(20, 37)):
        args = (a[rows].reshape(-1) for a in (y, velocity, acceleration, y_peak, y_final, span))
        k, reachable = peak.peak_weight_batch(*args)
        assert k.tobytes() == k_all[rows].reshape(-1).tobytes()
        np.testing.assert_array_equal(reachable, reach_all[rows].reshape(-1))


def test_peak_weight_from_state_at_the_final_time_is_zero():
    result = peak_weight_from_state([[0.02, 0.5, 1.0], [0.2, 0.0, 0.0]], 0.1, 0.0, [0.0, 0.0])
    np.testing.assert_array_equal(result.k, 0.0)
    np.testing.assert_array_equal(result.reachable, [True, False])  # 0.2 > 0.1 already
