"""The peak weight k of the planner T_y (eq. 14): eq. (20, k) as printed and the exact search.

T_y (Theorem 2) raises a bump ``(k T^6 / 1440) tau^3 (tau - 1)^3`` on the quintic of Lemma 1;
k (m/s^6, <= 0) sets how high the trajectory peaks. The paper's eq. (20, k) estimates k for a
stride from rest (:func:`paper_peak_weight`); :func:`peak_weight_from_state` finds the k that
peaks exactly at the wanted height from any current state (for a clearance that changes
mid-swing), and :func:`peak_weight` gives either for a stride from rest.

The search and its tables compute element by element (ufuncs, reductions along a fixed grid,
look-ups in fixed tables; no matrix products, whose rounding can depend on the matrix's shape
and the BLAS kernel), so a row of a batch gives the same bits in a batch of any size and on
every kernel: what the batched gait generator needs.
``exoped_env.core.planner`` re-exports every public name of this module.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exoped_env.core.checks import check_array
from exoped_env.core.minimum_jerk import BUMP_WEIGHT, POSITION_BASIS, POWERS, check_state, combine

__all__ = [
    "PeakWeight",
    "paper_peak_weight",
    "peak_weight",
    "peak_weight_batch",
    "peak_weight_from_state",
]

FloatArray = NDArray[np.float64]

# Peak search (peak_weight_from_state): a fixed grid in tau, then a Newton step.
_PEAK_GRID_SIZE = 257
# tau = sin^2(pi u / 2) on a uniform grid in u: points crowd near both ends (spacing
# ~4e-5 there), where a bump that peaks just after now or just before t_f is resolved.
_PEAK_U = np.linspace(0.0, 1.0, _PEAK_GRID_SIZE)
_PEAK_TAU = np.sin(0.5 * np.pi * _PEAK_U) ** 2
_PEAK_RTOL = 1e-3  # accepted peak error, relative to y_peak - min(y_now, y_final)
# Hermite rows 1-3 (multiplying ydot T, yddot T^2, y_final - y; row 0, multiplying y, is 1)
# at every grid point, (3, grid)
_PEAK_HERMITE = combine(_PEAK_TAU[:, None] ** POWERS, POSITION_BASIS[1:4].T).T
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
    basis = POSITION_BASIS[1:4, :6]  # degree 5
    for order in range(6):
        powers = tau[:, None] ** np.arange(basis.shape[1])
        taylor[:, order] = combine(powers, basis.T).T / math.factorial(order)
        basis = basis[:, 1:] * np.arange(1, basis.shape[1])  # d/dtau
    u, w = tau * (tau - 1.0), 2.0 * tau - 1.0
    bump = np.stack([u**3, 3.0 * u**2 * w, 6.0 * u * (w**2 + u), 2.0 * u**3])
    return cells, taylor, bump


_PEAK_CELLS, _PEAK_TAYLOR, _PEAK_BUMP = _peak_start_tables()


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
    state = check_state("state", state)
    y_peak = check_array("y_peak", y_peak, unit="m")
    y_final = check_array("y_final", y_final, unit="m")
    remaining = check_array("remaining", remaining, 0.0, unit="s")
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
    """:func:`peak_weight_from_state` without its input checks: the gait generator's fast path.

    Preconditions (not checked): finite float arrays that broadcast together, ``remaining``
    > 0 s. ``y``, ``velocity``, ``acceleration`` are the current state (m, m/s, m/s^2),
    ``y_peak`` and ``y_final`` heights (m). Element by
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
    k = bump * (BUMP_WEIGHT / (squared * squared * squared))
    return k, reachable


def paper_peak_weight(
    duration: FloatArray, y0: FloatArray, y_peak: FloatArray, y_final: FloatArray
) -> FloatArray:
    """Eq. (20, k) as printed, elementwise; 0 where it is 0/0, +-inf where only 1/0.

    The fast path of :func:`peak_weight` (``method="paper"``), which checks its inputs.
    Preconditions (not checked): float arrays (or numbers) that broadcast together,
    ``duration`` = t_f - t0 > 0 s, heights ``y0``, ``y_peak``, ``y_final`` finite (m).
    """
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
    duration = check_array("duration", duration, 0.0, unit="s", low_open=True)
    y0 = check_array("y0", y0, unit="m")
    y_peak = check_array("y_peak", y_peak, unit="m")
    y_final = check_array("y_final", y_final, unit="m")
    if method == "paper":
        return np.asarray(paper_peak_weight(duration, y0, y_peak, y_final), dtype=float)[()]
    if method == "exact":
        shape = np.broadcast_shapes(y0.shape, y_peak.shape, y_final.shape, duration.shape)
        state = np.zeros(shape + (3,))
        state[..., 0] = y0
        return peak_weight_from_state(state, y_peak, y_final, duration).k
    raise ValueError(f"method must be 'exact' or 'paper', got {method!r}")
