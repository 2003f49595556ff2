"""The ceiling of a task on the test seeds' first episodes: the shipped gait library, a finer
library chosen by the task's return (level ground; on the obstacle task obstacle_aware walks
over it), and a hindsight search per episode.

    python scripts/ceiling.py --env Exoped-v2 [--episodes 20] [--out docs/ceiling]
    python scripts/ceiling.py --env ExopedObstacles-v2 --base obstacle_aware

Writes into --out: ``fine_library.json`` (built once, level ground), ``<env>_baselines.csv``
(return per episode of each stored-gait policy) and ``<env>_hindsight.csv`` (one row per
episode as its search ends: the base's return, the best found, the episodes simulated).
Rows already there are kept and their episodes skipped, so a stopped run resumes.

    python scripts/ceiling.py --env Exoped-v2 --table docs/study3/report/study.json

prints the side-by-side table (mean return over the searched episodes): the stored-gait
policies, the hindsight search, and the study's learner on the same episodes (the mean of
its runs, and its best run).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from exoped_rl import fine_library  # noqa: E402
from exoped_rl.ceiling import hindsight_search  # noqa: E402
from exoped_rl.episodes import run_episodes  # noqa: E402
from policies import make_baseline  # noqa: E402

TEST_SEED = 2_000_000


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
    lines = [
        f"{env_id}, test episodes {seeds[0]}-{seeds[-1]} ({len(seeds)}):",
        "",
        "| policy | mean return | min | max |",
        "|---|---|---|---|",
    ]
    for label, values in rows:
        v = np.array(values)
        lines.append(f"| {label} | {v.mean():.1f} | {v.min():.1f} | {v.max():.1f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", required=True)
    parser.add_argument("--base", default="gait_library", help="the searched offsets' base")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path("docs/ceiling"))
    parser.add_argument("--population", type=int, default=64)
    parser.add_argument("--iterations", type=int, default=4)
    parser.add_argument("--elite", type=int, default=8)
    parser.add_argument("--max-episode-ticks", type=int, default=None, help="shorter episodes")
    parser.add_argument("--table", type=Path, help="a study.json: print the table, run nothing")
    args = parser.parse_args(argv)
    if args.table is not None:
        print(table(args.env, args.out, args.table))
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    seeds = [TEST_SEED + i for i in range(args.episodes)]
    kwargs = {} if args.max_episode_ticks is None else {"max_episode_ticks": args.max_episode_ticks}
    ticks = args.max_episode_ticks

    library = args.out / "fine_library.json"
    if not library.is_file():
        started = time.perf_counter()
        library.write_text(json.dumps(fine_library.build(), indent=2) + "\n")
        print(f"fine library built in {time.perf_counter() - started:.0f} s", flush=True)
    # the base, the task's shipped rule and that rule over the finer library, each once
    rule = "obstacle_aware" if args.env.startswith("ExopedObstacles") else "gait_library"
    policies = list(dict.fromkeys([args.base, rule, f"{rule}:library={library}"]))
    baselines = args.out / f"{args.env}_baselines.csv"
    done = {(r["policy"], int(r["seed"])) for r in _rows(baselines)}
    for spec in policies:
        todo = [s for s in seeds if (spec, s) not in done]
        if not todo:
            continue
        results = run_episodes(
            args.env,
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

    hindsight = args.out / f"{args.env}_hindsight.csv"
    searched = {int(r["seed"]) for r in _rows(hindsight)}
    for seed in seeds:
        if seed in searched:
            continue
        started = time.perf_counter()
        result = hindsight_search(
            args.env,
            seed,
            base=args.base,
            population=args.population,
            iterations=args.iterations,
            elite=args.elite,
            env_kwargs=kwargs,
        )
        _append(
            hindsight,
            {
                "seed": seed,
                "base": args.base,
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
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
