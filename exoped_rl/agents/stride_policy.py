"""Policies that decide once per stride, driving an env of the tick interface.

A model trained with ``decision="stride"`` chose one action per stride. ``PerStride`` asks
it at the first tick of each stride (and of each episode) of a tick-interface env, as the
env's ``core.stride_start`` says, and holds that action to the stride's end: the env then
runs the ticks of the stride interface, bit for bit, and the evaluation's per-tick metrics
apply to it as to any policy.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

#: env kwargs of the decision interface: evaluation runs the tick interface whatever a run
#: was trained in
DECISION_KEYS = ("decision", "max_episode_ticks")


def decides_per_stride(env_kwargs: Mapping[str, Any] | None) -> bool:
    """Whether env kwargs of a run select the stride interface."""
    return env_kwargs is not None and env_kwargs.get("decision", "tick") == "stride"


def tick_interface(env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """``env_kwargs`` without the decision interface's keys (the tick interface)."""
    return {k: v for k, v in env_kwargs.items() if k not in DECISION_KEYS}


class PerStride:
    """``policy`` asked once per stride of ``env`` (a single Exoped env or an Exoped vector
    env of the tick interface), its action held in between; SB3's ``predict`` signature."""

    def __init__(self, policy: Any, env: Any) -> None:
        self.policy = policy
        core = getattr(env, "core", None)
        self.core = core if core is not None else env.unwrapped.core
        n = self.core.n_envs
        self._held = np.zeros((n, 3), dtype=np.float32)
        self._asked = np.zeros(n, dtype=bool)  # each env has a held action

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        single = obs.ndim == 1
        new = self.core.stride_start | ~self._asked
        if episode_start is not None:
            new |= np.asarray(episode_start, dtype=bool).reshape(-1)
        if new.any():
            action, state = self.policy.predict(
                obs, state=state, episode_start=episode_start, deterministic=deterministic
            )
            action = np.asarray(action, dtype=np.float32).reshape(-1, 3)
            self._held[new] = action[new]
            self._asked |= new
        held = self._held.copy()
        return (held[0] if single else held), state
