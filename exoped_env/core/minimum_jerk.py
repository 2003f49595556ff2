"""The minimum-jerk polynomials of Lemmas 1 and 2 on a normalised time axis (plain numpy).

Every planner of the paper (Theorems 1 and 2) follows, while its target and t_f are held, one
polynomial of degree 6 in normalised time ``tau = t / T``, ``T = t_f - now``, written on the
quintic Hermite basis of the boundary values ``(x0, v0 T, a0 T^2, x_f - x0, v_f T, a_f T^2)``
plus the peak term ``(k T^6 / 1440) tau^3 (tau - 1)^3`` of Lemma 2 (eq. 15 integrated three
times gives its t^6 coefficient k / 1440). The tables here are those polynomials' coefficients;
``planner`` (the closed forms), ``peak`` (the peak weight k) and ``planner_batch`` (the gait
generator's batched evaluation) share them.

A planner state is array-like with last axis ``(position, velocity, acceleration)`` (m, m/s,
m/s^2): :func:`check_state` checks one.

:func:`combine` and :func:`horner` are the products with these tables, elementwise in a fixed
order: no matrix products, whose rounding depends on the BLAS kernel and on the matrix's shape,
so every CPU and every batch size computes the same bits.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exoped_env.core.checks import check_array

__all__ = [
    "ACCELERATION_BASIS",
    "BUMP_WEIGHT",
    "POSITION_BASIS",
    "POWERS",
    "STATE_BASIS",
    "VELOCITY_BASIS",
    "check_state",
    "combine",
    "horner",
]

FloatArray = NDArray[np.float64]

#: Coefficients of tau^0..tau^6 multiplying each boundary value, in the order
#: (x0, v0 T, a0 T^2, x_f - x0, v_f T, a_f T^2, k T^6 / 1440). Rows 1-5 are the quintic
#: Hermite basis (Lemma 1); the last row is tau^3 (tau - 1)^3 (Lemma 2, the k part).
POSITION_BASIS = np.array(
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
#: The powers 0..6 of tau.
POWERS = np.arange(7)
#: t^6 coefficient of the optimal y is k / 1440 (eq. 15 integrated)
BUMP_WEIGHT = 1440.0


def _derivative_basis(basis: FloatArray) -> FloatArray:
    """Coefficients of d/dtau of each row of ``basis`` (same width, zero-padded)."""
    out = np.zeros_like(basis)
    out[:, :-1] = basis[:, 1:] * POWERS[1:]
    return out


#: d/dtau and d2/dtau2 of the rows of POSITION_BASIS.
VELOCITY_BASIS = _derivative_basis(POSITION_BASIS)
ACCELERATION_BASIS = _derivative_basis(VELOCITY_BASIS)
#: (7 boundary values, 7 powers * 3 derivatives): boundary @ STATE_BASIS reshaped to
#: (..., 7, 3) holds, for each power of tau, the (position, d/dtau, d2/dtau2) coefficients.
STATE_BASIS = np.stack([POSITION_BASIS, VELOCITY_BASIS, ACCELERATION_BASIS], -1).reshape(7, 21)


def check_state(name: str, value: ArrayLike) -> FloatArray:
    """A planner state as a float array with last axis 3, every element finite."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 0 or array.shape[-1] != 3:
        raise ValueError(
            f"{name} must have a last axis of length 3 (position, velocity, acceleration), "
            f"got shape {array.shape}"
        )
    return check_array(name, array, unit="m, m/s, m/s^2")


def combine(values: FloatArray, basis: FloatArray) -> FloatArray:
    """``values @ basis`` as a sum over the rows of ``basis`` in order, elementwise.

    ``values`` is ``(..., R)``, ``basis`` ``(R, C)``; returns ``(..., C)``. Equal in exact
    arithmetic to the matrix product, and the same bits on every BLAS kernel and batch shape.
    """
    out = values[..., 0, None] * basis[0]
    for row in range(1, basis.shape[0]):
        out += values[..., row, None] * basis[row]
    return out


def horner(coefficients: FloatArray, tau: FloatArray) -> FloatArray:
    """``sum_p coefficients[..., p, :] * tau**p`` by Horner steps, elementwise.

    ``coefficients`` is ``(..., P, C)`` (power p on axis -2), ``tau`` broadcasts against
    ``coefficients[..., 0, :]``.
    """
    out = coefficients[..., -1, :] * tau
    for power in range(coefficients.shape[-2] - 2, 0, -1):
        out += coefficients[..., power, :]
        out *= tau
    out += coefficients[..., 0, :]
    return out
