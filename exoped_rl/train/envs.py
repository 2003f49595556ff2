"""Making Exoped envs by id (light: no torch, no Stable-Baselines3 imports)."""

from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Mapping
from typing import Any

import gymnasium as gym


def make_env(
    env_id: str,
    kwargs: Mapping[str, Any] | None = None,
    max_episode_steps: int | None = None,
    render_mode: str | None = None,
) -> gym.Env:
    """``gym.make`` of an Exoped env; importable, so subprocess workers can build it too.

    In a subprocess worker SIGINT is ignored: Ctrl-C reaches the trainer, which saves a
    checkpoint and then closes the workers itself.
    """
    import exoped_env  # noqa: F401  (registers the ids in worker processes)

    if multiprocessing.parent_process() is not None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    kwargs = dict(kwargs or {})
    if render_mode is not None:
        kwargs["render_mode"] = render_mode  # wins over a render_mode in the kwargs
    return gym.make(env_id, max_episode_steps=max_episode_steps, **kwargs)
