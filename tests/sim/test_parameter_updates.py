"""parameter_updates: each tick's action in force ("tick") or one action per stride ("stride")."""

import gymnasium as gym
import numpy as np
import pytest

import exoped_env  # noqa: F401
from policies import make_baseline

TICKS = 250


def _run(env, actions):
    obs, info = env.reset(seed=11)
    rows = []
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        rows.append((info["stride"], info["step_length"], info["clearance"], info["step_time"]))
        assert not (terminated or truncated)
    return np.array(rows, dtype=np.float64), obs


def test_stride_updates_change_the_parameters_only_when_a_stride_starts():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (TICKS, 3)).astype(np.float32)
    env = gym.make("Exoped-v2", parameter_updates="stride", pilot_height=1.75)
    rows, _ = _run(env, actions)
    # info["stride"] is the stride at the tick's end; the action is taken on the tick after
    # the stride index changed (or on the first tick)
    stride = rows[:, 0]
    first_tick = np.r_[True, False, stride[1:-1] != stride[:-2]]
    changed = np.r_[True, (rows[1:, 1:] != rows[:-1, 1:]).any(axis=1)]
    assert stride[-1] >= 3  # the random gait made strides
    assert not (changed & ~first_tick).any()
    assert changed[first_tick].sum() >= 3
    env.close()
    tick_env = gym.make("Exoped-v2", parameter_updates="tick", pilot_height=1.75)
    tick_rows, _ = _run(tick_env, actions)
    assert (tick_rows[1:, 1:] != tick_rows[:-1, 1:]).any(axis=1).mean() > 0.9
    tick_env.close()


def test_the_gait_library_walks_the_same_in_both_modes():
    """The library switches at stride starts: holding actions per stride changes nothing."""
    out = {}
    for mode in ("tick", "stride"):
        env = gym.make("Exoped-v2", parameter_updates=mode)
        policy = make_baseline("gait_library", env.unwrapped)
        obs, _ = env.reset(seed=5)
        trace = []
        for _ in range(TICKS):
            obs, reward, *_ = env.step(policy.predict(obs, deterministic=True)[0])
            trace.append(np.r_[obs, reward])
        out[mode] = np.array(trace)
        env.close()
    np.testing.assert_array_equal(out["tick"], out["stride"])


def test_a_batch_with_stride_updates_equals_single_envs():
    rng = np.random.default_rng(1)
    n = 3
    actions = rng.uniform(-1, 1, (120, n, 3)).astype(np.float32)
    venv = gym.make_vec(
        "Exoped-v2", num_envs=n, vectorization_mode="vector_entry_point", parameter_updates="stride"
    )
    obs, _ = venv.reset(seed=[20, 21, 22])
    for a in actions:
        obs, *_ = venv.step(a)
    venv.close()
    for i in range(n):
        env = gym.make("Exoped-v2", parameter_updates="stride")
        single, _ = env.reset(seed=20 + i)
        for a in actions[:, i]:
            single, *_ = env.step(a)
        env.close()
        np.testing.assert_array_equal(obs[i], single)


def test_bad_parameter_updates_names_the_choices():
    with pytest.raises(ValueError, match=r"parameter_updates must be one of \('tick', 'stride'\)"):
        gym.make("Exoped-v2", parameter_updates="never")
