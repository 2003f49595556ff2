"""Reward terms of the exoped environments (plain numpy, batched over a leading env axis).

The reward is the sum of named terms, each reported in ``info`` as ``reward_<name>``; each
term is its weight times a measure of one control tick, computed from arrays of the tick's
physics substeps. ``reward_terms`` computes them for N envs at once.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from exoped_env.core.checks import check_number

MAX_WEIGHT = 1e6  # the largest weight of any reward term
JERK_GUARD = 1e12  # m^2/s^6: summed squared jerk is clipped here before the log (a guard only)


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the level task's reward terms; each term is ``info["reward_<name>"]``.

    The field names are the envs' keyword arguments (``progress_weight`` weighs
    ``reward_progress``); the speed command's ``tracking_weight`` and the obstacle course's
    ``trip_penalty`` belong to those tasks.

    Attributes:
        progress_weight: per m/s of mean forward pelvis velocity over the tick.
        smoothness_weight: per unit of ``log(1 + J / jerk_scale^2)``, J the mean over the tick
            of the summed squared jerk of the six planned trajectories (m^2/s^6). The log
            keeps a gradient at every level of jerk (no flat cap) and keeps one abrupt re-plan
            from dwarfing an episode.
        jerk_scale: m/s^3, the jerk at which the smoothness penalty starts to grow like a log.
        effort_weight: per W of mean electrical power of the four motors (no credit for
            regeneration).
        heat_weight: per unit of thermal budget used, summed over the four windings:
            (T - T_ambient) / (T_max - T_ambient), 0 cold and 1 at the maximum winding
            temperature.
        overload_weight: per unit of mean squared joint torque above the continuous rating,
            summed over the joints: max(0, mean(tau^2) / tau_continuous^2 - 1), the copper
            loss in excess of the rated one.
        slip_weight: per m/s of sliding of the feet in contact with the ground (summed over
            feet).
        fall_penalty: on the tick the pilot falls (or the physics fails).
    """

    progress_weight: float = 1.0
    smoothness_weight: float = 0.01
    jerk_scale: float = 10.0  # m/s^3
    effort_weight: float = 2e-4  # per W
    heat_weight: float = 0.05
    overload_weight: float = 0.05
    slip_weight: float = 2.0  # per m/s
    fall_penalty: float = 50.0

    def __post_init__(self) -> None:
        for f in fields(RewardWeights):
            low, unit = (1e-6, "m/s^3") if f.name == "jerk_scale" else (0.0, "")
            weight = check_number(f.name, getattr(self, f.name), low, MAX_WEIGHT, unit)
            object.__setattr__(self, f.name, weight)


def smoothness(jerk: np.ndarray, jerk_scale: float) -> np.ndarray:
    """``-log(1 + J / jerk_scale^2)`` per env, J the mean summed squared jerk (m^2/s^6).

    ``jerk`` is ``(N, n_substeps, 6)`` in m/s^3.
    """
    mean_sq = (jerk * jerk).sum(axis=2).sum(axis=1) / jerk.shape[1]
    return -np.log1p(np.minimum(mean_sq, JERK_GUARD) / (jerk_scale * jerk_scale))


def tracking(walking_speed: np.ndarray, command: np.ndarray, width: float) -> np.ndarray:
    """``exp(-((v - v_cmd) / width)^2)``: 1 at the commanded speed, falling off either side."""
    error = (walking_speed - command) / width
    return np.exp(-error * error)


def heat(winding_rise: np.ndarray, max_rise: float) -> np.ndarray:
    """Minus the thermal budget used, summed over the windings ``(N, 4)`` (K above ambient)."""
    return -(np.maximum(winding_rise, 0.0) / max_rise).sum(axis=1)


def overload(torque_sq: np.ndarray, continuous_torque: float) -> np.ndarray:
    """Minus the excess of mean squared joint torque ``(N, 4)`` over the continuous rating."""
    return -np.maximum(torque_sq / (continuous_torque * continuous_torque) - 1.0, 0.0).sum(axis=1)


def reward_terms(
    w: RewardWeights,
    *,
    pelvis_speed: np.ndarray,
    jerk: np.ndarray,
    power: np.ndarray,
    winding_rise: np.ndarray,
    max_rise: float,
    torque_sq: np.ndarray,
    continuous_torque: float,
    slip_speed: np.ndarray,
    fallen: np.ndarray,
) -> dict[str, np.ndarray]:
    """The weighted reward terms of one tick, ``(N,)`` each, by name (without ``reward_``);
    ``pelvis_speed`` is the pelvis' mean forward velocity over the tick (m/s)."""
    return {
        "progress": w.progress_weight * pelvis_speed,
        "smoothness": w.smoothness_weight * smoothness(jerk, w.jerk_scale),
        "effort": -w.effort_weight * power,
        "heat": w.heat_weight * heat(winding_rise, max_rise),
        "overload": w.overload_weight * overload(torque_sq, continuous_torque),
        "slip": -w.slip_weight * slip_speed,
        "fall": np.where(fallen, -w.fall_penalty, 0.0),
    }
