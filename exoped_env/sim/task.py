"""The interface between the tick and the tasks: what a task adds to N envs' episodes.

The tick (``exoped_env.sim.tick.ExopedBatch``) plans, drives and simulates; a task says what
an episode asks of that motion: what the model needs besides the walker (obstacles, sensors),
what the agent observes beyond the tick's own entries, which reward terms are paid, when an
episode ends. An env is made of a list of tasks (``ExopedEnv.tasks``); the tick calls each of
them, in that order, at these points:

    build:  model_arguments(), add_sensors(spec), observation(start)
    bind(context)                         once the N simulations exist (``TaskContext``)
    reset(ids, rngs)                      new episodes in envs ids
    each tick, after the physics, with the tick's ``TickOutcome``:
        advance(outcome)                  per-env state from the tick (filters, counters)
        terminated(outcome)               (N,) bool or None: the episode ends (a fall)
        reward_terms(outcome, terminated) the task's own named reward terms
        end_tick(stepped, rngs)           rare per-env events (a new command, an obstacle moved)
        info(outcome)                     the task's ``info`` entries
    observe(obs, state)                   fill the task's entries of the observation (unscaled)
                                          from the envs' ``TickState``, after a reset or a tick

A task is handed what it needs (the context at bind, the outcome of each tick, the state to
observe), never the tick. The reward is the sum of every task's terms; a task whose term
takes the place of an earlier task's says so (``replaces``: the speed command's
``tracking`` in place of level walking's ``progress``), and the tick puts it there.

Every method works on arrays with the leading env axis; per-env Python belongs in ``reset``
and ``end_tick`` (rare events). A task's settings are a frozen dataclass whose fields are the
env's keyword arguments of the same names (``Settings``), their defaults the env's defaults.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

import numpy as np

from exoped_env.sim.observations import ObsField, pilot_observation, size

if TYPE_CHECKING:
    import mujoco

    from exoped_env.core.drive_data import DriveParams
    from exoped_env.model.index import ModelIndex
    from exoped_env.sim.physics import BatchPhysics


class TaskContext(NamedTuple):
    """What a task is bound to: the tick's fixed facts and its N simulations.

    ``physics`` is the simulations' live state as ``(N, ...)`` arrays (``qpos``, ``qvel``,
    ``site_xpos``, ``mocap_pos``, ...): tasks read the state there, and a task that moves
    things in the world (the obstacle course) writes there, as dm_control's tasks do."""

    n_envs: int
    dt: float  # s, the control tick
    model: mujoco.MjModel  # the base pilot's (every patient's shares its structure)
    index: ModelIndex  # the model's addresses
    observation_structure: dict[str, ObsField]  # the env's whole layout
    physics: BatchPhysics
    drive: DriveParams  # the four drives' data
    ambient: float  # deg C, the motors' ambient


class TickOutcome(NamedTuple):
    """What one control tick did, for the tasks: arrays over N envs (and the tick's physics
    substeps n where named)."""

    ok: np.ndarray  # (N,) bool: the physics did not fail
    sensors: np.ndarray  # (N, n, nsensordata)
    stride: np.ndarray  # (N,) the gait's stride index at the tick's last sample
    x_before: np.ndarray  # (N,) m, pelvis x before the tick
    x_after: np.ndarray  # (N,) m, after it (x_before where the physics failed)
    pelvis_speed: np.ndarray  # (N,) m/s, (x_after - x_before) / dt: the tick's mean
    jerk: np.ndarray  # (N, n, 6) m/s^3, the planned trajectories' jerk
    winding_rise: np.ndarray  # (N, 4) K, the windings above ambient after the tick (drives)
    standing_height: np.ndarray  # (N,) m, each pilot's standing pelvis height
    audit: dict[str, np.ndarray]  # the drives' (and arms') measures of the tick


class TickState(NamedTuple):
    """What the tasks observe of N envs besides the simulations (``TaskContext.physics``),
    after a reset or a tick: the gait, the parameters in force, the drives, the pilot."""

    swing: np.ndarray  # (N,) int8, the swing leg of the current stride (RIGHT or LEFT)
    stride_phase: np.ndarray  # (N,) (t - t0) / (t_f - t0) in [0, 1] (0 before a plan)
    gait_action: np.ndarray  # (N, 3) the gait parameters in force, in action units
    winding_rise: np.ndarray  # (N, 4) K, the windings above ambient
    standing_height: np.ndarray  # (N,) m, each pilot's standing pelvis height
    episode_time: np.ndarray  # (N,) s, since the episode's reset


def combine_terms(
    terms: dict[str, np.ndarray], own: dict[str, np.ndarray], replaces: dict[str, str]
) -> dict[str, np.ndarray]:
    """The reward terms so far, ``terms``, with a task's ``own`` added: each at the end,
    except one that ``replaces`` an earlier term (``{its name: the replaced name}``), which
    takes that term's place. A replaced term that no earlier task pays is an error (the order
    of the env's tasks would be wrong)."""
    out = dict(terms)
    for name, value in own.items():
        old = replaces.get(name)
        if old is None:
            out[name] = value
            continue
        if old not in out:
            raise ValueError(f"reward term {name!r} replaces {old!r}, which no earlier task pays")
        out = {(name if k == old else k): (value if k == old else v) for k, v in out.items()}
    return out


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
        """The task with the settings of the env keyword arguments (its fields' names); a
        field the env does not take as a keyword argument keeps its default."""
        if cls.Settings is None:
            return cls()
        given = {f.name: arguments[f.name] for f in fields(cls.Settings) if f.name in arguments}
        return cls(cls.Settings(**given))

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

    def bind(self, context: TaskContext) -> None:
        """Attach to the tick's simulations once they exist; per-env arrays are sized here."""
        self.context = context

    # episodes
    def reset(self, ids: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """Start new episodes in envs ``ids``, drawing from their generators."""

    def advance(self, outcome: TickOutcome) -> None:
        """Update the task's per-env state from the tick that just ran."""

    def terminated(self, outcome: TickOutcome) -> np.ndarray | None:
        """(N,) bool: episodes the task ends at this tick (None: never)."""
        return None

    def reward_terms(self, outcome: TickOutcome, terminated: np.ndarray) -> dict[str, np.ndarray]:
        """This task's named reward terms of the tick, ``(N,)`` each (``terminated``: the
        episodes that end at it, by any task)."""
        return {}

    def replaces(self) -> dict[str, str]:
        """The terms of earlier tasks that this task's terms take the place of: ``{its term:
        the replaced term}`` (the tick pays the replaced ones no more)."""
        return {}

    def info(self, outcome: TickOutcome) -> dict[str, np.ndarray]:
        """The task's ``info`` entries of this tick (new arrays)."""
        return {}

    def end_tick(self, stepped: np.ndarray | None, rngs: list[np.random.Generator]) -> None:
        """Rare per-env events after the reward, among the envs ``stepped`` ((N,) bool; None:
        all)."""

    def observe(self, obs: np.ndarray, state: TickState) -> None:
        """Fill the task's entries of ``obs`` (N, n_obs), unscaled, from ``state`` and the
        simulations."""

    @property
    def episode_ticks(self) -> int | None:
        """Ticks after which the task's episodes are over (truncated; None: no such end)."""
        return None


def observation_layout(tasks: Sequence[Task]) -> dict[str, ObsField]:
    """An env's observation structure: its tasks' entries in their order, then the pilot's."""
    structure: dict[str, ObsField] = {}
    for task in tasks:
        structure.update(task.observation(size(structure) if structure else 0))
    structure.update(pilot_observation(size(structure)))
    return structure


def add_sensors(spec: mujoco.MjSpec, tasks: Sequence[Task]) -> None:
    """Every task's sensors, added to a patient's model spec."""
    for task in tasks:
        task.add_sensors(spec)
