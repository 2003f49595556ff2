"""Tests of exoped_rl.studies.job's job file: strict pydantic sections, as the training configs."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from exoped_rl.config import load_config
from exoped_rl.config.validation import ConfigError
from exoped_rl.studies.job import JobConfig, JobEvaluate, JobTrain, load_job

MAIN = Path(__file__).resolve().parents[2] / "configs" / "main.yaml"


def _job(tmp_path: Path, **sections: object) -> Path:
    path = tmp_path / "job.yaml"
    path.write_text(yaml.safe_dump({"train": {"config": "ppo_exoped.yaml"}, **sections}))
    return path


def test_main_yaml_loads_to_its_values():
    job = load_job(MAIN)
    assert job == JobConfig(
        train=JobTrain(
            config="study4/cmaes_context.yaml",
            overrides={
                "total_timesteps": 2048000,
                "train.time_limit": None,
                "train.checkpoint_freq": 256000,
                "train.eval_freq": 256000,
                "train.eval_episodes": 10,
            },
        ),
        evaluate=JobEvaluate(
            env=None,
            policies=(
                "gait_library",
                "speed_matched_library",
                "scaling",
                "constant",
                "experiment1",
                "experiment2",
            ),
            episodes=20,
            seed=2000000,
            which="best",
            video=True,
            video_every=2,
            max_episode_steps=None,
        ),
        out="results/main",
    )


def test_main_yaml_overrides_reach_the_training_config():
    job = load_job(MAIN)
    config = load_config(
        MAIN.parent / job.train.config, settings=job.train.overrides, check_env=False
    )
    assert (config.algo, config.total_timesteps, config.env.id) == ("cmaes", 2048000, "Exoped-v2")
    assert config.env.kwargs["decision"] == "stride"
    t = config.train
    assert (t.checkpoint_freq, t.eval_freq, t.eval_episodes, t.time_limit) == (
        256000,
        256000,
        10,
        None,
    )


def test_sections_default_and_are_frozen(tmp_path):
    job = load_job(_job(tmp_path, evaluate=None))
    assert job.evaluate == JobEvaluate() and job.out == "results/main"
    assert job.evaluate.policies == ("experiment1", "experiment2", "constant")
    with pytest.raises(ValueError, match="frozen"):
        job.evaluate.episodes = 3  # type: ignore[misc]


def test_unknown_evaluate_key_names_it_with_a_suggestion(tmp_path):
    path = _job(tmp_path, evaluate={"episode": 3})
    with pytest.raises(
        ConfigError,
        match=r"^evaluate\.episode: unknown key \(did you mean 'episodes'\?\); allowed: ",
    ):
        load_job(path)


@pytest.mark.parametrize(
    ("evaluate", "message"),
    [
        ({"episodes": 0}, r"^evaluate\.episodes must be >= 1, got 0$"),
        ({"seed": -1}, r"^evaluate\.seed must be in \[0, 2\.14748e\+09\], got -1$"),
        ({"max_episode_steps": 0}, r"^evaluate\.max_episode_steps must be >= 1, got 0$"),
        ({"episodes": "5"}, r"^evaluate\.episodes must be an integer, got '5'$"),
        ({"which": "last"}, r"^evaluate\.which must be one of 'best', 'final', got 'last'$"),
        ({"policies": []}, r"^evaluate\.policies must be a non-empty list, got \[\]$"),
        ({"video": 1}, r"^evaluate\.video must be true or false, got 1$"),
    ],
)
def test_bad_evaluate_value_names_the_key_and_the_range(tmp_path, evaluate, message):
    with pytest.raises(ConfigError, match=message):
        load_job(_job(tmp_path, evaluate=evaluate))


def test_train_config_is_required(tmp_path):
    path = tmp_path / "job.yaml"
    path.write_text("train: {overrides: {seed: 1}}\n")
    with pytest.raises(ConfigError, match=r"^train\.config is required$"):
        load_job(path)


def test_integral_float_is_an_integer(tmp_path):
    job = load_job(_job(tmp_path, evaluate={"episodes": 1e1}))
    assert job.evaluate.episodes == 10 and isinstance(job.evaluate.episodes, int)
