"""The one episode loop: reset an env with a seed, step it with a policy until its episodes end.

Every driver of the envs runs its episodes through ``rollout``: evaluation and the grid
search (``exoped_rl.evaluate.episodes``), the walk tests, the gait tables' builds, the
hindsight ceiling and the other searches of ``exoped_rl.gaits``, and the paper's simulated
experiments (``exoped_rl.paper.experiments``). Training steps its SB3 ``VecEnv`` itself (SB3's
own loops, and the paired episodes of ``exoped_rl.search.rollout``): that env is the learner's,
wrapped (normalisation, residual), with SB3's interface. ``rollout`` takes a single env
(``gym.make``) or an Exoped vector env (``gym.make_vec``) and hands every step to an observer
as a ``Step`` of ``(N, ...)`` arrays, a single env's values with a leading axis of one, so
that one observer serves both. The policy sees the observations as the env gives them: one
``(n_obs,)`` observation from a single env, a batch ``(N, n_obs)`` from a vector env.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
from gymnasium.vector import VectorEnv

#: ``act(observations, episode_starts) -> actions``; ``episode_starts`` is ``(N,)`` bool.
Act = Callable[[np.ndarray, np.ndarray], np.ndarray]


class Step(NamedTuple):
    """One step of N envs; ``live`` marks the envs whose episode this step belongs to (the
    others ended earlier: a vector env has already reset them, their values are not theirs)."""

    tick: int  # steps since the reset, 0 for the first
    live: np.ndarray  # (N,) bool
    reward: np.ndarray  # (N,)
    terminated: np.ndarray  # (N,) bool
    truncated: np.ndarray  # (N,) bool
    info: Mapping[str, np.ndarray]  # (N, ...) arrays

    @property
    def done(self) -> np.ndarray:
        """``(N,)`` bool: the live envs whose episode ended with this step."""
        return self.live & (self.terminated | self.truncated)


def rollout(
    env: Any,
    act: Act,
    seed: int | Sequence[int],
    on_step: Callable[[Step], None],
    *,
    on_reset: Callable[[Mapping[str, np.ndarray]], None] | None = None,
    max_ticks: int | None = None,
) -> int:
    """Run ``env`` from ``reset(seed=seed)`` until every episode ended or ``max_ticks`` steps.

    ``on_reset`` gets the reset's info, ``on_step`` every step (both as ``(N, ...)`` arrays).
    Returns the number of steps taken.
    """
    batched = isinstance(env, VectorEnv)
    n = env.num_envs if batched else 1
    obs, info = env.reset(seed=seed if batched else int(seed))
    if on_reset is not None:
        on_reset(info if batched else _one(info))
    live = np.ones(n, dtype=bool)
    starts = np.ones(n, dtype=bool)
    tick = 0
    while live.any() and (max_ticks is None or tick < max_ticks):
        actions = act(obs, starts)
        starts = np.zeros(n, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(actions)
        if batched:
            step = Step(tick, live, reward, terminated, truncated, info)
        else:
            one = np.array([terminated]), np.array([truncated])
            step = Step(tick, live, np.array([reward]), *one, _one(info))
        on_step(step)
        live = live & ~step.done
        tick += 1
    return tick


def _one(info: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """A single env's info as arrays with a leading axis of one."""
    return {k: np.asarray(v)[None] for k, v in info.items()}


class TickLog:
    """The physics substeps of a single env's ticks (``env.unwrapped.last_tick``), by field."""

    def __init__(self, names: Sequence[str]) -> None:
        self.rows: dict[str, list[np.ndarray]] = {name: [] for name in names}

    def add(self, tick: Any) -> None:
        """Keep the named fields of one tick (arrays with a row per substep)."""
        for name, rows in self.rows.items():
            rows.append(getattr(tick, name))

    def arrays(self) -> dict[str, np.ndarray]:
        """Each field over all the ticks kept, substeps stacked."""
        return {name: np.concatenate(rows) for name, rows in self.rows.items()}
