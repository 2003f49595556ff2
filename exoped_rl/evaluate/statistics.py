"""Statistics of policies on the same held-out episodes: rliable's IQM with stratified-bootstrap
intervals and the probability of improvement, paired by episode.

Scores are the episode returns in a (runs x episodes) matrix, the episodes as rliable's
"tasks". The learning study (``exoped_rl.studies.heldout``), the main job and the Ray
studies' reports compute their tables with ``statistics`` and write them with
``results_table``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from exoped_rl.evaluate.episodes import EpisodeResult
from exoped_rl.evaluate.tables import markdown

REPS = 2000  # bootstrap resamples
AUDIT = ("hip_torque_ratio", "knee_torque_ratio", "at_torque_limit", "peak_winding", "arm_work")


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
    header = [
        "policy",
        "IQM return [95 % CI]",
        f"P({learner} > policy) [95 % CI]",
        "P's 95 % CI, episodes resampled too",
        "speed error m/s",
        "falls",
        "trips/m",
        "hip RMS/rated",
        "knee RMS/rated",
        "at limit",
        "winding max C",
        "arms J/stride",
    ]
    rows = []
    for label, s in stats.items():
        p, p_episodes = "-", "-"
        if "p_improvement" in s:
            lo, hi = s["p_improvement_ci"]
            p = f"{s['p_improvement']:.2f} [{lo:.2f}, {hi:.2f}]"
        if "p_improvement_ci_episodes" in s:
            lo, hi = s["p_improvement_ci_episodes"]
            p_episodes = f"[{lo:.2f}, {hi:.2f}]"
        lo, hi = s["iqm_ci"]
        rows.append(
            [
                label,
                f"{s['iqm_return']:.1f} [{lo:.1f}, {hi:.1f}]",
                p,
                p_episodes,
                f"{s['speed_error']:.3f}",
                f"{s['falls']}/{s['episodes']}",
                f"{s['trips_per_m']:.2f}",
                f"{s['hip_torque_ratio']:.2f}",
                f"{s['knee_torque_ratio']:.2f}",
                f"{s['at_torque_limit']:.1%}",
                f"{s['peak_winding_max']:.0f}",
                f"{s.get('arm_work', np.nan):.1f}",
            ]
        )
    return markdown(header, rows)
