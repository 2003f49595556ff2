"""The user's intent for N envs: a commanded walking speed, and the walking speed it is met by.

The speed command adds two observation entries (the command and the filtered walking speed)
and pays ``reward_tracking`` in place of the level task's ``reward_progress`` (``replaces``).
The walking speed, the pelvis speed through a first-order low-pass, is kept (and reported in
``info``, with the command, 0 without one) whether or not there is a command: every env has
this task, and ``speed_command_range=None`` means no command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exoped_env.core import rewards
from exoped_env.core.checks import check_number, check_range
from exoped_env.sim.observations import ObsField, fields
from exoped_env.sim.task import Task, TaskContext, TickOutcome, TickState


@dataclass(frozen=True)
class SpeedCommand:
    """The user's intent: a commanded walking speed, resampled during an episode.

    Every ``speed_command_period`` seconds (uniform) the command is drawn anew: 0 (stop) with
    ``stop_probability``, else uniform in ``speed_command_range`` (None: no command). The
    walking speed compared with it is the pelvis speed low-pass filtered with time constant
    ``speed_filter_time`` (a stride's stop-and-go is not a tracking error); ``reward_tracking``
    is at most ``tracking_weight`` per tick and falls to 1/e of it ``tracking_width`` off the
    command.
    """

    #: m/s: the gait library walks every height band at about 0.3 m/s within 1.2x the
    #: drives' continuous rating (``docs/gait_library.md``)
    speed_command_range: tuple[float, float] | None = (0.1, 0.3)  # m/s
    speed_command_period: tuple[float, float] = (3.0, 6.0)  # s
    stop_probability: float = 0.2
    speed_filter_time: float = 1.0  # s
    tracking_weight: float = 1.0
    tracking_width: float = 0.1  # m/s

    def __post_init__(self) -> None:
        checked = {
            "speed_command_period": check_range(
                "speed_command_period", self.speed_command_period, 0.2, 100.0
            ),
            "stop_probability": check_number("stop_probability", self.stop_probability, 0.0, 1.0),
            "speed_filter_time": check_number(
                "speed_filter_time", self.speed_filter_time, 0.02, 10.0, "s"
            ),
            "tracking_weight": check_number("tracking_weight", self.tracking_weight, 0.0, 1e6),
            "tracking_width": check_number(
                "tracking_width", self.tracking_width, 1e-3, 10.0, "m/s"
            ),
        }
        if self.speed_command_range is not None:
            checked["speed_command_range"] = check_range(
                "speed_command_range", self.speed_command_range, 0.0, 1.0
            )
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    @property
    def commanded(self) -> bool:
        """Whether there is a command (else the task only filters the walking speed)."""
        return self.speed_command_range is not None


def command_observation(start: int) -> dict[str, ObsField]:
    """The walking-command entries, appended at ``start`` when the env has a speed command."""
    return fields(
        [
            ("speed_command", 1, "m/s", 1.0, "the commanded walking speed"),
            ("walking_speed", 1, "m/s", 1.0, "pelvis forward speed, low-pass filtered"),
        ],
        start,
    )


class SpeedTracking(Task):
    """Per-env speed commands (m/s; 0 without a command), their schedule and the filtered
    walking speed, ``(N,)`` arrays."""

    name = "command"
    Settings = SpeedCommand
    ROW_STATE = ("speed_command", "walking_speed", "episode_time", "next_command")

    def observation(self, start: int) -> dict[str, ObsField]:
        return command_observation(start) if self.settings.commanded else {}

    def bind(self, context: TaskContext) -> None:
        super().bind(context)
        n = context.n_envs
        self.speed_command = np.zeros(n)  # m/s
        self.walking_speed = np.zeros(n)  # m/s, filtered
        self.episode_time = np.zeros(n)  # s
        self.next_command = np.zeros(n)  # s, episode time of the next draw
        self._alpha = 1.0 - math.exp(-context.dt / self.settings.speed_filter_time)

    def reset(self, ids: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """Start the episodes of envs ``ids``: still, with a first command."""
        self.episode_time[ids] = 0.0
        self.walking_speed[ids] = 0.0
        if self.settings.commanded:
            self.next_command[ids] = 0.0
            self._draw(ids, rngs)

    def advance(self, outcome: TickOutcome) -> None:
        """The clock and the filter, exact for the tick's mean speed held over the tick."""
        self.episode_time += self.context.dt
        self.walking_speed += self._alpha * (outcome.pelvis_speed - self.walking_speed)

    def reward_terms(self, outcome: TickOutcome, terminated: np.ndarray) -> dict[str, np.ndarray]:
        """``tracking``: how closely the walking speed meets the command (none without one)."""
        s = self.settings
        if not s.commanded:
            return {}
        match = rewards.tracking(self.walking_speed, self.speed_command, s.tracking_width)
        return {"tracking": s.tracking_weight * match}

    def replaces(self) -> dict[str, str]:
        """With a command the intent is paid in place of distance: ``tracking`` for
        ``progress``."""
        return {"tracking": "progress"} if self.settings.commanded else {}

    def info(self, outcome: TickOutcome) -> dict[str, np.ndarray]:
        return {
            "walking_speed": self.walking_speed.copy(),
            "speed_command": self.speed_command.copy(),
        }

    def end_tick(self, stepped: np.ndarray | None, rngs: list[np.random.Generator]) -> None:
        """New commands where they are due (among the envs ``stepped``, (N,) bool; None: all).
        They take effect from the next observation."""
        if not self.settings.commanded:
            return
        due = self.episode_time >= self.next_command - 1e-9
        if stepped is not None:
            due &= stepped
        if due.any():
            self._draw(np.flatnonzero(due), rngs)

    def observe(self, obs: np.ndarray, state: TickState) -> None:
        if self.settings.commanded:
            s = self.context.observation_structure
            obs[:, s["speed_command"].index.start] = self.speed_command
            obs[:, s["walking_speed"].index.start] = self.walking_speed

    def _draw(self, ids: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """New speed commands for envs ``ids`` (rare: every few seconds per env)."""
        s = self.settings
        for i in ids.tolist():
            rng = rngs[i]
            stop = rng.uniform() < s.stop_probability
            speed = float(rng.uniform(*s.speed_command_range))
            self.speed_command[i] = 0.0 if stop else speed
            period = float(rng.uniform(*s.speed_command_period))
            self.next_command[i] = self.episode_time[i] + period
