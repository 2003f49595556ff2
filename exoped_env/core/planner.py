"""Real-time minimum-jerk trajectory planners T_x and T_y (Kazemi & Ozgoli, Section III-A/B).

The paper drives each coordinate of each joint with a triple integrator (eq. 4, 13) whose
input is an optimal feedback law: Theorem 1 (eq. 10) for x, Theorem 2 (eq. 18) for y. Both
laws are the initial jerk of the open-loop optimum (Lemma 1, eq. 6; Lemma 2, eq. 15)
re-planned from the current state at every instant (eq. 11, 19). With the target and t_f
held fixed the closed loop therefore follows the open-loop polynomial exactly (Bellman's
principle), so one exact step of the feedback law over ``dt`` is: build that polynomial from
the current state over the remaining time ``T = t_f - t`` and evaluate it at ``dt``. This is
stable up to t = t_f, unlike Euler integration of eq. (10), whose gains grow like 1/T^3.

The polynomials are built in normalised time ``tau = t / T`` on the quintic Hermite basis of
``(x0, v0 T, a0 T^2, x_f, v_f T, a_f T^2)`` and their derivatives are divided by ``T`` and
``T^2``, so they stay accurate for T from 1e-9 s to 100 s:

- T_x (Lemma 1): the minimum-jerk quintic through the current and the target state.
- T_y (Lemma 2): the same quintic towards ``(y_f, 0, 0)`` plus
  ``(k T^6 / 1440) tau^3 (tau - 1)^3``; its t^6 coefficient is k/1440, as eq. (15)
  integrated three times gives, and its initial jerk is the last term of eq. (18).

Conventions: a state is array-like with last axis ``(position, velocity, acceleration)``,
shape ``(3,)`` or ``(..., 3)``; every other argument broadcasts against the batch shape
``state.shape[:-1]``. SI units: m, m/s, m/s^2, s; ``k`` in m/s^6 (eq. 14).

The peak search and the ``_batch`` planners compute element by element (ufuncs, Horner
steps, look-ups in fixed tables; no matrix products, whose rounding can depend on the
matrix's shape), so a row of a batch gives the same bits in a batch of any size: what the
batched gait generator needs.
"""

from __future__ import annotations

import math
from typing import NamedTuple, NoReturn

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "PeakWeight",
    "paper_peak_weight",
    "peak_weight",
    "peak_weight_batch",
    "peak_weight_from_state",
    "trajectory",
    "tx_jerk",
    "tx_step",
    "tx_trajectory",
    "ty_jerk",
    "ty_step",
    "ty_trajectory",
]

FloatArray = NDArray[np.float64]

# Coefficients of tau^0..tau^6 multiplying each boundary value, in the order
# (x0, v0 T, a0 T^2, x_f - x0, v_f T, a_f T^2, k T^6 / 1440). Rows 1-5 are the quintic
# Hermite basis (Lemma 1); the last row is tau^3 (tau - 1)^3 (Lemma 2, the k part).
_POSITION_BASIS = np.array(
    [
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, -6.0, 8.0, -3.0, 0.0],
        [0.0, 0.0, 0.5, -1.5, 1.5, -0.5, 0.0],
        [0.0, 0.0, 0.0, 10.0, -15.0, 6.0, 0.0],
        [0.0, 0.0, 0.0, -4.0, 7.0, -3.0, 0.0],
        [0.0, 0.0, 0.0, 0.5, -1.0, 0.5, 0.0],
        [0.0, 0.0, 0.0, -1.0, 3.0, -3.0, 1.0],
    ]
)
_POWERS = np.arange(7)
_DERIVATIVE_ORDERS = np.arange(3)


def _derivative_basis(basis: FloatArray) -> FloatArray:
    """Coefficients of d/dtau of each row of ``basis`` (same width, zero-padded)."""
    out = np.zeros_like(basis)
    out[:, :-1] = basis[:, 1:] * _POWERS[1:]
    return out


_VELOCITY_BASIS = _derivative_basis(_POSITION_BASIS)
_ACCELERATION_BASIS = _derivative_basis(_VELOCITY_BASIS)
# (7 boundary values, 7 powers * 3 derivatives): boundary @ _STATE_BASIS reshaped to
# (..., 7, 3) holds, for each power of tau, the (position, d/dtau, d2/dtau2) coefficients.
_STATE_BASIS = np.stack([_POSITION_BASIS, _VELOCITY_BASIS, _ACCELERATION_BASIS], -1).reshape(7, 21)
_BUMP_WEIGHT = 1440.0  # t^6 coefficient of the optimal y is k / 1440 (eq. 15 integrated)

# Peak search (peak_weight_from_state): a fixed grid in tau, then a Newton step.
_PEAK_GRID_SIZE = 257
# tau = sin^2(pi u / 2) on a uniform grid in u: points crowd near both ends (spacing
# ~4e-5 there), where a bump that peaks just after now or just before t_f is resolved.
_PEAK_U = np.linspace(0.0, 1.0, _PEAK_GRID_SIZE)
_PEAK_TAU = np.sin(0.5 * np.pi * _PEAK_U) ** 2
_PEAK_RTOL = 1e-3  # accepted peak error, relative to y_peak - min(y_now, y_final)
# Hermite rows 1-3 (multiplying ydot T, yddot T^2, y_final - y; row 0, multiplying y, is 1)
# at every grid point, (3, grid)
_PEAK_HERMITE = _POSITION_BASIS[1:4] @ (_PEAK_TAU[:, None] ** _POWERS).T
# 1 / (tau^3 (tau - 1)^3) at the interior grid points (the bump is < 0 there, 0 at the ends)
_PEAK_INVERSE_BUMP = 1.0 / (_PEAK_TAU[1:-1] ** 3 * (_PEAK_TAU[1:-1] - 1.0) ** 3)


def _peak_start_tables() -> tuple[FloatArray, FloatArray, FloatArray]:
    """Tables of Newton's start, by index of the best interior grid point (ratio's argmax).

    Newton starts from that point, moved off the two ends of the interior so that both
    neighbouring cells lie where b < 0. Returns for each index (last axis): tau there and at
    its two neighbours ``(3, grid - 2)``; the Taylor coefficients there, H^(q) / q! for
    q = 0..5, of the Hermite rows 1-3 ``(3, 6, grid - 2)``; and (b, b', b'', 2 b) of the bump
    b = tau^3 (tau - 1)^3 there ``(4, grid - 2)``.
    """
    point = np.minimum(np.maximum(np.arange(_PEAK_GRID_SIZE - 2), 1), _PEAK_GRID_SIZE - 4) + 1
    tau = _PEAK_TAU[point]
    cells = np.stack([_PEAK_TAU[point - 1], tau, _PEAK_TAU[point + 1]])
    taylor = np.empty((3, 6, tau.size))
    basis = _POSITION_BASIS[1:4, :6]  # degree 5
    for order in range(6):
        powers = tau[:, None] ** np.arange(basis.shape[1])
        taylor[:, order] = (powers @ basis.T).T / math.factorial(order)
        basis = basis[:, 1:] * np.arange(1, basis.shape[1])  # d/dtau
    u, w = tau * (tau - 1.0), 2.0 * tau - 1.0
    bump = np.stack([u**3, 3.0 * u**2 * w, 6.0 * u * (w**2 + u), 2.0 * u**3])
    return cells, taylor, bump


_PEAK_CELLS, _PEAK_TAYLOR, _PEAK_BUMP = _peak_start_tables()

# The batched planner (_trajectory_batch): rows 1, 2, 3 and 6 of the basis (multiplying v0 T,
# a0 T^2, x_f - x0 and k T^6 / 1440) with their tau-derivatives, (4, 7 powers, 3 derivatives,
# 1, 1); row 0 (x0) only adds to the constant term of the position.
_BATCH_BASIS = np.stack([_POSITION_BASIS, _VELOCITY_BASIS, _ACCELERATION_BASIS], -1)[
    [1, 2, 3, 6], :, :, None, None
]


class PeakWeight(NamedTuple):
    """Result of :func:`peak_weight_from_state`.

    Attributes
    ----------
    k : ndarray
        Peak weight of eq. (14) in m/s^6, <= 0. It is 0 where the trajectory with k = 0
        already reaches ``y_peak`` (no bump needed, or none possible).
    reachable : ndarray of bool
        False where the trajectory with k = 0 already rises above ``y_peak`` by more than
        the 0.1 % tolerance, so no k <= 0 can make it peak there.
    """

    k: FloatArray
    reachable: NDArray[np.bool_]


# --------------------------------------------------------------------------- validation


def _bad_value_error(
    name: str, array: FloatArray, ok: NDArray[np.bool_], expected: str
) -> NoReturn:
    index = tuple(int(i) for i in np.unravel_index(int(np.argmin(ok)), array.shape))
    where = f" at index {index}" if array.ndim else ""
    raise ValueError(f"{name} must be {expected}, got {float(array[index])}{where}")


def _finite(name: str, value: ArrayLike, unit: str) -> FloatArray:
    array = np.asarray(value, dtype=float)
    if array.size and not np.isfinite(array).all():
        _bad_value_error(name, array, np.isfinite(array), f"a finite number ({unit})")
    return array


def _time(name: str, value: ArrayLike, strict: bool) -> FloatArray:
    """A finite time in s, checked > 0 (``strict``) or >= 0."""
    array = np.asarray(value, dtype=float)
    if array.size:
        low, high = array.min(), array.max()  # NaN fails both comparisons below
        if not ((low > 0.0 if strict else low >= 0.0) and high < math.inf):
            ok = np.isfinite(array) & (array > 0.0 if strict else array >= 0.0)
            _bad_value_error(name, array, ok, f"a finite number {'>' if strict else '>='} 0 s")
    return array


def _state(name: str, value: ArrayLike) -> FloatArray:
    array = np.asarray(value, dtype=float)
    if array.ndim == 0 or array.shape[-1] != 3:
        raise ValueError(
            f"{name} must have a last axis of length 3 (position, velocity, acceleration), "
            f"got shape {array.shape}"
        )
    if not np.isfinite(array).all():
        _bad_value_error(name, array, np.isfinite(array), "finite (m, m/s, m/s^2)")
    return array


# ------------------------------------------------------------------------------- planning


def _boundary(
    state: FloatArray,
    displacement: ArrayLike,
    final_velocity: ArrayLike,
    final_acceleration: ArrayLike,
    bump: ArrayLike,
    remaining: FloatArray,
    shape: tuple[int, ...],
) -> FloatArray:
    """Boundary values ``(x0, v0 T, a0 T^2, x_f - x0, v_f T, a_f T^2, k T^6/1440)``."""
    squared = remaining * remaining
    boundary = np.empty(shape + (7,))
    boundary[..., 0] = state[..., 0]
    boundary[..., 1] = state[..., 1] * remaining
    boundary[..., 2] = state[..., 2] * squared
    boundary[..., 3] = displacement
    boundary[..., 4] = np.multiply(final_velocity, remaining)
    boundary[..., 5] = np.multiply(final_acceleration, squared)
    boundary[..., 6] = bump
    return boundary


def _evaluate(
    boundary: FloatArray, remaining: FloatArray, final: FloatArray, t: FloatArray
) -> FloatArray:
    """State of the planned polynomial at offsets ``t``; exactly ``final`` for t >= T."""
    safe = np.where(remaining > 0.0, remaining, 1.0)
    coefficients = (boundary @ _STATE_BASIS).reshape(boundary.shape[:-1] + (7, 3))
    coefficients *= (1.0 / safe)[..., None, None] ** _DERIVATIVE_ORDERS  # d/dt = d/dtau / T
    tau = np.minimum(t / safe, 1.0)
    powers = tau[..., None] ** _POWERS
    out = (powers[..., None, :] @ coefficients)[..., 0, :]
    return np.where((t >= remaining)[..., None], final, out)


def tx_trajectory(
    state: ArrayLike, target: ArrayLike, remaining: ArrayLike, t: ArrayLike
) -> FloatArray:
    """Closed-loop motion of T_x (Theorem 1, eq. 10) with target and t_f held fixed.

    This is the minimum-jerk quintic of Lemma 1 (eq. 6, with t0 = now) from ``state`` to
    ``target`` over ``remaining``, evaluated at offsets ``t`` from now.

    Parameters
    ----------
    state : array_like, shape (..., 3)
        Current (x, xdot, xddot).
    target : array_like, shape (..., 3)
        Final (x_f, xdot_f, xddot_f) at t_f.
    remaining : array_like
        t_f - now in s, >= 0.
    t : array_like
        Offsets from now in s, >= 0; broadcasts against the batch shape, e.g. state (6, 3),
        remaining (6,), t (20, 1) give (20, 6, 3).

    Returns
    -------
    ndarray, shape (..., 3)
        (x, xdot, xddot) at each offset; exactly ``target`` where t >= remaining.
    """
    state = _state("state", state)
    target = _state("target", target)
    remaining = _time("remaining", remaining, strict=False)
    t = _time("t", t, strict=False)
    shape = np.broadcast_shapes(state.shape[:-1], target.shape[:-1], remaining.shape)
    boundary = _boundary(
        state, target[..., 0] - state[..., 0], target[..., 1], target[..., 2], 0.0, remaining, shape
    )
    return _evaluate(boundary, remaining, target, t)


def trajectory(
    state: ArrayLike, target: ArrayLike, k: ArrayLike, remaining: ArrayLike, t: ArrayLike
) -> FloatArray:
    """T_x and T_y in one call, for planning many coordinates at once.

    The optimum of the cost (14) from ``state`` to the full target state
    ``(x_f, xdot_f, xddot_f)`` over ``remaining``: the quintic of Lemma 1 plus
    ``(k T^6 / 1440) tau^3 (tau - 1)^3``. With ``k = 0`` it is :func:`tx_trajectory`
    (Theorem 1); with a target of ``(y_f, 0, 0)`` it is :func:`ty_trajectory` (Theorem 2).
    The gait generator plans its six coordinates with one call of this function.

    Parameters are those of :func:`tx_trajectory`, plus ``k`` (m/s^6) broadcasting against
    the batch shape.
    """
    state = _state("state", state)
    target = _state("target", target)
    k = _finite("k", k, "m/s^6")
    remaining = _time("remaining", remaining, strict=False)
    t = _time("t", t, strict=False)
    return _trajectory(state, target, k, remaining, t)


def _trajectory(
    state: FloatArray, target: FloatArray, k: FloatArray, remaining: FloatArray, t: FloatArray
) -> FloatArray:
    """:func:`trajectory` without input checks (for callers that validated their inputs)."""
    shape = np.broadcast_shapes(
        state.shape[:-1], target.shape[:-1], np.shape(k), np.shape(remaining)
    )
    bump = k * remaining**6 / _BUMP_WEIGHT
    boundary = _boundary(
        state,
        target[..., 0] - state[..., 0],
        target[..., 1],
        target[..., 2],
        bump,
        remaining,
        shape,
    )
    return _evaluate(boundary, remaining, np.broadcast_to(target, shape + (3,)), t)


def _trajectory_batch(
    state: FloatArray, final: FloatArray, k: FloatArray, remaining: FloatArray, t: FloatArray
) -> FloatArray:
    """Theorems 1 and 2 with the targets held, for M rows of m coordinates each (no checks).

    ``state`` is ``(3, M, m)`` (position, velocity, acceleration of each coordinate), ``final``
    the final positions ``(M, m)``, reached at rest (every gait target is), ``k`` ``(M, m)``
    (0 for T_x), ``remaining`` the time to t_f of each row ``(M,)``, > 0, and ``t`` the offsets
    from now ``(n, M)``, >= 0. Returns ``(n, 3, M, m)``: position, velocity and acceleration at
    each offset, exactly ``(final, 0, 0)`` from t_f on.

    The polynomials of :func:`_trajectory` (equal to round-off), built and evaluated with
    elementwise ufuncs only (a sum over the fixed basis rows, then Horner steps in tau), so
    that each row gives the same bits whatever the other rows hold and however many there are.
    """
    return _batch_evaluate(_batch_coefficients(state, final, k, remaining), final, remaining, t)


def _batch_coefficients(
    state: FloatArray, final: FloatArray, k: FloatArray, remaining: FloatArray
) -> FloatArray:
    """Coefficients ``(7 powers of tau, 3 derivatives, M, m)`` of :func:`_trajectory_batch`.

    Derivatives are per second (d/dt = d/dtau / T), so that evaluating them at tau gives the
    position, velocity and acceleration at ``t = tau T``.
    """
    span = np.repeat(remaining, final.shape[1]).reshape(final.shape)  # T of every coordinate
    squared = span * span
    # boundary values v0 T, a0 T^2, x_f - x0 and k T^6 / 1440, each (M, m)
    slope = state[1] * span
    curve = state[2] * squared
    rise = final - state[0]
    bump = k * (squared * squared * squared / _BUMP_WEIGHT)
    # a sum over the basis rows, in a fixed order
    coefficients = _BATCH_BASIS[0] * slope
    term = np.empty_like(coefficients)
    for basis, value in (
        (_BATCH_BASIS[1], curve),
        (_BATCH_BASIS[2], rise),
        (_BATCH_BASIS[3], bump),
    ):
        coefficients += np.multiply(basis, value, out=term)
    coefficients[0, 0] += state[0]
    inverse = 1.0 / span
    coefficients[:, 1] *= inverse
    coefficients[:, 2] *= inverse * inverse
    return coefficients


def _batch_evaluate(
    coefficients: FloatArray, final: FloatArray, remaining: FloatArray, t: FloatArray
) -> FloatArray:
    """The polynomials of :func:`_batch_coefficients` at offsets ``t`` ``(n, M)``, Horner steps.

    Returns ``(n, 3, M, m)``; exactly ``(final, 0, 0)`` where ``t >= remaining``.
    """
    n = t.shape[0]
    tau = np.minimum(t * (1.0 / remaining), 1.0)
    tau = np.repeat(tau, final.shape[1]).reshape((n, 1) + final.shape)
    out = coefficients[6] * tau
    for power in range(5, 0, -1):
        out += coefficients[power]
        out *= tau
    out += coefficients[0]
    late = t >= remaining
    if np.count_nonzero(late):  # exactly the final state from t_f on
        rest = np.zeros((3,) + final.shape)
        rest[0] = final
        np.copyto(out, rest, where=late[:, None, :, None])
    return out


def tx_step(state: ArrayLike, target: ArrayLike, remaining: ArrayLike, dt: ArrayLike) -> FloatArray:
    """One exact step of duration ``dt`` of the closed loop (4) + (10).

    Equal to ``tx_trajectory(state, target, remaining, dt)``; where remaining <= dt the new
    state is exactly ``target``. Call it every tick with the current parameters: a change of
    target or t_f between calls keeps position, velocity and acceleration continuous.
    """
    dt = _time("dt", dt, strict=True)
    return tx_trajectory(state, target, remaining, dt)


def ty_trajectory(
    state: ArrayLike, y_final: ArrayLike, k: ArrayLike, remaining: ArrayLike, t: ArrayLike
) -> FloatArray:
    """Closed-loop motion of T_y (Theorem 2, eq. 18) with y_f, k and t_f held fixed.

    This is the optimum of Lemma 2 (eq. 15, t0 = now): the quintic from ``state`` to
    ``(y_final, 0, 0)`` over ``remaining`` plus ``(k T^6 / 1440) tau^3 (tau - 1)^3``.

    Parameters
    ----------
    state : array_like, shape (..., 3)
        Current (y, ydot, yddot).
    y_final : array_like
        Final height y_f in m (final velocity and acceleration are zero).
    k : array_like
        Peak weight of the cost (14) in m/s^6; k < 0 raises a bump (see :func:`peak_weight`).
    remaining : array_like
        t_f - now in s, >= 0.
    t : array_like
        Offsets from now in s, >= 0, broadcasting as in :func:`tx_trajectory`.

    Returns
    -------
    ndarray, shape (..., 3)
        (y, ydot, yddot) at each offset; exactly ``(y_final, 0, 0)`` where t >= remaining.
    """
    state = _state("state", state)
    y_final = _finite("y_final", y_final, "m")
    k = _finite("k", k, "m/s^6")
    remaining = _time("remaining", remaining, strict=False)
    t = _time("t", t, strict=False)
    shape = np.broadcast_shapes(state.shape[:-1], y_final.shape, k.shape, remaining.shape)
    bump = k * remaining**6 / _BUMP_WEIGHT
    boundary = _boundary(state, y_final - state[..., 0], 0.0, 0.0, bump, remaining, shape)
    final = np.zeros(shape + (3,))
    final[..., 0] = y_final
    return _evaluate(boundary, remaining, final, t)


def ty_step(
    state: ArrayLike, y_final: ArrayLike, k: ArrayLike, remaining: ArrayLike, dt: ArrayLike
) -> FloatArray:
    """One exact step of duration ``dt`` of the closed loop (13) + (18).

    Equal to ``ty_trajectory(state, y_final, k, remaining, dt)``; where remaining <= dt the
    new state is exactly ``(y_final, 0, 0)``.
    """
    dt = _time("dt", dt, strict=True)
    return ty_trajectory(state, y_final, k, remaining, dt)


def tx_jerk(state: ArrayLike, target: ArrayLike, remaining: ArrayLike) -> FloatArray:
    """Feedback law u_x of Theorem 1, eq. (10), as printed (m/s^3); needs remaining > 0."""
    state = _state("state", state)
    target = _state("target", target)
    remaining = _time("remaining", remaining, strict=True)
    x, v, a = state[..., 0], state[..., 1], state[..., 2]
    xf, vf, af = target[..., 0], target[..., 1], target[..., 2]
    jerk = (
        60.0 * (xf - x) / remaining**3
        - 12.0 * (2.0 * vf + 3.0 * v) / remaining**2
        + 3.0 * (af - 3.0 * a) / remaining
    )
    return jerk[()]


def ty_jerk(state: ArrayLike, y_final: ArrayLike, k: ArrayLike, remaining: ArrayLike) -> FloatArray:
    """Feedback law u_y of Theorem 2, eq. (18), as printed (m/s^3); needs remaining > 0."""
    state = _state("state", state)
    y_final = _finite("y_final", y_final, "m")
    k = _finite("k", k, "m/s^6")
    remaining = _time("remaining", remaining, strict=True)
    y, v, a = state[..., 0], state[..., 1], state[..., 2]
    jerk = (
        60.0 * (y_final - y) / remaining**3
        - 36.0 * v / remaining**2
        - 9.0 * a / remaining
        - k * remaining**3 / 240.0
    )
    return jerk[()]


# ---------------------------------------------------------------------------- peak weight


def peak_weight_from_state(
    state: ArrayLike, y_peak: ArrayLike, y_final: ArrayLike, remaining: ArrayLike
) -> PeakWeight:
    """The k for which T_y from ``state`` peaks at ``y_peak`` over the rest of the stride.

    Generalises eq. (20, k) to an arbitrary current state (e.g. when the clearance changes
    mid-swing). y is affine in k, y = a(tau) + k b(tau) with b <= 0, so the peak is convex
    and non-increasing in k <= 0 and the answer is k* = max over tau of
    (y_peak - a) / b. That maximum is taken on a fixed grid of 257 points in tau (crowded
    near both ends), then polished by a Newton step on the ratio's stationarity condition:
    the ratio is stationary at its maximum, so the remaining error in tau costs only its
    square (k within ~1e-8 relative, the peak within ~3e-7 of its rise). All of it is
    vectorised, element by element: a fixed number of array operations, no loops.

    Parameters
    ----------
    state : array_like, shape (..., 3)
        Current (y, ydot, yddot).
    y_peak : array_like
        Wanted maximum of y over [now, t_f] in m.
    y_final : array_like
        Final height in m.
    remaining : array_like
        t_f - now in s, >= 0 (k = 0 where it is 0).

    Returns
    -------
    PeakWeight
        ``k`` (m/s^6, <= 0) with the peak within 0.1 % of ``y_peak - min(y_now, y_final)``
        (in practice ~3e-7 or better), and ``reachable``, False where even k = 0 overshoots
        ``y_peak`` by more than that. k = 0 wherever k = 0 already peaks at or above
        ``y_peak``: the smallest bump that does the job.
    """
    state = _state("state", state)
    y_peak = _finite("y_peak", y_peak, "m")
    y_final = _finite("y_final", y_final, "m")
    remaining = _time("remaining", remaining, strict=False)
    k, reachable = _peak_weight(state, y_peak, y_final, remaining)
    return PeakWeight(k[()], reachable[()])


def _peak_weight(
    state: FloatArray, y_peak: FloatArray, y_final: FloatArray, remaining: FloatArray
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """:func:`peak_weight_from_state` without input checks; (k, reachable) as arrays."""
    shape = np.broadcast_shapes(state.shape[:-1], y_peak.shape, y_final.shape, remaining.shape)
    state = np.broadcast_to(state, shape + (3,))
    velocity, acceleration = state[..., 1], state[..., 2]
    remaining = np.broadcast_to(remaining, shape)
    ended = remaining <= 0.0
    if np.count_nonzero(ended):  # at t_f: no rate terms (they scale with T), and k = 0
        velocity = np.where(ended, 0.0, velocity)
        acceleration = np.where(ended, 0.0, acceleration)
        remaining = np.where(ended, 1.0, remaining)
    k, reachable = peak_weight_batch(
        state[..., 0],
        velocity,
        acceleration,
        np.broadcast_to(y_peak, shape),
        np.broadcast_to(y_final, shape),
        remaining,
    )
    return np.where(ended, 0.0, k), reachable


def peak_weight_batch(
    y: FloatArray,
    velocity: FloatArray,
    acceleration: FloatArray,
    y_peak: FloatArray,
    y_final: FloatArray,
    remaining: FloatArray,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """:func:`peak_weight_from_state` for arrays that broadcast together, ``remaining`` > 0.

    ``y``, ``velocity``, ``acceleration`` are the current state (m, m/s, m/s^2). Element by
    element: ufuncs, reductions along the fixed grid axis and look-ups in fixed tables only
    (no matrix products), so each element's (k, reachable) are the same bits in a batch of
    any size and shape.
    """
    squared = remaining * remaining
    # a(tau), the k = 0 part: the quintic of Lemma 1 from (y, ydot, yddot) now to (y_final, 0, 0)
    # at t_f, y + (ydot T) H1 + (yddot T^2) H2 + (y_final - y) H3 on the Hermite rows 1-3.
    slope = (velocity * remaining)[..., None]
    curve = (acceleration * squared)[..., None]
    rise = (y_final - y)[..., None]
    lift = slope * _PEAK_HERMITE[0]  # a - y on the grid
    lift += curve * _PEAK_HERMITE[1]
    lift += rise * _PEAK_HERMITE[2]
    # The end points are exact (and unaffected by k): y now, y_final at t_f.
    peak_without_bump = np.maximum(lift.max(-1) + y, np.maximum(y, y_final))
    tolerance = _PEAK_RTOL * np.abs(y_peak - np.minimum(y, y_final))
    reachable = peak_without_bump <= y_peak + tolerance

    # k* = max over tau of r = (y_peak - a) / b, in units of k T^6 / 1440 (metres): on the
    # interior grid, then from the best grid point one Newton step on r'(tau) = 0, i.e.
    # N = a' b + (y_peak - a) b' = 0, kept inside the two neighbouring cells (where b < 0).
    # r is stationary at its maximum, so an error of d in tau costs only O(d^2) of k.
    headroom = y_peak - y
    ratio = (headroom[..., None] - lift[..., 1:-1]) * _PEAK_INVERSE_BUMP
    mid = ratio.max(-1)  # the best grid value: a lower bound of k*
    best = ratio.argmax(-1)
    cells = _PEAK_CELLS[:, best]  # Newton's start and its neighbours
    taylor = _PEAK_TAYLOR[:, :, best]
    a = slope[..., 0] * taylor[0]  # Taylor coefficients of a - y at Newton's start (6, ...)
    a += curve[..., 0] * taylor[1]
    a += rise[..., 0] * taylor[2]
    b = _PEAK_BUMP[:, best]  # b, b', b'', 2 b there
    above = headroom - a[0]
    newton = a[1] * b[0] + above * b[1]  # N
    change = a[2] * b[3] + above * b[2]  # N' (the a' b' terms cancel)
    usable = change > 0.0  # r concave here (N and r' have opposite signs, b < 0)
    step = np.divide(newton, change, out=np.zeros(newton.shape), where=usable)
    tau = np.minimum(np.maximum(cells[1] - step, cells[0]), cells[2])
    offset = tau - cells[1]
    lift_tau = a[5] * offset  # a(tau) - y, Horner steps in the offset
    for order in range(4, 0, -1):
        lift_tau += a[order]
        lift_tau *= offset
    lift_tau += a[0]
    u = tau * (tau - 1.0)
    at_tau = (headroom - lift_tau) / (u * u * u)
    # k = 0 wherever the trajectory without a bump already reaches y_peak (k* >= 0, or
    # y_peak reached at an end point, where the ratio has a finite limit)
    bump = np.where(peak_without_bump < y_peak, np.minimum(np.maximum(at_tau, mid), 0.0), 0.0)
    k = bump * (_BUMP_WEIGHT / (squared * squared * squared))
    return k, reachable


def paper_peak_weight(
    duration: FloatArray, y0: FloatArray, y_peak: FloatArray, y_final: FloatArray
) -> FloatArray:
    """Eq. (20, k) as printed, elementwise; 0 where it is 0/0, +-inf where only 1/0."""
    rise, fall = y_peak - y0, y_peak - y_final
    numerator, denominator = rise * fall, rise + fall
    undefined = (numerator == 0.0) & (denominator == 0.0)
    with np.errstate(divide="ignore"):
        ratio = np.where(undefined, 0.0, numerator / np.where(undefined, 1.0, denominator))
    cube = duration * duration * duration
    return -5.0 * math.factorial(8) / (cube * cube) * ratio  # eq. (20, k)


def peak_weight(
    duration: ArrayLike,
    y0: ArrayLike,
    y_peak: ArrayLike,
    y_final: ArrayLike,
    method: str = "exact",
) -> FloatArray:
    """Peak weight k (m/s^6) of eq. (14) for a stride that starts at rest.

    Parameters
    ----------
    duration : array_like
        Stride time t_f - t0 in s, > 0.
    y0, y_peak, y_final : array_like
        Initial height (at rest), wanted maximum and final height in m.
    method : {"exact", "paper"}
        ``"paper"``: eq. (20, k) as printed, a trapezoid estimate that misses the peak by
        up to ~10 % (from rest with y0 = y_f = 0 the peak is 1.094 y_peak); k = 0 where it
        is 0/0 (y_peak = y0 = y_final) and +-inf where only its denominator vanishes
        (y_peak halfway between y0 and y_final, outside its domain). ``"exact"``:
        :func:`peak_weight_from_state` from rest, so the peak is y_peak within 0.1 % of
        ``y_peak - min(y0, y_final)``; k = 0 where y_peak <= max(y0, y_final).

    Returns
    -------
    ndarray
        k, broadcast over the inputs.
    """
    duration = _time("duration", duration, strict=True)
    y0 = _finite("y0", y0, "m")
    y_peak = _finite("y_peak", y_peak, "m")
    y_final = _finite("y_final", y_final, "m")
    if method == "paper":
        return np.asarray(paper_peak_weight(duration, y0, y_peak, y_final), dtype=float)[()]
    if method == "exact":
        shape = np.broadcast_shapes(y0.shape, y_peak.shape, y_final.shape, duration.shape)
        state = np.zeros(shape + (3,))
        state[..., 0] = y0
        return peak_weight_from_state(state, y_peak, y_final, duration).k
    raise ValueError(f"method must be 'exact' or 'paper', got {method!r}")
