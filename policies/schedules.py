"""Baselines that follow a gait given in advance: one constant gait, or a schedule over time
(the paper's experiments, ``exoped_env.core.experiments``)."""

from __future__ import annotations

import numpy as np

from exoped_env.core.experiments import SCHEDULES, Schedule, params_at
from exoped_env.core.gait_params import GaitParams
from policies.base import BaselinePolicy, GaitContext, check_in_map

#: The constant gait a prototype walked with (about 0.18 m/s; ``docs/paper.md``).
DEFAULT_CONSTANT_GAIT = GaitParams(step_length=0.6, clearance=0.1, step_time=1.2)


class ConstantGait(BaselinePolicy):
    """The same step length, clearance and step time at every tick."""

    name = "constant"

    def __init__(
        self,
        context: GaitContext,
        step_length: float = DEFAULT_CONSTANT_GAIT.step_length,
        clearance: float = DEFAULT_CONSTANT_GAIT.clearance,
        step_time: float = DEFAULT_CONSTANT_GAIT.step_time,
    ) -> None:
        super().__init__(context)
        self.params = GaitParams(step_length, clearance, step_time)
        check_in_map(self.params, self.action_map)
        self._row = np.array([[step_length, clearance, step_time]], dtype=np.float64)

    def _values(self, observations: np.ndarray, starts: np.ndarray) -> np.ndarray:
        return np.repeat(self._row, observations.shape[0], axis=0)


class SchedulePolicy(BaselinePolicy):
    """Piecewise-constant gait parameters over time (the paper's experiments).

    Tick ``k`` of an episode (k = 0 first) uses the parameters in force at ``t = k * dt``,
    as ``exoped_rl.paper.experiments.gait_run`` does. After the schedule's last change its
    parameters are held until the episode ends (experiment 1 then keeps stepping in place
    with Ls = 0).
    """

    def __init__(self, context: GaitContext, schedule: Schedule, name: str = "schedule") -> None:
        super().__init__(context)
        if not schedule or schedule[0][0] != 0.0:
            raise ValueError("schedule must be non-empty and start at t = 0 s")
        for _, params in schedule:
            check_in_map(params, self.action_map)
        self.schedule = schedule
        self.name = name
        self._ticks = np.zeros(0, dtype=np.int64)

    def _resize(self, n: int) -> None:
        self._ticks = np.zeros(n, dtype=np.int64)

    def _values(self, observations: np.ndarray, starts: np.ndarray) -> np.ndarray:
        self._ticks[starts] = 0
        out = np.empty((observations.shape[0], 3))
        for i, tick in enumerate(self._ticks):
            p = params_at(self.schedule, float(tick) * self.dt)
            out[i] = (p.step_length, p.clearance, p.step_time)
        self._ticks += 1
        return out


def experiment_policy(context: GaitContext, experiment: str) -> SchedulePolicy:
    """The schedule of ``"experiment1"`` or ``"experiment2"`` (``exoped_env.core.experiments``)."""
    if experiment not in SCHEDULES:
        raise ValueError(f"experiment must be one of {sorted(SCHEDULES)}, got {experiment!r}")
    return SchedulePolicy(context, SCHEDULES[experiment][0], name=experiment)
