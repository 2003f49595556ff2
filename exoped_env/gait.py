"""Walking pattern generator of Section III-C: gait parameters -> six planned coordinates -> joints.

Every call re-derives the stride's boundary conditions (Tables 1 and 2, eq. 22) from the gait
parameters it is given, and advances the six trajectories (x and y of the hip and of both
ankles) with the exact closed-loop planners of Theorems 1 and 2 (eq. 23). Parameters may
therefore change at any instant; position, velocity and acceleration stay continuous.

Conventions (paper, Section II, and ``NOTES.md``): sagittal plane, x forward, y up, origin at
the initial right ankle. The generator starts standing with the feet together; the right leg
swings first. The swing foot lands ``0.5 * step_length`` ahead of the stance foot and the hip
ends ``0.25 * step_length`` ahead of it, so a stride from feet together is a half step and
``step_length = 0`` brings the feet together (experiment 1's last half step). At each stride
end ``t_f = t0 + step_time`` the swing leg alternates and the next stride starts from the
state the last one ended in.

Plain numpy: a robot controller can import this module as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from exoped_env import kinematics, planner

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
    "step_length": (0.0, 1.0),  # m, Ls
    "clearance": (0.0, 0.3),  # m, Hs
    "step_time": (0.1, 10.0),  # s, ts
}
_UNITS = {"step_length": "m", "clearance": "m", "step_time": "s"}
_CHECKS = tuple((name, PARAM_RANGES[name], _UNITS[name]) for name in PARAM_RANGES)

_TIME_EPS = 1e-9  # s: a sample this close to a stride's end is at the end
DEFAULT_MIN_REMAINING = 0.2  # s; shortest time left to a stride's end after a cut of step_time

PeakMode = Literal["exact", "paper"]

_X = np.array([0, 2, 4])  # hip, right ankle, left ankle: x columns of COORDINATES
_Y = _X + 1  # and their y columns
_HIP, _RIGHT_ANKLE, _LEFT_ANKLE = 0, 1, 2  # rows of the (3, ...) per-joint planner arrays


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
    def _unchecked(cls, step_length: float, clearance: float, step_time: float) -> GaitParams:
        """For callers whose floats lie in ``PARAM_RANGES`` by construction (the action map)."""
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


def hip_drop(step_length: float, leg_length: float) -> float:
    """Delta_h of eq. (22): how far below full leg length the hip ends a stride (m)."""
    return leg_length - math.sqrt(leg_length**2 - (0.25 * step_length) ** 2)


class GaitGenerator:
    """Real-time walking pattern generator (Section III-C, eq. 22-23).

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
        if peak_mode not in ("exact", "paper"):
            raise ValueError(f"peak_mode must be 'exact' or 'paper', got {peak_mode!r}")
        if not (
            isinstance(min_remaining, int | float)
            and math.isfinite(min_remaining)
            and 0.05 <= min_remaining <= 1.0
        ):
            raise ValueError(f"min_remaining must be in [0.05, 1] s, got {min_remaining!r}")
        self.thigh = float(thigh)
        self.shank = float(shank)
        self.leg_length = self.thigh + self.shank
        self.peak_mode: PeakMode = peak_mode
        self.min_remaining = float(min_remaining)
        self._counts_cache = np.zeros(0)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Stand with the feet together at x = 0, legs straight; the right leg swings next."""
        self._state = np.zeros((6, 3))
        self._state[1, 0] = self.leg_length  # hip_y
        self._time = 0.0
        self._stride = 0
        self._begin_stride(swing=RIGHT)

    def _begin_stride(self, swing: int) -> None:
        self._swing = swing
        self._t0 = self._time
        self._t_end: float | None = None  # stride end in force (None: not yet planned)
        # (t_end, targets, k) once less than min_remaining is left: the landing is committed
        self._lock: tuple[float, np.ndarray, np.ndarray] | None = None
        stance_x = 4 if swing == RIGHT else 2
        self._stance_x0 = self._state[stance_x, 0]
        self._y0 = self._state[_Y, 0].copy()  # y at the stride start (eq. 20, paper mode)
        self._k = np.zeros(3)
        self._peaked = np.zeros(3, dtype=bool)
        self._unreachable = False
        # ((params, t_end), targets, k) of the last plan of this stride, reused while equal
        self._planned: tuple[tuple[GaitParams, float], np.ndarray, np.ndarray] | None = None

    @property
    def time(self) -> float:
        """Time since reset (s)."""
        return self._time

    @property
    def swing(self) -> int:
        """Swing leg of the current stride (``RIGHT`` or ``LEFT``)."""
        return self._swing

    @property
    def stride(self) -> int:
        """Index of the current stride (0 for the first)."""
        return self._stride

    @property
    def stride_start(self) -> float:
        """Start time t0 of the current stride (s)."""
        return self._t0

    @property
    def stride_end(self) -> float | None:
        """End time t_f of the current stride as last planned (s), None before planning."""
        return self._t_end

    @property
    def state(self) -> np.ndarray:
        """Copy of the planned ``(6, 3)`` state: position, velocity, acceleration per coordinate."""
        return self._state.copy()

    def joint_angles(self) -> np.ndarray:
        """Joint angles ``(4,)`` (order ``JOINTS``) of the current planned state (IK, eq. 3)."""
        return self._inverse_kinematics(self._state[None, :, 0])[0][0]

    def _inverse_kinematics(
        self, position: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joints (n, 4), IK clamped and excess (n, 2) for positions (n, 6), eq. (2-3)."""
        hip, knee, clamped, excess = kinematics._inverse(
            position[:, 2::2] - position[:, 0:1],  # right, left ankle x minus hip x
            position[:, 3::2] - position[:, 1:2],  # and their y minus hip y
            self.thigh,
            self.shank,
        )
        joints = np.empty(hip.shape + (2,))  # (n, leg, joint): hip_r, knee_r, hip_l, knee_l
        joints[..., 0] = hip
        joints[..., 1] = knee
        return joints.reshape(-1, 4), clamped, excess

    # ------------------------------------------------------------------ planning
    def step(self, dt: float, params: GaitParams) -> GaitSample:
        """Advance by ``dt`` (s) with ``params`` and return the planned sample at the end."""
        batch = self.plan(dt, 1, params)
        return GaitSample(*(field[0] for field in batch))

    def plan(self, dt: float, n: int, params: GaitParams) -> GaitSample:
        """Advance by ``n`` steps of ``dt`` (s) with ``params`` held; one sample per step.

        Planning a whole control tick at once is exact: with the parameters held, the
        closed loop of Theorems 1 and 2 follows the open-loop polynomials (Bellman).
        """
        if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a finite number > 0 s, got {dt!r}")
        if not (isinstance(n, int | np.integer) and n >= 1):
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        if not isinstance(params, GaitParams):
            raise ValueError(f"params must be a GaitParams, got {type(params).__name__}")

        times = self._time + dt * self._counts(n)
        states = np.empty((n, 6, 3))
        # per-sample flags and labels, filled stride segment by stride segment
        swing = np.empty(n, dtype=np.int8)
        stride = np.empty(n, dtype=np.int64)
        phase = np.empty(n)
        t_clamped = np.empty(n, dtype=bool)
        locked = np.empty(n, dtype=bool)
        unreachable = np.empty(n, dtype=bool)
        previous_acc = self._state[:, 2].copy()

        i = 0
        while i < n:
            if self._lock is not None:  # the landing is committed: parameters wait
                t_end, target, k = self._lock
                clamped = False
            else:
                t_end, clamped = self._stride_end(params)
                if self._planned is not None and self._planned[0] == (params, t_end):
                    target, k = self._planned[1:]  # same stride, parameters and end as before
                else:
                    target, y_peak, y_final = self._targets(params)
                    k = np.zeros(6)
                    k[_Y] = self._peak_weights(y_peak, y_final, t_end)
                    self._planned = ((params, t_end), target, k)
            # Samples within _TIME_EPS of t_end belong to (and end) this stride, so that
            # round-off in the caller's clock never stretches a stride by a step.
            if times[-1] <= t_end + _TIME_EPS:
                j = n
            else:
                j = i + int(np.searchsorted(times[i:], t_end + _TIME_EPS, side="right"))
            if j > i:
                # Theorems 1 and 2 for all six coordinates in one call (inputs validated at
                # the edges: GaitParams, dt and n)
                segment = planner._trajectory_shared_time(
                    self._state, target, k, t_end - self._time, times[i:j] - self._time
                )
                states[i:j] = segment
                swing[i:j] = self._swing
                stride[i:j] = self._stride
                phase[i:j] = (times[i:j] - self._t0) * (1.0 / (t_end - self._t0))
                t_clamped[i:j] = clamped
                locked[i:j] = self._lock is not None
                unreachable[i:j] = self._unreachable
                # once a y trajectory has started to descend, its peak is behind it: keep k
                self._peaked |= segment[:, 1::2, 1].min(axis=0) < 0.0
            if j < n or times[j - 1] >= t_end - _TIME_EPS:
                # The stride ends inside this window: land on the targets, alternate legs.
                self._state[:] = target
                self._time = t_end if j < n else float(times[-1])
                self._stride += 1
                self._begin_stride(LEFT if self._swing == RIGHT else RIGHT)
            else:
                self._state = states[-1].copy()
                self._time = float(times[-1])
                if self._lock is None and t_end - self._time <= self.min_remaining + _TIME_EPS:
                    # min_remaining before the end, the landing targets are committed
                    self._lock = (t_end, target, k)
            i = j

        position = states[..., 0]
        acceleration = states[..., 2]
        jerk = np.empty((n, 6))
        jerk[0] = acceleration[0] - previous_acc
        np.subtract(acceleration[1:], acceleration[:-1], out=jerk[1:])
        jerk *= 1.0 / dt
        joints, ik_clamped, ik_excess = self._inverse_kinematics(position)
        return GaitSample(
            time=times,
            position=position,
            velocity=states[..., 1],
            acceleration=acceleration,
            jerk=jerk,
            joints=joints,
            swing=swing,
            phase=phase,
            stride=stride,
            ik_clamped=ik_clamped,
            ik_excess=ik_excess,
            step_time_clamped=t_clamped,
            locked=locked,
            clearance_unreachable=unreachable,
        )

    def _counts(self, n: int) -> np.ndarray:
        """1, 2, ..., n as floats (cached: the env asks for the same n every tick)."""
        if self._counts_cache.shape[0] != n:
            self._counts_cache = np.arange(1.0, n + 1.0)
        return self._counts_cache

    # ------------------------------------------------------------------ boundary conditions
    def _stride_end(self, params: GaitParams) -> tuple[float, bool]:
        """t_f = t0 + ts, unless that is within ``min_remaining`` of now (then clamped)."""
        requested = self._t0 + params.step_time
        floor = self._time + self.min_remaining
        if self._t_end is not None:
            floor = min(floor, self._t_end)  # an end already in force is never pushed back
        clamped = requested < floor
        self._t_end = floor if clamped else requested
        return self._t_end, clamped

    def _targets(self, params: GaitParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tables 1 and 2 for the current swing leg.

        Returns the final state of the six coordinates ``(6, 3)`` (all at rest) and the
        y peaks and y finals ``(3,)`` of hip, right ankle, left ankle.
        """
        ls, leg, stance = params.step_length, self.leg_length, self._stance_x0
        right_swings = self._swing == RIGHT
        hip_final = leg - hip_drop(ls, leg)
        swing_x, stance_x = stance + 0.5 * ls, stance
        target = np.array(  # final (position, velocity, acceleration): at rest
            [
                (stance + 0.25 * ls, 0.0, 0.0),  # hip x
                (hip_final, 0.0, 0.0),  # hip y
                (swing_x if right_swings else stance_x, 0.0, 0.0),  # right ankle x
                (0.0, 0.0, 0.0),
                (stance_x if right_swings else swing_x, 0.0, 0.0),  # left ankle x
                (0.0, 0.0, 0.0),
            ]
        )
        clearance = params.clearance
        y_peak = np.array((leg, clearance, 0.0) if right_swings else (leg, 0.0, clearance))
        y_final = np.array((hip_final, 0.0, 0.0))
        return target, y_peak, y_final

    def _peak_weights(self, y_peak: np.ndarray, y_final: np.ndarray, t_end: float) -> np.ndarray:
        """Peak weight k of the three y trajectories (eq. 20, or exact)."""
        if self.peak_mode == "paper":
            self._k = planner.peak_weight(t_end - self._t0, self._y0, y_peak, y_final, "paper")
            return self._k
        replan = ~self._peaked  # (plan() reuses k itself while parameters and end hold)
        if not replan.any():
            return self._k
        rows = slice(None) if replan.all() else replan  # a view when every row is solved
        k, reachable = planner._peak_weight(
            self._state[_Y][rows], y_peak[rows], y_final[rows], np.float64(t_end - self._time)
        )
        self._k[rows] = k
        swing_row = _RIGHT_ANKLE if self._swing == RIGHT else _LEFT_ANKLE
        if replan[swing_row]:
            self._unreachable = not bool(reachable[int(np.count_nonzero(replan[:swing_row]))])
        return self._k
