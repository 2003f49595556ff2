"""``exoped-gaits``: the offline gait searches, and the tables the baselines walk with.

    exoped-gaits grid --env Exoped-v2 --episodes 1 --workers 2 --out results/grid
    exoped-gaits library gait_library --out policies/data/gait_library.json
    exoped-gaits library speed_matched_library --out policies/data/speed_matched_library.json
    exoped-gaits library distance_gait --out policies/data/distance_gait.json
    exoped-gaits ceiling --env Exoped-v2 [--episodes 20] [--out docs/ceiling] [--table STUDY]
    exoped-gaits long-walks [--ticks 18000] [--heights 1.55 1.75 1.95] [--out FILE.csv]
    exoped-gaits reward-scales

``grid`` is the grid search over constant gaits (``exoped_rl.gaits.grid``): values are
'a,b,c' or 'start:stop:count' (both ends included); it writes
<out>/best_constant_<env>.json (every cell, the best per objective, the seeds) and
<out>/grid_<env>.csv, and prints the best as an evaluate.py policy string. ``library``
builds one of the baselines' tables (``exoped_rl.gaits.gait_library``,
``speed_matched_library``, ``distance_gait``). ``ceiling`` is a task's ceiling on the test
seeds' first episodes (``exoped_rl.gaits.ceiling_report``); ``long-walks`` six minutes of
constant gaits across the action ranges (``exoped_rl.gaits.long_walks``); ``reward-scales``
the reward terms of a few gaits over a 20 s episode (``exoped_rl.gaits.reward_scales``).

Exit codes: 0 done, 1 bad input, 2 bad command line.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from exoped_rl.cli.evaluate import add_episode_arguments, check_episode_arguments

LIBRARIES = ("gait_library", "speed_matched_library", "distance_gait")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="exoped-gaits",
        description="Offline gait searches and the baselines' gait tables.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n\n".join(__doc__.split("\n\n")[1:]),
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("grid", help="grid search over constant gaits (Ls, Hs, ts)")
    p.add_argument("--env", nargs="+", default=["Exoped-v2"], help="env ids")
    p.add_argument("--step-length", default="0.2:0.8:7", help="Ls values (m)")
    p.add_argument("--clearance", default="0.04,0.06,0.08,0.1,0.12,0.16", help="Hs values (m)")
    p.add_argument(
        "--step-time", default="0.5,0.6,0.7,0.8,1.0,1.2,1.6,2.0,3.0,4.0", help="ts values (s)"
    )
    add_episode_arguments(p, 1, "seeded episodes per gait")
    p.add_argument(
        "--objective",
        choices=("return", "distance", "mean_speed"),
        default="return",
        help="what 'best' maximises",
    )
    p.add_argument("--workers", type=int, default=1, help="parallel processes")
    p.add_argument("--out", type=Path, default=Path("results/grid"), help="output folder")

    p = sub.add_parser("library", help="build a baseline's gait table (JSON)")
    p.add_argument("name", choices=LIBRARIES, help="the table (the baseline that reads it)")
    p.add_argument("--out", type=Path, required=True, help="JSON file")
    p.add_argument("--ticks", type=int, default=1000, help="ticks per episode (not distance_gait)")
    p.add_argument(
        "--max-torque-ratio",
        type=float,
        default=1.2,
        help="speed_matched_library: RMS torque / continuous rating a gait may need",
    )

    p = sub.add_parser("ceiling", help="a task's ceiling: stored gaits and hindsight searches")
    p.add_argument("--env", required=True)
    p.add_argument("--base", default="gait_library", help="the searched offsets' base")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--out", type=Path, default=Path("docs/ceiling"))
    p.add_argument("--population", type=int, default=64)
    p.add_argument("--iterations", type=int, default=4)
    p.add_argument("--elite", type=int, default=8)
    p.add_argument("--max-episode-ticks", type=int, default=None, help="shorter episodes")
    p.add_argument("--table", type=Path, help="a study.json: print the table, run nothing")

    p = sub.add_parser("long-walks", help="six minutes of constant gaits across the ranges")
    p.add_argument("--ticks", type=int, default=18000, help="ticks per walk (20 ms each)")
    p.add_argument(
        "--heights", type=float, nargs="+", default=[1.55, 1.65, 1.75, 1.85, 1.95], help="m"
    )
    p.add_argument("--out", type=Path, default=None, help="CSV of every walk")

    sub.add_parser("reward-scales", help="reward terms of a few gaits over a 20 s episode")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command == "grid":
        return _grid(parser, args)
    if args.command == "library":
        return _library(args)
    if args.command == "ceiling":
        from exoped_rl.gaits.ceiling_report import run_ceiling, table

        if args.table is not None:
            print(table(args.env, args.out, args.table))
            return 0
        run_ceiling(
            args.env,
            args.out,
            base=args.base,
            episodes=args.episodes,
            population=args.population,
            iterations=args.iterations,
            elite=args.elite,
            max_episode_ticks=args.max_episode_ticks,
        )
        return 0
    if args.command == "long-walks":
        from exoped_rl.gaits.long_walks import summary, walk, write_csv

        rows = []
        for height in args.heights:
            start = time.perf_counter()
            rows += walk(height, args.ticks)
            print(f"{height} m: {time.perf_counter() - start:.0f} s", flush=True)
        if args.out is not None:
            write_csv(rows, args.out)
        print("\n".join(summary(rows)))
        return 0
    from exoped_rl.evaluate.tables import markdown
    from exoped_rl.gaits.reward_scales import scale_table

    print(markdown(*scale_table()))
    return 0


def _grid(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    check_episode_arguments(parser, args)
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")

    from exoped_rl.config.validation import ConfigError
    from exoped_rl.gaits.grid import describe, grid_search, parse_values, write_grid

    try:
        values = [parse_values(v) for v in (args.step_length, args.clearance, args.step_time)]
        for env_id in args.env:
            result = grid_search(
                env_id,
                *values,
                episodes=args.episodes,
                seed=args.seed,
                max_episode_steps=args.max_episode_steps,
                objective=args.objective,
                workers=args.workers,
            )
            paths = write_grid(result, args.out)
            print(describe(result))
            print(f"  policy: {result.best['policy']}")
            print(f"  written: {', '.join(str(p) for p in paths)}")
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


def _library(args: argparse.Namespace) -> int:
    from exoped_rl.gaits.held import write_table

    if args.name == "gait_library":
        from exoped_rl.gaits.gait_library import build

        print(f"written: {write_table(build(args.ticks), args.out)}")
        return 0
    if args.name == "distance_gait":
        from exoped_rl.gaits.distance_gait import build

        table = build()
        path = write_table(table, args.out)
        for (low, high), (g,) in zip(table["height_bands"], table["gaits"], strict=True):
            print(
                f"{low}-{high} m: Ls {g['step_length']:.3f} Hs {g['clearance']} "
                f"ts {g['step_time']} -> {g['distance']:.1f} m, "
                f"winding max {g['peak_winding']:.0f} C"
            )
        print(f"written: {path}")
        return 0
    from exoped_rl.gaits.speed_matched_library import build

    library = build(max_torque_ratio=args.max_torque_ratio, ticks=args.ticks)
    print(f"written: {write_table(library, args.out)}")
    for (low, high), row in zip(library["height_bands"], library["gaits"], strict=True):
        for (s_low, s_high), g in zip(library["speed_bands"], row, strict=True):
            print(
                f"  {low}-{high} m, {s_low}-{s_high} m/s: Ls {g['step_length']} Hs "
                f"{g['clearance']} ts {g['step_time']} -> {g['speed']:.3f} m/s, "
                f"torque ratio {g['torque_ratio']:.2f}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
