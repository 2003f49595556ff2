"""The six-minute walk's stored gaits: per height band, the constant gait that walks farthest.

``ExopedWalkTest-v1`` asks for distance in six minutes, with no speed command. Its answer
from stored gaits is one constant gait per height band: every gait of a grid around the
fastest ones walks one six-minute test for the middle height of each of the gait library's
7 height bands (body mass index 24, no start noise), all side by side in one batched vector
env, and per band the gait that walks farthest without a fall is kept. Nothing of the
build sees a test patient: the walk tests' patients (1.55-1.95 m in 10 cm steps) are not
the bands' middles. The ``distance_gait`` baseline drives with the result (one gait per
band: ``fastest_gait`` over this table).

    exoped-gaits library distance_gait --out policies/data/distance_gait.json
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np

from exoped_env.envs.vector import ExopedWalkTestVectorEnv
from exoped_rl.gaits.gait_library import HEIGHT_EDGES
from exoped_rl.gaits.held import BMI, walk_held

STEP_LENGTHS = (0.7, 0.8, 0.9)  # m, for a 1.75 m pilot (scaled with height)
CLEARANCES = (0.06, 0.1)  # m
STEP_TIMES = (1.0, 1.1, 1.2)  # s


def walk_distances(height: float, gaits: Sequence[tuple[float, float, float]]) -> list[dict]:
    """One six-minute walk test of each constant gait (Ls of the 1.75 m pilot, Hs, ts) for a
    pilot of ``height`` (m, body mass index ``BMI``), all in one batch: the gait as walked,
    its distance (m), whether it fell, its hottest winding (deg C)."""
    venv = ExopedWalkTestVectorEnv(
        len(gaits),
        pilot_height=height,
        pilot_mass=BMI * height * height,
        reset_noise_scale=0.0,
    )
    try:
        values = np.array(gaits, dtype=np.float64)
        values[:, 0] *= float(venv.core.step_length_scale[0])
        results = walk_held(venv, values, [0] * len(gaits))
        duration = float(venv.test_duration)
    finally:
        venv.close()
    return [
        {
            "step_length": float(v[0]),
            "clearance": float(v[1]),
            "step_time": float(v[2]),
            "distance": r.metrics["distance"],
            "fell": bool(r.terminated),
            "peak_winding": r.metrics["peak_winding"],
            "speed": r.metrics["distance"] / duration,
        }
        for v, r in zip(values, results, strict=True)
    ]


def build(gaits: Sequence[tuple[float, float, float]] | None = None) -> dict[str, Any]:
    """The table (the gait library's JSON layout with one speed band; each gait's ``speed``
    is its mean speed over the test)."""
    grid = list(itertools.product(STEP_LENGTHS, CLEARANCES, STEP_TIMES)) if gaits is None else gaits
    heights = list(zip(HEIGHT_EDGES[:-1], HEIGHT_EDGES[1:], strict=True))
    table: dict[str, Any] = {
        "height_bands": [list(b) for b in heights],
        "speed_bands": [[0.0, 10.0]],
        "chosen_by": "the distance of a six-minute walk test without a fall (ExopedWalkTest-v1)",
        "grid": {"step_length": STEP_LENGTHS, "clearance": CLEARANCES, "step_time": STEP_TIMES},
        "gaits": [],
    }
    for low, high in heights:
        walked = walk_distances(0.5 * (low + high), grid)
        usable = [w for w in walked if not w["fell"]]
        if not usable:
            raise RuntimeError(f"every gait of the grid fell for heights {low}-{high} m")
        best = max(usable, key=lambda w: w["distance"])
        table["gaits"].append([best])
    return table
