"""The per-env state of the batched gait generator: clocks, strides, plans in force.

:class:`BatchGaitState` holds what each of N exoskeletons' gait generators carries from one
control tick to the next (leg lengths, time, stride and swing leg, the plan in force and its
committed landing) and the operations on it outside planning: reset, new legs, save and restore
of some envs' rows, read-only views. :class:`~exoped_env.core.gait_batch.BatchGaitGenerator`
adds the planning. Arrays have the env axis N (first, except ``_state`` and ``_polynomial``).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exoped_env.core.checks import check_array, check_integer, check_number
from exoped_env.core.gait_sample import RIGHT, joint_angles

__all__ = ["DEFAULT_MIN_REMAINING", "TIME_EPS", "BatchGaitState", "PeakMode"]

FloatArray = NDArray[np.float64]

TIME_EPS = 1e-9  # s: a sample this close to a stride's end is at the end
DEFAULT_MIN_REMAINING = 0.2  # s; shortest time left to a stride's end after a cut of step_time

PeakMode = Literal["exact", "paper"]


def _lengths(name: str, value: ArrayLike, n_envs: int) -> FloatArray:
    """One segment length per env (m): a number for all, or an array of shape (n_envs,)."""
    array = check_array(name, value, 0.0, unit="m", low_open=True, axis_name="env")
    if array.shape not in ((), (n_envs,)):
        raise ValueError(
            f"{name} must be a number or an array of shape ({n_envs},) (m), got shape {array.shape}"
        )
    return np.broadcast_to(array, (n_envs,)).copy()


class _EnvState:
    """A read-only attribute of a :class:`BatchGaitGenerator`: a copy of one per-env array."""

    def __init__(self, source: str, doc: str) -> None:
        self._source = source
        self.__doc__ = doc

    def __get__(self, generator: object, owner: type | None = None) -> np.ndarray:
        return getattr(generator, self._source).copy()


class BatchGaitState:
    """The state of N gait generators between ticks; the base of ``BatchGaitGenerator``.

    Args: those of :class:`~exoped_env.core.gait_batch.BatchGaitGenerator`.
    """

    def __init__(
        self,
        thigh: ArrayLike,
        shank: ArrayLike,
        n_envs: int,
        peak_mode: PeakMode = "exact",
        min_remaining: float = DEFAULT_MIN_REMAINING,
    ) -> None:
        n_envs = check_integer("n_envs", n_envs, 1)
        if peak_mode not in ("exact", "paper"):
            raise ValueError(f"peak_mode must be 'exact' or 'paper', got {peak_mode!r}")
        min_remaining = check_number("min_remaining", min_remaining, 0.05, 1.0, "s")
        self.n_envs = n_envs
        #: ``(N,)`` thigh, shank and leg lengths (m)
        self.thigh = _lengths("thigh", thigh, n_envs)
        self.shank = _lengths("shank", shank, n_envs)
        self.leg_length = self.thigh + self.shank
        self.peak_mode: PeakMode = peak_mode
        self.min_remaining = float(min_remaining)
        # the inverse kinematics broadcasts the lengths over (leg, samples, env)
        self._ik_lengths = tuple(
            float(length[0]) if np.ndim(given) == 0 else length
            for length, given in ((self.thigh, thigh), (self.shank, shank))
        )
        self._offsets_key: tuple[float, int] = (math.nan, 0)
        self._offsets_cache = np.zeros(0)  # (n, 1): dt, 2 dt, ..., n dt
        self._sample_cache = np.zeros(0, dtype=np.int64)
        self._commit_before = self.min_remaining + TIME_EPS  # s: landing committed this close

        # Per-env state. The planned state: (position, velocity, acceleration) x env x COORDINATES
        self._state = np.zeros((3, n_envs, 6))
        self._time = np.zeros(n_envs)  # s since reset
        self._stride = np.zeros(n_envs, dtype=np.int64)
        self._swing = np.zeros(n_envs, dtype=np.int8)
        self._t0 = np.zeros(n_envs)  # start of the current stride (s)
        self._t_end = np.zeros(n_envs)  # end in force (s); NaN before the stride is planned
        self._locked = np.zeros(n_envs, dtype=bool)  # landing committed (min_remaining left)
        self._stance = np.zeros(n_envs)  # stance ankle's x at the stride's start (m)
        self._y0 = np.zeros((n_envs, 3))  # y of hip, right, left ankle at the stride's start
        self._target = np.zeros((n_envs, 6))  # final positions of the plan in force (at rest)
        self._k = np.zeros((n_envs, 6))  # peak weights of the plan in force (0 for x)
        self._peaked = np.zeros((n_envs, 3), dtype=bool)  # y trajectory past its peak: k kept
        self._unreachable = np.zeros(n_envs, dtype=bool)
        # (step_length, clearance, step_time, t_end) of the plan in force; NaN: none yet. The
        # plan (targets and k) is kept while these four are unchanged.
        self._plan_key = np.zeros((n_envs, 4))
        # the plan's polynomials (7 powers of tau, 3 derivatives, N, 6) in tau = (t - origin) / span
        self._polynomial = np.zeros((7, 3, n_envs, 6))
        self._origin = np.zeros(n_envs)  # s, time the plan was made
        self._span = np.ones(n_envs)  # s, t_end - origin
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, ids: ArrayLike | None = None) -> None:
        """Stand with the feet together at x = 0, legs straight; the right leg swings next.

        Args:
            ids: the envs to reset: env indices, a boolean mask ``(N,)``, or None for all.
        """
        rows = self._rows(ids)
        self._state[:, rows] = 0.0
        self._state[0, rows, 1] = self.leg_length[rows]  # hip_y
        self._time[rows] = 0.0
        self._stride[rows] = 0
        self._begin_stride(rows, RIGHT)

    def set_legs(self, ids: ArrayLike, thigh: ArrayLike, shank: ArrayLike) -> None:
        """Give envs ``ids`` other leg lengths (m; another patient), then reset them."""
        rows = np.arange(self.n_envs)[self._rows(ids)]
        thigh = np.broadcast_to(
            check_array("thigh", thigh, 0.0, unit="m", low_open=True), rows.shape
        )
        shank = np.broadcast_to(
            check_array("shank", shank, 0.0, unit="m", low_open=True), rows.shape
        )
        self.thigh = self.thigh.copy()
        self.shank = self.shank.copy()
        self.thigh[rows], self.shank[rows] = thigh, shank
        self.leg_length = self.thigh + self.shank
        self._ik_lengths = (self.thigh, self.shank)  # per env from now on
        self.reset(rows)

    #: The per-env state arrays and their env axis (save_rows / restore_rows copy these).
    _ENV_STATE = (
        ("_state", 1),
        ("_time", 0),
        ("_stride", 0),
        ("_swing", 0),
        ("_t0", 0),
        ("_t_end", 0),
        ("_locked", 0),
        ("_stance", 0),
        ("_y0", 0),
        ("_target", 0),
        ("_k", 0),
        ("_peaked", 0),
        ("_unreachable", 0),
        ("_plan_key", 0),
        ("_polynomial", 2),
        ("_origin", 0),
        ("_span", 0),
    )

    def save_rows(self, ids: ArrayLike) -> dict[str, np.ndarray]:
        """A copy of the state of envs ``ids``, for :meth:`restore_rows`."""
        rows = self._rows(ids)
        return {
            name: np.take(getattr(self, name), np.arange(self.n_envs)[rows], axis=axis)
            for name, axis in self._ENV_STATE
        } | {"_rows": np.arange(self.n_envs)[rows]}

    def restore_rows(self, saved: dict[str, np.ndarray]) -> None:
        """Put back the state of the envs that :meth:`save_rows` copied."""
        rows = saved["_rows"]
        for name, axis in self._ENV_STATE:
            target = getattr(self, name)
            index = [slice(None)] * target.ndim
            index[axis] = rows
            target[tuple(index)] = saved[name]

    def _rows(self, ids: ArrayLike | None) -> slice | np.ndarray:
        """Env indices (int array) of ``ids``, or ``slice(None)`` for all."""
        if ids is None:
            return slice(None)
        array = np.asarray(ids)
        if array.dtype == bool:
            if array.shape != (self.n_envs,):
                raise ValueError(
                    f"ids as a mask must have shape ({self.n_envs},), got shape {array.shape}"
                )
            return np.flatnonzero(array)
        if array.dtype.kind not in "iu" or array.ndim > 1:
            raise ValueError(f"ids must be env indices, a boolean mask or None, got {ids!r}")
        array = array.reshape(-1)
        if array.size and not (0 <= array.min() and array.max() < self.n_envs):
            raise ValueError(f"ids must lie in [0, {self.n_envs - 1}], got {ids!r}")
        return array

    def _begin_stride(self, rows: slice | np.ndarray, swing: int | np.ndarray) -> None:
        """Start a stride of envs ``rows`` at their time and state, leg ``swing`` swinging."""
        self._swing[rows] = swing
        self._t0[rows] = self._time[rows]
        self._t_end[rows] = np.nan
        self._locked[rows] = False
        position = self._state[0, rows]
        self._stance[rows] = np.where(self._swing[rows] == RIGHT, position[:, 4], position[:, 2])
        self._y0[rows] = position[:, 1::2]  # (eq. 20, paper mode)
        self._k[rows] = 0.0
        self._peaked[rows] = False
        self._unreachable[rows] = False
        self._plan_key[rows] = np.nan

    time = _EnvState("_time", "Time since reset of each env ``(N,)`` (s).")
    swing = _EnvState("_swing", "Swing leg of each env's current stride ``(N,)`` (RIGHT or LEFT).")
    stride = _EnvState("_stride", "Index of each env's current stride ``(N,)`` (0 for the first).")
    stride_start = _EnvState("_t0", "Start time t0 of each env's current stride ``(N,)`` (s).")
    stride_end = _EnvState(
        "_t_end",
        "End time t_f of each env's current stride as last planned ``(N,)`` (s); NaN before.",
    )

    @property
    def state(self) -> np.ndarray:
        """Copy of the planned ``(N, 6, 3)`` states: position, velocity, acceleration."""
        return self._state.transpose(1, 2, 0).copy()

    def joint_angles(self) -> np.ndarray:
        """Joint angles ``(N, 4)`` (order ``JOINTS``) of the current planned states (IK, eq. 3)."""
        return self._inverse_kinematics(self._state[0])[0]

    def _inverse_kinematics(
        self, position: FloatArray
    ) -> tuple[FloatArray, NDArray[np.bool_], FloatArray]:
        """Joints, IK clamped and excess of planned positions ``(..., N, 6)`` (see joint_angles)."""
        return joint_angles(position, *self._ik_lengths)
