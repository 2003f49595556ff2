"""The exoskeleton's own parts and joint ranges, as the MuJoCo model builds them in.

The paper gives no masses. The defaults of ``ExoParams`` are assumptions for a 20 kg
exoskeleton of Exoped's type (4 drives of ~2 kg each: EC 90 flat 0.6 kg + gearhead and
housing): pelvis frame + battery + two hip drives 8 kg, each thigh frame + knee drive 3.5 kg,
each shank frame 1.5 kg, each foot plate (with shoe) 1.0 kg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from exoped_env.core.checks import check_number, check_positive

__all__ = ["ExoParams", "JointLimits"]

_DEG = math.pi / 180.0  # rad per degree


@dataclass(frozen=True)
class ExoParams:
    """Exoped's own parts. The paper gives none of these: all are documented assumptions."""

    pelvis_mass: float = 8.0  # kg: pelvis frame + battery + both hip drives
    pelvis_com: tuple[float, float] = (-0.05, 0.05)  # m (x, z) from the hip centre; battery behind
    thigh_mass: float = 3.5  # kg per leg: thigh frame + knee drive
    thigh_com_fraction: float = 0.6  # of the thigh length from the hip (knee drive near the knee)
    shank_mass: float = 1.5  # kg per leg: shank frame
    shank_com_fraction: float = 0.4  # of the shank length from the knee
    foot_mass: float = 1.0  # kg per leg: foot plate and shoe, COM at the foot's centre
    gyration_fraction: float = 0.3  # radius of gyration of a frame part / its segment length
    hip_half_width: float = 0.10  # m, lateral distance of each hip joint from the midline
    heel_fraction: float = 0.25  # of the foot length behind the ankle (the rest is in front)
    # Of the foot length from the heel: where the rigid sole (foot plate) ends, at the metatarsal
    # heads (the ball of the foot); the toes beyond it bend and carry no floor load
    # (``exoped_env.model.body``).
    sole_fraction: float = 0.725

    def __post_init__(self) -> None:
        for name in ("pelvis_mass", "thigh_mass", "shank_mass", "foot_mass"):
            check_positive(name, getattr(self, name), "kg", allow_zero=True)
        for name in ("thigh_com_fraction", "shank_com_fraction", "heel_fraction"):
            check_number(name, getattr(self, name), 0.0, 1.0)
        # the sole ends ahead of the ankle (at heel_fraction) and before the toe tip
        check_number(
            "sole_fraction",
            self.sole_fraction,
            self.heel_fraction,
            1.0,
            low_open=True,
            high_open=True,
        )
        check_positive("gyration_fraction", self.gyration_fraction)
        check_positive("hip_half_width", self.hip_half_width, "m")
        for c in self.pelvis_com:
            check_number("pelvis_com", c, unit="m")

    @property
    def total_mass(self) -> float:
        """kg: pelvis + two legs."""
        return self.pelvis_mass + 2.0 * (self.thigh_mass + self.shank_mass + self.foot_mass)


@dataclass(frozen=True)
class JointLimits:
    """Safe joint ranges of the exoskeleton (rad), enforced as joint limits in the model.

    The env clamps its joint references to these (read them from ``ModelIndex.joint_range``).
    Hip: 30 deg extension to 100 deg flexion (walking needs about -20..+40, sitting 90); knee:
    110 deg flexion to full extension, with a hard stop at 0 (no hyperextension); ankle (passive):
    +-30 deg.
    """

    hip: tuple[float, float] = (-30.0 * _DEG, 100.0 * _DEG)
    knee: tuple[float, float] = (-110.0 * _DEG, 0.0 * _DEG)
    ankle: tuple[float, float] = (-30.0 * _DEG, 30.0 * _DEG)

    def __post_init__(self) -> None:
        for name in ("hip", "knee", "ankle"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"{name} range must be finite with low < high (rad), got {lo, hi}")
