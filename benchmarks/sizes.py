"""Which batch size to pick: env ticks a second and memory of the batched env at each N.

    python -m benchmarks.sizes [--sizes 1 8 32 64 128 256] [--ticks 200] [--repeats 5]

Rates: every N's ``ExopedVectorEnv`` (random actions, autoresets) in one process, measured in
interleaved rounds (``benchmarks.harness``), so that a change of the machine's load moves them
together. Memory: each N in a fresh process, its resident set after building the env and
stepping it ``--ticks`` ticks, less that of a process that imported the same modules and built
nothing; per env, that difference over N.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from collections.abc import Sequence

from benchmarks.batch import env_rate, vector_env
from benchmarks.harness import check_at_least, interleave, machine_info, progress

_HOLD = """
import json, sys, numpy as np, psutil
import exoped_env
from exoped_env.envs.vector import ExopedVectorEnv
n, ticks = int(sys.argv[1]), int(sys.argv[2])
if n:
    venv = ExopedVectorEnv(n)
    venv.reset(seed=0)
    for a in np.random.default_rng(0).uniform(-1, 1, (ticks, n, 3)):
        venv.step(a)
print(json.dumps(psutil.Process().memory_info().rss / 2**20))
"""


def resident_mb(n: int, ticks: int) -> float:
    """RSS (MB) of a fresh process holding an ``ExopedVectorEnv(n)`` (n = 0: none)."""
    out = subprocess.run(
        [sys.executable, "-c", _HOLD, str(n), str(ticks)],
        capture_output=True,
        text=True,
        check=True,
    )
    return float(json.loads(out.stdout.strip().splitlines()[-1]))


def rates(sizes: Sequence[int], ticks: int, repeats: int) -> dict[int, list[float]]:
    """Env ticks/s of every N, in interleaved rounds."""
    contenders = {n: env_rate(vector_env(n), ticks) for n in sizes}
    values = interleave(list(contenders.values()), repeats)
    return {n: values[c.name] for n, c in contenders.items()}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.sizes", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 8, 32, 64, 128, 256])
    parser.add_argument("--ticks", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    check_at_least(parser, 1, sizes=args.sizes, ticks=args.ticks, repeats=args.repeats)
    progress("sizes", f"rates of N in {args.sizes}, {args.repeats} rounds")
    measured = rates(args.sizes, args.ticks, args.repeats)
    progress("sizes", "memory, a fresh process per N")
    base = resident_mb(0, args.ticks)
    lines = [
        f"Machine: {json.dumps(machine_info())}",
        "",
        f"Baseline process (modules imported, no env): {base:.0f} MB",
        "",
        "| N | env ticks/s (median) | rounds | RSS MB | MB per env |",
        "|---:|---:|---|---:|---:|",
    ]
    for n in args.sizes:
        rss = resident_mb(n, args.ticks)
        series = ", ".join(f"{v:,.0f}" for v in measured[n])
        lines.append(
            f"| {n} | {statistics.median(measured[n]):,.0f} | {series} | {rss:.0f} | "
            f"{(rss - base) / n:.2f} |"
        )
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
