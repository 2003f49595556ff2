"""The learning study's test: trained runs and baselines on held-out episodes.

    exoped-study heldout --runs results/study/runs --out results/study/report

For every task (env id) found among the run folders, the selected model of each run
(``best_model.zip``, the rule of ``docs/learning_protocol.md``) and every baseline of
``BASELINES`` walk the same test episodes (seeds ``TEST_SEED`` on, which neither training
nor model selection used); ``exoped_rl.evaluate.statistics`` compares them. Written into
the report folder: ``study.json`` (every episode's metrics, the estimates), ``results.md``
(the tables), ``curves_<env id>.png`` (validation return against env steps and wall-clock
time, one line per training seed). ``restate`` recomputes a report from the episodes its
``study.json`` recorded.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from exoped_rl.config import config_from_dict
from exoped_rl.config.learners import learners
from exoped_rl.config.sources import load_yaml
from exoped_rl.evaluate.episodes import EpisodeResult, run_episodes
from exoped_rl.evaluate.statistics import results_table, statistics
from exoped_rl.evaluate.tables import markdown
from policies import make_baseline

TEST_SEED = 2_000_000  # first test episode's seed
N_TEST = 100  # test episodes per run and per baseline
BASELINES: dict[str, tuple[str, ...]] = {
    "Exoped-v2": (
        "gait_library",
        "speed_matched_library",
        "scaling",
        "constant",
        "experiment1",
        "experiment2",
    ),
    "ExopedObstacles-v2": (
        "obstacle_aware",
        "obstacle_aware:over=speed_matched_library",
        "obstacle_aware:over=scaling",
        "gait_library",
        "scaling",
        "constant",
        "experiment1",
        "experiment2",
    ),
}
#: the reference baseline of each task's goal
REFERENCE = {"Exoped-v2": "gait_library", "ExopedObstacles-v2": "obstacle_aware"}


def find_runs(folder: Path) -> dict[str, list[Path]]:
    """Run folders under ``folder`` by env id, in seed order."""
    runs: dict[str, list[tuple[int, Path]]] = {}
    for config_file in sorted(folder.glob("*/config.yaml")):
        config = config_from_dict(load_yaml(config_file))
        runs.setdefault(config.env.id, []).append((config.seed, config_file.parent))
    return {env_id: [p for _, p in sorted(found)] for env_id, found in runs.items()}


def learner_label(run_dirs: Sequence[Path]) -> str:
    """The learner of a task's runs, as the tables name it (``PPO``, ``TQC``, ...)."""
    algos = {config_from_dict(load_yaml(d / "config.yaml")).algo for d in run_dirs}
    if len(algos) > 1:
        raise ValueError(f"the runs of one task use one learner, found {sorted(algos)}")
    return algos.pop().upper() if algos else "PPO"


def evaluate_task(
    env_id: str,
    run_dirs: Sequence[Path],
    baselines: Sequence[str],
    seeds: Sequence[int],
    learner: str = "PPO",
    max_episode_steps: int | None = None,
) -> dict[str, list[list[EpisodeResult]]]:
    """Episodes of every policy: ``{label: [episodes of run 0, of run 1, ...]}``, ``learner``
    the label of the runs, ``max_episode_steps`` a shorter time limit (ticks; tests). Every
    policy drives the tick interface (``evaluate.py``'s way): a run trained per stride is
    asked once per stride, a residual run through its base."""
    from exoped_rl.evaluate.evaluation import load_policies, policy_on  # torch, SB3

    out: dict[str, list[list[EpisodeResult]]] = {}
    kwargs: dict[str, Any] = {}  # no runs: the env's defaults
    if run_dirs:  # the selected model of each run, all resolved on one probe env of the task
        loaded, kwargs, _ = load_policies([str(d) for d in run_dirs], env_id, which="best")
        per_run = []
        for run_dir, p in zip(run_dirs, loaded, strict=True):
            per_run.append(
                run_episodes(
                    env_id,
                    kwargs,
                    None,
                    seeds,
                    max_episode_steps=max_episode_steps,
                    make_policy=lambda venv, p=p: policy_on(p, p.policy, venv),
                )
            )
            print(f"  {run_dir.name}: {np.mean([r.metrics['return'] for r in per_run[-1]]):.1f}")
        out[learner] = per_run
    # the baselines drive the task the runs were trained on, through the env's own interface:
    # how often a learner's action is taken (parameter_updates) is the learner's setting
    base_kwargs = {k: v for k, v in kwargs.items() if k != "parameter_updates"}
    for spec in baselines:
        episodes = run_episodes(
            env_id,
            base_kwargs,
            None,
            seeds,
            max_episode_steps=max_episode_steps,
            make_policy=lambda v, s=spec: make_baseline(s, v),
        )
        out[spec] = [episodes]
        print(f"  {spec}: {np.mean([r.metrics['return'] for r in episodes]):.1f}")
    return out


def runs_table(
    run_dirs: Sequence[Path], stats: Mapping[str, Mapping[str, Any]], learner: str = "PPO"
) -> str:
    """Markdown table of the runs: the selected model and its test mean return."""
    header = ["run", "selected at step", "validation return", "test mean return"]
    test = stats.get(learner, {}).get("runs", [])
    rows = []
    for j, run_dir in enumerate(run_dirs):
        best = json.loads((run_dir / "best.json").read_text())
        score = f"{test[j]:.1f}" if j < len(test) else "-"
        rows.append([run_dir.name, f"{best['step']:,}", f"{best['mean_reward']:.1f}", score])
    return markdown(header, rows)


def read_curve(run_dir: Path) -> np.ndarray:
    """A run's learning curve ``(k, 4)``: step, wall-clock s, mean and std return."""
    path = run_dir / "eval" / "curve.csv"
    if not path.is_file():
        return np.zeros((0, 4))
    curve = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    history = run_dir / "eval" / "evaluations.npz"
    if history.is_file() and curve.size:  # only evaluations that completed (SB3's record)
        with np.load(history) as data:
            curve = curve[np.isin(curve[:, 0], data["timesteps"])]
    return curve


def plot_curves(env_id: str, run_dirs: Sequence[Path], path: Path, learner: str = "PPO") -> Path:
    """Validation return against env steps and wall-clock minutes, a line per seed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    unit = "ticks"
    for run_dir in run_dirs:
        curve = read_curve(run_dir)
        if curve.size == 0:
            continue
        config = config_from_dict(load_yaml(run_dir / "config.yaml"))
        label = f"s{config.seed}"
        axes[0].plot(curve[:, 0], curve[:, 2], marker=".", label=label)
        axes[1].plot(curve[:, 1] / 60.0, curve[:, 2], marker=".", label=label)
        per_stride = config.env.kwargs.get("decision") == "stride"
        search = learners()[config.algo].kind == "search"  # a search counts env ticks
        unit = "strides" if per_stride and not search else "ticks"
    axes[0].set_xlabel(f"env steps ({unit})")
    axes[1].set_xlabel("wall-clock time (min)")
    axes[0].set_ylabel("mean validation return (10 episodes)")
    axes[0].legend(title="training seed", fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"{env_id}: {learner} learning curves")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def report_runs(
    runs_folder: Path,
    out: Path,
    episodes: int = N_TEST,
    seed: int = TEST_SEED,
    env_ids: Sequence[str] | None = None,
    extra_baselines: Sequence[str] = (),
) -> dict[str, Any]:
    """Evaluate every task found in ``runs_folder`` against its ``BASELINES`` and
    ``extra_baselines``; write ``study.json``, ``results.md``, the curves into ``out``;
    return the statistics."""
    out.mkdir(parents=True, exist_ok=True)
    seeds = [seed + i for i in range(episodes)]
    report: dict[str, Any] = {"test_seeds": [seeds[0], seeds[-1]], "tasks": {}}
    lines = [f"Test episodes: seeds {seeds[0]}-{seeds[-1]}, {episodes} per run and baseline.", ""]
    for env_id, run_dirs in find_runs(runs_folder).items():
        if env_ids and env_id not in env_ids:
            continue
        print(f"{env_id}: {len(run_dirs)} runs")
        learner = learner_label(run_dirs)
        baselines = (*BASELINES.get(env_id, ()), *extra_baselines)
        episodes_by_policy = evaluate_task(env_id, run_dirs, baselines, seeds, learner)
        stats = statistics(episodes_by_policy, learner)
        curve = plot_curves(env_id, run_dirs, out / f"curves_{env_id}.png", learner)
        curves = {d.name: read_curve(d).tolist() for d in run_dirs}
        report["tasks"][env_id] = {
            "runs": [str(d) for d in run_dirs],
            "learner": learner,
            "statistics": stats,
            "curves": curves,
            "episodes": {
                label: [[r._asdict() for r in run] for run in runs]
                for label, runs in episodes_by_policy.items()
            },
        }
        lines += _section(env_id, run_dirs, stats, learner, curve)
    _write(out, report, lines)
    return report


def _section(
    env_id: str, run_dirs: Sequence[Path], stats: Mapping[str, Any], learner: str, curve: Path
) -> list[str]:
    """One task's lines of ``results.md``: the results table, the runs and the curves."""
    table, runs = results_table(env_id, stats, learner), runs_table(run_dirs, stats, learner)
    return [
        f"## {env_id}",
        "",
        table,
        "",
        runs,
        "",
        f"![learning curves of {env_id}]({curve.name})",
        "",
    ]


def _write(out: Path, report: Mapping[str, Any], lines: Sequence[str]) -> None:
    """``study.json`` and ``results.md`` into ``out``."""
    (out / "study.json").write_text(json.dumps(report, indent=1) + "\n")
    (out / "results.md").write_text("\n".join(lines))


def episodes_from_json(data: Mapping[str, Any]) -> dict[str, list[list[EpisodeResult]]]:
    """The episodes of a ``study.json`` task, ``{label: [[episode, ...] per run]}``."""
    return {
        label: [[EpisodeResult(**r) for r in run] for run in runs] for label, runs in data.items()
    }


def restate(out: Path) -> dict[str, Any]:
    """Recompute the statistics, tables and curves of the study in ``out`` from the episodes
    its ``study.json`` recorded (no episode is run again); rewrite both files."""
    report = json.loads((out / "study.json").read_text())
    first, last = report["test_seeds"]
    n = last - first + 1
    lines = [f"Test episodes: seeds {first}-{last}, {n} per run and baseline.", ""]
    for env_id, task in report["tasks"].items():
        run_dirs = [Path(r) for r in task["runs"]]
        learner = task["learner"]
        episodes = episodes_from_json(task["episodes"])
        stats = statistics(episodes, learner)
        task["statistics"] = stats
        curve = plot_curves(env_id, run_dirs, out / f"curves_{env_id}.png", learner)
        lines += _section(env_id, run_dirs, stats, learner, curve)
    _write(out, report, lines)
    return report
