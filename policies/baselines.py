"""Hand-written gaits with the ``predict()`` of a Stable-Baselines3 model.

Every baseline chooses the three gait parameters (Ls, Hs, ts) in SI units and turns them into
an action with the env's ``ActionMap``, clipped into the action space (float32, like the
actions of an SB3 model). ``predict`` takes one observation ``(n_obs,)`` or a batch
``(n_envs, n_obs)`` from a vector env and returns an action of the same batch shape.

Baselines keep per-environment state (time since the episode start, the stride being
walked). An entry is reset where ``episode_start`` is True (SB3's evaluation loops pass it;
under a ``VecEnv`` the observation after a ``done`` is already the next episode's first), and
all entries are reset on the first call or when the number of environments changes. Time is
counted in calls: one call per control tick of ``dt`` seconds, never the wall clock.

Observation indices used here are those documented in ``exoped_env.envs.exoped.ExopedEnv`` and
``ExopedObstaclesEnv`` (scales included).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from exoped_env.core.actions import ActionMap, step_length_scale
from exoped_env.core.checks import check_number, check_positive
from exoped_env.core.drive_data import AMBIENT_TEMPERATURE, DriveParams
from exoped_env.core.experiments import SCHEDULES, Schedule, params_at
from exoped_env.core.gait_params import GaitParams
from exoped_env.sim.observations import BASE_OBSERVATION, N_BASE_OBS
from exoped_env.tasks.obstacles import obstacle_observation

# Observation layout: read from the env's one source, ``batch_env.BASE_OBSERVATION``.
_OBS = BASE_OBSERVATION
OBS_SWING = _OBS["swing_leg"].index.start  # +1 right leg swings, -1 left
OBS_PHASE = _OBS["stride_phase"].index.start  # stride phase in [0, 1]
OBS_RIGHT_ANKLE_X = _OBS["ankles"].index.start  # right ankle x relative to the hip
OBS_LEFT_ANKLE_X = OBS_RIGHT_ANKLE_X + 2  # left ankle x relative to the hip
ANKLE_SCALE = _OBS["ankles"].scale[0]  # m
OBS_OBSTACLES = N_BASE_OBS  # N_BASE_OBS + 2i: hip to near face, + 2i + 1: its height
_OBSTACLE = obstacle_observation(1)
OBSTACLE_DISTANCE_SCALE = _OBSTACLE["obstacle_0_distance"].scale[0]  # m
OBSTACLE_HEIGHT_SCALE = _OBSTACLE["obstacle_0_height"].scale[0]  # m
SENSOR_RANGE = 3.0  # m: the distance reported when no obstacle is seen
PILOT_HEIGHT_LIMITS = (1.4, 2.1)  # m: the heights the env accepts

#: Without a speed command or a pilot height in the observation, the baselines walk at
#: ``NOMINAL_SPEED`` for a pilot of ``REFERENCE_HEIGHT`` (the model's reference pilot).
NOMINAL_SPEED = 0.25  # m/s
REFERENCE_HEIGHT = 1.75  # m

#: The constant gait a prototype walked with (about 0.18 m/s; ``docs/paper.md``).
DEFAULT_CONSTANT_GAIT = GaitParams(step_length=0.6, clearance=0.1, step_time=1.2)

_DRIVE = DriveParams()  # the envs' drives
#: deg C: the winding temperature from which the driver derates its current limit
DERATING_START = _DRIVE.derating_start
PACING_SLOW_ABOVE = DERATING_START - 10.0  # deg C: thermal_pacing slows above this winding
PACING_SPEED_UP_BELOW = DERATING_START - 20.0  # deg C: and speeds up again below this


@dataclass(frozen=True)
class GaitContext:
    """What a baseline needs to know about the env it drives.

    Attributes:
        action_map: the env's map between actions and gait parameters.
        dt: control period (s), one ``predict`` call per period.
        toe: how far the toe is ahead of the ankle (m), for the reference 1.75 m pilot.
        heel: how far the heel is behind the ankle (m), same pilot (feet scale with height).
        obstacle_depth: obstacle length along x (m); None on level ground.
    """

    action_map: ActionMap
    dt: float
    toe: float = 0.2
    heel: float = 0.07
    obstacle_depth: float | None = None
    observation_structure: Any = None  # the env's {name: ObsField}; None: the base layout
    ambient_temperature: float = AMBIENT_TEMPERATURE  # deg C: the motors' ambient

    def __post_init__(self) -> None:
        if not isinstance(self.action_map, ActionMap):
            raise ValueError(f"action_map must be an ActionMap, got {type(self.action_map)}")
        check_positive("dt", self.dt, "s")
        for name in ("toe", "heel"):
            check_positive(name, getattr(self, name), "m", allow_zero=True)

    @classmethod
    def from_env(cls, env: Any) -> GaitContext:
        """Read the context from a Gymnasium env (any wrappers) or an SB3 ``VecEnv``."""

        def attr(name: str) -> Any:
            if hasattr(env, "get_attr") and hasattr(env, "num_envs"):  # an SB3 VecEnv
                try:
                    return env.get_attr(name, [0])[0]
                except AttributeError:
                    return None
            return getattr(env.unwrapped, name, None)

        action_map, dt, model, index = (attr(n) for n in ("action_map", "dt", "model", "index"))
        if action_map is None or dt is None or model is None or index is None:
            raise ValueError("GaitContext.from_env needs an Exoped env (action_map, dt, model)")
        # the model is that of the env's base pilot; feet scale with height: the reference's
        pilot = attr("pilot")
        scale = 1.0 if pilot is None else step_length_scale(pilot.height)
        toe = float(model.site_pos[index.toe_sites[0], 0]) / scale
        heel = float(-model.site_pos[index.heel_sites[0], 0]) / scale
        depth = attr("obstacle_depth")
        structure = attr("observation_structure")
        ambient = getattr(attr("core"), "ambient", AMBIENT_TEMPERATURE)  # deg C
        return cls(
            action_map,
            float(dt),
            toe,
            heel,
            None if depth is None else float(depth),
            None if structure is None else dict(structure),
            float(ambient),
        )


class BaselinePolicy:
    """Base class: batching, per-env episode bookkeeping, clipping into the action space.

    Subclasses implement ``_values(observations, starts) -> (n, 3)`` gait parameters (m, m, s)
    for a batch, given which entries start a new episode.
    """

    name = "baseline"

    def __init__(self, context: GaitContext) -> None:
        self.context = context
        self.action_map = context.action_map
        self.dt = context.dt
        self.label = self.name
        self._n: int | None = None
        self._pilot_height_field = (context.observation_structure or {}).get("pilot_height")

    def observed_heights(self, observations: np.ndarray) -> np.ndarray | None:
        """Pilot heights (m) ``(n,)`` read from a batch of observations, kept inside the
        range a pilot model can have; None if the observation has none."""
        f = self._pilot_height_field
        if f is None:
            return None
        observed = observations[:, f.index.start] * f.scale[0]
        return np.clip(np.nan_to_num(observed, nan=PILOT_HEIGHT_LIMITS[0]), *PILOT_HEIGHT_LIMITS)

    def step_length_scales(self, observations: np.ndarray) -> np.ndarray:
        """The env's per-pilot scale of the step-length range, ``(n,)``, from the observed
        pilot height (1 if the observation has none)."""
        heights = self.observed_heights(observations)
        return np.ones(observations.shape[0]) if heights is None else step_length_scale(heights)

    def reset(self) -> None:
        """Forget all per-environment state (the next call starts new episodes everywhere)."""
        self._n = None

    def _resize(self, n: int) -> None:
        """(Re)allocate per-environment state for ``n`` environments."""

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Actions for one observation or a batch, as ``BaseAlgorithm.predict``.

        ``state`` is passed through unchanged (baselines keep their own state);
        ``deterministic`` is accepted for compatibility: every baseline is deterministic.
        """
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        if batch.ndim != 2 or batch.shape[1] < N_BASE_OBS:
            raise ValueError(
                f"{self.name} expects Exoped observations of shape (n_obs,) or (n_envs, n_obs) "
                f"with n_obs >= {N_BASE_OBS}, got shape {obs.shape}"
            )
        n = batch.shape[0]
        if self._n != n:
            self._n = n
            self._resize(n)
            starts = np.ones(n, dtype=bool)
        elif episode_start is None:
            starts = np.zeros(n, dtype=bool)
        else:
            starts = np.asarray(episode_start, dtype=bool).reshape(-1)
            if starts.size == 1 and n > 1:
                starts = np.repeat(starts, n)
            if starts.shape != (n,):
                raise ValueError(f"episode_start must have {n} entries, got {starts.shape}")
        values = self._values(batch, starts)
        scales = self.step_length_scales(batch)
        actions = np.clip(self.action_map.to_action(values, scales), -1.0, 1.0)
        actions = actions.astype(np.float32)
        return (actions[0] if single else actions), state

    def _values(self, observations: np.ndarray, starts: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class ConstantGait(BaselinePolicy):
    """The same step length, clearance and step time at every tick."""

    name = "constant"

    def __init__(
        self,
        context: GaitContext,
        step_length: float = DEFAULT_CONSTANT_GAIT.step_length,
        clearance: float = DEFAULT_CONSTANT_GAIT.clearance,
        step_time: float = DEFAULT_CONSTANT_GAIT.step_time,
    ) -> None:
        super().__init__(context)
        self.params = GaitParams(step_length, clearance, step_time)
        check_in_map(self.params, self.action_map)
        self._row = np.array([[step_length, clearance, step_time]], dtype=np.float64)

    def _values(self, observations: np.ndarray, starts: np.ndarray) -> np.ndarray:
        return np.repeat(self._row, observations.shape[0], axis=0)


class SchedulePolicy(BaselinePolicy):
    """Piecewise-constant gait parameters over time (the paper's experiments).

    Tick ``k`` of an episode (k = 0 first) uses the parameters in force at ``t = k * dt``,
    as ``exoped_rl.paper.gait_run`` does. After the schedule's last change its parameters
    are held until the episode ends (experiment 1 then keeps stepping in place with Ls = 0).
    """

    def __init__(self, context: GaitContext, schedule: Schedule, name: str = "schedule") -> None:
        super().__init__(context)
        if not schedule or schedule[0][0] != 0.0:
            raise ValueError("schedule must be non-empty and start at t = 0 s")
        for _, params in schedule:
            check_in_map(params, self.action_map)
        self.schedule = schedule
        self.name = name
        self._ticks = np.zeros(0, dtype=np.int64)

    def _resize(self, n: int) -> None:
        self._ticks = np.zeros(n, dtype=np.int64)

    def _values(self, observations: np.ndarray, starts: np.ndarray) -> np.ndarray:
        self._ticks[starts] = 0
        out = np.empty((observations.shape[0], 3))
        for i, tick in enumerate(self._ticks):
            p = params_at(self.schedule, float(tick) * self.dt)
            out[i] = (p.step_length, p.clearance, p.step_time)
        self._ticks += 1
        return out


def experiment_policy(context: GaitContext, experiment: str) -> SchedulePolicy:
    """The schedule of ``"experiment1"`` or ``"experiment2"`` (``exoped_env.core.experiments``)."""
    if experiment not in SCHEDULES:
        raise ValueError(f"experiment must be one of {sorted(SCHEDULES)}, got {experiment!r}")
    return SchedulePolicy(context, SCHEDULES[experiment][0], name=experiment)


class StrideHeld(BaselinePolicy):
    """Parameters chosen per env at each stride's start (``_choose``) and held through it."""

    def _resize(self, n: int) -> None:
        self._params = np.zeros((n, 3))
        self._swing = np.zeros(n)

    def _values(self, observations: np.ndarray, starts: np.ndarray) -> np.ndarray:
        swing = np.sign(observations[:, OBS_SWING])
        rows = np.flatnonzero(starts | (swing != self._swing))
        if rows.size:
            self._params[rows] = self._choose(observations, rows)
        self._swing = swing
        return self._params.copy()

    def _choose(self, observations: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Gait parameters ``(len(rows), 3)`` for the envs ``rows`` that start a stride."""
        raise NotImplementedError


class _PilotAndCommand(StrideHeld):
    """A stride-held gait of the observed pilot height and commanded speed.

    Both are read where the env's observation structure puts them; an env that observes
    neither gets ``pilot_height`` and ``nominal_speed``.
    """

    def __init__(self, context: GaitContext, nominal_speed: float, pilot_height: float) -> None:
        super().__init__(context)
        self.nominal_speed = check_number("nominal_speed", nominal_speed, 0.0, 1.0, "m/s")
        self.pilot_height = check_number("pilot_height", pilot_height, *PILOT_HEIGHT_LIMITS, "m")
        self._command = (context.observation_structure or {}).get("speed_command")

    def _pilot_and_command(
        self, observations: np.ndarray, rows: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pilot heights (m) and commanded speeds (m/s) of the envs ``rows``."""
        heights = self.observed_heights(observations[rows])
        if heights is None:
            heights = np.full(rows.size, self.pilot_height)
        if self._command is None:
            speeds = np.full(rows.size, self.nominal_speed)
        else:
            speeds = observations[rows, self._command.index.start] * self._command.scale[0]
        return heights, speeds


def check_in_map(params: GaitParams, action_map: ActionMap) -> None:
    """Fail if gait parameters lie outside the env's action ranges (they would be clipped)."""
    for name, value in (
        ("step_length", params.step_length),
        ("clearance", params.clearance),
        ("step_time", params.step_time),
    ):
        low, high = getattr(action_map, name)
        if not low - 1e-12 <= value <= high + 1e-12:
            raise ValueError(
                f"{name} must be in the env's action range [{low}, {high}], got {value}"
            )


class ScalingRule(_PilotAndCommand):
    """Step length in proportion to leg length, cadence from the commanded speed.

    Walking's dynamic similarity (equal Froude numbers v^2 / (g l) for bodies of different
    leg length l) scales the step with the leg: Ls = ``step_fraction`` x (thigh + shank),
    the leg lengths of the observed pilot height (Winter's fractions; the env's fixed pilot
    when it does not observe one). The hip advances Ls / 2 per stride, so the step time that
    walks at the commanded speed v is ts = Ls / (2 v), kept inside the action range; a
    command of 0 brings the feet together (Ls = 0) and stands. Without a speed command in
    the observation it walks at ``nominal_speed``. The parameters are chosen at a stride's
    start and held through it.
    """

    name = "scaling"

    def __init__(
        self,
        context: GaitContext,
        step_fraction: float = 0.9,
        clearance: float = 0.1,
        nominal_speed: float = NOMINAL_SPEED,
        pilot_height: float = REFERENCE_HEIGHT,
    ) -> None:
        super().__init__(context, nominal_speed, pilot_height)
        self.step_fraction = check_number("step_fraction", step_fraction, 0.0, 1.2)
        check_in_map(GaitParams(0.0, clearance, self.action_map.step_time[1]), self.action_map)
        self.clearance = float(clearance)

    def _choose(self, observations: np.ndarray, rows: np.ndarray) -> np.ndarray:
        from exoped_env.core.body import PilotParams, leg_lengths

        heights, speeds = self._pilot_and_command(observations, rows)
        (ls_low, ls_high), (ts_low, ts_high) = (
            self.action_map.step_length,
            self.action_map.step_time,
        )
        scales = self.step_length_scales(observations[rows]).tolist()
        out = np.empty((rows.size, 3))
        for j, (height, speed) in enumerate(zip(heights.tolist(), speeds.tolist(), strict=True)):
            lengths = leg_lengths(PilotParams(height=height, mass=70.0))
            low, high = ls_low * scales[j], ls_high * scales[j]  # this pilot's range
            if speed <= 1e-3:  # stop: feet together, slowly
                out[j] = (max(low, 0.0), self.clearance, ts_high)
                continue
            step = min(max(self.step_fraction * (lengths.thigh + lengths.shank), low), high)
            out[j] = (step, self.clearance, min(max(0.5 * step / speed, ts_low), ts_high))
        return out


_DATA = Path(__file__).resolve().parent / "data"
#: the gait library: per band of height and speed, the gait of the highest return of the
#: level task's reward (``exoped_rl.fine_library``, ``docs/gait_library.md``)
LIBRARY_FILE = _DATA / "gait_library.json"
#: the 3 x 3 table of the gait walking closest to each band's speed within the drives'
#: rating (``exoped_rl.gait_library``): the ``speed_matched_library`` baseline, and the
#: levels of ``fastest_gait`` and ``thermal_pacing``
SPEED_MATCHED_FILE = _DATA / "speed_matched_library.json"
#: per height band, the constant gait of the farthest six-minute walk test
#: (``exoped_rl.walk_library``): the ``distance_gait`` baseline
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


class GaitLibrary(_PilotAndCommand):
    """Stored constant gaits, one per band of pilot height and commanded speed.

    The way exoskeletons with stored trajectories are run: at each stride's start the gait
    of the band of the observed pilot height (the env's fixed pilot, ``pilot_height``, when
    it does not observe one) and of the commanded speed (``nominal_speed`` without a
    command) is chosen from the library: by default the gaits of the highest return of the
    level task's reward, which ``exoped_rl.fine_library`` built by grid search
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
