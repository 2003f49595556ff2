"""The gait library, chosen by the task's own return (the ``gait_library`` baseline's table).

The speed-matched table (``exoped_rl.gaits.speed_matched_library``, the
``speed_matched_library`` baseline) keeps, per band of 3 heights x 3 speeds, the gait of a
coarse grid that walks closest to the band's speed within 1.2 x the drives' rating. This one is
finer (7 height bands, speed bands 0.025 m/s wide, a finer Ls and ts grid) and picks per band
the gait with the highest return of ``Exoped-v2``'s reward for a command held at the band's
middle speed: every gait of the grid walks one 20 s episode per height band (its middle height,
body mass index 24, no start noise, no command), all side by side in a batched vector env, and
the return for command ``v`` is computed from the same ticks: the tracking term of the tick's
filtered walking speed against ``v`` plus the command-free terms (smoothness, effort, heat,
overload, slip, fall). Lookup is by band, as the ``gait_library`` baseline does
(``gait_library:library=<file>`` drives with it). Its first band is a stop (0 m/s, the command
of a stop): its gait is chosen by return like the others, so this library never takes the
speed-matched table's stand (Ls 0), which it otherwise would below its slowest band.

    exoped-gaits library gait_library --out policies/data/gait_library.json
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np

from exoped_env import MAX_EPISODE_STEPS
from exoped_env.core import rewards
from exoped_env.envs.exoped import ExopedEnv
from exoped_env.envs.face import keyword_defaults
from exoped_env.envs.rollout import Step, rollout
from exoped_rl.gaits.held import holding, level_ground

HEIGHT_EDGES = tuple(np.round(np.linspace(1.55, 1.95, 8), 4).tolist())  # m, 7 bands
#: m/s: a stop, then 9 bands 0.025 m/s wide over the commands' range
SPEED_CENTRES = (0.0, *np.round(np.arange(0.1, 0.3001, 0.025), 4).tolist())
STEP_LENGTHS = tuple(np.round(np.arange(0.3, 0.9001, 0.05), 3).tolist())  # m, 1.75 m pilot
CLEARANCES = (0.04, 0.06, 0.08, 0.1)  # m
STEP_TIMES = tuple(np.round(np.arange(0.7, 2.0001, 0.1), 2).tolist()) + (2.5, 3.0, 4.0)  # s
CHUNK = 128  # gaits per batch


def returns_by_command(
    height: float,
    gaits: Sequence[tuple[float, float, float]],
    commands: Sequence[float],
    ticks: int = MAX_EPISODE_STEPS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For a pilot of ``height`` (m, BMI 24), the return of each gait (rows; Ls of the
    1.75 m pilot, scaled with height as the action range is) for each held command
    (columns), each gait's mean walking speed (m/s) and the gaits as walked (N, 3); the
    envs are the shipped library's (``exoped_rl.gaits.held.level_ground``)."""
    defaults = keyword_defaults(ExopedEnv)
    weight, width = defaults["tracking_weight"], defaults["tracking_width"]
    targets = np.asarray(commands, dtype=np.float64)
    out = np.zeros((len(gaits), targets.size))
    speeds = np.zeros(len(gaits))
    walked = np.zeros((len(gaits), 3))
    for start in range(0, len(gaits), CHUNK):
        chunk = np.array(gaits[start : start + CHUNK], dtype=np.float64)
        n = len(chunk)
        venv = level_ground(height, n)
        values = chunk.copy()
        values[:, 0] *= float(venv.core.step_length_scale[0])
        walked[start : start + n] = values
        out[start : start + n], speeds[start : start + n] = _returns(
            venv, holding(venv, values), targets, weight, width, ticks
        )
        venv.close()
    return out, speeds, walked


def _returns(
    venv: Any, actions: np.ndarray, targets: np.ndarray, weight: float, width: float, ticks: int
) -> tuple[np.ndarray, np.ndarray]:
    """Env ``i`` of ``venv`` holding ``actions[i]`` for one episode from ``reset(seed=0)`` of
    at most ``ticks``: its return for each command of ``targets`` (columns) and its mean
    walking speed (m/s)."""
    n = actions.shape[0]
    total = np.zeros((n, targets.size))
    x0, x, length = np.zeros(n), np.zeros(n), np.zeros(n)

    def on_reset(info: Any) -> None:
        x0[:] = venv.core.physics.qpos[:, venv.core.index.root_qpos[0]]
        x[:] = x0

    def on_step(step: Step) -> None:
        info, alive = step.info, step.live
        free = sum(v for k, v in info.items() if k.startswith("reward_") and k != "reward_progress")
        track = weight * rewards.tracking(info["walking_speed"][:, None], targets, width)
        total[alive] += (free[:, None] + track)[alive]
        x[:] = np.where(alive, info["x_position"], x)
        length[alive] += 1.0

    rollout(venv, lambda obs, starts: actions, 0, on_step, on_reset=on_reset, max_ticks=ticks)
    return total, (x - x0) / (length * venv.core.dt)


def build(
    ticks: int = MAX_EPISODE_STEPS, gaits: Sequence[tuple[float, float, float]] | None = None
) -> dict[str, Any]:
    """The finer library (the JSON layout of ``policies/data/gait_library.json``)."""
    grid = (
        list(itertools.product(STEP_LENGTHS, CLEARANCES, STEP_TIMES))
        if gaits is None
        else list(gaits)
    )
    half = 0.0125
    bands = [[round(c - half, 4), round(c + half, 4)] for c in SPEED_CENTRES]
    heights = list(zip(HEIGHT_EDGES[:-1], HEIGHT_EDGES[1:], strict=True))
    library: dict[str, Any] = {
        "height_bands": [list(b) for b in heights],
        "speed_bands": bands,
        "chosen_by": "the return of Exoped-v2's reward for a command held at the band's middle",
        "grid": {"step_length": STEP_LENGTHS, "clearance": CLEARANCES, "step_time": STEP_TIMES},
        "gaits": [],
    }
    for low, high in heights:
        middle = 0.5 * (low + high)
        returns, speeds, walked = returns_by_command(middle, grid, SPEED_CENTRES, ticks)
        row = []
        for j in range(len(SPEED_CENTRES)):
            i = int(np.argmax(returns[:, j]))
            ls, hs, ts = walked[i].tolist()
            row.append(
                {
                    "step_length": ls,
                    "clearance": hs,
                    "step_time": ts,
                    "speed": float(speeds[i]),
                    "return": float(returns[i, j]),
                }
            )
        library["gaits"].append(row)
    return library
