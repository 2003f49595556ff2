"""The interface between the tick and the tasks: what a task adds to N envs' episodes.

The tick (``exoped_env.sim.tick.ExopedBatch``) plans, drives and simulates; a task says what
an episode asks of that motion: what the model needs besides the walker (obstacles, sensors),
what the agent observes beyond the tick's own entries, which reward terms are paid, when an
episode ends. An env is made of a list of tasks (``ExopedEnv.tasks``); the tick calls each of
them, in that order, at these points:

    build:  model_arguments(), add_sensors(spec), observation(start)
    bind(tick)                            once the N simulations exist
    reset(ids, rngs)                      new episodes in envs ids
    each tick, after the physics:
        advance(outcome)                  per-env state from the tick (filters, counters)
        terminated(outcome)               (N,) bool or None: the episode ends (a fall)
        reward_terms(terms, outcome)      the named reward terms, added or replaced, in order
        info(outcome)                     the task's ``info`` entries
        end_tick(stepped, rngs)           rare per-env events (a new command, an obstacle moved)
    observe(obs)                          fill the task's entries of the observation (unscaled)

Every method works on arrays with the leading env axis; per-env Python belongs in ``reset``
and ``end_tick`` (rare events). A task's settings are a frozen dataclass whose fields are the
env's keyword arguments of the same names (``Settings``), their defaults the env's defaults.
"""

from __future__ import annotations

from dataclasses import fields
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

import numpy as np

from exoped_env.sim.observations import ObsField

if TYPE_CHECKING:
    import mujoco


class TickOutcome(NamedTuple):
    """What one control tick did, for the tasks: arrays over N envs (and the tick's physics
    substeps n where named)."""

    ok: np.ndarray  # (N,) bool: the physics did not fail
    sensors: np.ndarray  # (N, n, nsensordata)
    stride: np.ndarray  # (N,) the gait's stride index at the tick's end
    x_before: np.ndarray  # (N,) m, pelvis x before the tick
    x_after: np.ndarray  # (N,) m, after it (x_before where the physics failed)
    jerk: np.ndarray  # (N, n, 6) m/s^3, the planned trajectories' jerk
    audit: dict[str, np.ndarray]  # the drives' (and arms') measures of the tick


class Task:
    """One task over the tick (see the module docstring for when each method is called).

    Subclasses set ``name`` (the key in ``ExopedBatch.tasks``), ``Settings`` (the dataclass
    of their keyword arguments) and ``ROW_STATE`` (the attributes holding per-env state,
    ``(N, ...)`` arrays, which the tick saves and restores around a partial step).
    """

    name: ClassVar[str] = ""
    Settings: ClassVar[type | None] = None
    ROW_STATE: ClassVar[tuple[str, ...]] = ()

    def __init__(self, settings: Any = None) -> None:
        self.settings = settings

    @classmethod
    def from_arguments(cls, arguments: dict[str, Any]) -> Task:
        """The task with the settings of the env keyword arguments (its fields' names)."""
        if cls.Settings is None:
            return cls()
        return cls(cls.Settings(**{f.name: arguments[f.name] for f in fields(cls.Settings)}))

    @classmethod
    def argument_names(cls) -> tuple[str, ...]:
        """The env keyword arguments this task takes."""
        return () if cls.Settings is None else tuple(f.name for f in fields(cls.Settings))

    # build
    def model_arguments(self) -> dict[str, Any]:
        """Keyword arguments of ``build_spec`` the task needs (e.g. obstacle boxes)."""
        return {}

    def add_sensors(self, spec: mujoco.MjSpec) -> None:
        """Add the task's sensors to the model's spec (before it is compiled)."""

    def observation(self, start: int) -> dict[str, ObsField]:
        """The task's observation entries, laid out from index ``start`` on."""
        return {}

    def bind(self, tick: Any) -> None:
        """Attach to the tick (an ``exoped_env.sim.tick.ExopedBatch``) once its simulations
        exist; per-env arrays are sized here."""
        self.tick = tick

    # episodes
    def reset(self, ids: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """Start new episodes in envs ``ids``, drawing from their generators."""

    def advance(self, outcome: TickOutcome) -> None:
        """Update the task's per-env state from the tick that just ran."""

    def terminated(self, outcome: TickOutcome) -> np.ndarray | None:
        """(N,) bool: episodes the task ends at this tick (None: never)."""
        return None

    def reward_terms(
        self, terms: dict[str, np.ndarray], outcome: TickOutcome, terminated: np.ndarray
    ) -> dict[str, np.ndarray]:
        """The reward terms so far with this task's added (or replaced), ``(N,)`` each."""
        return terms

    def info(self, outcome: TickOutcome) -> dict[str, np.ndarray]:
        """The task's ``info`` entries of this tick (new arrays)."""
        return {}

    def end_tick(self, stepped: np.ndarray | None, rngs: list[np.random.Generator]) -> None:
        """Rare per-env events after the reward, among the envs ``stepped`` ((N,) bool; None:
        all)."""

    def observe(self, obs: np.ndarray) -> None:
        """Fill the task's entries of ``obs`` (N, n_obs), unscaled."""

    @property
    def episode_ticks(self) -> int | None:
        """Ticks after which the task's episodes are over (truncated; None: no such end)."""
        return None
