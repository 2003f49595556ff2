"""Baseline controllers: the paper's gaits and hand-written gaits, with SB3's ``predict()``.

By job: ``registry`` (the baselines by name, ``make_baseline``), ``base`` (what a baseline
knows of its env, ``GaitContext``, and the base classes), ``schedules`` (a constant gait, the
paper's experiments), ``scaling`` (a gait scaled to the pilot and the command),
``libraries`` (stored gaits by pilot and speed, the fastest gait, thermal pacing) and
``obstacle_aware`` (landings planned around obstacles); the gait tables are in ``data/``.
``policies.registry`` lists every baseline.
"""

from policies.base import BaselinePolicy, GaitContext, StrideHeld
from policies.libraries import FastestGait, GaitLibrary, ThermalPacing
from policies.obstacle_aware import ObstacleAwareGait
from policies.registry import BASELINES, is_baseline, make_baseline, parse_baseline
from policies.scaling import ScalingRule
from policies.schedules import DEFAULT_CONSTANT_GAIT, ConstantGait, SchedulePolicy

__all__ = [
    "BASELINES",
    "DEFAULT_CONSTANT_GAIT",
    "BaselinePolicy",
    "ConstantGait",
    "FastestGait",
    "GaitContext",
    "GaitLibrary",
    "ObstacleAwareGait",
    "ScalingRule",
    "SchedulePolicy",
    "StrideHeld",
    "ThermalPacing",
    "is_baseline",
    "make_baseline",
    "parse_baseline",
]
