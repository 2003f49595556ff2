"""The observation's structure: one source of every entry's name, slice, unit and scale.

The level-walking entries come first (``BASE_OBSERVATION``); the other tasks of an env
(``exoped_env.tasks``) append theirs in the env's order, and the pilot's size comes last. The
env, the baselines, evaluation and the docs read the layout from
``env.observation_structure``; the tick fills each entry with value / scale, clipped to
[-OBS_LIMIT, OBS_LIMIT].
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

OBS_LIMIT = 10.0  # normalised observations are clipped to [-OBS_LIMIT, OBS_LIMIT]
TEMPERATURE_SCALE = 100.0  # K: the observed winding rise above ambient is divided by this


class ObsField(NamedTuple):
    """One entry of an observation structure: name, slice, unit and scale (obs = value / scale)."""

    name: str
    index: slice
    unit: str
    scale: tuple[float, ...]
    meaning: str


def fields(entries: list[tuple[str, int, str, float, str]], start: int = 0) -> dict[str, ObsField]:
    """Consecutive observation entries (name, size, unit, scale, meaning) from ``start`` on."""
    out = {}
    for name, size, unit, scale, meaning in entries:
        out[name] = ObsField(name, slice(start, start + size), unit, (scale,) * size, meaning)
        start += size
    return out


def size(structure: dict[str, ObsField]) -> int:
    """The length of an observation with this structure (where the next entry would start)."""
    return max(f.index.stop for f in structure.values())


#: The observation of the level-walking task, in order (the obstacle task appends its own).
BASE_OBSERVATION = fields(
    [
        ("joint_angles", 4, "rad", 1.0, "right hip, right knee, left hip, left knee"),
        ("joint_velocities", 4, "rad/s", 5.0, "same order"),
        ("torso_pitch", 1, "rad", 0.5, "forward lean positive"),
        ("torso_pitch_rate", 1, "rad/s", 2.0, "forward lean rate"),
        ("pelvis_height", 1, "m", 0.1, "hip joint height minus its standing height"),
        ("pelvis_velocity", 1, "m/s", 1.0, "forward velocity of the hip joint"),
        ("swing_leg", 1, "-", 1.0, "+1 right, -1 left"),
        ("stride_phase", 1, "-", 1.0, "(t - t0) / (t_f - t0) in [0, 1]"),
        ("gait_parameters", 3, "-", 1.0, "Ls, Hs, ts in force, in action units"),
        ("ankles", 4, "m", 0.5, "right ankle x, z, left ankle x, z relative to the hip"),
        ("winding_temperature", 4, "K", TEMPERATURE_SCALE, "winding rise above ambient"),
    ]
)
N_BASE_OBS = size(BASE_OBSERVATION)


def pilot_observation(start: int) -> dict[str, ObsField]:
    """The pilot's size, appended at ``start`` when the env draws a pilot per episode."""
    return fields(
        [
            ("pilot_height", 1, "m", 1.0, "body height of this episode's pilot"),
            ("pilot_mass", 1, "kg", 100.0, "body mass of this episode's pilot"),
        ],
        start,
    )


def inverse_scale(structure: dict[str, ObsField]) -> np.ndarray:
    """1 / scale of every observation value, ``(size(structure),)``."""
    scale = np.ones(size(structure))
    for f in structure.values():
        scale[f.index] = f.scale
    return 1.0 / scale


def normalise(obs: np.ndarray, inverse: np.ndarray) -> np.ndarray:
    """``obs`` (N, n_obs) in place: divided by its scales, non-finite values 0, clipped."""
    obs *= inverse
    obs[~np.isfinite(obs)] = 0.0
    np.minimum(obs, OBS_LIMIT, out=obs)
    return np.maximum(obs, -OBS_LIMIT, out=obs)
