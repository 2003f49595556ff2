"""A stride's boundary conditions (Tables 1 and 2, eq. 22) and the peak weights of its plan.

Each stride ends with the swing foot ``0.5 * step_length`` and the hip ``0.25 * step_length``
ahead of the stance foot, the hip ``hip_drop`` below full leg length (eq. 22) and both ankles
at y = 0; on the way the hip peaks at full leg length and the swing ankle at the clearance.
:func:`stride_targets` gives these for M envs at once, :func:`solve_peaks` the exact peak
weights k of the y trajectories that still have to reach their peak. Elementwise over the env
axis, as the batched gait generator needs. ``exoped_env.core.gait`` re-exports ``hip_drop``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exoped_env.core.peak import peak_weight_batch

__all__ = ["MOVING_Y", "StrideTargets", "hip_drop", "solve_peaks", "stride_targets"]

FloatArray = NDArray[np.float64]

# Boundary conditions of a stride (Tables 1 and 2) as patterns over COORDINATES and the three
# y rows (hip, right ankle, left ankle), by swing leg where they depend on it:
_STANCE_X = np.array([1.0, 0.0, 1.0, 0.0, 1.0, 0.0])  # final x: the stance foot's x, plus
_STEP_X = np.array(  # these multiples of step_length
    [[0.25, 0.0, 0.5, 0.0, 0.0, 0.0], [0.25, 0.0, 0.0, 0.0, 0.5, 0.0]]  # RIGHT, LEFT swings
)
_SWING_Y = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # the swing ankle peaks at clearance
_HIP_Y = np.array([1.0, 0.0, 0.0])  # only the hip ends a stride away from y = 0
#: The y rows (hip, right ankle, left ankle) that move in a stride, by swing leg: hip and
#: swing ankle (the stance ankle rests at y = 0 = y_peak = y_final).
MOVING_Y = np.array([[True, True, False], [True, False, True]])
_COMPACT_ROWS = 16  # y rows from which the peak search skips those it need not solve


class StrideTargets(NamedTuple):
    """Where a stride's plan heads, for M envs (m).

    Attributes:
        final: ``(M, 6)`` final positions in the order of ``COORDINATES``, reached at rest.
        y_peak: ``(M, 3)`` peaks of the y rows (hip, right ankle, left ankle).
        y_final: ``(M, 3)`` final heights of the y rows.
    """

    final: FloatArray
    y_peak: FloatArray
    y_final: FloatArray


def hip_drop(step_length: ArrayLike, leg_length: ArrayLike) -> FloatArray:
    """Delta_h of eq. (22): how far below full leg length the hip ends a stride (m).

    Elementwise over arrays; a number for numbers.
    """
    return leg_length - np.sqrt(np.square(leg_length) - np.square(0.25 * step_length))


def stride_targets(
    leg: FloatArray,
    stance: FloatArray,
    swing: NDArray[np.integer],
    step_length: FloatArray,
    clearance: FloatArray,
) -> StrideTargets:
    """Tables 1 and 2 with eq. (22) for M envs: leg lengths, stance ankle x (m), swing leg
    (``RIGHT`` or ``LEFT``), step length and clearance (m), each ``(M,)``."""
    hip_final = leg - hip_drop(step_length, leg)
    # x: the hip a quarter and the swing foot half a step ahead of the stance foot
    final = stance[:, None] * _STANCE_X + step_length[:, None] * _STEP_X[swing]
    final[:, 1] = hip_final
    # y of hip, right ankle, left ankle: peaks at full leg length and at the clearance
    y_peak = clearance[:, None] * _SWING_Y[swing]
    y_peak[:, 0] = leg
    y_final = hip_final[:, None] * _HIP_Y
    return StrideTargets(final, y_peak, y_final)


def solve_peaks(
    solve: NDArray[np.bool_],
    y: FloatArray,
    y_peak: FloatArray,
    y_final: FloatArray,
    remaining: FloatArray,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Exact k and reachability ``(M, 3)`` of the y rows, meaningful where ``solve`` (not
    all False).

    ``y`` is the y state ``(3 derivatives, M, 3)``, ``remaining`` the time to the stride's
    end ``(M, 3)``, > 0 s. Many rows with few to solve: only those are computed (the same
    numbers row by row, less work).
    """
    if solve.size < _COMPACT_ROWS or 2 * np.count_nonzero(solve) > solve.size:
        return peak_weight_batch(y[0], y[1], y[2], y_peak, y_final, remaining)
    k = np.zeros(solve.shape)
    reachable = np.ones(solve.shape, dtype=bool)
    flat = np.flatnonzero(solve)
    state = y.reshape(3, -1)[:, flat]
    k.reshape(-1)[flat], reachable.reshape(-1)[flat] = peak_weight_batch(
        state[0],
        state[1],
        state[2],
        y_peak.reshape(-1)[flat],
        y_final.reshape(-1)[flat],
        remaining.reshape(-1)[flat],
    )
    return k, reachable
