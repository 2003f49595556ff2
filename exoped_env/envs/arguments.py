"""The envs' keyword arguments as the tick's: each task's settings, and the tick's own.

An env class (``exoped_env.envs.exoped``) declares its keyword arguments with their defaults
and the tasks it is made of; each task's ``Settings`` dataclass takes the arguments of its
fields' names and checks them. The rest go to ``ExopedBatch`` as they are, which checks them
(the model's against ``exoped_env.model.spec.MODEL_BOUNDS``).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from typing import Any

from exoped_env.sim.task import Task

#: The face's own keyword arguments (rendering, the decision interface), not the tick's.
FACE_KEYS = ("render_mode", "width", "height", "decision", "max_episode_ticks")


def task_class(entry: type[Task] | str) -> type[Task]:
    """A task class, or the one a ``"module:Name"`` entry names (imported now): an env class's
    ``tasks`` may list a task by its entry point, so adding one takes that entry alone."""
    if not isinstance(entry, str):
        return entry
    module, _, name = entry.partition(":")
    cls = getattr(importlib.import_module(module), name, None) if name else None
    if not (isinstance(cls, type) and issubclass(cls, Task)):
        raise ValueError(f"a task entry must be 'module:TaskClass', got {entry!r}")
    return cls


def tick_arguments(k: dict[str, Any], tasks: Sequence[type[Task] | str]) -> dict[str, Any]:
    """``ExopedBatch``'s keyword arguments from an env's (all of them, the face's removed):
    ``tasks`` built from their arguments, the rest as they are."""
    tasks = [task_class(task) for task in tasks]
    built = [task.from_arguments(k) for task in tasks]
    taken = {name for task in tasks for name in task.argument_names()}
    return {**{n: v for n, v in k.items() if n not in taken}, "tasks": built}
