"""The ``scaling`` baseline: a gait scaled to the pilot's legs and the commanded speed."""

from __future__ import annotations

import numpy as np

from exoped_env.core.body import PilotParams, leg_lengths
from exoped_env.core.checks import check_number
from exoped_env.core.gait_params import GaitParams
from policies.base import (
    NOMINAL_SPEED,
    REFERENCE_HEIGHT,
    GaitContext,
    PilotAndCommand,
    check_in_map,
)


class ScalingRule(PilotAndCommand):
    """Step length in proportion to leg length, cadence from the commanded speed.

    Walking's dynamic similarity (equal Froude numbers v^2 / (g l) for bodies of different
    leg length l) scales the step with the leg: Ls = ``step_fraction`` x (thigh + shank),
    the leg lengths of the observed pilot height (Winter's fractions; the env's fixed pilot
    when it does not observe one). The hip advances Ls / 2 per stride, so the step time that
    walks at the commanded speed v is ts = Ls / (2 v), kept inside the action range; a
    command of 0 brings the feet together (Ls = 0) and stands. Without a speed command in
    the observation it walks at ``nominal_speed``. The parameters are chosen at a stride's
    start and held through it.
    """

    name = "scaling"

    def __init__(
        self,
        context: GaitContext,
        step_fraction: float = 0.9,
        clearance: float = 0.1,
        nominal_speed: float = NOMINAL_SPEED,
        pilot_height: float = REFERENCE_HEIGHT,
    ) -> None:
        super().__init__(context, nominal_speed, pilot_height)
        self.step_fraction = check_number("step_fraction", step_fraction, 0.0, 1.2)
        check_in_map(GaitParams(0.0, clearance, self.action_map.step_time[1]), self.action_map)
        self.clearance = float(clearance)

    def _choose(self, observations: np.ndarray, rows: np.ndarray) -> np.ndarray:
        heights, speeds = self._pilot_and_command(observations, rows)
        (ls_low, ls_high), (ts_low, ts_high) = (
            self.action_map.step_length,
            self.action_map.step_time,
        )
        scales = self.step_length_scales(observations[rows]).tolist()
        out = np.empty((rows.size, 3))
        for j, (height, speed) in enumerate(zip(heights.tolist(), speeds.tolist(), strict=True)):
            lengths = leg_lengths(PilotParams(height=height))  # Winter: height alone
            low, high = ls_low * scales[j], ls_high * scales[j]  # this pilot's range
            if speed <= 1e-3:  # stop: feet together, slowly
                out[j] = (max(low, 0.0), self.clearance, ts_high)
                continue
            step = min(max(self.step_fraction * (lengths.thigh + lengths.shank), low), high)
            out[j] = (step, self.clearance, min(max(0.5 * step / speed, ts_low), ts_high))
        return out
