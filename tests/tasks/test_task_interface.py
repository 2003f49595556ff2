"""A new task is a Task subclass and an env class naming it: the tick takes it unchanged."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from exoped_env.core.checks import check_number
from exoped_env.envs.arguments import tick_arguments
from exoped_env.envs.exoped import ExopedEnv
from exoped_env.envs.face import keyword_defaults, make_core
from exoped_env.sim.observations import fields
from exoped_env.sim.task import Task
from exoped_env.tasks.command import SpeedTracking
from exoped_env.tasks.walking import LevelWalking


@dataclass(frozen=True)
class UprightSettings:
    upright_weight: float = 0.5
    upright_ticks: int = 30

    def __post_init__(self) -> None:
        check_number("upright_weight", self.upright_weight, 0.0, 10.0)


class Upright(Task):
    """Pays for a level torso, observes the pitch in degrees, ends after ``upright_ticks``."""

    name = "upright"
    Settings = UprightSettings
    ROW_STATE = ("pitch",)

    def observation(self, start):
        return fields([("pitch_deg", 1, "deg", 90.0, "torso pitch")], start)

    def bind(self, context):
        super().bind(context)
        self.pitch = np.zeros(context.n_envs)
        self._column = context.observation_structure["pitch_deg"].index.start

    def advance(self, outcome):
        qpos = self.context.physics.qpos
        self.pitch = np.degrees(qpos[:, self.context.index.root_qpos[2]])

    def reward_terms(self, outcome, terminated):
        return {"upright": -self.settings.upright_weight * np.abs(self.pitch)}

    def info(self, outcome):
        return {"pitch_deg": self.pitch.copy()}

    def observe(self, obs, state):
        obs[:, self._column] = self.pitch

    @property
    def episode_ticks(self):
        return self.settings.upright_ticks


class UprightEnv(ExopedEnv):
    """Exoped-v2 plus Upright (a test task)."""

    tasks: ClassVar = (LevelWalking, Upright, SpeedTracking)

    def __init__(
        self,
        *,
        upright_weight: float = UprightSettings.upright_weight,
        upright_ticks: int = UprightSettings.upright_ticks,
        **kwargs,
    ):
        kwargs = {**keyword_defaults(ExopedEnv), **kwargs}
        kwargs.update(upright_weight=upright_weight, upright_ticks=upright_ticks)
        self._set_up(kwargs)


def test_a_new_task_adds_its_observation_reward_info_and_end():
    env = UprightEnv(upright_weight=2.0)
    s = env.observation_structure
    assert s["pitch_deg"].index == slice(25, 26)  # after level walking's, before the command
    assert s["speed_command"].index == slice(26, 27) and env.observation_space.shape == (30,)
    obs, _ = env.reset(seed=0)
    ticks = 0
    truncated = False
    while not truncated:
        obs, reward, terminated, truncated, info = env.step(np.zeros(3))
        ticks += 1
        assert not terminated
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert reward == pytest.approx(sum(terms.values()), abs=1e-12)
        assert info["reward_upright"] == pytest.approx(-2.0 * abs(info["pitch_deg"]))
        assert obs[25] == pytest.approx(info["pitch_deg"] / 90.0)
    assert ticks == 30 == env.max_episode_ticks  # the task's end, in the tick interface too


def test_a_new_tasks_settings_are_checked_and_its_state_saved_with_the_tick():
    with pytest.raises(ValueError, match="upright_weight"):
        UprightEnv(upright_weight=-1.0)
    core = make_core(UprightEnv, {}, n_envs=2, nthread=1)
    core.reset(np.arange(2), [0, 1])
    core.step(np.zeros((2, 3)))
    task = core.tasks["upright"]
    kept = task.pitch[0]
    core.step(np.full((2, 3), 0.5), active=np.array([False, True]))
    assert task.pitch[0] == kept  # the waiting env's row put back


class UprightByEntryEnv(ExopedEnv):
    """Exoped-v2 plus Upright named by its entry point: the one line a task takes."""

    tasks: ClassVar = (LevelWalking, f"{__name__}:Upright", SpeedTracking)


def test_a_task_named_by_its_entry_point_is_the_task_with_its_default_settings():
    env = UprightByEntryEnv()
    assert isinstance(env.core.tasks["upright"], Upright)
    assert env.core.tasks["upright"].settings == UprightSettings()
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(3))
    assert info["reward_upright"] == pytest.approx(-0.5 * abs(info["pitch_deg"]))
    with pytest.raises(ValueError, match="module:TaskClass"):
        tick_arguments({}, [f"{__name__}:UprightSettings"])
