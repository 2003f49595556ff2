"""The user's intent for N envs: a commanded walking speed, and the walking speed it is met by.

The speed command adds two observation entries (the command and the filtered walking speed)
and replaces the level task's ``reward_progress`` by ``reward_tracking``. The walking speed,
the pelvis speed through a first-order low-pass, is kept (and reported in ``info``) with or
without a command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exoped_env.core import rewards
from exoped_env.sim.observations import ObsField, fields

_DEFAULT_FILTER_TIME = 1.0  # s, of the walking speed in ``info`` when there is no command


@dataclass(frozen=True)
class SpeedCommand:
    """The user's intent: a commanded walking speed, resampled during an episode.

    Every ``period_range`` seconds (uniform) the command is drawn anew: 0 (stop) with
    ``stop_probability``, else uniform in ``speed_range``. The walking speed compared with it
    is the pelvis speed low-pass filtered with time constant ``filter_time`` (a stride's
    stop-and-go is not a tracking error).
    """

    speed_range: tuple[float, float] = (0.1, 0.35)  # m/s
    period_range: tuple[float, float] = (3.0, 6.0)  # s
    stop_probability: float = 0.2
    filter_time: float = 1.0  # s
    tracking_width: float = 0.1  # m/s: reward_tracking falls to 1/e this far off the command


def command_observation(start: int) -> dict[str, ObsField]:
    """The walking-command entries, appended at ``start`` when the env has a speed command."""
    return fields(
        [
            ("speed_command", 1, "m/s", 1.0, "the commanded walking speed"),
            ("walking_speed", 1, "m/s", 1.0, "pelvis forward speed, low-pass filtered"),
        ],
        start,
    )


class CommandTracker:
    """Per-env speed commands (m/s; 0 without a ``command``), their schedule and the filtered
    walking speed, ``(N,)`` arrays; ``ROW_STATE`` names the per-env state."""

    ROW_STATE = ("speed_command", "walking_speed", "episode_time", "next_command")

    def __init__(self, command: SpeedCommand | None, n_envs: int) -> None:
        self.command = command
        self.speed_command = np.zeros(n_envs)  # m/s
        self.walking_speed = np.zeros(n_envs)  # m/s, filtered
        self.episode_time = np.zeros(n_envs)  # s
        self.next_command = np.zeros(n_envs)  # s, episode time of the next draw
        self._filter_time = _DEFAULT_FILTER_TIME if command is None else command.filter_time

    def reset(self, ids: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """Start the episodes of envs ``ids``: still, with a first command."""
        self.episode_time[ids] = 0.0
        self.walking_speed[ids] = 0.0
        if self.command is not None:
            self.next_command[ids] = 0.0
            self._draw(ids, rngs)

    def advance(self, dt: float, speed: np.ndarray) -> None:
        """One tick of ``dt`` at the mean pelvis speed ``speed`` (m/s): the clock and the
        filter (exact for the tick's mean speed held over the tick)."""
        self.episode_time += dt
        alpha = 1.0 - math.exp(-dt / self._filter_time)
        self.walking_speed += alpha * (speed - self.walking_speed)

    def add_reward(self, terms: dict[str, np.ndarray], weight: float) -> dict[str, np.ndarray]:
        """The reward terms with the intent in place of distance (no change without one)."""
        if self.command is None:
            return terms
        del terms["progress"]
        match = rewards.tracking(
            self.walking_speed, self.speed_command, self.command.tracking_width
        )
        return {"tracking": weight * match, **terms}

    def redraw(self, ids: np.ndarray | None, rngs: list[np.random.Generator]) -> None:
        """New commands where they are due (among envs ``ids``; None: all). They take effect
        from the next observation."""
        if self.command is None:
            return
        due = self.episode_time >= self.next_command - 1e-9
        if ids is not None:
            among = np.zeros(due.size, dtype=bool)
            among[ids] = True
            due &= among
        if due.any():
            self._draw(np.flatnonzero(due), rngs)

    def observe(self, obs: np.ndarray, structure: dict[str, ObsField]) -> None:
        """Fill the command's entries of ``obs`` (N, n_obs), unscaled."""
        if self.command is not None:
            obs[:, structure["speed_command"].index.start] = self.speed_command
            obs[:, structure["walking_speed"].index.start] = self.walking_speed

    def _draw(self, ids: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """New speed commands for envs ``ids`` (rare: every few seconds per env)."""
        cmd = self.command
        for i in ids.tolist():
            rng = rngs[i]
            stop = rng.uniform() < cmd.stop_probability
            speed = float(rng.uniform(*cmd.speed_range))
            self.speed_command[i] = 0.0 if stop else speed
            self.next_command[i] = self.episode_time[i] + float(rng.uniform(*cmd.period_range))
