"""``obstacle_aware``: a nominal gait that moves each stride's landing around the obstacles.

The stride planner of the obstacle course, over the nominal gait of another baseline
(``policies.libraries``, ``policies.scaling`` or a constant gait).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from exoped_env.core.checks import check_number
from exoped_env.core.gait_params import GaitParams
from policies.base import (
    ANKLE_SCALE,
    OBS_LEFT_ANKLE_X,
    OBS_OBSTACLES,
    OBS_RIGHT_ANKLE_X,
    OBS_SWING,
    OBSTACLE_DISTANCE_SCALE,
    OBSTACLE_HEIGHT_SCALE,
    SENSOR_RANGE,
    GaitContext,
    StrideHeld,
    check_in_map,
)
from policies.libraries import SPEED_MATCHED_FILE, GaitLibrary
from policies.scaling import ScalingRule
from policies.schedules import DEFAULT_CONSTANT_GAIT


def _obstacle_readings(structure: dict[str, Any] | None) -> np.ndarray:
    """Columns ``(k, 2)`` of the obstacle readings (distance, height) in the observation, by
    name from the env's ``observation_structure``; without one, two readings right after the
    base observation (the default layout)."""
    if structure is None:
        return OBS_OBSTACLES + np.arange(4).reshape(2, 2)
    columns = []
    while f"obstacle_{len(columns)}_distance" in structure:
        i = len(columns)
        distance, height = structure[f"obstacle_{i}_distance"], structure[f"obstacle_{i}_height"]
        if (distance.scale[0], height.scale[0]) != (OBSTACLE_DISTANCE_SCALE, OBSTACLE_HEIGHT_SCALE):
            raise ValueError(f"obstacle_aware reads obstacle {i} at scales it does not know")
        columns.append((distance.index.start, height.index.start))
    if not columns:
        raise ValueError("obstacle_aware needs an observation with obstacle readings")
    return np.array(columns)


class ObstacleAwareGait(StrideHeld):
    """A nominal gait that plans each stride's landing around the obstacles it sees.

    The nominal gait of each stride is that of the baseline ``over`` (``"gait_library"``,
    ``"speed_matched_library"``, ``"scaling"``: the observed pilot and command; ``"constant"``:
    ``step_length``,
    ``clearance``, ``step_time``), chosen at the stride's start; ``library`` names another
    gait library file for ``over="gait_library"`` (as ``gait_library:library=...``).

    At the first tick of each stride (the swing leg in the observation changed, or an episode
    started) it works in the frame of the stance foot: the swing ankle starts at ``s0``, each
    seen obstacle occupies ``[near, near + depth]`` and has height ``h``. It searches, on a
    grid over the env's range of Ls, the landing ``s1 = Ls / 2`` of this stride together
    with the landing ``s2`` of the next one (the stance foot's swing) and keeps the pair of
    least total cost. For each swing from ``a`` to landing ``b``:

    - infeasible: the landing foot straddles an obstacle's near face or stops with its toe
      less than ``toe_margin`` before one, the heel lands more than ``max_heel_on_top`` onto
      an obstacle's top, or the foot starts over an obstacle;
    - cost: ``((Ls - step_length) / 0.1 m)^2`` plus, for each obstacle the swing crosses,
      ``((rise_factor * h - gap) / gap_unit)^2`` if the toe's gap ``gap`` to the near face at
      lift-off is less than ``rise_factor * h`` (the sole rises about as fast as the toe
      moves forward, so a toe close to a tall face hits it), and
      ``((margin - g) / gap_unit)^2`` if the heel lands less than ``margin`` past the far
      face (or on the top). A foot that lands before an obstacle pays the first of these for
      its toe gap there (it will cross from it later). ``gap_unit`` (2 cm) is coarse enough
      that crossing from a poor spot costs less than stepping in place for ever.

    A swing that crosses an obstacle uses clearance ``h / peak_fraction + height_margin``
    (capped by the env's range); other strides the nominal ``clearance``. The parameters
    chosen at a stride's start are held for the whole stride. With no feasible plan it walks
    the nominal step at the highest clearance.

    Geometry makes crossing tight: a foot lands at most ``Ls_max / 2`` ahead of the other,
    and crossing needs that reach to span the stance foot's toe (0.2 m ahead of the ankle
    for the 1.75 m reference pilot; feet scale with height), the obstacle (0.1 m) and the
    landing heel (0.07 m behind the ankle), about 0.37 m; real landings miss the plan by a
    few cm (the stance foot slips, the passive ankle tilts), so trips remain possible,
    mostly the toe meeting a near face as the foot lifts off or lands close to it.
    """

    name = "obstacle_aware"

    def __init__(
        self,
        context: GaitContext,
        step_length: float = DEFAULT_CONSTANT_GAIT.step_length,
        clearance: float = 0.12,
        step_time: float = DEFAULT_CONSTANT_GAIT.step_time,
        crossing_step_time: float = 1.2,
        margin: float = 0.02,
        height_margin: float = 0.04,
        peak_fraction: float = 0.5,
        rise_factor: float = 1.0,
        max_heel_on_top: float = 0.05,
        toe_margin: float = 0.03,
        gap_unit: float = 0.02,
        n_candidates: int = 81,
        over: str = "gait_library",
        library: str | None = None,
    ) -> None:
        super().__init__(context)
        if context.obstacle_depth is None:
            raise ValueError("obstacle_aware needs an obstacle env (ExopedObstacles-v2)")
        inner = {
            "gait_library": GaitLibrary,
            "speed_matched_library": GaitLibrary,
            "scaling": ScalingRule,
            "constant": None,
        }
        if over not in inner:
            raise ValueError(f"over must be one of {sorted(inner)}, got {over!r}")
        if library is not None and over != "gait_library":
            raise ValueError(f"library applies to over='gait_library', not over={over!r}")
        self.over = over
        if over == "speed_matched_library":
            self._inner = GaitLibrary(context, library=str(SPEED_MATCHED_FILE))
        elif over == "gait_library":
            self._inner = GaitLibrary(context, library=library)
        else:
            self._inner = None if inner[over] is None else inner[over](context)
        nominal = GaitParams(step_length, clearance, step_time)
        check_in_map(nominal, self.action_map)
        check_in_map(GaitParams(step_length, clearance, crossing_step_time), self.action_map)
        if isinstance(n_candidates, bool) or not (
            isinstance(n_candidates, int) and n_candidates >= 2
        ):
            raise ValueError(f"n_candidates must be an integer >= 2, got {n_candidates!r}")
        self.nominal = nominal
        self.crossing_step_time = float(crossing_step_time)
        self.margin = check_number("margin", margin, 0.0, 0.5, "m")
        self.height_margin = check_number("height_margin", height_margin, 0.0, 0.2, "m")
        self.peak_fraction = check_number("peak_fraction", peak_fraction, 0.1, 1.0)
        self.rise_factor = check_number("rise_factor", rise_factor, 0.0, 10.0)
        self.max_heel_on_top = check_number("max_heel_on_top", max_heel_on_top, 0.0, 0.5, "m")
        self.toe_margin = check_number("toe_margin", toe_margin, 0.0, 0.5, "m")
        self.gap_unit = check_number("gap_unit", gap_unit, 1e-3, 1.0, "m")
        low, high = self.action_map.step_length
        self._half_steps = 0.5 * np.linspace(low, high, n_candidates)  # candidate landings
        self._readings = _obstacle_readings(context.observation_structure)

    def _values(self, observations: np.ndarray, starts: np.ndarray) -> np.ndarray:
        needed = int(self._readings.max()) + 1
        if observations.shape[1] < needed:
            raise ValueError(
                "obstacle_aware needs ExopedObstacles-v2 observations (obstacle readings at "
                f"{self._readings.ravel().tolist()}), got {observations.shape[1]} values"
            )
        return super()._values(observations, starts)

    def _choose(self, observations: np.ndarray, rows: np.ndarray) -> np.ndarray:
        scales = self.step_length_scales(observations[rows])
        if self._inner is None:
            n = self.nominal
            nominal = np.tile([n.step_length, n.clearance, n.step_time], (rows.size, 1))
        else:
            nominal = self._inner._choose(observations, rows)
        return np.array(
            [
                self.plan_stride(observations[i], GaitParams(*nominal[j].tolist()), scales[j])
                for j, i in enumerate(rows.tolist())
            ]
        )

    def obstacles(self, observation: np.ndarray) -> tuple[float, np.ndarray]:
        """Swing start ``s0`` and obstacles ``(k, 3)`` of (near, far, height), stance frame."""
        right_swings = observation[OBS_SWING] > 0
        right_x = observation[OBS_RIGHT_ANKLE_X] * ANKLE_SCALE
        left_x = observation[OBS_LEFT_ANKLE_X] * ANKLE_SCALE
        swing_x, stance_x = (right_x, left_x) if right_swings else (left_x, right_x)
        distance = observation[self._readings[:, 0]] * OBSTACLE_DISTANCE_SCALE
        height = observation[self._readings[:, 1]] * OBSTACLE_HEIGHT_SCALE
        seen = (height > 1e-6) & (distance < SENSOR_RANGE - 1e-9)
        near = distance[seen] - stance_x
        depth = float(self.context.obstacle_depth or 0.0)
        return swing_x - stance_x, np.stack([near, near + depth, height[seen]], axis=-1)

    def plan_stride(
        self, observation: np.ndarray, nominal: GaitParams | None = None, scale: float = 1.0
    ) -> np.ndarray:
        """(Ls, Hs, ts) for the stride starting now, from one observation.

        ``nominal`` is the stride's gait without obstacles (default: the constant one),
        ``scale`` the env's step-length scale of this pilot (``step_length_scales``).
        """
        s0, obstacles = self.obstacles(observation)
        nominal = self.nominal if nominal is None else nominal
        if obstacles.shape[0] == 0 or nominal.step_length <= 0.0:  # nothing to plan; stand
            return np.array([nominal.step_length, nominal.clearance, nominal.step_time])
        half = self._half_steps * scale  # candidate landings of this pilot
        s1 = half  # landing of this stride's swing foot (stance foot at 0)
        s2 = s1[:, None] + half[None, :]  # next swing: the stance foot, past s1
        foot = (self.context.toe * scale, self.context.heel * scale)  # this pilot's feet
        cost1, height1 = self._swing_cost(s0, 0.0, s1, obstacles, nominal.step_length, foot)
        cost2, _ = self._swing_cost(0.0, s1[:, None], s2, obstacles, nominal.step_length, foot)
        total = cost1[:, None] + cost2
        flat = int(np.argmin(total))
        if not math.isfinite(float(total.flat[flat])):
            return np.array([nominal.step_length, self.action_map.clearance[1], nominal.step_time])
        best = int(np.unravel_index(flat, total.shape)[0])
        ls = 2.0 * float(s1[best])
        if height1[best] > 0:
            hs = height1[best] / self.peak_fraction + self.height_margin
            hs = min(max(hs, nominal.clearance), self.action_map.clearance[1])
            return np.array([ls, hs, self.crossing_step_time])
        return np.array([ls, nominal.clearance, nominal.step_time])

    def _swing_cost(
        self,
        start: float,
        stance: float | np.ndarray,
        landing: np.ndarray,
        obstacles: np.ndarray,
        nominal_step: float,
        foot: tuple[float, float],
    ) -> tuple[np.ndarray, np.ndarray]:
        """Cost of swinging a foot from ``start`` to each ``landing`` past the stance foot.

        Returns the cost (inf where infeasible) and the highest obstacle crossed (0 if none),
        both of the shape of ``landing``.
        """
        toe, heel = foot  # m: toe ahead of and heel behind the ankle
        near, far, h = (obstacles[:, k] for k in range(3))
        land = landing[..., None]
        # Swept: ahead of the foot's heel at lift-off and behind its toe at landing.
        swept = (far > start - heel) & (near < land + toe)
        start_gap = near - (start + toe)  # toe to near face at lift-off
        land_gap = land - heel - far  # far face to heel at landing (< 0: heel on the top)
        # Ahead: the foot lands before the obstacle and will have to cross it from there.
        ahead = near >= land + toe
        ahead_gap = near - (land + toe)
        infeasible = (
            (swept & (start_gap < 0.0))  # starts over (or on) the obstacle
            | (swept & (land - heel < near))  # the landing toe would be in the near face
            | (swept & (land_gap < -self.max_heel_on_top))
            | (ahead & (ahead_gap < self.toe_margin))  # lands with the toe at the face
        ).any(axis=-1)
        rise = np.maximum(self.rise_factor * h - start_gap, 0.0) / self.gap_unit
        short = np.maximum(self.margin - land_gap, 0.0) / self.gap_unit
        later = np.maximum(self.rise_factor * h - ahead_gap, 0.0) / self.gap_unit
        crossing_cost = np.where(swept, rise**2 + short**2, 0.0) + np.where(ahead, later**2, 0.0)
        height = np.where(swept, h, 0.0).max(axis=-1)
        step_length = 2.0 * (landing - stance)
        cost = ((step_length - nominal_step) / 0.1) ** 2 + crossing_cost.sum(axis=-1)
        return np.where(infeasible, np.inf, cost), height
