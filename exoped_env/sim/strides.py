"""One decision per stride: where strides start, and an env step that runs one stride.

A stride (one leg's swing) starts at an episode's first observation and at every
observation whose swing leg (``swing_leg``: +1 right, -1 left) differs from the one before:
``StrideStarts`` decides it from what a policy sees (observations and episode starts, as
SB3's ``predict`` gets them), and the tick decides it with the same function
(``ExopedBatch.stride_start``) to hold a stride's parameters (``parameter_updates="stride"``)
and to end the stride steps below. The legs alternate at every stride's end, and a tick
ends at most one stride (``control_dt`` is at most the shortest step time), so the swing
leg of consecutive observations differs exactly when a stride has ended between them.

With ``decision="stride"`` an env step takes one action, holds it for the ticks of the
stride that starts now (one leg's swing), and returns when the next stride has begun: its
observation is the next stride's first, its reward the sum of the ticks' rewards. A fall or
a physics error ends the step at once (terminated); the episode's tick limit ends it in
mid-stride (truncated). Holding an action for a stride in the tick interface gives the same
ticks bit for bit: the tick interface takes each action at once, so an action held from a
stride's first tick to its last is that stride's gait either way.

In a batch every env runs until its own stride ends: ``ExopedBatch.step(..., active=...)``
steps only those still inside theirs (MuJoCo steps only those), the others wait.

What the ticks of a step reported is aggregated per ``info`` key (``AGGREGATES``): sums of
what adds up (reward terms, the arms' work, slip), means of per-tick averages (power,
squared torques, velocity), the RMS of the tracking error, maxima of temperatures and peaks,
the minimum of the torque limit, "any" of flags, and the last value of states (position,
stride, trips, gait parameters). ``info["ticks"]`` is the number of ticks the step ran.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from exoped_env.sim.observations import BASE_OBSERVATION, ObsField

#: how an env decides: each control tick, or once per stride
DECISIONS = ("tick", "stride")
#: ticks a stride may take at most (4 s steps and a cut's remainder are far below): a guard
#: against a stride that never ends, not a limit any gait reaches
MAX_STRIDE_TICKS = 2000

#: the observation column of the swing leg (+1 right, -1 left) in every Exoped env
SWING_COLUMN = BASE_OBSERVATION["swing_leg"].index.start


def stride_starts(swing: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """(N,) bool: the envs whose observation of swing leg ``swing`` (N,) is the first of a
    stride, given the swing leg of the observation before it in the same episode,
    ``previous`` (N,): the legs differ (by sign: observations are scaled and clipped)."""
    return np.sign(swing) != np.sign(previous)


class StrideStarts:
    """The stride starts of N envs, found in their observations: for a policy, which sees
    only those (``predict(observation, state, episode_start, ...)``).

    Each call takes the envs' observations ``(N, n_obs)`` (or one, ``(n_obs,)``) and their
    episode starts (True: the observation is an episode's first) and returns (N,) bool:
    which observations start a stride (``stride_starts`` against the previous call's;
    every env on the first call, or when N changes). ``structure`` is the env's
    ``observation_structure`` (None: the swing leg at ``SWING_COLUMN``, as in every Exoped
    env). The tick's ``stride_start`` is the same decision on the same observations.
    """

    def __init__(self, structure: dict[str, ObsField] | None = None) -> None:
        field = (structure or BASE_OBSERVATION)["swing_leg"]
        self.column = field.index.start
        self._swing: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the previous observations: the next call starts a stride everywhere."""
        self._swing = None

    def __call__(
        self, observation: np.ndarray, episode_start: np.ndarray | None = None
    ) -> np.ndarray:
        obs = np.asarray(observation)
        swing = obs.reshape(-1, obs.shape[-1])[:, self.column].copy()
        if self._swing is None or self._swing.shape != swing.shape:
            starts = np.ones(swing.shape, dtype=bool)
        else:
            starts = stride_starts(swing, self._swing)
        if episode_start is not None:
            starts |= np.asarray(episode_start, dtype=bool).reshape(-1)
        self._swing = swing
        return starts


#: info key -> how the ticks of one stride step combine; keys not named keep the last value
AGGREGATES: dict[str, str] = {
    "arm_work": "sum",
    "slip": "sum",
    "new_trips": "sum",
    "electrical_power": "mean",
    "joint_torque_sq": "mean",
    "torque_at_limit": "mean",
    "jerk_sq": "mean",
    "x_velocity": "mean",
    "slip_speed": "mean",
    "tracking_error": "rms",
    "winding_temperature": "max",
    "housing_temperature": "max",
    "max_joint_speed": "max",
    "ik_excess": "max",
    "torque_limit": "min",
    "fallen": "any",
    "action_clipped": "any",
    "reference_clipped": "any",
    "ik_clamped": "any",
    "step_time_clamped": "any",
    "landing_committed": "any",
    "clearance_unreachable": "any",
}


def aggregate_of(key: str) -> str:
    """How ``info[key]`` combines over a stride's ticks (reward terms are summed)."""
    return "sum" if key.startswith("reward_") else AGGREGATES.get(key, "last")


class StrideStep(NamedTuple):
    """One stride step of N envs: rows of envs that did not take part are meaningless."""

    observation: np.ndarray  # (N, n_obs): each env's first observation of its next stride
    reward: np.ndarray  # (N,) the sum over the stride's ticks
    terminated: np.ndarray  # (N,) bool: a fall or a physics error ended the stride
    truncated: np.ndarray  # (N,) bool: the episode's tick limit ended it
    info: dict[str, np.ndarray]  # aggregated per AGGREGATES, with "ticks" (N,)


class _Aggregator:
    """The ``info`` of N envs combined over the ticks of a stride step (see AGGREGATES).

    Each tick adds the rows that ran (a mask) with ufuncs' ``where=``: no fancy indexing."""

    def __init__(self, n: int) -> None:
        self.ticks = np.zeros(n, dtype=np.int64)
        self.values: dict[str, tuple[str, np.ndarray]] = {}

    def add(self, rows: np.ndarray, info: dict[str, np.ndarray]) -> None:
        self.ticks += rows
        for key, value in info.items():
            if key not in self.values:
                self.values[key] = _start(key, np.asarray(value))
            rule, acc = self.values[key]
            where = rows.reshape((-1,) + (1,) * (acc.ndim - 1))
            if rule == "message":  # a physics error's message, kept once there is one
                new = rows & (value != "")
                acc[new] = value[new]
            elif rule in ("sum", "mean"):
                np.add(acc, value, out=acc, where=where)
            elif rule == "rms":
                np.add(acc, np.square(value), out=acc, where=where)
            elif rule == "max":
                np.maximum(acc, value, out=acc, where=where)
            elif rule == "min":
                np.minimum(acc, value, out=acc, where=where)
            elif rule == "any":
                np.logical_or(acc, value, out=acc, where=where)
            else:
                np.copyto(acc, value, where=where)

    def result(self) -> dict[str, np.ndarray]:
        ticks = np.maximum(self.ticks, 1)
        out: dict[str, np.ndarray] = {}
        for key, (rule, acc) in self.values.items():
            per = ticks.reshape((-1,) + (1,) * (acc.ndim - 1))
            if rule == "mean":
                out[key] = acc / per
            elif rule == "rms":
                out[key] = np.sqrt(acc / per)
            else:
                out[key] = acc
        out["ticks"] = self.ticks.copy()
        return out


def _start(key: str, value: np.ndarray) -> tuple[str, np.ndarray]:
    """The rule of ``key`` and its accumulator, shaped as ``value``."""
    if value.dtype == object or value.dtype.kind in "US":
        return "message", np.full(value.shape, "", dtype=object)
    rule = aggregate_of(key)
    if rule == "any":
        return rule, np.zeros(value.shape, dtype=bool)
    if rule in ("sum", "mean", "rms"):
        return rule, np.zeros(value.shape, dtype=np.float64)
    if rule in ("max", "min"):
        return rule, np.full(value.shape, -np.inf if rule == "max" else np.inf)
    return rule, np.zeros_like(value)


def run_strides(
    core: Any, actions: np.ndarray, live: np.ndarray, max_ticks: int | None
) -> StrideStep:
    """Every env of ``live`` (N,) bool runs the stride that starts now with its row of
    ``actions`` (N, 3) held, until an observation starts its next stride
    (``core.stride_start``), it falls or fails, or its episode reaches ``max_ticks`` ticks
    (None: no limit). ``core`` is an ``ExopedBatch``."""
    n = core.n_envs
    running = np.asarray(live, dtype=bool).copy()
    obs = core.last_obs.copy()
    reward = np.zeros(n)
    terminated = np.zeros(n, dtype=bool)
    truncated = np.zeros(n, dtype=bool)
    acc = _Aggregator(n)
    ticks = 0
    while running.any():
        if ticks >= MAX_STRIDE_TICKS:
            rows = np.flatnonzero(running).tolist()
            raise RuntimeError(f"the strides of envs {rows} did not end in {ticks} ticks")
        result = core.step(actions, active=None if running.all() else running)
        ticks += 1
        acc.add(running, result.info)
        reward[running] += result.reward[running]
        ended = core.stride_start
        term = running & result.terminated
        trunc = running & (core.episode_ticks >= max_ticks) if max_ticks else np.zeros(n, bool)
        done = running & (ended | term | trunc)
        obs[done] = result.observation[done]
        terminated |= term
        truncated |= trunc
        running &= ~done
    return StrideStep(obs, reward, terminated, truncated, acc.result())
