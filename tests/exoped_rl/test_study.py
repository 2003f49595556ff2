"""The learning study's statistics and the shipped pretrained policies."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats as scipy_stats

import exoped_env  # noqa: F401
from exoped_rl.agents.loading import EvaluationError, resolve_policy
from exoped_rl.evaluate.episodes import METRICS, EpisodeResult
from exoped_rl.evaluate.statistics import (
    improvement_interval_over_episodes,
    probability_of_improvement,
    statistics,
)
from exoped_rl.studies.heldout import evaluate_task, learner_label, read_curve, restate


def _episodes(returns: np.ndarray) -> list[list[EpisodeResult]]:
    """(runs, episodes) returns as EpisodeResults with the other metrics 0."""
    out = []
    for run in np.atleast_2d(returns):
        episodes = []
        for i, value in enumerate(run):
            metrics = {name: 0.0 for name in METRICS}
            metrics.update({"return": float(value), "distance": 1.0, "trips": float(i % 2)})
            episodes.append(EpisodeResult(i, metrics, False, ""))
        out.append(episodes)
    return out


def test_iqm_intervals_and_probability_of_improvement():
    rng = np.random.default_rng(0)
    learner = rng.normal(10.0, 1.0, (5, 40))
    baseline = rng.normal(8.0, 1.0, (1, 40))
    same = baseline.copy()
    result = statistics(
        {"PPO": _episodes(learner), "base": _episodes(baseline), "twin": _episodes(same)},
        reps=200,
    )
    # the IQM is the 25 %-trimmed mean of all scores
    assert result["PPO"]["iqm_return"] == pytest.approx(
        scipy_stats.trim_mean(learner.ravel(), 0.25)
    )
    for label in ("PPO", "base"):
        low, high = result[label]["iqm_ci"]
        assert low <= result[label]["iqm_return"] <= high
        assert high - low > 0  # episodes are resampled: the interval has a width
    assert result["base"]["p_improvement"] > 0.8
    assert result["base"]["p_improvement"] == result["twin"]["p_improvement"]
    assert result["base"]["trips_per_m"] == pytest.approx(0.5)  # 20 trips over 40 m
    equal = statistics({"PPO": _episodes(baseline), "base": _episodes(baseline)}, reps=50)
    assert equal["base"]["p_improvement"] == pytest.approx(0.5)


def test_probability_of_improvement_is_rliables_exactly():
    # Same mathematics, exact: both count half-integer pairs and divide by the same integer.
    from rliable import metrics

    rng = np.random.default_rng(1)
    for runs_x, runs_y in ((5, 1), (5, 5), (3, 4)):
        x = rng.integers(0, 4, (runs_x, 30)).astype(float)  # small integers: many ties
        y = rng.integers(0, 4, (runs_y, 30)).astype(float)
        assert probability_of_improvement(x, y) == metrics.probability_of_improvement(x, y)
        z = rng.normal(size=(runs_x, 30))
        assert probability_of_improvement(z, z) == metrics.probability_of_improvement(z, z)


def test_the_interval_over_episodes_widens_rliables_and_holds_the_point():
    """With one baseline run, rliable's interval (runs resampled) is narrow; resampling the
    episodes too widens it and keeps the point estimate inside; a learner better on every
    episode stays at 1 under any resampling; and a shift of the episodes decides."""
    rng = np.random.default_rng(3)
    episode = rng.normal(0.0, 10.0, 60)  # what the episode's patient and command give
    learner = episode + rng.normal(0.5, 1.0, (5, 60))
    baseline = episode[None, :] + rng.normal(0.0, 1.0, (1, 60))
    result = statistics({"L": _episodes(learner), "b": _episodes(baseline)}, "L", reps=300)
    low, high = result["b"]["p_improvement_ci_episodes"]
    r_low, r_high = result["b"]["p_improvement_ci"]
    assert low <= result["b"]["p_improvement"] <= high
    assert high - low > r_high - r_low
    assert improvement_interval_over_episodes(learner + 100, baseline, reps=50) == (1.0, 1.0)
    again = improvement_interval_over_episodes(learner, baseline, reps=300)
    assert again == (low, high)  # the same seed, the same replicates


def test_restate_recomputes_the_recorded_studys_statistics(tmp_path):
    """``--restate`` gives the statistics ``statistics`` gives for the recorded episodes."""
    import json

    rng = np.random.default_rng(4)
    episodes = {
        "CMAES": _episodes(rng.normal(5, 1, (2, 10))),
        "b": _episodes(rng.normal(4, 1, (1, 10))),
    }
    runs = []
    for k in range(2):
        run = tmp_path / f"run_s{k}"
        (run / "eval").mkdir(parents=True)
        (run / "best.json").write_text(json.dumps({"mean_reward": 1.0, "step": 0}))
        runs.append(str(run))
    task = {
        "runs": runs,
        "learner": "CMAES",
        "statistics": {},
        "episodes": {k: [[r._asdict() for r in run] for run in v] for k, v in episodes.items()},
    }
    (tmp_path / "study.json").write_text(
        json.dumps({"test_seeds": [0, 9], "tasks": {"Exoped-v2": task}})
    )
    report = restate(tmp_path)
    stats = report["tasks"]["Exoped-v2"]["statistics"]
    assert stats == json.loads(json.dumps(statistics(episodes, "CMAES")))
    assert "| b |" in (tmp_path / "results.md").read_text()


def test_learning_curve_keeps_only_completed_evaluations(tmp_path):
    (tmp_path / "eval").mkdir()
    (tmp_path / "eval" / "curve.csv").write_text(
        "step,wall_clock_s,mean_return,std_return\n100,1.0,5,1\n200,2.0,6,1\n300,3.0,6,1\n"
    )
    np.savez(tmp_path / "eval" / "evaluations.npz", timesteps=np.array([100, 200]))
    curve = read_curve(tmp_path)
    np.testing.assert_array_equal(curve[:, 0], [100, 200])


def test_the_study_evaluates_a_stride_residual_run_as_evaluate_does(tmp_path, tiny_stride_run):
    """A run trained per stride as a residual on the library: the study drives the tick
    interface through the residual and asks once per stride, as ``evaluate()`` does, so the
    two give the same episodes (the same computation: exactly); the label is the learner's."""
    from exoped_rl.evaluate.evaluation import evaluate

    run = tiny_stride_run("env.residual={base: gait_library, scale: 0.3}")
    assert learner_label([run]) == "PPO"
    seeds = [2_000_000, 2_000_001]
    found = evaluate_task("Exoped-v2", [run], ["gait_library"], seeds, "PPO", max_episode_steps=150)
    reference = evaluate(
        [str(run)],
        "Exoped-v2",
        2,
        tmp_path / "eval",
        seed=seeds[0],
        max_episode_steps=150,
        plots=False,
    )
    expected = [e["metrics"]["return"] for e in reference.results["policies"][0]["episodes"]]
    assert [r.metrics["return"] for r in found["PPO"][0]] == expected
    assert len(found["gait_library"][0]) == 2


@pytest.mark.parametrize("env_id", ["Exoped-v2", "ExopedObstacles-v2"])
def test_the_pretrained_policy_of_each_task_loads_by_name_and_acts(env_id):
    """Study 4's selected run of each task, trained per stride: by name on the plain env,
    asked once per stride (``policy_on``), its actions in the env's action space."""
    from exoped_rl.agents.stride_policy import PerStride
    from exoped_rl.evaluate.evaluation import policy_on

    env = gym.make(env_id)
    loaded = resolve_policy(f"pretrained:{env_id}", env, env_id)
    assert loaded.label == f"pretrained:{env_id}" and loaded.kind == "model"
    provenance = json.loads((exoped_env_pretrained() / env_id / "provenance.json").read_text())
    assert provenance["env_id"] == env_id and provenance["versions"]
    policy = policy_on(loaded, loaded.policy, env)
    assert isinstance(policy, PerStride)
    obs, _ = env.reset(seed=2_000_000)
    for _ in range(3):
        action, _ = policy.predict(obs, deterministic=True)
        assert env.action_space.contains(np.asarray(action, dtype=np.float32))
        obs, *_ = env.step(action)
    with pytest.raises(EvaluationError, match="pretrained:Exoped-v2"):
        resolve_policy("pretrained:Nope-v0", env, env_id)


@pytest.mark.parametrize("env_id", ["Exoped-v2", "ExopedObstacles-v2"])
def test_the_pretrained_policy_walks_its_study_runs_first_test_episode_again(env_id):
    """``pretrained:<id>`` is the run its provenance names: on the first test episode it
    walks the return the study recorded for that run, bit for bit (the same computation)."""
    from pathlib import Path

    from exoped_rl.evaluate.episodes import run_episodes
    from exoped_rl.evaluate.evaluation import load_policies, policy_on

    provenance = json.loads((exoped_env_pretrained() / env_id / "provenance.json").read_text())
    report = Path(provenance["runs"].replace("/runs/", "/report/")) / "study.json"
    task = json.loads((Path(__file__).resolve().parents[2] / report).read_text())["tasks"][env_id]
    index = [Path(r).name for r in task["runs"]].index(provenance["run"])
    recorded = task["episodes"][task["learner"]][index][0]
    (loaded,), kwargs, _ = load_policies([f"pretrained:{env_id}"], env_id, which="best")
    (walked,) = run_episodes(
        env_id,
        kwargs,
        None,
        [provenance["test_seeds"][0]],
        make_policy=lambda venv: policy_on(loaded, loaded.policy, venv),
    )
    assert walked.metrics["return"] == recorded["metrics"]["return"]


def exoped_env_pretrained():
    from exoped_rl.agents.loading import PRETRAINED

    return PRETRAINED
