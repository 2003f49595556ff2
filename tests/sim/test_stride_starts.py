"""One rule for where a stride starts (exoped_env.sim.strides.StrideStarts), and everything
that decides per stride agreeing on it: the stride interface, the per-stride holder
(``parameter_updates="stride"``), ``PerStride`` and the stride-held baselines."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import exoped_env  # noqa: F401
from exoped_env.sim.strides import SWING_COLUMN, StrideStarts, stride_starts
from exoped_rl.agents.stride_policy import PerStride
from policies import GaitContext, StrideHeld

KW = dict(pilot_height=1.75, max_episode_ticks=450)
GRID_STRIDES = 3  # the first strides take 0.7 s: 35 ticks, ending on a tick's end


class RandomStrides(StrideHeld):
    """A stride-held baseline of random gaits: 0.7 s steps first (an end on the tick grid),
    then step times drawn anew for every stride; records the ticks it chose at."""

    name = "random_strides"

    def __init__(self, context: GaitContext, seed: int) -> None:
        super().__init__(context)
        self.rng = np.random.default_rng(seed)
        self.chosen = 0
        self.calls = 0
        self.at: list[int] = []

    def _values(self, observations: np.ndarray, starts: np.ndarray) -> np.ndarray:
        self.calls += 1
        return super()._values(observations, starts)

    def _choose(self, observations: np.ndarray, rows: np.ndarray) -> np.ndarray:
        ls1, (hs0, hs1), ts0 = (
            self.action_map.step_length[1],
            self.action_map.clearance,
            self.action_map.step_time[0],
        )
        step_time = ts0 if self.chosen < GRID_STRIDES else self.rng.uniform(ts0, 2.0)
        self.chosen += 1
        self.at.append(self.calls - 1)
        ls, hs = self.rng.uniform(0.3 * ls1, 0.7 * ls1), self.rng.uniform(hs0, 0.5 * hs1)
        return np.array([[ls, hs, step_time]] * rows.size)


def _tick_run(**kwargs):
    """The tick interface driven by the baseline at every tick: per tick the observation,
    the action, the env's stride_start before it and the gait's stride index after it."""
    env = gym.make("Exoped-v2", **KW, **kwargs)
    policy = RandomStrides(GaitContext.from_env(env), seed=4)
    core = env.unwrapped.core
    obs, _ = env.reset(seed=9)
    rows = {"obs": [], "action": [], "flag": [], "stride": [], "reward": []}
    done, first = False, True
    while not done:
        rows["flag"].append(bool(core.stride_start[0]))
        action, _ = policy.predict(obs, episode_start=np.array([first]))
        rows["obs"].append(obs)
        rows["action"].append(action)
        obs, reward, terminated, truncated, _ = env.step(action)
        rows["stride"].append(int(core.gait.stride[0]))
        rows["reward"].append(reward)
        done, first = terminated or truncated, False
    env.close()
    return policy, {k: np.array(v) for k, v in rows.items()}


def test_every_decision_per_stride_starts_at_the_same_ticks():
    baseline, run = _tick_run()
    ticks = len(run["flag"])
    # the truth: the gait's counter changed in the tick before (or the episode starts)
    before = np.r_[0, run["stride"][:-1]]  # the stride index at each tick's start
    counter = np.r_[True, before[1:] != before[:-1]]
    starts = np.flatnonzero(counter)
    assert len(starts) >= 8 and run["stride"][-1] >= 7  # strides of changing step times
    assert np.all(np.diff(starts)[:GRID_STRIDES] == 35)  # 0.7 s: ends on a tick's end
    assert len(set(np.diff(starts).tolist())) > 3
    # the env's flag and the baseline's choices (StrideStarts on what it observes)
    np.testing.assert_array_equal(np.flatnonzero(run["flag"]), starts)
    assert baseline.at == starts.tolist()
    # StrideStarts on the observations alone, as any SB3-style policy can use it
    found = StrideStarts()
    seen = [found(o, np.array([k == 0]))[0] for k, o in enumerate(run["obs"])]
    np.testing.assert_array_equal(np.flatnonzero(seen), starts)

    # PerStride asks its policy at those ticks only, and the env runs the same ticks
    env = gym.make("Exoped-v2", **KW)
    inner = RandomStrides(GaitContext.from_env(env), seed=4)
    per_stride = PerStride(inner, env)
    obs, _ = env.reset(seed=9)
    for k in range(ticks):
        action, _ = per_stride.predict(obs, episode_start=np.array([k == 0]))
        np.testing.assert_array_equal(action, run["action"][k], err_msg=f"tick {k}")
        obs, *_ = env.step(action)
    assert inner.calls == len(starts)  # asked once per stride
    env.close()

    # the holder (parameter_updates="stride") takes an action at those ticks only: other
    # actions in between change nothing
    env = gym.make("Exoped-v2", parameter_updates="stride", **KW)
    core = env.unwrapped.core
    env.reset(seed=9)
    noise = np.random.default_rng(1).uniform(-1, 1, (ticks, 3)).astype(np.float32)
    for k in range(ticks):
        assert core.stride_start[0] == counter[k]
        action = run["action"][k] if counter[k] else noise[k]
        _, reward, *_ = env.step(action)
        assert reward == run["reward"][k], k
    env.close()

    # the stride interface: one step per stride, of the ticks between two starts
    env = gym.make("Exoped-v2", decision="stride", **KW)
    policy = RandomStrides(GaitContext.from_env(env), seed=4)
    obs, _ = env.reset(seed=9)
    ends = np.r_[starts[1:], ticks]
    for j, (start, end) in enumerate(zip(starts, ends, strict=True)):
        np.testing.assert_array_equal(obs, run["obs"][start])  # a stride's first observation
        action, _ = policy.predict(obs, episode_start=np.array([j == 0]))
        np.testing.assert_array_equal(action, run["action"][start])
        obs, reward, terminated, truncated, info = env.step(action)
        assert info["ticks"] == end - start, j
        assert obs[SWING_COLUMN] != run["obs"][start][SWING_COLUMN] or truncated
    assert truncated and policy.at == list(range(len(starts)))
    env.close()


def test_a_stride_ending_on_a_ticks_end_ends_its_stride_step_there():
    env = gym.make("Exoped-v2", decision="stride", pilot_height=1.75, reset_noise_scale=0.0)
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        swing = obs[SWING_COLUMN]
        obs, *_, info = env.step(np.array([0.0, 0.0, -1.0], np.float32))  # ts = 0.7 s
        assert info["ticks"] == 35  # 0.7 s of 20 ms ticks, none of the next stride
        assert obs[SWING_COLUMN] == -swing and obs[13] == 0.0  # the next stride's first
    env.close()


def test_stride_starts_follow_the_swing_leg_and_the_episode_starts():
    np.testing.assert_array_equal(
        stride_starts(np.array([1.0, -1.0, 1.0]), np.array([1.0, 1.0, -1.0])),
        [False, True, True],
    )
    found = StrideStarts()
    obs = np.zeros((2, SWING_COLUMN + 1))
    obs[:, SWING_COLUMN] = [1.0, -1.0]
    np.testing.assert_array_equal(found(obs), [True, True])  # the first call
    np.testing.assert_array_equal(found(obs), [False, False])
    np.testing.assert_array_equal(found(obs, np.array([False, True])), [False, True])
    obs[0, SWING_COLUMN] = -1.0
    np.testing.assert_array_equal(found(obs), [True, False])
    np.testing.assert_array_equal(found(obs[0]), [True])  # another N: all start
    found.reset()
    np.testing.assert_array_equal(found(obs), [True, True])


def test_a_tick_longer_than_the_shortest_step_is_refused():
    with pytest.raises(ValueError, match=r"control_dt must be at most the shortest step time"):
        gym.make("Exoped-v2", control_dt=0.5, step_time_range=(0.4, 2.0))
