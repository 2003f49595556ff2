"""The baselines' common parts: what a baseline knows of its env, and its base classes.

Every baseline chooses the three gait parameters (Ls, Hs, ts) in SI units and turns them into
an action with the env's ``ActionMap``, clipped into the action space (float32, like the
actions of an SB3 model). ``predict`` takes one observation ``(n_obs,)`` or a batch
``(n_envs, n_obs)`` from a vector env and returns an action of the same batch shape.

Baselines keep per-environment state (time since the episode start, the stride being
walked). An entry is reset where ``episode_start`` is True (SB3's evaluation loops pass it;
under a ``VecEnv`` the observation after a ``done`` is already the next episode's first), and
all entries are reset on the first call or when the number of environments changes. Time is
counted in calls: one call per control tick of ``dt`` seconds, never the wall clock. A
stride-held baseline (``StrideHeld``) finds the strides' starts with the env's own rule,
``exoped_env.sim.strides.StrideStarts``.

Observation indices used here are those documented in ``exoped_env.envs.exoped.ExopedEnv`` and
``ExopedObstaclesEnv`` (scales included), read from ``BASE_OBSERVATION`` and the obstacle
task's layout.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from exoped_env.core.actions import ActionMap, step_length_scale
from exoped_env.core.body import REFERENCE_HEIGHT
from exoped_env.core.checks import check_number, check_positive
from exoped_env.core.drive_data import AMBIENT_TEMPERATURE
from exoped_env.core.gait_params import GaitParams
from exoped_env.sim.observations import BASE_OBSERVATION, N_BASE_OBS
from exoped_env.sim.patients import PILOT_HEIGHT_LIMITS
from exoped_env.sim.strides import StrideStarts
from exoped_env.tasks.obstacles import SENSOR_RANGE, obstacle_observation

__all__ = [
    "NOMINAL_SPEED",
    "PILOT_HEIGHT_LIMITS",
    "REFERENCE_HEIGHT",
    "SENSOR_RANGE",
    "BaselinePolicy",
    "GaitContext",
    "PilotAndCommand",
    "StrideHeld",
    "check_in_map",
]

_OBS = BASE_OBSERVATION
OBS_SWING = _OBS["swing_leg"].index.start  # +1 right leg swings, -1 left
OBS_RIGHT_ANKLE_X = _OBS["ankles"].index.start  # right ankle x relative to the hip
OBS_LEFT_ANKLE_X = OBS_RIGHT_ANKLE_X + 2  # left ankle x relative to the hip
ANKLE_SCALE = _OBS["ankles"].scale[0]  # m
OBS_OBSTACLES = N_BASE_OBS  # N_BASE_OBS + 2i: hip to near face, + 2i + 1: its height
_OBSTACLE = obstacle_observation(1)
OBSTACLE_DISTANCE_SCALE = _OBSTACLE["obstacle_0_distance"].scale[0]  # m
OBSTACLE_HEIGHT_SCALE = _OBSTACLE["obstacle_0_height"].scale[0]  # m

#: Without a speed command or a pilot height in the observation, the baselines walk at
#: ``NOMINAL_SPEED`` for a pilot of ``REFERENCE_HEIGHT`` (the model's reference pilot).
NOMINAL_SPEED = 0.25  # m/s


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


class StrideHeld(BaselinePolicy):
    """Parameters chosen per env at each stride's start (``_choose``) and held through it.

    A stride starts at an episode's first observation and where the observed swing leg
    changes (``StrideStarts``, the rule the env's stride interface and
    ``parameter_updates="stride"`` follow)."""

    def _resize(self, n: int) -> None:
        self._params = np.zeros((n, 3))
        self._stride_starts = StrideStarts(self.context.observation_structure)

    def _values(self, observations: np.ndarray, starts: np.ndarray) -> np.ndarray:
        rows = np.flatnonzero(self._stride_starts(observations, starts))
        if rows.size:
            self._params[rows] = self._choose(observations, rows)
        return self._params.copy()

    def _choose(self, observations: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Gait parameters ``(len(rows), 3)`` for the envs ``rows`` that start a stride."""
        raise NotImplementedError


class PilotAndCommand(StrideHeld):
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
