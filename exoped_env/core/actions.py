"""The agent's action <-> gait parameters: a linear map of [-1, 1]^3 onto safe ranges.

``ActionMap`` is what the environments use, and what baselines and plots use to go the other
way (parameters -> action). The step-length range is that of the reference pilot
(``REFERENCE_HEIGHT``); an env scales it per episode by its pilot's height over the
reference (``step_length_scale``), so that the same action asks every pilot for the same
step relative to their legs (leg lengths are proportional to height in Winter's
anthropometry). A zero action is the middle of every range: a slow walk for every pilot.
Plain numpy.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np

from exoped_env.core.body import REFERENCE_HEIGHT
from exoped_env.core.checks import check_array, check_range
from exoped_env.core.gait_params import PARAM_RANGES, PARAM_UNITS, GaitParams

#: Default safe ranges of the environments' gait parameters (SI units, reference pilot).
#: The middle, (0.45 m, 0.11 m, 2.35 s), walks at about 0.1 m/s; 0.7 s is the shortest step
#: time of the grid search under the drive limits; 4 s is the paper's slowest (experiment 1).
DEFAULT_STEP_LENGTH_RANGE = (0.0, 0.9)  # m
DEFAULT_CLEARANCE_RANGE = (0.02, 0.2)  # m
DEFAULT_STEP_TIME_RANGE = (0.7, 4.0)  # s


def step_length_scale(height: float | np.ndarray) -> float | np.ndarray:
    """How much a pilot of ``height`` (m) scales the step-length range of the reference."""
    if np.ndim(height):
        return np.asarray(height, dtype=np.float64) / REFERENCE_HEIGHT
    return float(height) / REFERENCE_HEIGHT


class MappedAction(NamedTuple):
    """Result of mapping an action: the parameters and whether the action was clipped."""

    params: GaitParams
    clipped: bool


@dataclass(frozen=True)
class ActionMap:
    """Linear map of an action in [-1, 1]^3 to (step_length, clearance, step_time).

    -1 maps to each range's low end and +1 to its high end. Each range must lie inside
    ``gait.PARAM_RANGES`` and have low < high.
    """

    step_length: tuple[float, float] = DEFAULT_STEP_LENGTH_RANGE
    clearance: tuple[float, float] = DEFAULT_CLEARANCE_RANGE
    step_time: tuple[float, float] = DEFAULT_STEP_TIME_RANGE

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            allowed, unit = PARAM_RANGES[f.name], PARAM_UNITS[f.name]
            low, high = check_range(f"{f.name}_range", value, *allowed, unit)
            if not low < high:  # a range of one value would map every action to it
                raise ValueError(f"{f.name}_range must have low < high, got {value!r}")
            object.__setattr__(self, f.name, (low, high))
        self._set_arrays()

    def _set_arrays(self) -> None:
        low = np.array([self.step_length[0], self.clearance[0], self.step_time[0]])
        high = np.array([self.step_length[1], self.clearance[1], self.step_time[1]])
        object.__setattr__(self, "_low", low)
        object.__setattr__(self, "_high", high)
        object.__setattr__(self, "_low_list", low.tolist())  # for the per-tick map
        object.__setattr__(self, "_high_list", high.tolist())

    @property
    def low(self) -> np.ndarray:
        """Lowest (step_length, clearance, step_time)."""
        return self._low.copy()

    @property
    def high(self) -> np.ndarray:
        """Highest (step_length, clearance, step_time)."""
        return self._high.copy()

    def to_params(self, action: np.ndarray) -> MappedAction:
        """Map an action to gait parameters; finite values outside [-1, 1] are clipped.

        Raises:
            ValueError: if the action does not have 3 entries or is not finite.
        """
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (3,):
            raise ValueError(f"action must have 3 entries (Ls, Hs, ts), got shape {a.shape}")
        values = check_array("action", a).tolist()
        clipped = False
        for i, (v, low, high) in enumerate(
            zip(values, self._low_list, self._high_list, strict=True)
        ):
            if v < -1.0 or v > 1.0:
                clipped = True
                v = -1.0 if v < -1.0 else 1.0
            # the map of to_values; round-off may push the ends a hair past the range
            values[i] = min(max(low + 0.5 * (v + 1.0) * (high - low), low), high)
        # in range by construction: the ranges lie in PARAM_RANGES (checked in __post_init__)
        return MappedAction(GaitParams.unchecked(*values), clipped)

    def map_batch(
        self, actions: np.ndarray, step_length_scale: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Map actions ``(N, 3)`` to parameter values ``(N, 3)`` and clipped flags ``(N,)``.

        The same arithmetic as :meth:`to_params`, element by element (so row i equals the map
        of row i alone), then Ls times ``step_length_scale`` ``(N,)`` if given. The caller
        checks that the actions are finite.
        """
        a = np.asarray(actions, dtype=np.float64)
        clipped = ((a < -1.0) | (a > 1.0)).any(axis=-1)
        v = np.minimum(np.maximum(a, -1.0), 1.0)
        values = self._low + 0.5 * (v + 1.0) * (self._high - self._low)
        values = np.minimum(np.maximum(values, self._low), self._high)
        if step_length_scale is not None:
            values[:, 0] *= step_length_scale
        return values, clipped

    def to_values(self, action: np.ndarray) -> np.ndarray:
        """Vectorised map of actions ``(..., 3)`` in [-1, 1] to parameter values ``(..., 3)``."""
        return self._low + 0.5 * (np.asarray(action) + 1.0) * (self._high - self._low)

    def to_action(
        self, params: GaitParams | np.ndarray, step_length_scale: float | np.ndarray = 1.0
    ) -> np.ndarray:
        """Inverse map: parameters (a GaitParams or ``(..., 3)`` values) to actions.

        ``step_length_scale`` (a number, or one per row of ``params``) is the pilot's scale
        of the step-length range (``step_length_scale(height)``). Values outside the ranges
        map outside [-1, 1]; clip if an in-space action is needed.
        """
        if isinstance(params, GaitParams) and np.ndim(step_length_scale) == 0:
            scale = float(step_length_scale)
            values = (params.step_length / scale, params.clearance, params.step_time)
            return np.array(
                [
                    2.0 * (v - low) / (high - low) - 1.0
                    for v, low, high in zip(values, self._low_list, self._high_list, strict=True)
                ]
            )
        if isinstance(params, GaitParams):
            params = np.array([params.step_length, params.clearance, params.step_time])
        values = np.array(params, dtype=np.float64)
        values[..., 0] = values[..., 0] / step_length_scale
        return 2.0 * (values - self._low) / (self._high - self._low) - 1.0
