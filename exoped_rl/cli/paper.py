"""Write the paper's planner and walking-pattern figures as PNG files.

    exoped-paper [--out figures/paper] [--height 1.75] [--simulate]
    python reproduce_paper.py [...]        (the same, from a checkout)

Figs. 10-16 and 21-23 and the planned joint angles of both experiments
(``exoped_rl.paper.figures.reproduce``); ``--simulate`` also drives both experiments through
``Exoped-v2`` and writes the paper's per-joint figures (Figs. 17-20 and 24-27) from the
simulation, and prints a table of how well the exoskeleton followed them
(``exoped_rl.paper.figures.simulate``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from exoped_env.core.body import REFERENCE_HEIGHT
from exoped_rl.paper.figures import reproduce, simulate


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("figures/paper"), help="output folder")
    parser.add_argument("--height", type=float, default=REFERENCE_HEIGHT, help="pilot height (m)")
    parser.add_argument(
        "--simulate",
        action="store_true",
        help="also drive both experiments through Exoped-v2 (Figs. 17-20, 24-27, a table)",
    )
    args = parser.parse_args(argv)
    for path in reproduce(args.out, args.height):
        print(path)
    if args.simulate:
        paths, rows = simulate(args.out)
        for path in paths:
            print(path)
        print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
