"""Walking pattern generator of Section III-C: gait parameters -> six planned coordinates -> joints.

Every call re-derives the stride's boundary conditions (Tables 1 and 2, eq. 22) from the gait
parameters it is given, and advances the six trajectories (x and y of the hip and of both
ankles) with the exact closed-loop planners of Theorems 1 and 2 (eq. 23). Parameters may
therefore change at any instant; position, velocity and acceleration stay continuous. While
the parameters and the stride's end are unchanged the plan is kept: with its targets held the
closed loop follows the plan's polynomials (Bellman), so they are evaluated as planned.

Conventions (the paper, Section II; ``docs/paper.md``): sagittal plane, x forward, y up, origin at
the initial right ankle. The generator starts standing with the feet together; the right leg
swings first. The swing foot lands ``0.5 * step_length`` ahead of the stance foot and the hip
ends ``0.25 * step_length`` ahead of it, so a stride from feet together is a half step and
``step_length = 0`` brings the feet together (experiment 1's last half step). At each stride
end ``t_f = t0 + step_time`` the swing leg alternates and the next stride starts from the
state the last one ended in.

:class:`BatchGaitGenerator` plans N exoskeletons at once, every array with a leading env axis;
:class:`GaitGenerator` is its N = 1 case with a scalar face. Plain numpy: a robot controller
can import this module as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exoped_env.core import kinematics, planner

FloatArray = NDArray[np.float64]

#: Order of the six planned coordinates in every ``(..., 6)`` array of this module.
COORDINATES: tuple[str, ...] = (
    "hip_x",
    "hip_y",
    "right_ankle_x",
    "right_ankle_y",
    "left_ankle_x",
    "left_ankle_y",
)
#: Order of the four joints in every ``(..., 4)`` array of this module.
JOINTS: tuple[str, ...] = ("right_hip", "right_knee", "left_hip", "left_knee")
#: Codes of the swing leg.
RIGHT, LEFT = 0, 1

#: Accepted range of each gait parameter (inclusive), SI units. Wider than an env's action
#: ranges, which pick safe sub-ranges of these.
PARAM_RANGES: dict[str, tuple[float, float]] = {
    "step_length": (0.0, 1.2),  # m, Ls
    "clearance": (0.0, 0.3),  # m, Hs
    "step_time": (0.1, 10.0),  # s, ts
}
_UNITS = {"step_length": "m", "clearance": "m", "step_time": "s"}
_CHECKS = tuple((name, PARAM_RANGES[name], _UNITS[name]) for name in PARAM_RANGES)

_TIME_EPS = 1e-9  # s: a sample this close to a stride's end is at the end
DEFAULT_MIN_REMAINING = 0.2  # s; shortest time left to a stride's end after a cut of step_time

PeakMode = Literal["exact", "paper"]

# Boundary conditions of a stride (Tables 1 and 2) as patterns over COORDINATES and the three
# y rows (hip, right ankle, left ankle), by swing leg where they depend on it:
_STANCE_X = np.array([1.0, 0.0, 1.0, 0.0, 1.0, 0.0])  # final x: the stance foot's x, plus
_STEP_X = np.array(  # these multiples of step_length
    [[0.25, 0.0, 0.5, 0.0, 0.0, 0.0], [0.25, 0.0, 0.0, 0.0, 0.5, 0.0]]  # RIGHT, LEFT swings
)
_SWING_Y = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # the swing ankle peaks at clearance
_HIP_Y = np.array([1.0, 0.0, 0.0])  # only the hip ends a stride away from y = 0
_MOVING_Y = np.array([[True, True, False], [True, False, True]])  # hip and swing ankle
_COMPACT_ROWS = 16  # y rows from which the peak search skips those it need not solve


@dataclass(frozen=True)
class GaitParams:
    """The three walking parameters of the paper (Section III).

    Attributes:
        step_length: Ls (m), distance one foot travels in a full step.
        clearance: Hs (m), peak height of the swing ankle above its standing height.
        step_time: ts (s), duration of the stride, counted from the stride's start.
    """

    step_length: float
    clearance: float
    step_time: float

    def __post_init__(self) -> None:
        for name, (low, high), unit in _CHECKS:
            value = getattr(self, name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ValueError(
                    f"{name} must be a number in [{low}, {high}] {unit}, got {value!r}"
                ) from None
            if not low <= number <= high:  # False for NaN too
                raise ValueError(f"{name} must be in [{low}, {high}] {unit}, got {value!r}")
            object.__setattr__(self, name, number)

    @classmethod
    def unchecked(cls, step_length: float, clearance: float, step_time: float) -> GaitParams:
        """GaitParams without the range checks, for the per-tick fast path.

        Precondition (not checked): finite floats inside ``PARAM_RANGES``, as the action map
        produces by construction.
        """
        params = object.__new__(cls)
        object.__setattr__(params, "step_length", step_length)
        object.__setattr__(params, "clearance", clearance)
        object.__setattr__(params, "step_time", step_time)
        return params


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


class BatchGaitSample(NamedTuple):
    """What a :class:`BatchGaitGenerator` planned in one call: :class:`GaitSample` per env.

    Every field has a leading env axis, then the sample axis: for N envs and n samples
    ``time``, ``swing``, ``phase``, ``stride``, ``step_time_clamped``, ``locked`` and
    ``clearance_unreachable`` are ``(N, n)``; ``position``, ``velocity``, ``acceleration`` and
    ``jerk`` ``(N, n, 6)``; ``joints`` ``(N, n, 4)``; ``ik_clamped`` and ``ik_excess``
    ``(N, n, 2)``. Meanings and units are those of :class:`GaitSample`. The arrays may be
    strided views of buffers that belong to this result alone (each call makes new ones).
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


def hip_drop(step_length: ArrayLike, leg_length: ArrayLike) -> FloatArray:
    """Delta_h of eq. (22): how far below full leg length the hip ends a stride (m).

    Elementwise over arrays; a number for numbers.
    """
    return leg_length - np.sqrt(np.square(leg_length) - np.square(0.25 * step_length))


def _lengths(name: str, value: ArrayLike, n_envs: int) -> FloatArray:
    """One segment length per env (m): a number for all, or an array of shape (n_envs,)."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a finite length > 0 m or an array of {n_envs} of them, got {value!r}"
        ) from None
    if array.shape not in ((), (n_envs,)):
        raise ValueError(
            f"{name} must be a number or an array of shape ({n_envs},) (m), got shape {array.shape}"
        )
    ok = np.isfinite(array) & (array > 0.0)
    if not ok.all():
        where = "" if array.ndim == 0 else f" for env {int(np.argmin(ok))}"
        raise ValueError(
            f"{name} must be a finite length > 0 m, got {array.flat[np.argmin(ok)]}{where}"
        )
    return np.broadcast_to(array, (n_envs,)).copy()


def _check_plan_step(dt: float, n: int) -> None:
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite number > 0 s, got {dt!r}")
    if not (isinstance(n, int | np.integer) and n >= 1):
        raise ValueError(f"n must be an integer >= 1, got {n!r}")


class _Tick:
    """Per-sample results of one :meth:`BatchGaitGenerator.plan`, filled segment by segment."""

    __slots__ = (
        "times",
        "sample",
        "out",
        "swing",
        "stride",
        "phase",
        "clamped",
        "locked",
        "unreachable",
    )

    def __init__(self, times: FloatArray, sample: np.ndarray) -> None:
        shape = times.shape  # (n, N)
        self.times = times
        self.sample = sample  # (n, 1): 0, 1, ..., n - 1
        self.out: FloatArray = np.empty(0)  # (n, 3, N, 6), the first segment's array
        self.phase: FloatArray = np.empty(0)
        self.swing = np.empty(shape, dtype=np.int8)
        self.stride = np.empty(shape, dtype=np.int64)
        self.clamped = np.empty(shape, dtype=bool)
        self.locked = np.empty(shape, dtype=bool)
        self.unreachable = np.empty(shape, dtype=bool)


class BatchGaitGenerator:
    """Real-time walking pattern generator (Section III-C, eq. 22-23) for N exoskeletons at once.

    The algorithm of :class:`GaitGenerator` (which is this class with N = 1) over a leading env
    axis: one :meth:`plan` call plans a control tick for every env. Each env has its own leg
    lengths, clock, strides, peak weights and committed landing, and its results are bit for
    bit those of a batch of one fed its inputs, whatever the other envs do and however many
    there are: every operation is elementwise along the env axis (no matrix products, no sums
    across envs or along axes whose length depends on N).

    Strides end at different samples in different envs. A tick is planned in segments: every
    env plans its current stride over the whole tick; the envs whose stride ended inside the
    tick then plan their next stride from its end, and so on. That loop runs once per stride
    end inside the tick (normally once or twice), never once per env; within it everything is
    masks and ``np.where``. An ``if mask.any()`` only skips work whose results the mask would
    discard, and compacting the rows of a mask only saves work: a port to JAX or Warp keeps the
    algorithm as it is (compute all rows, select with the masks; the bounded segment loop
    becomes a fixed count or a ``while_loop``). Per-env Python runs only in :meth:`reset`.

    Args:
        thigh: thigh length lT (m), hip to knee: a number for all envs or an array ``(N,)``.
        shank: shank length lS (m), knee to ankle: likewise.
        n_envs: N, the number of exoskeletons (>= 1).
        peak_mode: ``"exact"`` or ``"paper"``, as for :class:`GaitGenerator`.
        min_remaining: as for :class:`GaitGenerator` (s), the same for all envs.
    """

    def __init__(
        self,
        thigh: ArrayLike,
        shank: ArrayLike,
        n_envs: int,
        peak_mode: PeakMode = "exact",
        min_remaining: float = DEFAULT_MIN_REMAINING,
    ) -> None:
        if not (isinstance(n_envs, int | np.integer) and not isinstance(n_envs, bool)):
            raise ValueError(f"n_envs must be an integer >= 1, got {n_envs!r}")
        if n_envs < 1:
            raise ValueError(f"n_envs must be an integer >= 1, got {n_envs!r}")
        if peak_mode not in ("exact", "paper"):
            raise ValueError(f"peak_mode must be 'exact' or 'paper', got {peak_mode!r}")
        if not (
            isinstance(min_remaining, int | float)
            and math.isfinite(min_remaining)
            and 0.05 <= min_remaining <= 1.0
        ):
            raise ValueError(f"min_remaining must be in [0.05, 1] s, got {min_remaining!r}")
        n_envs = int(n_envs)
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
        self._commit_before = self.min_remaining + _TIME_EPS  # s: landing committed this close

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
        thigh = np.broadcast_to(np.asarray(thigh, dtype=np.float64), rows.shape)
        shank = np.broadcast_to(np.asarray(shank, dtype=np.float64), rows.shape)
        for name, values in (("thigh", thigh), ("shank", shank)):
            if not (np.isfinite(values).all() and (values > 0.0).all()):
                raise ValueError(f"{name} must be finite lengths > 0 m, got {values.tolist()}")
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

    @property
    def time(self) -> np.ndarray:
        """Time since reset of each env ``(N,)`` (s)."""
        return self._time.copy()

    @property
    def swing(self) -> np.ndarray:
        """Swing leg of each env's current stride ``(N,)`` (``RIGHT`` or ``LEFT``)."""
        return self._swing.copy()

    @property
    def stride(self) -> np.ndarray:
        """Index of each env's current stride ``(N,)`` (0 for the first)."""
        return self._stride.copy()

    @property
    def stride_start(self) -> np.ndarray:
        """Start time t0 of each env's current stride ``(N,)`` (s)."""
        return self._t0.copy()

    @property
    def stride_end(self) -> np.ndarray:
        """End time t_f of each env's current stride as last planned ``(N,)`` (s); NaN before."""
        return self._t_end.copy()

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
        """Joints ``(..., N, 4)``, IK clamped and excess ``(2 legs, ..., N)`` for ``(..., N, 6)``.

        Eq. (2-3) for both legs in one call, leg axis first (contiguous along the envs).
        """
        thigh, shank = self._ik_lengths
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

    # ------------------------------------------------------------------ planning
    def check_params(
        self, step_length: ArrayLike, clearance: ArrayLike, step_time: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The three gait parameters as float arrays ``(N,)``, checked against ``PARAM_RANGES``.

        A number applies to every env. Raises a ValueError naming the parameter, its range
        and the first env outside it.
        """
        checked = []
        for (name, (low, high), unit), value in zip(
            _CHECKS, (step_length, clearance, step_time), strict=True
        ):
            try:
                array = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(
                    f"{name} must be numbers in [{low}, {high}] {unit}, got {value!r}"
                ) from None
            if array.shape not in ((), (self.n_envs,)):
                raise ValueError(
                    f"{name} must be a number or an array of shape ({self.n_envs},), "
                    f"got shape {array.shape}"
                )
            ok = (array >= low) & (array <= high)  # False for NaN too
            if not ok.all():
                where = "" if array.ndim == 0 else f" for env {int(np.argmin(ok))}"
                bad = array.flat[np.argmin(ok)]
                raise ValueError(f"{name} must be in [{low}, {high}] {unit}, got {bad}{where}")
            checked.append(np.broadcast_to(array, (self.n_envs,)).copy())
        return checked[0], checked[1], checked[2]

    def plan_checked(
        self, dt: float, n: int, step_length: ArrayLike, clearance: ArrayLike, step_time: ArrayLike
    ) -> BatchGaitSample:
        """:meth:`plan` after :meth:`check_params` (for callers that do not check at their edge)."""
        return self.plan(dt, n, *self.check_params(step_length, clearance, step_time))

    def plan(
        self,
        dt: float,
        n: int,
        step_length: FloatArray,
        clearance: FloatArray,
        step_time: FloatArray,
    ) -> BatchGaitSample:
        """Advance every env by ``n`` steps of ``dt`` (s), its parameters held; one sample per step.

        ``step_length``, ``clearance`` and ``step_time`` are float arrays ``(N,)`` already
        inside ``PARAM_RANGES`` (m, m, s): they are not checked here (the env checks actions at
        its edge; :meth:`check_params` and :meth:`plan_checked` check). Planning a whole tick at
        once is exact: with the parameters held, the closed loop of Theorems 1 and 2 follows
        the open-loop polynomials (Bellman).
        """
        samples = self._plan(dt, n, step_length, clearance, step_time)
        return BatchGaitSample(*(field.swapaxes(0, 1) for field in samples))

    def _plan(
        self,
        dt: float,
        n: int,
        step_length: FloatArray,
        clearance: FloatArray,
        step_time: FloatArray,
    ) -> tuple[np.ndarray, ...]:
        """:meth:`plan`'s fields sample axis first: ``(n, N, ...)``."""
        _check_plan_step(dt, n)
        if self._offsets_key != (dt, n):
            self._offsets_key = (dt, n)
            self._offsets_cache = dt * np.arange(1.0, n + 1.0)[:, None]
            self._sample_cache = np.arange(n)[:, None]
        tick = _Tick(self._offsets_cache + self._time, self._sample_cache)  # (n, N) sample times
        previous_acceleration = self._state[2].copy()
        rows: slice | np.ndarray = slice(None)
        start: np.ndarray | None = None
        while True:  # once per stride end inside the tick, and once more
            following = self._segment(tick, rows, start, step_length, clearance, step_time)
            if following is None:
                break
            rows, start = following

        out = tick.out  # (n, 3, N, 6)
        position, acceleration = out[:, 0], out[:, 2]
        jerk = np.empty(position.shape)
        np.subtract(acceleration[0], previous_acceleration, out=jerk[0])
        np.subtract(acceleration[1:], acceleration[:-1], out=jerk[1:])
        jerk *= 1.0 / dt
        joints, ik_clamped, ik_excess = self._inverse_kinematics(position)
        return (  # in the order of BatchGaitSample's fields
            tick.times,
            position,
            out[:, 1],
            acceleration,
            jerk,
            joints,
            tick.swing,
            tick.phase,
            tick.stride,
            ik_clamped.transpose(1, 2, 0),
            ik_excess.transpose(1, 2, 0),
            tick.clamped,
            tick.locked,
            tick.unreachable,
        )

    def _segment(
        self,
        tick: _Tick,
        rows: slice | np.ndarray,
        start: np.ndarray | None,
        step_length: FloatArray,
        clearance: FloatArray,
        step_time: FloatArray,
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Plan the current stride of envs ``rows`` over the tick, from sample ``start`` on.

        ``rows`` is ``slice(None)`` with ``start`` None for the tick's first segment (all envs
        from its first sample). Returns the envs whose stride ended before the tick's last
        sample and the sample where each one's next stride starts, or None.
        """
        first = start is None
        times = tick.times if first else tick.times[:, rows]  # (n, M)
        time, t0, locked = self._time[rows], self._t0[rows], self._locked[rows]
        in_force = self._t_end[rows]
        if not first:
            step_length, clearance, step_time = step_length[rows], clearance[rows], step_time[rows]

        # Stride end t_f = t0 + ts, unless that is within min_remaining of now (then clamped);
        # an end already in force is never pushed back (fmin: NaN, no end yet, loses).
        requested = t0 + step_time
        floor = np.fmin(time + self.min_remaining, in_force)
        clamped = requested < floor
        t_end = np.maximum(requested, floor)
        any_locked = np.count_nonzero(locked) > 0
        if any_locked:  # the landing is committed: end, targets and k stay, parameters wait
            t_end = np.where(locked, in_force, t_end)
            clamped &= ~locked
        key = self._plan_key[rows]
        kept = key[:, 3] == t_end  # same stride, parameters and end as before: plan kept
        kept &= key[:, 0] == step_length
        kept &= key[:, 1] == clearance
        kept &= key[:, 2] == step_time
        if any_locked:
            kept |= locked
        self._t_end[rows] = t_end
        if np.count_nonzero(kept) < kept.shape[0]:
            self._replan(
                rows, kept, locked if any_locked else None, time, t_end, step_length, clearance
            )
            key[:, 0] = step_length  # harmless where kept (equal) or locked (key unused)
            key[:, 1] = clearance
            key[:, 2] = step_time
            key[:, 3] = t_end
            self._plan_key[rows] = key

        # Theorems 1 and 2 for all six coordinates of every env, over every sample of the tick:
        # with the plan held the closed loop follows its polynomial (Bellman), kept as planned
        segment = planner._batch_evaluate(
            self._polynomial[:, :, rows],
            self._target[rows],
            self._span[rows],
            times - self._origin[rows],
        )
        # Samples within _TIME_EPS of t_end belong to (and end) this stride, so that round-off
        # in the caller's clock never stretches a stride by a step.
        last = times[-1]
        phase = (times - t0) * (1.0 / (t_end - t0))
        falling = segment[:, 1, :, 1::2] < 0.0  # y velocities (n, M, 3)
        if first:  # later segments overwrite the samples of the strides that follow
            tick.out = segment
            tick.phase = phase
            tick.swing[...] = self._swing
            tick.stride[...] = self._stride
            tick.clamped[...] = clamped
            tick.locked[...] = locked
            tick.unreachable[...] = self._unreachable
        else:
            inside = tick.sample >= start  # (n, M): samples of this stride and later
            tick.out[:, :, rows] = np.where(inside[:, None, :, None], segment, tick.out[:, :, rows])
            for array, value in (
                (tick.phase, phase),
                (tick.swing, self._swing[rows]),
                (tick.stride, self._stride[rows]),
                (tick.clamped, clamped),
                (tick.locked, locked),
                (tick.unreachable, self._unreachable[rows]),
            ):
                array[:, rows] = np.where(inside, value, array[:, rows])
            falling &= inside[:, :, None]
        # once a y trajectory has started to descend, its peak is behind it: keep k
        self._peaked[rows] |= falling.any(axis=0)

        # Envs still inside the stride at the tick's last sample continue from it; from
        # min_remaining before the end their end and landing targets are committed.
        self._state[:, rows] = segment[-1]
        self._time[rows] = last
        self._locked[rows] |= t_end - last <= self._commit_before
        ended = last >= t_end - _TIME_EPS
        if not np.count_nonzero(ended):
            return None
        # The others' strides ended inside the tick: land on the targets, alternate legs.
        limit = t_end + _TIME_EPS
        early = last > limit  # and the next stride starts inside the tick
        ids = np.flatnonzero(ended) if first else rows[ended]
        self._state[:, ids] = 0.0
        self._state[0, ids] = self._target[ids]
        self._time[ids] = np.where(early, t_end, last)[ended]
        self._stride[ids] += 1
        self._begin_stride(ids, 1 - self._swing[ids])
        if not np.count_nonzero(early):
            return None
        # its first sample: the first after t_end + _TIME_EPS
        stop = np.count_nonzero(times[:, early] <= limit[early], axis=0)
        return (np.flatnonzero(early) if first else rows[early]), stop

    # ------------------------------------------------------------------ boundary conditions
    def _replan(
        self,
        rows: slice | np.ndarray,
        kept: NDArray[np.bool_],
        locked: NDArray[np.bool_] | None,
        time: FloatArray,
        t_end: FloatArray,
        step_length: FloatArray,
        clearance: FloatArray,
    ) -> None:
        """A new plan where ``kept`` is False: targets (Tables 1 and 2, eq. 22), k, polynomial.

        Computed for all ``rows`` and selected with the masks; the targets need no mask where
        the plan is kept (they are a function of the same parameters), only where locked.
        """
        leg, stance, swing = self.leg_length[rows], self._stance[rows], self._swing[rows]
        hip_final = leg - hip_drop(step_length, leg)
        # x: the hip a quarter and the swing foot half a step ahead of the stance foot
        target = stance[:, None] * _STANCE_X + step_length[:, None] * _STEP_X[swing]
        target[:, 1] = hip_final
        if locked is not None:
            target = np.where(locked[:, None], self._target[rows], target)
        self._target[rows] = target
        # y of hip, right ankle, left ankle: peaks at full leg length and at the clearance
        y_peak = clearance[:, None] * _SWING_Y[swing]
        y_peak[:, 0] = leg
        y_final = hip_final[:, None] * _HIP_Y
        new = ~kept
        remaining = t_end - time
        state = self._state[:, rows]
        if self.peak_mode == "paper":  # eq. (20, k) from the stride's start, every plan
            k = planner.paper_peak_weight(
                (t_end - self._t0[rows])[:, None], self._y0[rows], y_peak, y_final
            )
            self._k[rows, 1::2] = np.where(new[:, None], k, self._k[rows, 1::2])
        else:  # exact k from the current state, for the y trajectories still before their peak
            # (the stance ankle rests at y = 0 = y_peak = y_final: its k = 0 stays)
            solve = (new[:, None] & _MOVING_Y[swing]) & ~self._peaked[rows]
            if np.count_nonzero(solve):
                k, reachable = self._solve_peaks(
                    solve,
                    state[:, :, 1::2],
                    y_peak,
                    y_final,
                    np.repeat(remaining, 3).reshape(-1, 3),
                )
                self._k[rows, 1::2] = np.where(solve, k, self._k[rows, 1::2])
                right = swing == RIGHT
                self._unreachable[rows] = np.where(
                    np.where(right, solve[:, 1], solve[:, 2]),
                    ~np.where(right, reachable[:, 1], reachable[:, 2]),
                    self._unreachable[rows],
                )
        # the polynomials of the plan (Theorems 1 and 2), from now to t_f
        polynomial = planner._batch_coefficients(state, target, self._k[rows], remaining)
        origin = time
        if np.count_nonzero(kept):
            polynomial = np.where(new[:, None], polynomial, self._polynomial[:, :, rows])
            origin = np.where(new, time, self._origin[rows])
            remaining = np.where(new, remaining, self._span[rows])
        self._polynomial[:, :, rows] = polynomial
        self._origin[rows] = origin
        self._span[rows] = remaining

    @staticmethod
    def _solve_peaks(
        solve: NDArray[np.bool_],
        y: FloatArray,
        y_peak: FloatArray,
        y_final: FloatArray,
        remaining: FloatArray,
    ) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Exact k and reachability ``(M, 3)`` of the y rows, meaningful where ``solve`` (not
        all False).

        ``y`` is the y state ``(3 derivatives, M, 3)``. Many rows with few to solve: only
        those are computed (the same numbers row by row, less work).
        """
        if solve.size < _COMPACT_ROWS or 2 * np.count_nonzero(solve) > solve.size:
            return planner.peak_weight_batch(y[0], y[1], y[2], y_peak, y_final, remaining)
        k = np.zeros(solve.shape)
        reachable = np.ones(solve.shape, dtype=bool)
        flat = np.flatnonzero(solve)
        state = y.reshape(3, -1)[:, flat]
        k.reshape(-1)[flat], reachable.reshape(-1)[flat] = planner.peak_weight_batch(
            state[0],
            state[1],
            state[2],
            y_peak.reshape(-1)[flat],
            y_final.reshape(-1)[flat],
            remaining.reshape(-1)[flat],
        )
        return k, reachable


class GaitGenerator:
    """Real-time walking pattern generator (Section III-C, eq. 22-23) for one exoskeleton.

    A :class:`BatchGaitGenerator` with N = 1 behind a scalar face: the same numbers, bit for
    bit, as env i of a batch fed the same inputs.

    Args:
        thigh: thigh length lT (m), hip to knee.
        shank: shank length lS (m), knee to ankle.
        peak_mode: ``"exact"`` (default) chooses the peak weight k of each y trajectory so
            that it peaks exactly at its target (swing ankle at ``clearance``, hip at
            ``thigh + shank``), re-solving from the current state whenever a target changes
            before the peak; ``"paper"`` uses eq. (20, k) as printed, recomputed every call
            from the stride's start (the swing ankle then peaks about 9 % above Hs).
        min_remaining: shortest time (s) left to the end of a stride when a cut of
            ``step_time`` would put the end at or before now. Once less than this is left,
            the stride's end and landing targets are committed: later parameters wait for
            the next stride (so no change can ask for a landing in a few milliseconds).
    """

    def __init__(
        self,
        thigh: float,
        shank: float,
        peak_mode: PeakMode = "exact",
        min_remaining: float = DEFAULT_MIN_REMAINING,
    ) -> None:
        for name, value in (("thigh", thigh), ("shank", shank)):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite length > 0 m, got {value!r}")
        self._batch = BatchGaitGenerator(float(thigh), float(shank), 1, peak_mode, min_remaining)
        self._set_face()

    @classmethod
    def over(cls, batch: BatchGaitGenerator) -> GaitGenerator:
        """The face of an existing batch of one (what a single env shows of its planner)."""
        if batch.n_envs != 1:
            raise ValueError(f"a GaitGenerator face needs a batch of 1, got {batch.n_envs}")
        face = cls.__new__(cls)
        face._batch = batch
        face._set_face()
        return face

    def _set_face(self) -> None:
        batch = self._batch
        thigh, shank = float(batch.thigh[0]), float(batch.shank[0])
        peak_mode, min_remaining = batch.peak_mode, batch.min_remaining
        self.thigh = float(thigh)
        self.shank = float(shank)
        self.leg_length = self.thigh + self.shank
        self.peak_mode: PeakMode = peak_mode
        self.min_remaining = float(min_remaining)

    def reset(self) -> None:
        """Stand with the feet together at x = 0, legs straight; the right leg swings next."""
        self._batch.reset()

    @property
    def time(self) -> float:
        """Time since reset (s)."""
        return float(self._batch._time[0])

    @property
    def swing(self) -> int:
        """Swing leg of the current stride (``RIGHT`` or ``LEFT``)."""
        return int(self._batch._swing[0])

    @property
    def stride(self) -> int:
        """Index of the current stride (0 for the first)."""
        return int(self._batch._stride[0])

    @property
    def stride_start(self) -> float:
        """Start time t0 of the current stride (s)."""
        return float(self._batch._t0[0])

    @property
    def stride_end(self) -> float | None:
        """End time t_f of the current stride as last planned (s), None before planning."""
        end = float(self._batch._t_end[0])
        return None if math.isnan(end) else end

    @property
    def state(self) -> np.ndarray:
        """Copy of the planned ``(6, 3)`` state: position, velocity, acceleration per coordinate."""
        return self._batch._state[:, 0].T.copy()

    @property
    def _state(self) -> np.ndarray:
        """The planned ``(6, 3)`` state itself, a writable view (for tests that perturb it)."""
        return self._batch._state[:, 0].T

    def joint_angles(self) -> np.ndarray:
        """Joint angles ``(4,)`` (order ``JOINTS``) of the current planned state (IK, eq. 3)."""
        return self._batch.joint_angles()[0]

    def step(self, dt: float, params: GaitParams) -> GaitSample:
        """Advance by ``dt`` (s) with ``params`` and return the planned sample at the end."""
        batch = self.plan(dt, 1, params)
        return GaitSample(*(field[0] for field in batch))

    def plan(self, dt: float, n: int, params: GaitParams) -> GaitSample:
        """Advance by ``n`` steps of ``dt`` (s) with ``params`` held; one sample per step.

        Planning a whole control tick at once is exact: with the parameters held, the
        closed loop of Theorems 1 and 2 follows the open-loop polynomials (Bellman).
        """
        if not isinstance(params, GaitParams):
            raise ValueError(f"params must be a GaitParams, got {type(params).__name__}")
        samples = self._batch._plan(
            dt,
            n,
            np.array([params.step_length]),
            np.array([params.clearance]),
            np.array([params.step_time]),
        )
        return GaitSample(*(field[:, 0] for field in samples))
