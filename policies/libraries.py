"""Baselines that choose stored gaits: a library by band of pilot height and commanded speed,
its fastest gait per height band, and that gait paced by the windings' temperature.

The tables are JSON files in ``policies/data`` (``load_gait_library``), built by grid search
and walk tests in ``exoped_rl``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import numpy as np

from exoped_env.core.checks import check_number
from exoped_env.core.drive_data import DriveParams
from exoped_env.core.gait_params import GaitParams
from exoped_env.sim.observations import BASE_OBSERVATION
from policies.base import (
    NOMINAL_SPEED,
    PILOT_HEIGHT_LIMITS,
    REFERENCE_HEIGHT,
    GaitContext,
    PilotAndCommand,
    StrideHeld,
    check_in_map,
)

_DRIVE = DriveParams()  # the envs' drives
#: deg C: the winding temperature from which the driver derates its current limit
DERATING_START = _DRIVE.derating_start
PACING_SLOW_ABOVE = DERATING_START - 10.0  # deg C: thermal_pacing slows above this winding
PACING_SPEED_UP_BELOW = DERATING_START - 20.0  # deg C: and speeds up again below this

_DATA = Path(__file__).resolve().parent / "data"
#: the gait library: per band of height and speed, the gait of the highest return of the
#: level task's reward (``exoped_rl.gaits.gait_library``, ``docs/gait_library.md``)
LIBRARY_FILE = _DATA / "gait_library.json"
#: the 3 x 3 table of the gait walking closest to each band's speed within the drives'
#: rating (``exoped_rl.gaits.speed_matched_library``): the ``speed_matched_library``
#: baseline, and the levels of ``fastest_gait`` and ``thermal_pacing``
SPEED_MATCHED_FILE = _DATA / "speed_matched_library.json"
#: per height band, the constant gait of the farthest six-minute walk test
#: (``exoped_rl.gaits.distance_gait``): the ``distance_gait`` baseline
DISTANCE_FILE = _DATA / "distance_gait.json"


class GaitTable(NamedTuple):
    """The gait library: a gait per band of pilot height and of walking speed."""

    height_edges: np.ndarray  # m, (H - 1,): the inner edges of the H height bands
    speed_bands: np.ndarray  # m/s, (S, 2): each speed band's (low, high)
    gaits: np.ndarray  # (H, S, 3): Ls, Hs, ts (m, m, s)
    speeds: np.ndarray  # m/s, (H, S): each gait's measured walking speed


def load_gait_library(library: str | Path | None = None) -> GaitTable:
    """The gait library of ``library`` (a JSON file; None: ``LIBRARY_FILE``)."""
    path = LIBRARY_FILE if library is None else Path(library)
    data = json.loads(path.read_text())
    rows = data["gaits"]
    return GaitTable(
        height_edges=np.array([band[1] for band in data["height_bands"][:-1]]),
        speed_bands=np.array(data["speed_bands"]),
        gaits=np.array(
            [[(g["step_length"], g["clearance"], g["step_time"]) for g in r] for r in rows]
        ),
        speeds=np.array([[g["speed"] for g in row] for row in rows]),
    )


class GaitLibrary(PilotAndCommand):
    """Stored constant gaits, one per band of pilot height and commanded speed.

    The way exoskeletons with stored trajectories are run: at each stride's start the gait
    of the band of the observed pilot height (the env's fixed pilot, ``pilot_height``, when
    it does not observe one) and of the commanded speed (``nominal_speed`` without a
    command) is chosen from the library: by default the gaits of the highest return of the
    level task's reward, which ``exoped_rl.gaits.gait_library`` built by grid search
    (``policies/data/gait_library.json``); ``library`` names another file, such as the
    speed-matched 3 x 3 table (``speed_matched_library``). A command below the slowest band
    stands (feet together); one above the fastest takes the fastest band's gait.
    """

    name = "gait_library"

    def __init__(
        self,
        context: GaitContext,
        nominal_speed: float = NOMINAL_SPEED,
        pilot_height: float = REFERENCE_HEIGHT,
        library: str | None = None,
    ) -> None:
        super().__init__(context, nominal_speed, pilot_height)
        table = load_gait_library(library)
        self.height_edges, self.speed_bands = table.height_edges, table.speed_bands
        self.gaits = table.gaits  # (height bands, speed bands, 3)
        for row in self.gaits:
            for values in row:
                check_in_map(GaitParams(*values.tolist()), self.action_map)
        low, high = self.action_map.clearance[0], self.action_map.step_time[1]
        self._stand = np.array([self.action_map.step_length[0], low, high])

    def _choose(self, observations: np.ndarray, rows: np.ndarray) -> np.ndarray:
        heights, speeds = self._pilot_and_command(observations, rows)
        height_band = np.searchsorted(self.height_edges, heights, side="right")
        speed_band = np.minimum(
            np.searchsorted(self.speed_bands[:, 1], speeds, side="left"), len(self.speed_bands) - 1
        )
        chosen = self.gaits[height_band, speed_band]
        stand = speeds < self.speed_bands[0, 0]
        return np.where(stand[:, None], self._stand, chosen)


class FastestGait(StrideHeld):
    """The speed-matched table's fastest gait of the observed pilot's height band, held per
    stride (``library`` names another table).

    For a timed walk without a speed command (``ExopedWalkTest-v1``; it works on any
    Exoped env, ignoring a command): of the library's gaits of the pilot's height band (the
    env's fixed pilot, ``pilot_height``, when the observation has none), the one with the
    highest measured speed, chosen at each stride's start.

    ``levels`` holds each band's distinct gaits, fastest first ``(H, L, 3)`` (a band with
    fewer than L repeats its slowest), ``level_speeds`` their measured speeds (m/s) and
    ``n_levels`` how many each band has.
    """

    name = "fastest_gait"

    def __init__(
        self,
        context: GaitContext,
        pilot_height: float = REFERENCE_HEIGHT,
        library: str | None = None,
    ) -> None:
        super().__init__(context)
        self.pilot_height = check_number("pilot_height", pilot_height, *PILOT_HEIGHT_LIMITS, "m")
        table = load_gait_library(SPEED_MATCHED_FILE if library is None else library)
        for row in table.gaits:
            for values in row:
                check_in_map(GaitParams(*values.tolist()), self.action_map)
        self.height_edges = table.height_edges
        self.levels, self.level_speeds, self.n_levels = _speed_levels(table)

    def height_bands(self, observations: np.ndarray) -> np.ndarray:
        """The library's height band (index) of each observed pilot, ``(n,)``."""
        heights = self.observed_heights(observations)
        if heights is None:
            heights = np.full(observations.shape[0], self.pilot_height)
        return np.searchsorted(self.height_edges, heights, side="right")

    def _choose(self, observations: np.ndarray, rows: np.ndarray) -> np.ndarray:
        return self.levels[self.height_bands(observations[rows]), 0]


def _speed_levels(table: GaitTable) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each height band's distinct gaits by measured speed, fastest first: gaits (H, L, 3),
    speeds (H, L) in m/s and the count per band (H,); short bands repeat their slowest."""
    bands = []
    for gaits, speeds in zip(table.gaits, table.speeds, strict=True):
        order = np.argsort(-speeds, kind="stable")
        kept: list[int] = []
        for j in order.tolist():
            if not any(np.array_equal(gaits[j], gaits[k]) for k in kept):
                kept.append(j)
        bands.append(kept)
    n_levels = np.array([len(kept) for kept in bands])
    width = int(n_levels.max())
    index = np.array([kept + [kept[-1]] * (width - len(kept)) for kept in bands])
    rows = np.arange(len(bands))[:, None]
    return table.gaits[rows, index], table.speeds[rows, index], n_levels


class ThermalPacing(FastestGait):
    """The fastest gait while the windings are cool, the library's slower ones as they heat.

    Each env starts an episode at its height band's fastest gait (level 0, ``FastestGait``).
    At each stride's start the hottest of the four observed windings (K above ambient, plus
    the env's ambient: deg C) is compared with two thresholds below the driver's derating
    point (``DERATING_START``, 100 deg C): above ``slow_above`` the gait steps down one level
    to the band's next slower distinct gait (by measured speed), below ``speed_up_below``
    it steps up one level; in between (the hysteresis) it keeps its level.
    """

    name = "thermal_pacing"

    def __init__(
        self,
        context: GaitContext,
        slow_above: float = PACING_SLOW_ABOVE,
        speed_up_below: float = PACING_SPEED_UP_BELOW,
        pilot_height: float = REFERENCE_HEIGHT,
        library: str | None = None,
    ) -> None:
        super().__init__(context, pilot_height, library)
        self.ambient = context.ambient_temperature  # deg C
        t_max = _DRIVE.motor.max_winding_temperature  # deg C
        self.slow_above = check_number(
            "slow_above", slow_above, self.ambient, t_max, "deg C", low_open=True
        )
        self.speed_up_below = check_number(
            "speed_up_below",
            speed_up_below,
            self.ambient,
            self.slow_above,
            "deg C",
            low_open=True,
            high_open=True,
        )
        self._winding = (context.observation_structure or BASE_OBSERVATION)["winding_temperature"]
        self._level = np.zeros(0, dtype=np.int64)

    def hottest_winding(self, observations: np.ndarray) -> np.ndarray:
        """The hottest of the four windings of each observation, ``(n,)`` deg C."""
        f = self._winding
        rise = observations[:, f.index] * np.asarray(f.scale)  # K above ambient
        return self.ambient + rise.max(axis=1)

    def _resize(self, n: int) -> None:
        super()._resize(n)
        self._level = np.zeros(n, dtype=np.int64)

    def _values(self, observations: np.ndarray, starts: np.ndarray) -> np.ndarray:
        self._level[starts] = 0  # a new episode: cold windings, the fastest gait
        return super()._values(observations, starts)

    def _choose(self, observations: np.ndarray, rows: np.ndarray) -> np.ndarray:
        bands = self.height_bands(observations[rows])
        hottest = self.hottest_winding(observations[rows])
        level = self._level[rows]
        level = np.where(hottest > self.slow_above, level + 1, level)
        level = np.where(hottest < self.speed_up_below, level - 1, level)
        level = np.clip(level, 0, self.n_levels[bands] - 1)
        self._level[rows] = level
        return self.levels[bands, level]
