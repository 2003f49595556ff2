"""Data behind the paper's figures: the planners of Section IV-A and the experiments of IV-B.

Each function runs the closed-loop planners (or the walking pattern generator) the way a
controller would, one fixed step ``dt`` at a time, and returns the time series as a small
named result. ``reproduce_paper.py`` plots them; the tests check them.
"""

from __future__ import annotations

from typing import NamedTuple

import gymnasium as gym
import numpy as np

import exoped_env  # noqa: F401  (registers the ids)
from exoped_env.core import peak, planner
from exoped_env.core.body import REFERENCE_HEIGHT
from exoped_env.core.experiments import SCHEDULES, params_at
from exoped_env.core.gait import GaitGenerator
from exoped_env.core.gait_sample import GaitSample
from exoped_env.envs.rollout import Step, TickLog, rollout

FIGURE_DT = 0.001  # s, step of the closed-loop planner runs


class PlannerRun(NamedTuple):
    """A closed-loop planner run: ``state[i]`` = (position, velocity, acceleration) at ``time[i]``.

    ``events`` lists ``(time, label)`` of the boundary-condition changes.
    """

    time: np.ndarray
    state: np.ndarray
    jerk: np.ndarray
    events: tuple[tuple[float, str], ...]


def _closed_loop(law, t_end: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step a planner from rest until ``t_end``: ``law(t, state) -> (next_state, jerk)``."""
    n = int(round(t_end / dt))
    time = dt * np.arange(n + 1)
    states = np.zeros((n + 1, 3))
    jerks = np.zeros(n + 1)
    for i in range(n):
        states[i + 1], jerks[i] = law(time[i], states[i])
    jerks[n] = jerks[n - 1]
    return time, states, jerks


def tx_run(changes: bool, dt: float = FIGURE_DT) -> PlannerRun:
    """Fig. 10 (``changes=False``) and Fig. 11 (``changes=True``) of the paper.

    Fig. 10: from [0, 0, 0] to [2, 1, 1] at t_f = 5. Fig. 11: the target becomes
    [1, -0.5, -1] at t = 2 and t_f is brought forward to 4 at t = 3.
    """
    first, second = np.array([2.0, 1.0, 1.0]), np.array([1.0, -0.5, -1.0])

    def law(t: float, state: np.ndarray) -> tuple[np.ndarray, float]:
        target = second if changes and t >= 2.0 - 1e-12 else first
        t_f = 4.0 if changes and t >= 3.0 - 1e-12 else 5.0
        remaining = max(t_f - t, 0.0)
        jerk = float(planner.tx_jerk(state, target, remaining)) if remaining > 0 else 0.0
        return planner.tx_step(state, target, remaining, dt), jerk

    time, states, jerks = _closed_loop(law, 4.0 if changes else 5.0, dt)
    events = ((2.0, "target -> [1, -0.5, -1]"), (3.0, "t_f 5 -> 4")) if changes else ()
    return PlannerRun(time, states, jerks, events)


#: Fig. 13's changes are not stated in the paper (only their times, 1, 2 and 3 s): ours.
FIG13_CHANGES: tuple[tuple[float, float, float, float], ...] = (
    # (time s, y_peak, y_final, t_f s)
    (0.0, 2.0, 1.0, 5.0),
    (1.0, 2.5, 1.0, 5.0),
    (2.0, 2.5, 0.5, 5.0),
    (3.0, 2.5, 0.5, 4.5),
)


def ty_run(changes: bool, method: str = "exact", dt: float = FIGURE_DT) -> PlannerRun:
    """Fig. 12 (``changes=False``: t_f = 5, y_p = 2, y_f = 1 from rest) and Fig. 13.

    Fig. 13 applies ``FIG13_CHANGES``. With ``method="paper"`` k follows eq. (20, k) over the
    whole run (t0 = 0, y0 = 0); with ``"exact"`` k is re-solved from the current state at
    each change before the peak so that the rest of the trajectory peaks at the (new) y_p,
    and kept after it (as ``GaitGenerator`` does).
    """
    table = FIG13_CHANGES if changes else FIG13_CHANGES[:1]
    solved: dict[int, float] = {}

    def law(t: float, state: np.ndarray) -> tuple[np.ndarray, float]:
        index = max(i for i, row in enumerate(table) if row[0] <= t + 1e-12)
        _, y_peak, y_final, t_f = table[index]
        remaining = max(t_f - t, 0.0)
        if index not in solved:
            if method == "paper":
                solved[index] = float(peak.peak_weight(t_f, 0.0, y_peak, y_final, "paper"))
            elif index == 0 or state[1] > 0.0:  # before the peak: re-solve from the state
                solved[index] = float(
                    peak.peak_weight_from_state(state, y_peak, y_final, remaining).k
                )
            else:  # past the peak: keep k, as the gait generator does
                solved[index] = solved[index - 1]
        k = solved[index]
        jerk = float(planner.ty_jerk(state, y_final, k, remaining)) if remaining > 0 else 0.0
        return planner.ty_step(state, y_final, k, remaining, dt), jerk

    time, states, jerks = _closed_loop(law, table[-1][3], dt)
    events = tuple((row[0], f"y_p={row[1]}, y_f={row[2]}, t_f={row[3]}") for row in table[1:])
    return PlannerRun(time, states, jerks, events)


class GaitRun(NamedTuple):
    """The walking pattern generator driven through an experiment's schedule.

    ``params[i]`` = (step_length, clearance, step_time) in force during step ``i``;
    ``sample`` holds the planned values at ``time`` (a leading sample at t = 0 included).
    """

    time: np.ndarray
    params: np.ndarray
    sample: GaitSample


def gait_run(experiment: str, gait: GaitGenerator, dt: float = FIGURE_DT) -> GaitRun:
    """Run experiment ``"experiment1"`` or ``"experiment2"`` through the generator ``gait``
    (its legs and peak mode), from its reset: feet together, standing."""
    schedule, duration = SCHEDULES[experiment]
    gait.reset()
    n = int(round(duration / dt))
    samples = []
    params = np.zeros((n, 3))
    for i in range(n):
        p = params_at(schedule, i * dt)
        params[i] = (p.step_length, p.clearance, p.step_time)
        samples.append(gait.step(dt, p))
    stacked = GaitSample(*(np.stack(field) for field in zip(*samples, strict=True)))
    return GaitRun(stacked.time, params, stacked)


class SimulatedRun(NamedTuple):
    """An experiment's schedule driven through ``Exoped-v2``, logged at every physics step.

    Joint arrays ``(n, 4)`` are right hip, right knee, left hip, left knee; ``planned`` is
    ``(n, 6)`` in the order of ``gait.COORDINATES``; ``pelvis`` ``(n, 2)`` world x, z.
    """

    time: np.ndarray
    params: np.ndarray
    reference: np.ndarray
    measured: np.ndarray
    torque: np.ndarray
    current: np.ndarray
    planned: np.ndarray
    pelvis: np.ndarray
    winding_temperature: np.ndarray
    torque_limit: np.ndarray
    continuous_torque: float
    fell: bool


#: SimulatedRun field -> the env's tick field it logs
_LOGGED = {
    "time": "time",
    "reference": "joint_reference",
    "measured": "joint_position",
    "torque": "torque",
    "current": "current",
    "planned": "planned_position",
    "pelvis": "pelvis",
    "winding_temperature": "winding_temperature",
}

#: The paper's setting: one pilot (the model's 1.75 m, 75 kg), no speed command, a still start
PAPER_TASK = {
    "pilot_height": REFERENCE_HEIGHT,
    "speed_command_range": None,
    "reset_noise_scale": 0.0,
}


def simulate_experiment(experiment: str, **env_kwargs) -> SimulatedRun:
    """Drive ``Exoped-v2`` through an experiment's schedule, one action per control tick.

    The env is ``PAPER_TASK`` updated by ``env_kwargs``; the run ends with the schedule or
    at a fall.
    """
    schedule, duration = SCHEDULES[experiment]
    env = gym.make("Exoped-v2", **{**PAPER_TASK, **env_kwargs})
    u = env.unwrapped
    params = [params_at(schedule, i * u.dt) for i in range(int(round(duration / u.dt)))]
    actions = iter(
        [np.clip(u.action_map.to_action(p, u.step_length_scale), -1.0, 1.0) for p in params]
    )
    log = TickLog(_LOGGED.values())
    tiled: list[np.ndarray] = []
    fell = False

    def on_step(step: Step) -> None:
        nonlocal fell
        tick = u.last_tick
        log.add(tick)
        p = params[step.tick]
        tiled.append(np.tile([p.step_length, p.clearance, p.step_time], (len(tick.time), 1)))
        fell = bool(step.terminated[0])

    rollout(env, lambda obs, starts: next(actions), 0, on_step, max_ticks=len(params))
    env.close()
    logged = log.arrays()
    return SimulatedRun(
        params=np.concatenate(tiled),
        **{field: logged[name] for field, name in _LOGGED.items()},
        torque_limit=u.index.torque_limit.copy(),
        continuous_torque=u.drive.continuous_torque,
        fell=fell,
    )
