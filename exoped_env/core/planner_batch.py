"""Theorems 1 and 2 evaluated for many coordinates at once: the gait generator's kernels.

With the targets held, each of the gait generator's coordinates follows one polynomial of the
planners T_x and T_y (``exoped_env.core.planner``); these kernels build those polynomials for
M rows of m coordinates and evaluate them at the samples of a control tick. Every gait target
is reached at rest, so the final velocity and acceleration are zero.

They compute with elementwise ufuncs only (a sum over the fixed basis rows in a fixed order,
then Horner steps in tau; no matrix products, whose rounding can depend on the matrix's
shape), so each row gives the same bits whatever the other rows hold and however many there
are. Nothing here checks its inputs: the callers pass arrays that meet the preconditions.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from exoped_env.core.minimum_jerk import (
    ACCELERATION_BASIS,
    BUMP_WEIGHT,
    POSITION_BASIS,
    VELOCITY_BASIS,
)

__all__ = ["batch_coefficients", "batch_evaluate", "trajectory_batch"]

FloatArray = NDArray[np.float64]

# Rows 1, 2, 3 and 6 of the basis (multiplying v0 T, a0 T^2, x_f - x0 and k T^6 / 1440) with
# their tau-derivatives, (4, 7 powers, 3 derivatives, 1, 1); row 0 (x0) only adds to the
# constant term of the position.
_BATCH_BASIS = np.stack([POSITION_BASIS, VELOCITY_BASIS, ACCELERATION_BASIS], -1)[
    [1, 2, 3, 6], :, :, None, None
]


def trajectory_batch(
    state: FloatArray, final: FloatArray, k: FloatArray, remaining: FloatArray, t: FloatArray
) -> FloatArray:
    """Theorems 1 and 2 with the targets held, for M rows of m coordinates each (no checks).

    ``state`` is ``(3, M, m)`` (position, velocity, acceleration of each coordinate), ``final``
    the final positions ``(M, m)``, reached at rest, ``k`` ``(M, m)`` (0 for T_x),
    ``remaining`` the time to t_f of each row ``(M,)``, > 0, and ``t`` the offsets from now
    ``(n, M)``, >= 0. Returns ``(n, 3, M, m)``: position, velocity and acceleration at each
    offset, exactly ``(final, 0, 0)`` from t_f on. Equal to round-off to
    ``planner.trajectory`` with a target ``(final, 0, 0)``.
    """
    return batch_evaluate(batch_coefficients(state, final, k, remaining), final, remaining, t)


def batch_coefficients(
    state: FloatArray, final: FloatArray, k: FloatArray, remaining: FloatArray
) -> FloatArray:
    """Coefficients ``(7 powers of tau, 3 derivatives, M, m)`` of :func:`trajectory_batch`.

    Derivatives are per second (d/dt = d/dtau / T), so that evaluating them at tau gives the
    position, velocity and acceleration at ``t = tau T``.
    """
    span = np.repeat(remaining, final.shape[1]).reshape(final.shape)  # T of every coordinate
    squared = span * span
    # boundary values v0 T, a0 T^2, x_f - x0 and k T^6 / 1440, each (M, m)
    slope = state[1] * span
    curve = state[2] * squared
    rise = final - state[0]
    bump = k * (squared * squared * squared / BUMP_WEIGHT)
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


def batch_evaluate(
    coefficients: FloatArray, final: FloatArray, remaining: FloatArray, t: FloatArray
) -> FloatArray:
    """The polynomials of :func:`batch_coefficients` at offsets ``t`` ``(n, M)``, Horner steps.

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
