"""Tests of exoped_rl.agents.residual: a learned correction on top of a baseline's actions."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import exoped_env  # noqa: F401  (registers the ids)
from exoped_rl.agents.loading import load_model
from exoped_rl.agents.residual import ResidualAction, ResidualPolicy, check_scale, compose
from exoped_rl.config import config_from_dict, load_config
from exoped_rl.config.validation import ConfigError
from exoped_rl.evaluate.episodes import run_episode
from exoped_rl.evaluate.evaluation import evaluate
from policies import make_baseline

ROOT = Path(__file__).resolve().parents[2]
TICKS = 120


def test_compose_adds_the_scaled_residual_and_clips():
    base = np.array([0.5, -0.9, 0.0])
    out = compose(base, np.array([1.0, -1.0, 0.5]), 0.3)
    np.testing.assert_allclose(out, [0.8, -1.0, 0.15], rtol=1e-6)
    assert out.dtype == np.float32
    assert np.isnan(compose(base, np.array([np.nan, 0.0, 0.0]), 0.3)[0])  # left to the env


@pytest.mark.parametrize("scale", [0.0, -0.1, 2.5, float("nan"), True, "0.3"])
def test_bad_scales_are_refused(scale):
    with pytest.raises(ValueError, match="residual scale"):
        check_scale(scale)


def test_a_zero_residual_walks_exactly_like_the_baseline():
    """Through the wrapper with zero corrections, the env sees the baseline's actions."""
    plain = gym.make("ExopedObstacles-v2")
    base = make_baseline("obstacle_aware", plain)
    wrapped = ResidualAction(gym.make("ExopedObstacles-v2"), "obstacle_aware", 0.3)
    obs, _ = plain.reset(seed=4)
    wrapped_obs, _ = wrapped.reset(seed=4)
    start = True
    for _ in range(TICKS):
        action, _ = base.predict(obs, episode_start=np.array([start]))
        start = False
        obs, reward, terminated, truncated, _ = plain.step(action)
        wrapped_obs, wrapped_reward, *_, info = wrapped.step(np.zeros(3, dtype=np.float32))
        np.testing.assert_array_equal(info["base_action"], action)
        np.testing.assert_array_equal(wrapped_obs, obs)
        assert wrapped_reward == reward
        if terminated or truncated:
            break


def test_a_residual_moves_the_gait_parameters_by_scale_in_action_units():
    env = ResidualAction(gym.make("Exoped-v2"), "constant", 0.25)
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    base, _ = env.base.predict(obs)  # the baseline reads this episode's pilot from obs
    _, _, _, _, info = env.step(np.array([1.0, -1.0, 0.0], dtype=np.float32))
    np.testing.assert_array_equal(info["base_action"], base)
    got = u.action_map.to_action(  # this pilot's metres back to action units
        np.array([info["step_length"], info["clearance"], info["step_time"]]),
        u.step_length_scale,
    )
    np.testing.assert_allclose(got, np.clip(base + [0.25, -0.25, 0.0], -1, 1), atol=1e-6)


def test_step_before_reset_and_non_finite_residuals_fail():
    env = ResidualAction(gym.make("Exoped-v2"), "constant", 0.3)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(3))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0, 0.0]))


@pytest.mark.parametrize(
    "residual, message",
    [
        ({"base": "nonsense"}, "env.residual.base: unknown baseline 'nonsense'"),
        ({"base": "constant", "scale": 3.0}, r"env.residual.scale must be in \(0, 2\]"),
        ({"base": "constant", "sclae": 0.2}, "env.residual.sclae: unknown key"),
    ],
)
def test_bad_residual_configs_name_the_key(residual, message):
    with pytest.raises(ConfigError, match=message):
        config_from_dict({"algo": "ppo", "total_timesteps": 64, "env": {"residual": residual}})


def test_the_default_base_is_the_gait_library():
    config = config_from_dict(
        {"algo": "ppo", "total_timesteps": 64, "env": {"residual": {"scale": 0.2}}}
    )
    assert config.env.residual.base == "gait_library"
    assert config.env.residual.scale == 0.2


@pytest.mark.parametrize("decision", ["tick", "stride"])
def test_a_zero_residual_on_the_library_is_the_library_bit_for_bit(decision):
    """In either interface the zero residual drives the env exactly as its base does."""
    kw = dict(decision=decision, max_episode_ticks=400)
    plain = gym.make("Exoped-v2", **kw)
    base = make_baseline("gait_library", plain)
    wrapped = ResidualAction(gym.make("Exoped-v2", **kw), "gait_library", 0.3)
    obs, _ = plain.reset(seed=9)
    wrapped_obs, _ = wrapped.reset(seed=9)
    start, steps = True, 0
    while True:
        action, _ = base.predict(obs, episode_start=np.array([start]))
        start = False
        obs, reward, terminated, truncated, info = plain.step(action)
        wrapped_obs, wrapped_reward, w_term, w_trunc, w_info = wrapped.step(
            np.zeros(3, dtype=np.float32)
        )
        np.testing.assert_array_equal(w_info["base_action"], action)
        np.testing.assert_array_equal(wrapped_obs, obs)
        assert (wrapped_reward, w_term, w_trunc) == (reward, terminated, truncated)
        steps += 1
        if terminated or truncated:
            break
    assert steps >= (3 if decision == "stride" else 400)


def test_a_baseline_that_does_not_fit_the_env_fails_at_load(tmp_path):
    """obstacle_aware needs obstacle observations: refused before any training."""
    with pytest.raises(ConfigError, match="env.residual: obstacle_aware needs an obstacle env"):
        load_config(ROOT / "configs" / "smoke.yaml", ["env.residual={base: obstacle_aware}"])


def test_a_residual_run_is_evaluated_through_its_baseline(tmp_path):
    """Train a few steps as a residual, evaluate the run folder: notes say so, and the
    evaluated policy is the baseline plus the model's correction."""
    from exoped_rl.train.training import train

    config = load_config(
        ROOT / "configs" / "smoke.yaml",
        [
            "total_timesteps=128",
            "train.checkpoint_freq=64",
            "train.eval_freq=64",
            "env.residual={base: 'constant:step_length=0.7', scale: 0.2}",
        ],
    )
    run = train(config, tmp_path / "runs", command=["test"]).run_dir
    result = evaluate(
        [str(run)], "Exoped-v2", 1, tmp_path / "eval", max_episode_steps=30, plots=False
    )
    entry = result.results["policies"][0]
    assert "residual on constant:step_length=0.7 (scale 0.2)" in entry["notes"]
    # the same episode by hand: the model's correction on top of the baseline
    env = gym.make("Exoped-v2", max_episode_steps=30)
    model = load_model(run / "best_model.zip", env.observation_space.shape)
    policy = ResidualPolicy(model, make_baseline("constant:step_length=0.7", env), 0.2)
    by_hand, _, _ = run_episode(env, policy, 0)
    assert by_hand.metrics["return"] == entry["episodes"][0]["metrics"]["return"]
    plain, _, _ = run_episode(env, model, 0)  # without the baseline it is another policy
    assert plain.metrics["return"] != by_hand.metrics["return"]
