"""Reward terms of the exoped environments (plain numpy, batched over a leading env axis).

The reward is the sum of named terms, each reported in ``info`` as ``reward_<name>``; each
term is its weight times a measure of one control tick, computed from arrays of the tick's
physics substeps. ``reward_terms`` computes them for N envs at once.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from exoped_env.core.checks import check_number

JERK_GUARD = 1e12  # m^2/s^6: summed squared jerk is clipped here before the log (a guard only)


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms; each is reported as ``info["reward_<name>"]``.

    Attributes:
        progress: per m/s of mean forward pelvis velocity over the tick.
        tracking: with a speed command (which replaces progress), at most this per tick:
            ``exp(-((v - v_command) / width)^2)`` of the filtered walking speed v.
        smoothness: per unit of ``log(1 + J / jerk_scale^2)``, J the mean over the tick of the
            summed squared jerk of the six planned trajectories (m^2/s^6). The log keeps a
            gradient at every level of jerk (no flat cap) and keeps one abrupt re-plan from
            dwarfing an episode.
        jerk_scale: m/s^3, the jerk at which the smoothness penalty starts to grow like a log.
        effort: per W of mean electrical power of the four motors (no credit for regeneration).
        heat: per unit of thermal budget used, summed over the four windings: (T - T_ambient)
            / (T_max - T_ambient), 0 cold and 1 at the maximum winding temperature.
        overload: per unit of mean squared joint torque above the continuous rating, summed
            over the joints: max(0, mean(tau^2) / tau_continuous^2 - 1), the copper loss in
            excess of the rated one.
        slip: per m/s of sliding of the feet in contact with the ground (summed over feet).
        fall_penalty: on the tick the pilot falls (or the physics fails).
        trip_penalty: obstacle task, per new trip.
    """

    progress: float = 1.0
    tracking: float = 1.0
    smoothness: float = 0.01
    jerk_scale: float = 10.0
    effort: float = 2e-4
    heat: float = 0.05
    overload: float = 0.05
    slip: float = 2.0
    fall_penalty: float = 50.0
    trip_penalty: float = 5.0

    def __post_init__(self) -> None:
        for f in fields(self):
            low = 1e-6 if f.name == "jerk_scale" else 0.0
            weight = check_number(f"{f.name} weight", getattr(self, f.name), low, 1e6)
            object.__setattr__(self, f.name, weight)


def progress(x_before: np.ndarray, x_after: np.ndarray, dt: float) -> np.ndarray:
    """Mean forward velocity of the pelvis over the tick (m/s)."""
    return (x_after - x_before) / dt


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
    dt: float,
    x_before: np.ndarray,
    x_after: np.ndarray,
    jerk: np.ndarray,
    power: np.ndarray,
    winding_rise: np.ndarray,
    max_rise: float,
    torque_sq: np.ndarray,
    continuous_torque: float,
    slip_speed: np.ndarray,
    fallen: np.ndarray,
) -> dict[str, np.ndarray]:
    """The weighted reward terms of one tick, ``(N,)`` each, by name (without ``reward_``)."""
    return {
        "progress": w.progress * progress(x_before, x_after, dt),
        "smoothness": w.smoothness * smoothness(jerk, w.jerk_scale),
        "effort": -w.effort * power,
        "heat": w.heat * heat(winding_rise, max_rise),
        "overload": w.overload * overload(torque_sq, continuous_torque),
        "slip": -w.slip * slip_speed,
        "fall": np.where(fallen, -w.fall_penalty, 0.0),
    }
