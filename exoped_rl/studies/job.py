"""The main job: train a config on a short budget, then evaluate it against baselines.

A job file (``configs/main.yaml``)::

    train:
      config: ppo_exoped.yaml          # training config, relative to the job file
      overrides: {total_timesteps: 200000}   # dotted keys of that config
    evaluate:
      env: null                        # null: the training env
      policies: [experiment1, experiment2, constant]   # compared with the trained run
      episodes: 5
      seed: 0
      which: best
      video: true
    out: results/main                  # runs/ and report/ go here

``run_job`` trains into ``<out>/runs/<run>/`` and writes the evaluation (table, JSON, CSV,
plots, videos, ``report.md``) into ``<out>/report/``; the report ends with the interquartile
means of the returns with 95 % bootstrap intervals and the probability that the trained
run does better than each baseline (``rliable``, episodes as tasks, one run), and the run's
learning curve (``curve.png``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, Literal, NamedTuple

from pydantic import Field

from exoped_rl.config import load_config
from exoped_rl.config.sources import load_yaml
from exoped_rl.config.validation import Bool, Int, Section, Str, interval, validated
from exoped_rl.evaluate.statistics import episodes_of_evaluation, results_table, statistics
from exoped_rl.studies.heldout import plot_curves

_AT_LEAST_ONE = Annotated[Int, interval(1)]


class JobTrain(Section):
    """Which training config, with which changes."""

    config: Str  # relative to the job file
    overrides: dict[Str, Any] = Field(default_factory=dict)  # dotted keys of that config


class JobEvaluate(Section):
    """How to evaluate the trained run, and against what."""

    env: Str | None = None  # None: the training env
    policies: Annotated[tuple[Str, ...], Field(min_length=1)] = (
        "experiment1",
        "experiment2",
        "constant",
    )
    episodes: _AT_LEAST_ONE = 5
    seed: Annotated[Int, interval(0, 2**31 - 1)] = 0
    which: Literal["best", "final"] = "best"
    video: Bool = False
    video_every: _AT_LEAST_ONE = 2  # frames: every n-th control step
    max_episode_steps: _AT_LEAST_ONE | None = None  # None: the env's own limit


class JobConfig(Section):
    """A main job: training, then evaluation."""

    train: JobTrain
    evaluate: JobEvaluate = Field(default_factory=JobEvaluate)
    out: Str = "results/main"


class JobResult(NamedTuple):
    run_dir: Path
    report_dir: Path
    table: str


def load_job(path: Path | str) -> JobConfig:
    """Read and validate a job file (strict, like training configs)."""
    return validated(JobConfig, load_yaml(path))


def run_job(
    path: Path | str,
    *,
    out: Path | str | None = None,
    overrides: Sequence[str] = (),
    command: Sequence[str] | None = None,
) -> JobResult:
    """Train, then evaluate; ``overrides`` (``KEY=VALUE``) change the training config.

    The training config is fully validated before anything runs.
    """
    from exoped_rl.evaluate.evaluation import evaluate  # torch, SB3
    from exoped_rl.train.training import train

    path = Path(path)
    job = load_job(path)
    config = load_config(path.parent / job.train.config, overrides, settings=job.train.overrides)
    folder = Path(job.out if out is None else out)
    result = train(config, folder / "runs", command=command)
    ev = job.evaluate
    evaluation = evaluate(
        [str(result.run_dir), *ev.policies],
        ev.env or config.env.id,
        ev.episodes,
        folder / "report",
        seed=ev.seed,
        which=ev.which,
        max_episode_steps=ev.max_episode_steps,
        video=ev.video,
        video_every=ev.video_every,
    )
    report = folder / "report"
    _append_statistics(report, evaluation.results, result.run_dir, config.env.id)
    return JobResult(result.run_dir, report, evaluation.table)


def _append_statistics(report: Path, results: dict[str, Any], run_dir: Path, env_id: str) -> None:
    """The rliable table and the learning curve, at the end of ``report.md``."""
    episodes = episodes_of_evaluation(results)
    learner = results["policies"][0]["label"]
    stats = statistics(episodes, learner=learner, reps=500)  # 500 resamples: a quick report
    curve = plot_curves(env_id, [run_dir], report / "curve.png")
    text = (
        "\n## Interquartile means (rliable)\n\n"
        f"{results_table(env_id, stats, learner=learner)}\n\n"
        "One training run: the intervals resample the episodes, not training seeds; the "
        "learning study (docs/study4.md) has five seeds per task.\n\n"
        f"![learning curve]({curve.name})\n"
    )
    with (report / "report.md").open("a") as f:
        f.write(text)
    (report / "statistics.json").write_text(json.dumps(stats, indent=1) + "\n")
