"""Constant gaits held in batched envs: the walks every gait search of ``exoped_rl.gaits`` makes.

A gait search walks every gait ``(Ls, Hs, ts)`` of a grid for one pilot, all of them side by
side in one batched vector env, env ``i`` holding gait ``i`` from its reset to its end.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from exoped_env.envs.vector import ExopedVectorEnv
from exoped_rl.evaluate.episodes import EpisodeResult, measure

BMI = 24.0  # kg/m^2: the gait tables' pilot


def level_ground(height: float, n: int) -> ExopedVectorEnv:
    """``n`` envs of ``Exoped-v2`` side by side, all for one pilot of ``height`` (m, body mass
    index ``BMI``) on level ground: no speed command, no start noise, no time limit."""
    return ExopedVectorEnv(
        n,
        pilot_height=height,
        pilot_mass=BMI * height * height,
        speed_command_range=None,
        reset_noise_scale=0.0,
        max_episode_steps=None,
    )


def holding(venv: ExopedVectorEnv, gaits: np.ndarray) -> np.ndarray:
    """The actions of ``venv`` that hold each gait ``(Ls, Hs, ts)`` (rows), clipped to [-1, 1]."""
    return np.clip(venv.action_map.to_action(gaits, venv.core.step_length_scale), -1.0, 1.0)


def walk_held(
    venv: ExopedVectorEnv, gaits: np.ndarray, seeds: Sequence[int], max_ticks: int | None = None
) -> list[EpisodeResult]:
    """Env ``i`` of ``venv`` walking row ``i`` of ``gaits`` ``(Ls, Hs, ts)`` held constant from
    ``reset(seeds[i])``, measured (``exoped_rl.evaluate.episodes.measure``)."""
    actions = holding(venv, np.asarray(gaits, dtype=np.float64))
    return measure(venv, lambda obs, starts: actions, [int(s) for s in seeds], max_ticks)


def write_table(table: dict[str, Any], out: Path | str) -> Path:
    """A gait table as the JSON the baselines read (``policies/data/``); the path written."""
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(table, indent=2) + "\n")
    return path
