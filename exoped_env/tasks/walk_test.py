"""A timed walk test (the six-minute walk test of gait rehabilitation): its clock and its end.

The test lasts ``test_duration``: the agent observes the time since reset on that scale (the
share of the test done, 0 to 1), and the episode is over, truncated, after the test's ticks.
Everything else is level walking without a speed command (``ExopedWalkTest-v1``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exoped_env.core.checks import check_number
from exoped_env.sim.observations import ObsField, fields
from exoped_env.sim.task import Task, TaskContext, TickState


@dataclass(frozen=True)
class WalkTestSettings:
    """The test's duration (s): the episode's end and the clock's scale."""

    test_duration: float = 360.0  # s: six minutes

    def __post_init__(self) -> None:
        duration = check_number("test_duration", self.test_duration, 1e-3, 86400.0, "s")
        object.__setattr__(self, "test_duration", duration)


def elapsed_time_observation(start: int, test_duration: float) -> dict[str, ObsField]:
    """The walk test's clock, at ``start``: the time since reset over the test's duration
    (s; the share of the test done, 0 to 1)."""
    return fields([("elapsed_time", 1, "s", test_duration, "time since reset")], start)


class WalkTestClock(Task):
    """The test's clock in the observation and its end after ``round(test_duration / dt)``
    ticks (at least one)."""

    name = "walk_test"
    Settings = WalkTestSettings

    def observation(self, start: int) -> dict[str, ObsField]:
        return elapsed_time_observation(start, self.settings.test_duration)

    def bind(self, context: TaskContext) -> None:
        super().bind(context)
        check_number("test_duration", self.settings.test_duration, context.dt, 86400.0, "s")
        self._ticks = int(round(self.settings.test_duration / context.dt))
        self._column = context.observation_structure["elapsed_time"].index.start

    @property
    def episode_ticks(self) -> int:
        return self._ticks

    def observe(self, obs: np.ndarray, state: TickState) -> None:
        obs[:, self._column] = state.episode_time
