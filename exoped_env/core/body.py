"""The pilot's body: segment lengths, masses, centres of mass, radii of gyration (stdlib only).

``PilotParams`` scales Winter's anthropometric fractions by the pilot's body height H and body
mass M; ``leg_lengths(pilot)`` is the one source of the thigh and shank lengths (and the ankle
height) that the MuJoCo model (``exoped_env.model.spec``), the planner and the inverse kinematics
(``exoped_env.core.gait``, ``exoped_env.core.kinematics``) share. A controller of the real
exoskeleton gets the pilot's leg lengths from here without MuJoCo.

Anthropometry (D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley
2009, Table 4.1 and Fig. 4.1):

==============================  ==========  =========  =================  ==================
Segment (end points)            Length      Mass       COM from proximal  Radius of gyration
                                                       (fraction)         about COM (fraction)
==============================  ==========  =========  =================  ==================
HAT (greater trochanter to      0.288 H     0.678 M    0.626              0.496
glenohumeral joint)             (Fig. 4.1:
                                0.818-0.530)
Thigh (greater trochanter to    0.245 H     0.100 M    0.433              0.323
femoral condyles)
Leg/shank (femoral condyles     0.246 H     0.0465 M   0.433              0.302
to medial malleolus)
Foot                            0.152 H     0.0145 M   box centre         uniform box
                                long,                  (Winter: 0.50 of
                                0.055 H                malleolus to
                                wide                   metatarsal II)
Ankle height                    0.039 H
==============================  ==========  =========  =================  ==================

Standing hip (greater trochanter) height is thigh + shank + ankle height = 0.530 H, as in Winter's
Fig. 4.1; the hip joint centre is put at the greater trochanter.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from exoped_env.core.checks import check_positive

__all__ = ["REFERENCE_HEIGHT", "LegLengths", "PilotParams", "leg_lengths"]

#: m: the reference pilot's height, the model's by default; the action ranges' step lengths
#: are this pilot's, and other pilots' scale by their height over it
REFERENCE_HEIGHT = 1.75


class LegLengths(NamedTuple):
    """The lengths the planner and the inverse kinematics need (m)."""

    thigh: float  # l_T: hip to knee
    shank: float  # l_S: knee to ankle
    ankle_height: float  # ankle above the sole; the planner's y = 0 is this high above the floor


@dataclass(frozen=True)
class PilotParams:
    """The pilot's body: Winter (2009) Table 4.1 fractions of height and mass (module table)."""

    height: float = REFERENCE_HEIGHT  # m
    mass: float = 75.0  # kg

    def __post_init__(self) -> None:
        check_positive("height", self.height, "m")
        check_positive("mass", self.mass, "kg")

    # Lengths (m)
    @property
    def thigh_length(self) -> float:
        return 0.245 * self.height

    @property
    def shank_length(self) -> float:
        return 0.246 * self.height

    @property
    def ankle_height(self) -> float:
        return 0.039 * self.height

    @property
    def foot_length(self) -> float:
        return 0.152 * self.height

    @property
    def foot_width(self) -> float:
        return 0.055 * self.height

    @property
    def hat_length(self) -> float:
        """Greater trochanter (0.530 H) to glenohumeral joint (0.818 H), Fig. 4.1."""
        return (0.818 - 0.530) * self.height

    # Masses (kg)
    @property
    def hat_mass(self) -> float:
        return 0.678 * self.mass

    @property
    def thigh_mass(self) -> float:
        return 0.100 * self.mass

    @property
    def shank_mass(self) -> float:
        return 0.0465 * self.mass

    @property
    def foot_mass(self) -> float:
        return 0.0145 * self.mass

    # Centres of mass, from the proximal joint along the segment (m)
    @property
    def hat_com(self) -> float:
        return 0.626 * self.hat_length

    @property
    def thigh_com(self) -> float:
        return 0.433 * self.thigh_length

    @property
    def shank_com(self) -> float:
        return 0.433 * self.shank_length

    # Radii of gyration about the segment's COM (m)
    @property
    def hat_gyration(self) -> float:
        return 0.496 * self.hat_length

    @property
    def thigh_gyration(self) -> float:
        return 0.323 * self.thigh_length

    @property
    def shank_gyration(self) -> float:
        return 0.302 * self.shank_length


def leg_lengths(pilot: PilotParams | None = None) -> LegLengths:
    """Thigh length l_T, shank length l_S and ankle height (m): the model's and the planner's."""
    pilot = PilotParams() if pilot is None else pilot
    return LegLengths(pilot.thigh_length, pilot.shank_length, pilot.ankle_height)
