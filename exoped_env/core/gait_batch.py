"""The batched walking pattern generator (Section III-C, eq. 22-23): N exoskeletons at once.

:class:`BatchGaitGenerator` plans a control tick for every env, on the per-env state of
``exoped_env.core.gait_state`` (clock, stride and swing leg, the plan in force, the committed
landing). Each :meth:`~BatchGaitGenerator.plan` call re-derives the stride's boundary conditions
(``exoped_env.core.stride``) from the gait parameters given, keeps the plan while they and the
stride's end are unchanged, and evaluates the planners of Theorems 1 and 2
(``exoped_env.core.planner_batch``) over the samples of the tick. ``exoped_env.core.gait``
describes the algorithm, gives its one-exoskeleton face and re-exports this class.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exoped_env.core import planner_batch
from exoped_env.core.checks import check_integer, check_positive
from exoped_env.core.gait_params import check_gait_params
from exoped_env.core.gait_sample import RIGHT, BatchGaitSample
from exoped_env.core.gait_state import TIME_EPS, BatchGaitState
from exoped_env.core.peak import paper_peak_weight
from exoped_env.core.stride import MOVING_Y, solve_peaks, stride_targets

__all__ = ["BatchGaitGenerator"]

FloatArray = NDArray[np.float64]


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


class BatchGaitGenerator(BatchGaitState):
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

    # ------------------------------------------------------------------ planning
    def check_params(
        self, step_length: ArrayLike, clearance: ArrayLike, step_time: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The three gait parameters as float arrays ``(N,)``, checked against ``PARAM_RANGES``.

        A number applies to every env. Raises a ValueError naming the parameter, its range
        and the first env outside it.
        """
        return check_gait_params(self.n_envs, step_length, clearance, step_time)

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
        check_positive("dt", dt, "s")
        check_integer("n", n, 1)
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
        segment = planner_batch.batch_evaluate(
            self._polynomial[:, :, rows],
            self._target[rows],
            self._span[rows],
            times - self._origin[rows],
        )
        # Samples within TIME_EPS of t_end belong to (and end) this stride, so that round-off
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
        ended = last >= t_end - TIME_EPS
        if not np.count_nonzero(ended):
            return None
        # The others' strides ended inside the tick: land on the targets, alternate legs.
        limit = t_end + TIME_EPS
        early = last > limit  # and the next stride starts inside the tick
        ids = np.flatnonzero(ended) if first else rows[ended]
        self._state[:, ids] = 0.0
        self._state[0, ids] = self._target[ids]
        self._time[ids] = np.where(early, t_end, last)[ended]
        self._stride[ids] += 1
        self._begin_stride(ids, 1 - self._swing[ids])
        if not np.count_nonzero(early):
            return None
        # its first sample: the first after t_end + TIME_EPS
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
        swing = self._swing[rows]
        target, y_peak, y_final = stride_targets(
            self.leg_length[rows], self._stance[rows], swing, step_length, clearance
        )
        if locked is not None:
            target = np.where(locked[:, None], self._target[rows], target)
        self._target[rows] = target
        new = ~kept
        remaining = t_end - time
        state = self._state[:, rows]
        if self.peak_mode == "paper":  # eq. (20, k) from the stride's start, every plan
            k = paper_peak_weight(
                (t_end - self._t0[rows])[:, None], self._y0[rows], y_peak, y_final
            )
            self._k[rows, 1::2] = np.where(new[:, None], k, self._k[rows, 1::2])
        else:  # exact k from the current state, for the y trajectories still before their peak
            # (the stance ankle rests at y = 0 = y_peak = y_final: its k = 0 stays)
            solve = (new[:, None] & MOVING_Y[swing]) & ~self._peaked[rows]
            if np.count_nonzero(solve):
                k, reachable = solve_peaks(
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
        polynomial = planner_batch.batch_coefficients(state, target, self._k[rows], remaining)
        origin = time
        if np.count_nonzero(kept):
            polynomial = np.where(new[:, None], polynomial, self._polynomial[:, :, rows])
            origin = np.where(new, time, self._origin[rows])
            remaining = np.where(new, remaining, self._span[rows])
        self._polynomial[:, :, rows] = polynomial
        self._origin[rows] = origin
        self._span[rows] = remaining
