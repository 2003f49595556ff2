"""Planar kinematics of one Exoped leg (Kazemi & Ozgoli, Section II, eqs. 1-3).

Plain numpy, no simulator: a robot controller can import this module as it is.

Conventions (the paper's; ``docs/paper.md``): sagittal plane, x forward,
y up. ``(x, y)`` is the ankle relative to the hip, eq. (2): ``X = X_ankle - X_hip``,
``Y = Y_ankle - Y_hip``. Angles are in radians and 0 with the leg straight down; a
positive hip angle moves the foot forward; knee flexion is negative (``knee <= 0``).
``thigh`` (l_T) and ``shank`` (l_S) are lengths in m. One function serves both legs.

Every function broadcasts over its arguments (the lengths too, so one call can hold
legs of different sizes) and returns numpy scalars for scalar input.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exoped_env.core.checks import check_array, check_positive

__all__ = [
    "FULL_EXTENSION_TOL",
    "AnklePosition",
    "LegAngles",
    "forward",
    "inverse",
    "inverse_unchecked",
    "jacobian",
]

FULL_EXTENSION_TOL = 1e-9  # m; a target this close outside the annulus is not flagged

_TWO_PI = 2.0 * np.pi


class AnklePosition(NamedTuple):
    """Ankle position relative to the hip, eq. (2), in m."""

    x: NDArray[np.float64]
    y: NDArray[np.float64]


class LegAngles(NamedTuple):
    """Result of :func:`inverse`.

    Attributes
    ----------
    hip, knee
        Joint angles in rad; ``hip`` in (-pi, pi], ``knee`` in [-pi, 0].
    clamped
        True where the target lay more than the tolerance outside the reachable annulus
        ``|l_T - l_S| <= r <= l_T + l_S``; the angles then reach the nearest point.
    excess
        Signed distance (m) the target lay outside the annulus: ``r - (l_T + l_S) > 0``
        beyond reach, ``r - |l_T - l_S| < 0`` too close, exactly 0 inside. Round-off
        outside (below the tolerance) shows here but not in ``clamped``.
    """

    hip: NDArray[np.float64]
    knee: NDArray[np.float64]
    clamped: NDArray[np.bool_]
    excess: NDArray[np.float64]


def _length(name: str, value: ArrayLike) -> float | NDArray[np.float64]:
    """A segment length (m, > 0) as a float, or a float array for an array."""
    if type(value) is float or type(value) is int:  # fast path for the usual scalar
        return check_positive(name, value, "m")
    return check_array(name, value, 0.0, unit="m", low_open=True)


def forward(hip: ArrayLike, knee: ArrayLike, thigh: ArrayLike, shank: ArrayLike) -> AnklePosition:
    """Ankle position relative to the hip from the joint angles, eq. (1).

    Parameters
    ----------
    hip, knee
        Joint angles in rad (knee flexion negative).
    thigh, shank
        Segment lengths l_T and l_S in m, finite and > 0.

    Returns
    -------
    AnklePosition
        ``x = l_T sin(hip) + l_S sin(hip + knee)``,
        ``y = -l_T cos(hip) - l_S cos(hip + knee)``, in m.
    """
    h = check_array("hip", hip)
    k = check_array("knee", knee)
    lt = _length("thigh", thigh)
    ls = _length("shank", shank)
    hk = h + k
    x = lt * np.sin(h) + ls * np.sin(hk)
    y = -(lt * np.cos(h) + ls * np.cos(hk))
    return AnklePosition(x[()], y[()])


def inverse(
    x: ArrayLike,
    y: ArrayLike,
    thigh: ArrayLike,
    shank: ArrayLike,
    tol: float = FULL_EXTENSION_TOL,
) -> LegAngles:
    """Joint angles that put the ankle at ``(x, y)`` relative to the hip, eq. (3).

    Implements eq. (3) with the hip sign corrected (``docs/paper.md``):
    ``knee = -acos(A) - acos(B)`` and ``hip = atan(-X/Y) + acos(A)``, with
    ``A = (r^2 + l_T^2 - l_S^2) / (2 l_T r)``, ``B = (r^2 + l_S^2 - l_T^2) / (2 l_S r)``
    and ``r = sqrt(X^2 + Y^2)``. ``atan(-X/Y)`` is evaluated as ``atan2(X, -Y)`` (equal
    for Y < 0, right over the full circle). The two ``acos`` are evaluated through their
    half-angle forms, which are exact where A or B reach +-1 (the straight leg the
    planner reaches at the end of every stride, and the fully folded leg) and never
    leave their domain.

    Targets outside the reachable annulus ``|l_T - l_S| <= r <= l_T + l_S`` are moved
    along the hip-to-ankle ray onto its boundary (straight down for ``r == 0``): the
    leg is straight beyond reach and folded (knee = -pi) too close. Only targets more
    than ``tol`` outside are flagged in ``clamped``, so round-off at full extension
    gives the straight leg unflagged.

    Parameters
    ----------
    x, y
        Ankle position relative to the hip, eq. (2), in m.
    thigh, shank
        Segment lengths l_T and l_S in m, finite and > 0.
    tol
        Distance outside the annulus (m) below which a target is not flagged as clamped.

    Returns
    -------
    LegAngles
        ``hip`` in (-pi, pi], ``knee`` in [-pi, 0] (rad), ``clamped`` and ``excess`` (m).

    Notes
    -----
    Near the straight knee the angle is inherently sensitive to the position: a
    distance ``d`` short of full extension gives ``|knee| ~ sqrt(2 d (l_T + l_S) /
    (l_T l_S))``, so round-off of 1e-16 m already gives about 3e-8 rad.
    """
    xa = check_array("x", x)
    ya = check_array("y", y)
    lt = _length("thigh", thigh)
    ls = _length("shank", shank)
    hip, knee, clamped, excess = inverse_unchecked(xa, ya, lt, ls, tol)
    return LegAngles(hip[()], knee[()], clamped[()], excess[()])


def inverse_unchecked(
    xa: NDArray[np.float64],
    ya: NDArray[np.float64],
    lt: float | NDArray[np.float64],
    ls: float | NDArray[np.float64],
    tol: float = FULL_EXTENSION_TOL,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64]]:
    """:func:`inverse` without its input checks: the fast path of the gait generator's tick.

    Preconditions (not checked): ``xa``, ``ya`` finite float arrays of one shape (ankle
    relative to hip, m), ``lt``, ``ls`` > 0 broadcasting with them. Returns hip and knee
    angles, whether the leg was clamped at full extension and by how much (m).
    """
    reach = lt + ls  # m, full extension
    inner = abs(lt - ls)  # m, fully folded

    r = np.hypot(xa, ya)
    rc = np.minimum(np.maximum(r, inner), reach)  # target moved onto the annulus
    excess = r - rc
    clamped = np.abs(excess) > tol

    # Direction of the hip->ankle ray from straight down, atan(-X/Y) of eq. (3).
    # Adding/subtracting +0.0 turns -0.0 into +0.0, so r == 0 gives atan2(+0, +0) = 0,
    # straight down (atan2(0, -0) would be pi, "up"), and x = -0 does not give -pi.
    ray = np.arctan2(xa + 0.0, 0.0 - ya)

    # Hip-triangle angle acos(A) = 2 atan(sqrt((1 - A) / (1 + A))), factored so that no
    # difference of nearly equal squares is formed; every factor is >= 0 because rc
    # lies in [inner, reach] (exact in floating point: fl(a - b) == -fl(b - a)).
    # Knee flexion acos(A) + acos(B) = pi - (interior knee angle), in half-angle form:
    # reach^2 - r^2 = 4 l_T l_S sin^2(phi/2) and r^2 - inner^2 = 4 l_T l_S cos^2(phi/2).
    # Both half angles in one arctan2: rows 0 (hip triangle) and 1 (knee) of num / den.
    short, long = reach - rc, reach + rc
    num = np.empty((2,) + rc.shape)
    den = np.empty_like(num)
    np.multiply(short, ls - lt + rc, out=num[0, ...])
    np.multiply(lt - ls + rc, long, out=den[0, ...])
    np.multiply(short, long, out=num[1, ...])
    np.multiply(rc - inner, rc + inner, out=den[1, ...])
    half = np.arctan2(np.sqrt(num, out=num), np.sqrt(den, out=den), out=num)
    half *= 2.0
    alpha, flexion = half[0], half[1]

    hip = ray + alpha  # in [-pi, 2 pi]; -pi when atan2 rounds to it for tiny x < 0
    hip = np.where(hip > np.pi, hip - _TWO_PI, np.where(hip == -np.pi, np.pi, hip))
    return hip, -flexion, clamped, excess


def jacobian(
    hip: ArrayLike, knee: ArrayLike, thigh: ArrayLike, shank: ArrayLike
) -> NDArray[np.float64]:
    """Jacobian of eq. (1): ankle velocity per joint velocity.

    ``(xdot, ydot) = J @ (hipdot, kneedot)``; ``J[..., i, j]`` is the derivative of
    ``(x, y)[i]`` with respect to ``(hip, knee)[j]``, in m/rad. Its determinant is
    ``l_T l_S sin(knee)``: singular with the knee straight, where the planner puts the
    leg at the end of every stride, so do not invert it there.

    Parameters
    ----------
    hip, knee
        Joint angles in rad.
    thigh, shank
        Segment lengths l_T and l_S in m, finite and > 0.

    Returns
    -------
    ndarray, shape (..., 2, 2)
        Jacobian over the broadcast shape of the arguments.
    """
    h = check_array("hip", hip)
    k = check_array("knee", knee)
    lt = _length("thigh", thigh)
    ls = _length("shank", shank)
    hk = h + k
    shank_x = ls * np.cos(hk)  # d x / d knee
    shank_y = ls * np.sin(hk)  # d y / d knee
    jac = np.empty(np.broadcast_shapes(shank_x.shape, np.shape(lt), h.shape) + (2, 2))
    jac[..., 0, 0] = lt * np.cos(h) + shank_x
    jac[..., 0, 1] = shank_x
    jac[..., 1, 0] = lt * np.sin(h) + shank_y
    jac[..., 1, 1] = shank_y
    return jac
