"""The gait parameters of the paper (Section III): step length, foot clearance, step time.

``GaitParams`` holds one set; ``PARAM_RANGES`` is what the gait generator accepts (an env's
action ranges pick safe sub-ranges of it); :func:`check_gait_params` checks one set per env
for the batched generator. ``exoped_env.core.gait`` re-exports every name of this module.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exoped_env.core.checks import check_array, check_number

__all__ = ["PARAM_RANGES", "PARAM_UNITS", "GaitParams", "check_gait_params"]

FloatArray = NDArray[np.float64]

#: Accepted range of each gait parameter (inclusive), SI units. Wider than an env's action
#: ranges, which pick safe sub-ranges of these.
PARAM_RANGES: dict[str, tuple[float, float]] = {
    "step_length": (0.0, 1.2),  # m, Ls
    "clearance": (0.0, 0.3),  # m, Hs
    "step_time": (0.1, 10.0),  # s, ts
}
#: Unit of each gait parameter.
PARAM_UNITS: dict[str, str] = {"step_length": "m", "clearance": "m", "step_time": "s"}
_CHECKS = tuple((name, PARAM_RANGES[name], PARAM_UNITS[name]) for name in PARAM_RANGES)


@dataclass(frozen=True)
class GaitParams:
    """The three walking parameters of the paper (Section III), checked against PARAM_RANGES.

    Attributes:
        step_length: Ls (m), distance one foot travels in a full step.
        clearance: Hs (m), peak height of the swing ankle above its standing height.
        step_time: ts (s), duration of the stride, counted from the stride's start.
    """

    step_length: float
    clearance: float
    step_time: float

    def __post_init__(self) -> None:
        for name, (low, high), unit in _CHECKS:
            number = check_number(name, getattr(self, name), low, high, unit)
            object.__setattr__(self, name, number)

    @classmethod
    def unchecked(cls, step_length: float, clearance: float, step_time: float) -> GaitParams:
        """GaitParams without the range checks, for the per-tick fast path.

        Precondition (not checked): finite floats inside ``PARAM_RANGES``, as the action map
        produces by construction.
        """
        params = object.__new__(cls)
        object.__setattr__(params, "step_length", step_length)
        object.__setattr__(params, "clearance", clearance)
        object.__setattr__(params, "step_time", step_time)
        return params


def check_gait_params(
    n_envs: int, step_length: ArrayLike, clearance: ArrayLike, step_time: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The three gait parameters as float arrays ``(n_envs,)``, checked against PARAM_RANGES.

    A number applies to every env. Raises a ValueError naming the parameter, its range
    and the first env outside it.
    """
    checked = []
    for (name, (low, high), unit), value in zip(
        _CHECKS, (step_length, clearance, step_time), strict=True
    ):
        array = check_array(name, value, low, high, unit, axis_name="env")
        if array.shape not in ((), (n_envs,)):
            raise ValueError(
                f"{name} must be a number or an array of shape ({n_envs},), got shape {array.shape}"
            )
        checked.append(np.broadcast_to(array, (n_envs,)).copy())
    return checked[0], checked[1], checked[2]
