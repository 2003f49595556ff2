"""The ceiling of a task on the test seeds' first episodes: the shipped gait library, a finer
library chosen by the task's return (level ground; on the obstacle task obstacle_aware walks
over it), and a hindsight search per episode.

    exoped-gaits ceiling --env Exoped-v2 [--episodes 20] [--out docs/ceiling]
    exoped-gaits ceiling --env ExopedObstacles-v2 --base obstacle_aware

Writes into --out: ``fine_library.json`` (built once, level ground), ``<env>_baselines.csv``
(return per episode of each stored-gait policy) and ``<env>_hindsight.csv`` (one row per
episode as its search ends: the base's return, the best found, the episodes simulated).
Rows already there are kept and their episodes skipped, so a stopped run resumes.

    exoped-gaits ceiling --env Exoped-v2 --table docs/study3/report/study.json

prints the side-by-side table (mean return over the searched episodes): the stored-gait
policies, the hindsight search, and the study's learner on the same episodes (the mean of
its runs, and its best run).
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np

from exoped_rl.evaluate.episodes import run_episodes
from exoped_rl.evaluate.tables import markdown
from exoped_rl.gaits import gait_library
from exoped_rl.gaits.ceiling import hindsight_search
from exoped_rl.gaits.held import write_table
from exoped_rl.studies.heldout import TEST_SEED
from policies import make_baseline


def _rows(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(path.open())) if path.is_file() else []


def _append(path: Path, row: dict) -> None:
    new = not path.is_file()
    with path.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(row))
        if new:
            writer.writeheader()
        writer.writerow(row)


def table(env_id: str, out: Path, study: Path) -> str:
    """The markdown table of ``env_id``'s ceiling beside the study's learner (see above)."""
    searched = {int(r["seed"]): r for r in _rows(out / f"{env_id}_hindsight.csv")}
    seeds = sorted(searched)
    if not seeds:
        raise SystemExit(f"no hindsight rows for {env_id} in {out}")
    by_policy: dict[str, dict[int, float]] = {}
    for r in _rows(out / f"{env_id}_baselines.csv"):
        by_policy.setdefault(r["policy"], {})[int(r["seed"])] = float(r["return"])
    rows = [(p, [v[s] for s in seeds]) for p, v in by_policy.items() if set(seeds) <= set(v)]
    rows.append(
        ("hindsight search (best per episode)", [float(searched[s]["best_return"]) for s in seeds])
    )
    task = json.loads(study.read_text())["tasks"].get(env_id)
    if task is not None:
        learner = task.get("learner", "PPO")
        per_run = []
        for run in task["episodes"][learner]:
            returns = {e["seed"]: e["metrics"]["return"] for e in run}
            per_run.append([returns[s] for s in seeds])
        runs = np.array(per_run)
        rows.append((f"{learner}, mean of {len(runs)} runs", runs.mean(axis=0).tolist()))
        best = int(np.argmax(runs.mean(axis=1)))
        rows.append((f"{learner}, best run on these episodes", runs[best].tolist()))
    cells = []
    for label, values in rows:
        v = np.array(values)
        cells.append([label, f"{v.mean():.1f}", f"{v.min():.1f}", f"{v.max():.1f}"])
    title = f"{env_id}, test episodes {seeds[0]}-{seeds[-1]} ({len(seeds)}):"
    return "\n".join([title, "", markdown(["policy", "mean return", "min", "max"], cells)])


def run_ceiling(
    env_id: str,
    out: Path,
    *,
    base: str = "gait_library",
    episodes: int = 20,
    population: int = 64,
    iterations: int = 4,
    elite: int = 8,
    max_episode_ticks: int | None = None,
) -> None:
    """Build the finer library into ``out`` (once), then walk the stored-gait policies and
    search each of the first ``episodes`` test episodes in hindsight (``base`` the
    searched offsets' base), appending to the CSVs of ``out`` (see the module docstring)."""
    out.mkdir(parents=True, exist_ok=True)
    seeds = [TEST_SEED + i for i in range(episodes)]
    kwargs = {} if max_episode_ticks is None else {"max_episode_ticks": max_episode_ticks}
    ticks = max_episode_ticks

    library = out / "fine_library.json"
    if not library.is_file():
        started = time.perf_counter()
        write_table(gait_library.build(), library)
        print(f"fine library built in {time.perf_counter() - started:.0f} s", flush=True)
    # the base, the task's shipped rule and that rule over the finer library, each once
    rule = "obstacle_aware" if env_id.startswith("ExopedObstacles") else "gait_library"
    policies = list(dict.fromkeys([base, rule, f"{rule}:library={library}"]))
    baselines = out / f"{env_id}_baselines.csv"
    done = {(r["policy"], int(r["seed"])) for r in _rows(baselines)}
    for spec in policies:
        todo = [s for s in seeds if (spec, s) not in done]
        if not todo:
            continue
        results = run_episodes(
            env_id,
            {},
            None,
            todo,
            max_episode_steps=ticks,
            make_policy=lambda venv, spec=spec: make_baseline(spec, venv),
        )
        for r in results:
            _append(
                baselines,
                {
                    "policy": spec,
                    "seed": r.seed,
                    "return": r.metrics["return"],
                    "fell": r.metrics["fell"],
                    "distance": r.metrics["distance"],
                },
            )
        print(f"{spec}: {len(results)} episodes", flush=True)

    hindsight = out / f"{env_id}_hindsight.csv"
    searched = {int(r["seed"]) for r in _rows(hindsight)}
    for seed in seeds:
        if seed in searched:
            continue
        started = time.perf_counter()
        result = hindsight_search(
            env_id,
            seed,
            base=base,
            population=population,
            iterations=iterations,
            elite=elite,
            env_kwargs=kwargs,
        )
        _append(
            hindsight,
            {
                "seed": seed,
                "base": base,
                "base_return": result.base_return,
                "best_return": result.best_return,
                "episodes": result.episodes,
                "curve": " ".join(f"{c:.2f}" for c in result.curve),
                "seconds": round(time.perf_counter() - started, 1),
            },
        )
        print(
            f"seed {seed}: base {result.base_return:.1f} best {result.best_return:.1f}", flush=True
        )
