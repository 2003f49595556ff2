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

The generator is split by job over these modules:

- ``gait_params``: ``GaitParams``, ``PARAM_RANGES`` and their checks;
- ``gait_sample``: ``COORDINATES``, ``JOINTS``, ``RIGHT``/``LEFT``, ``GaitSample``,
  ``BatchGaitSample`` and the inverse kinematics of the six coordinates;
- ``stride``: the boundary conditions of a stride (Tables 1 and 2, eq. 22: ``hip_drop``) and
  its peak weights;
- ``gait_state``, ``gait_batch``: :class:`BatchGaitGenerator`, its per-env state and its
  planning of a tick;
- here: :class:`GaitGenerator`, the scalar face of a batch of one.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from exoped_env.core.checks import check_positive
from exoped_env.core.gait_batch import BatchGaitGenerator
from exoped_env.core.gait_params import GaitParams
from exoped_env.core.gait_sample import (
    GaitSample,
)
from exoped_env.core.gait_state import DEFAULT_MIN_REMAINING, PeakMode

__all__ = ["GaitGenerator"]


class _FirstEnv:
    """A read-only attribute of a :class:`GaitGenerator`: env 0's entry of a batch array."""

    def __init__(self, source: str, convert: Callable[[np.generic], float | int], doc: str) -> None:
        self._source = source
        self._convert = convert
        self.__doc__ = doc

    def __get__(self, face: GaitGenerator, owner: type | None = None) -> float | int:
        return self._convert(getattr(face._batch, self._source)[0])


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
        thigh = check_positive("thigh", thigh, "m")
        shank = check_positive("shank", shank, "m")
        self._batch = BatchGaitGenerator(thigh, shank, 1, peak_mode, min_remaining)
        self.refresh()

    @classmethod
    def over(cls, batch: BatchGaitGenerator) -> GaitGenerator:
        """The face of an existing batch of one (what a single env shows of its planner)."""
        if batch.n_envs != 1:
            raise ValueError(f"a GaitGenerator face needs a batch of 1, got {batch.n_envs}")
        face = cls.__new__(cls)
        face._batch = batch
        face.refresh()
        return face

    @property
    def batch(self) -> BatchGaitGenerator:
        """The batch of one this face shows."""
        return self._batch

    def refresh(self) -> None:
        """Read the leg lengths and settings from the batch again (after ``set_legs``)."""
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

    time = _FirstEnv("time", float, "Time since reset (s).")
    swing = _FirstEnv("swing", int, "Swing leg of the current stride (``RIGHT`` or ``LEFT``).")
    stride = _FirstEnv("stride", int, "Index of the current stride (0 for the first).")
    stride_start = _FirstEnv("stride_start", float, "Start time t0 of the current stride (s).")

    @property
    def stride_end(self) -> float | None:
        """End time t_f of the current stride as last planned (s), None before planning."""
        end = float(self._batch.stride_end[0])
        return None if math.isnan(end) else end

    @property
    def state(self) -> np.ndarray:
        """Copy of the planned ``(6, 3)`` state: position, velocity, acceleration per coordinate."""
        return self._batch.state[0]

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
        samples = self._batch.plan(
            dt,
            n,
            np.array([params.step_length]),
            np.array([params.clearance]),
            np.array([params.step_time]),
        )
        return GaitSample(*(field[0] for field in samples))
