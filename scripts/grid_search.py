"""Grid search over constant gaits: the best fixed (Ls, Hs, ts) per env, written as JSON.

    python scripts/grid_search.py --env Exoped-v2 --episodes 1 --workers 2 --out results/grid
    python scripts/grid_search.py --env ExopedObstacles-v2 --episodes 3 --workers 2 \\
        --out results/grid

(Exoped-v2 starts without noise, so one episode per gait tells all; obstacle courses are
random.) The default grid covers the action ranges, finer where the best gaits are:
Ls 0.2-0.8 m in 7 steps, Hs 0.04-0.16 m, ts 0.5-4 s; 420 gaits.

Values are 'a,b,c' or 'start:stop:count' (both ends included). Writes
<out>/best_constant_<env>.json (every cell, the best per objective, the seeds) and
<out>/grid_<env>.csv; the best is also printed as an evaluate.py policy string. The best
cell maximises the mean --objective (return, distance or mean_speed) over the episodes.

Exit codes: 0 done, 1 bad input, 2 bad command line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from exoped_rl.cli.evaluate import add_episode_arguments, check_episode_arguments


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n\n".join(__doc__.split("\n\n")[1:]),
    )
    parser.add_argument("--env", nargs="+", default=["Exoped-v2"], help="env ids")
    parser.add_argument("--step-length", default="0.2:0.8:7", help="Ls values (m)")
    parser.add_argument("--clearance", default="0.04,0.06,0.08,0.1,0.12,0.16", help="Hs values (m)")
    parser.add_argument(
        "--step-time", default="0.5,0.6,0.7,0.8,1.0,1.2,1.6,2.0,3.0,4.0", help="ts values (s)"
    )
    add_episode_arguments(parser, 1, "seeded episodes per gait")
    parser.add_argument(
        "--objective",
        choices=("return", "distance", "mean_speed"),
        default="return",
        help="what 'best' maximises",
    )
    parser.add_argument("--workers", type=int, default=1, help="parallel processes")
    parser.add_argument("--out", type=Path, default=Path("results/grid"), help="output folder")
    args = parser.parse_args(argv)
    check_episode_arguments(parser, args)
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")

    from exoped_rl.config.validation import ConfigError
    from exoped_rl.grid import describe, grid_search, parse_values, write_grid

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


if __name__ == "__main__":
    sys.exit(main())
