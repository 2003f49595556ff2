"""Build the speed-matched table (``speed_matched_library``): for each band of pilot height
and walking speed, the constant gait that walks closest to the band's speed.

Exoskeletons with stored trajectories walk from a library of gaits chosen by the user's size
and the speed asked for. Here every gait of a grid walks one level-ground episode per pilot
height band (the band's middle height, body mass index 24), all of them side by side in one
batched vector env, and for each speed band the library keeps the gait that, without a fall
and within ``max_torque_ratio`` of the drives' continuous rating (RMS, worst joint), walks
closest to the band's middle speed (less electrical energy breaks ties within 1 cm/s).

    exoped-gaits library speed_matched_library --out policies/data/speed_matched_library.json
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np

from exoped_env import MAX_EPISODE_STEPS
from exoped_rl.gaits.held import level_ground, walk_held

HEIGHT_BANDS = ((1.55, 1.68), (1.68, 1.81), (1.81, 1.95))  # m
SPEED_BANDS = ((0.05, 0.15), (0.15, 0.25), (0.25, 0.35))  # m/s; below the first: stand
STEP_LENGTHS = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8)  # m
CLEARANCES = (0.06, 0.1, 0.14)  # m
STEP_TIMES = (0.7, 0.8, 1.0, 1.2, 1.6, 2.0, 2.5, 3.0, 4.0)  # s


def evaluate_grid(
    height: float,
    gaits: Sequence[tuple[float, float, float]],
    ticks: int = MAX_EPISODE_STEPS,
    seed: int = 0,
) -> list[dict[str, float]]:
    """One episode of ``ticks`` of each constant gait for a pilot of ``height`` (m), all in
    one batch (``fell``: ended early; what a gait that fell measured stops with its fall)."""
    n = len(gaits)
    venv = level_ground(height, n)
    results = walk_held(venv, np.array(gaits, dtype=np.float64), range(seed, seed + n), ticks)
    venv.close()
    return [
        {
            "step_length": g[0],
            "clearance": g[1],
            "step_time": g[2],
            "fell": r.terminated,
            "speed": r.metrics["mean_speed"],
            "torque_ratio": max(r.metrics["hip_torque_ratio"], r.metrics["knee_torque_ratio"]),
            "energy": r.metrics["energy"],
        }
        for g, r in zip(gaits, results, strict=True)
    ]


def choose(
    results: Sequence[dict[str, float]], speed: float, max_torque_ratio: float
) -> dict[str, float] | None:
    """The gait walking closest to ``speed`` without a fall within the rating, or None."""
    usable = [r for r in results if not r["fell"] and r["torque_ratio"] <= max_torque_ratio]
    if not usable:
        return None
    return min(usable, key=lambda r: (round(abs(r["speed"] - speed), 2), r["energy"]))


def build(max_torque_ratio: float = 1.2, ticks: int = MAX_EPISODE_STEPS) -> dict[str, Any]:
    """The library: per height band and speed band, the chosen gait and what it measured."""
    gaits = list(itertools.product(STEP_LENGTHS, CLEARANCES, STEP_TIMES))
    library: dict[str, Any] = {
        "height_bands": [list(b) for b in HEIGHT_BANDS],
        "speed_bands": [list(b) for b in SPEED_BANDS],
        "max_torque_ratio": max_torque_ratio,
        "grid": {"step_length": STEP_LENGTHS, "clearance": CLEARANCES, "step_time": STEP_TIMES},
        "gaits": [],
    }
    for low, high in HEIGHT_BANDS:
        results = evaluate_grid(0.5 * (low + high), gaits, ticks)
        row = []
        for s_low, s_high in SPEED_BANDS:
            chosen = choose(results, 0.5 * (s_low + s_high), max_torque_ratio)
            if chosen is None:
                raise RuntimeError(f"no gait walks within the rating for heights {low}-{high} m")
            row.append(chosen)
        library["gaits"].append(row)
    return library
