"""What the gait generator plans: six coordinates, their joint angles, and the stride's flags.

``COORDINATES`` and ``JOINTS`` give the order of every ``(..., 6)`` and ``(..., 4)`` array of
the gait generator; ``GaitSample`` (one exoskeleton) and ``BatchGaitSample`` (N at once) are its
results; :func:`joint_angles` turns planned coordinates into joint angles (eqs. 2-3).
``exoped_env.core.gait`` re-exports every name of this module.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from exoped_env.core import kinematics

__all__ = [
    "COORDINATES",
    "JOINTS",
    "LEFT",
    "RIGHT",
    "BatchGaitSample",
    "GaitSample",
    "joint_angles",
]

FloatArray = NDArray[np.float64]

#: Order of the six planned coordinates in every ``(..., 6)`` array of the gait generator.
COORDINATES: tuple[str, ...] = (
    "hip_x",
    "hip_y",
    "right_ankle_x",
    "right_ankle_y",
    "left_ankle_x",
    "left_ankle_y",
)
#: Order of the four joints in every ``(..., 4)`` array of the gait generator.
JOINTS: tuple[str, ...] = ("right_hip", "right_knee", "left_hip", "left_knee")
#: Codes of the swing leg.
RIGHT, LEFT = 0, 1


class GaitSample(NamedTuple):
    """What the generator planned, for ``n`` instants (leading axis) or one (``step``).

    Attributes:
        time: time of each sample (s).
        position, velocity, acceleration, jerk: ``(..., 6)`` planned coordinates in the
            order of ``COORDINATES`` (m, m/s, m/s^2, m/s^3). ``jerk`` is the mean jerk over
            the step that ended at the sample (change of acceleration / dt).
        joints: ``(..., 4)`` joint angles from the inverse kinematics (rad), order ``JOINTS``.
        swing: swing leg (``RIGHT`` = 0 or ``LEFT`` = 1).
        phase: stride phase ``(t - t0) / (t_f - t0)`` in [0, 1].
        stride: index of the stride the sample belongs to (0 for the first).
        ik_clamped: ``(..., 2)`` True where a leg's planned hip-ankle distance lay outside
            the reachable annulus and was clamped (right, left).
        ik_excess: ``(..., 2)`` signed distance (m) the target lay outside the annulus.
        step_time_clamped: True where ``t0 + step_time`` lay too close to now and the
            stride end was set to ``min_remaining`` ahead instead.
        locked: True where less than ``min_remaining`` was left of the stride when the
            sample was planned: its end and landing targets were committed, and the
            parameters given wait for the next stride.
        clearance_unreachable: True where the requested clearance could not be met from
            the swing ankle's state when it was (re)planned (it is already higher or rising
            too fast); the ankle then descends with k = 0.
    """

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    joints: np.ndarray
    swing: np.ndarray
    phase: np.ndarray
    stride: np.ndarray
    ik_clamped: np.ndarray
    ik_excess: np.ndarray
    step_time_clamped: np.ndarray
    locked: np.ndarray
    clearance_unreachable: np.ndarray


class BatchGaitSample(GaitSample):
    """What a :class:`BatchGaitGenerator` planned in one call: :class:`GaitSample` per env.

    The fields of :class:`GaitSample`, each with a leading env axis, then the sample axis: for
    N envs and n samples ``time``, ``swing``, ``phase``, ``stride``, ``step_time_clamped``,
    ``locked`` and ``clearance_unreachable`` are ``(N, n)``; ``position``, ``velocity``,
    ``acceleration`` and ``jerk`` ``(N, n, 6)``; ``joints`` ``(N, n, 4)``; ``ik_clamped`` and
    ``ik_excess`` ``(N, n, 2)``. Meanings and units are those of :class:`GaitSample`. The
    arrays may be strided views of buffers that belong to this result alone (each call makes
    new ones).
    """

    __slots__ = ()


def joint_angles(
    position: FloatArray, thigh: float | FloatArray, shank: float | FloatArray
) -> tuple[FloatArray, NDArray[np.bool_], FloatArray]:
    """Joints ``(..., N, 4)``, IK clamped and excess ``(2 legs, ..., N)`` for ``(..., N, 6)``.

    Eq. (2-3) for both legs in one call, leg axis first (contiguous along the envs).
    Preconditions (not checked): ``position`` finite, in the order of ``COORDINATES`` (m);
    ``thigh`` and ``shank`` > 0 (m), numbers or arrays ``(N,)``.
    """
    relative = np.empty((2, 2) + position.shape[:-1])  # (x, y) x (right, left) x (..., N)
    np.subtract(position[..., 2], position[..., 0], out=relative[0, 0])  # ankle minus hip
    np.subtract(position[..., 4], position[..., 0], out=relative[0, 1])
    np.subtract(position[..., 3], position[..., 1], out=relative[1, 0])
    np.subtract(position[..., 5], position[..., 1], out=relative[1, 1])
    hip, knee, clamped, excess = kinematics.inverse_unchecked(
        relative[0], relative[1], thigh, shank
    )
    joints = np.empty(position.shape[:-1] + (4,))  # hip_r, knee_r, hip_l, knee_l
    joints[..., 0] = hip[0]
    joints[..., 1] = knee[0]
    joints[..., 2] = hip[1]
    joints[..., 3] = knee[1]
    return joints, clamped, excess
