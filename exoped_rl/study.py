"""The learning study: trained runs and baselines on held-out episodes, with rliable statistics.

    python -m exoped_rl.study --runs results/study/runs --out results/study/report

For every task (env id) found among the run folders, the selected model of each run
(``best_model.zip``, the rule of ``docs/learning_protocol.md``) and every baseline of
``BASELINES`` walk the same test episodes (seeds ``TEST_SEED`` on, which neither training
nor model selection used). Scores are the episode returns in a (runs x episodes) matrix,
the episodes as rliable's "tasks". Written into ``--out``: ``study.json`` (every episode's
metrics, the estimates), ``results.md`` (the tables), ``curves_<env id>.png`` (validation
return against env steps and wall-clock time, one line per training seed).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from exoped_rl.config import config_from_dict
from exoped_rl.config.learners import learners
from exoped_rl.config.sources import load_yaml
from exoped_rl.episodes import EpisodeResult, run_episodes
from policies import make_baseline

TEST_SEED = 2_000_000  # first test episode's seed
N_TEST = 100  # test episodes per run and per baseline
REPS = 2000  # bootstrap resamples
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
AUDIT = ("hip_torque_ratio", "knee_torque_ratio", "at_torque_limit", "peak_winding", "arm_work")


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
    from exoped_rl.evaluation import load_policies, policy_on  # torch, SB3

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


def score_matrix(runs: Sequence[Sequence[EpisodeResult]], metric: str = "return") -> np.ndarray:
    """(runs x episodes) matrix of one metric."""
    return np.array([[r.metrics[metric] for r in episodes] for episodes in runs], dtype=float)


def probability_of_improvement(scores_x: np.ndarray, scores_y: np.ndarray) -> float:
    """P(X > Y) averaged over tasks, as ``rliable.metrics.probability_of_improvement``.

    Both are the Mann-Whitney U statistic over (runs of X) x (runs of Y) per task, divided by
    the number of pairs: U counts the pairs with x > y plus half the ties. Counting the pairs
    with one array comparison gives the same half-integers as scipy's rank sums, so the result
    is the same float, at a fraction of the cost of one scipy call per task (the bootstrap makes
    thousands of these per pair of policies).
    """
    x = np.asarray(scores_x, dtype=float)[:, None, :]
    y = np.asarray(scores_y, dtype=float)[None, :, :]
    u = (x > y).sum(axis=(0, 1)) + 0.5 * (x == y).sum(axis=(0, 1))
    return float(np.mean(u / (x.shape[0] * y.shape[1])))


def improvement_interval_over_episodes(
    scores_x: np.ndarray, scores_y: np.ndarray, reps: int = REPS, seed: int = 0
) -> tuple[float, float]:
    """95 % percentile interval of ``probability_of_improvement`` when the episodes are
    resampled too: each replicate draws the episodes (the same draw for both, since the
    episodes are paired by seed) and, within them, the runs of each policy. rliable's
    interval for a pair of score matrices resamples runs only (its ``task_bootstrap`` does
    not apply to pairs), which treats the test episodes as a fixed set of tasks; this one
    treats them as a sample of the task's episodes."""
    x, y = np.asarray(scores_x, dtype=float), np.asarray(scores_y, dtype=float)
    rng = np.random.default_rng(seed)
    n = x.shape[1]
    values = np.empty(reps)
    for i in range(reps):
        e = rng.integers(0, n, n)
        rx = rng.integers(0, x.shape[0], x.shape[0])
        ry = rng.integers(0, y.shape[0], y.shape[0])
        values[i] = probability_of_improvement(x[np.ix_(rx, e)], y[np.ix_(ry, e)])
    low, high = np.percentile(values, [2.5, 97.5])
    return float(low), float(high)


def statistics(
    episodes: Mapping[str, Sequence[Sequence[EpisodeResult]]],
    learner: str = "PPO",
    seed: int = 0,
    reps: int = REPS,
) -> dict[str, dict[str, Any]]:
    """IQM of the return with its 95 % stratified-bootstrap interval (over runs and episodes)
    per policy, and the probability that ``learner`` improves on each baseline."""
    from rliable import library as rly
    from rliable import metrics

    scores = {label: score_matrix(runs) for label, runs in episodes.items()}
    np.random.seed(seed)  # noqa: NPY002 (rliable resamples with numpy's global generator)

    def iqm(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(x)])

    point, interval = rly.get_interval_estimates(scores, iqm, task_bootstrap=True, reps=reps)
    out: dict[str, dict[str, Any]] = {}
    for label in scores:
        out[label] = {
            "iqm_return": float(point[label][0]),
            "iqm_ci": [float(interval[label][0][0]), float(interval[label][1][0])],
        }
    if learner in scores:
        pairs = {label: [scores[learner], s] for label, s in scores.items() if label != learner}

        def improvement(x: np.ndarray, y: np.ndarray) -> np.ndarray:
            return np.array([probability_of_improvement(x, y)])

        if pairs:
            p_point, p_interval = rly.get_interval_estimates(pairs, improvement, reps=reps)
            for label in pairs:
                out[label]["p_improvement"] = float(p_point[label][0])
                out[label]["p_improvement_ci"] = [
                    float(p_interval[label][0][0]),
                    float(p_interval[label][1][0]),
                ]
                out[label]["p_improvement_ci_episodes"] = list(
                    improvement_interval_over_episodes(*pairs[label], reps=reps, seed=seed)
                )
    for label, runs in episodes.items():
        flat = [r for run in runs for r in run]
        distance = sum(max(r.metrics["distance"], 0.0) for r in flat)
        out[label].update(
            mean_return=float(np.mean([r.metrics["return"] for r in flat])),
            speed_error=float(np.sqrt(np.mean([r.metrics["speed_error"] ** 2 for r in flat]))),
            falls=int(sum(r.metrics["fell"] for r in flat)),
            episodes=len(flat),
            trips_per_m=float(sum(r.metrics["trips"] for r in flat) / max(distance, 1e-9)),
            distance=float(np.mean([r.metrics["distance"] for r in flat])),
            # nan where older results did not measure it (arm_work came with v2)
            **{k: float(np.mean([r.metrics.get(k, np.nan) for r in flat])) for k in AUDIT},
            peak_winding_max=float(max(r.metrics["peak_winding"] for r in flat)),
            runs=[float(np.mean([r.metrics["return"] for r in run])) for run in runs],
        )
    return out


def episodes_of_evaluation(results: Mapping[str, Any]) -> dict[str, list[list[EpisodeResult]]]:
    """``evaluation.evaluate``'s results as ``{label: [episodes]}`` (one run per policy)."""
    return {
        p["label"]: [
            [
                EpisodeResult(e["seed"], e["metrics"], e["terminated"], e["physics_error"])
                for e in p["episodes"]
            ]
        ]
        for p in results["policies"]
    }


def results_table(env_id: str, stats: Mapping[str, Mapping[str, Any]], learner: str = "PPO") -> str:
    """Markdown table of one task's statistics."""
    header = (
        f"| policy | IQM return [95 % CI] | P({learner} > policy) [95 % CI] | "
        "P's 95 % CI, episodes resampled too | speed error m/s | "
        "falls | trips/m | hip RMS/rated | knee RMS/rated | at limit | winding max C | "
        "arms J/stride |"
    )
    lines = [header, "|" + "---|" * 12]
    for label, s in stats.items():
        p, p_episodes = "-", "-"
        if "p_improvement" in s:
            lo, hi = s["p_improvement_ci"]
            p = f"{s['p_improvement']:.2f} [{lo:.2f}, {hi:.2f}]"
        if "p_improvement_ci_episodes" in s:
            lo, hi = s["p_improvement_ci_episodes"]
            p_episodes = f"[{lo:.2f}, {hi:.2f}]"
        lo, hi = s["iqm_ci"]
        lines.append(
            f"| {label} | {s['iqm_return']:.1f} [{lo:.1f}, {hi:.1f}] | {p} | {p_episodes} | "
            f"{s['speed_error']:.3f} | {s['falls']}/{s['episodes']} | {s['trips_per_m']:.2f} | "
            f"{s['hip_torque_ratio']:.2f} | {s['knee_torque_ratio']:.2f} | "
            f"{s['at_torque_limit']:.1%} | {s['peak_winding_max']:.0f} | "
            f"{s.get('arm_work', np.nan):.1f} |"
        )
    return "\n".join(lines)


def runs_table(
    run_dirs: Sequence[Path], stats: Mapping[str, Mapping[str, Any]], learner: str = "PPO"
) -> str:
    """Markdown table of the runs: the selected model and its test mean return."""
    lines = [
        "| run | selected at step | validation return | test mean return |",
        "|---|---|---|---|",
    ]
    test = stats.get(learner, {}).get("runs", [])
    for j, run_dir in enumerate(run_dirs):
        best = json.loads((run_dir / "best.json").read_text())
        score = f"{test[j]:.1f}" if j < len(test) else "-"
        lines.append(f"| {run_dir.name} | {best['step']:,} | {best['mean_reward']:.1f} | {score} |")
    return "\n".join(lines)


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


def run_study(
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
        episodes = {
            label: [[EpisodeResult(**r) for r in run] for run in runs]
            for label, runs in task["episodes"].items()
        }
        stats = statistics(episodes, learner)
        task["statistics"] = stats
        curve = plot_curves(env_id, run_dirs, out / f"curves_{env_id}.png", learner)
        lines += _section(env_id, run_dirs, stats, learner, curve)
    _write(out, report, lines)
    return report


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=Path, help="folder of run folders")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--episodes", type=int, default=N_TEST, help="test episodes")
    parser.add_argument("--seed", type=int, default=TEST_SEED, help="seed of test episode 0")
    parser.add_argument("--env", action="append", help="only this task (repeatable)")
    parser.add_argument(
        "--baseline", action="append", default=[], help="another baseline (repeatable)"
    )
    parser.add_argument(
        "--restate",
        action="store_true",
        help="recompute the statistics of --out from the episodes its study.json recorded",
    )
    args = parser.parse_args(argv)
    if args.restate:
        restate(args.out)
    elif args.runs is None:
        parser.error("--runs is required (or --restate)")
    else:
        run_study(args.runs, args.out, args.episodes, args.seed, args.env, args.baseline)
    print((args.out / "results.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
