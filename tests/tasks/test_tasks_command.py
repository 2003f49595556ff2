"""The speed command task on its own: settings, the walking-speed filter, the reward swap, draws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exoped_env.envs.exoped import ExopedEnv
from exoped_env.envs.face import make_core
from exoped_env.sim.task import TickOutcome, combine_terms
from exoped_env.tasks.command import SpeedCommand, SpeedTracking


def _tick(n: int = 3, **kwargs):
    return make_core(ExopedEnv, kwargs, n_envs=n, nthread=1)


def _outcome(speed: np.ndarray, dt: float) -> TickOutcome:
    n = len(speed)
    return TickOutcome(
        ok=np.ones(n, dtype=bool),
        sensors=np.zeros((n, 1, 1)),
        stride=np.zeros(n, dtype=np.int64),
        x_before=np.zeros(n),
        x_after=speed * dt,
        pelvis_speed=speed,
        jerk=np.zeros((n, 1, 6)),
        winding_rise=np.zeros((n, 4)),
        standing_height=np.ones(n),
        audit={},
    )


@pytest.mark.parametrize(
    ("name", "value", "allowed"),
    [
        ("stop_probability", 1.5, "[0, 1]"),
        ("speed_filter_time", 0.0, "[0.02, 10]"),
        ("tracking_width", -1.0, "[0.001, 10]"),
        ("speed_command_period", (6.0, 3.0), "speed_command_period"),
    ],
)
def test_bad_settings_name_the_argument_and_its_range(name, value, allowed):
    with pytest.raises(ValueError, match=name) as error:
        SpeedCommand(**{name: value})
    assert allowed in str(error.value)


def test_the_filter_follows_its_closed_form():
    core = _tick(2)
    task: SpeedTracking = core.tasks["command"]
    task.reset(np.arange(2), core.rngs)
    dt, tau = core.dt, task.settings.speed_filter_time
    speed = np.array([0.3, 0.1])
    for _ in range(50):
        task.advance(_outcome(speed, dt))
    # a first-order low-pass of a step: v (1 - exp(-t / tau)) at t = 50 dt, exact per tick
    expected = speed * (1.0 - math.exp(-50 * dt / tau))
    np.testing.assert_allclose(task.walking_speed, expected, rtol=1e-12)
    assert task.episode_time == pytest.approx([50 * dt] * 2)


def test_tracking_replaces_progress_first_and_pays_the_bell_curve():
    core = _tick(2)
    task: SpeedTracking = core.tasks["command"]
    task.speed_command[:] = [0.2, 0.2]
    task.walking_speed[:] = [0.2, 0.3]
    own = task.reward_terms(_outcome(np.zeros(2), core.dt), np.zeros(2, dtype=bool))
    assert list(own) == ["tracking"] and task.replaces() == {"tracking": "progress"}
    w, width = task.settings.tracking_weight, task.settings.tracking_width
    np.testing.assert_allclose(own["tracking"], [w, w * math.exp(-((0.1 / width) ** 2))])
    # the tick puts it in the place of progress; the terms before are kept as they were
    terms = {"progress": np.ones(2), "fall": np.zeros(2)}
    out = combine_terms(terms, own, task.replaces())
    assert list(out) == ["tracking", "fall"] and "progress" in terms
    assert out["tracking"] is own["tracking"]


def test_a_term_that_replaces_one_no_earlier_task_pays_is_an_error():
    with pytest.raises(ValueError, match="'tracking' replaces 'progress', which no earlier task"):
        combine_terms({"fall": np.zeros(1)}, {"tracking": np.ones(1)}, {"tracking": "progress"})
    # terms that replace nothing are added at the end
    out = combine_terms({"fall": np.zeros(1)}, {"trip": np.ones(1)}, {})
    assert list(out) == ["fall", "trip"]


def test_without_a_command_the_terms_and_observation_are_unchanged():
    core = _tick(1, speed_command_range=None)
    task: SpeedTracking = core.tasks["command"]
    assert task.reward_terms(_outcome(np.zeros(1), core.dt), np.zeros(1, bool)) == {}
    assert task.replaces() == {}
    assert task.observation(25) == {} and "speed_command" not in core.observation_structure
    task.reset(np.arange(1), core.rngs)
    assert task.speed_command[0] == 0.0  # info reports 0: no command


def test_commands_are_drawn_when_due_only_among_the_stepped_envs():
    core = _tick(3, stop_probability=0.0)
    task: SpeedTracking = core.tasks["command"]
    core.reset(np.arange(3), [1, 2, 3])
    low, high = task.settings.speed_command_range
    assert np.all((task.speed_command >= low) & (task.speed_command <= high))
    first, due = task.speed_command.copy(), task.next_command.copy()
    task.episode_time[:] = due + 1e-3  # all three are due
    task.end_tick(np.array([True, False, True]), core.rngs)
    assert task.speed_command[1] == first[1] and task.next_command[1] == due[1]
    assert task.speed_command[0] != first[0] and task.speed_command[2] != first[2]
    lo, hi = task.settings.speed_command_period
    assert np.all(task.next_command[[0, 2]] - task.episode_time[[0, 2]] >= lo)
    assert np.all(task.next_command[[0, 2]] - task.episode_time[[0, 2]] <= hi)


def test_the_draws_repeat_under_a_seed():
    a, b = _tick(1), _tick(1)
    for core in (a, b):
        core.reset(np.arange(1), [7])
        task = core.tasks["command"]
        task.episode_time[:] = task.next_command + 1.0
        task.end_tick(None, core.rngs)
    first, second = (core.tasks["command"].speed_command for core in (a, b))
    np.testing.assert_array_equal(first, second)
