"""Where one batch tick spends its time: cProfile of ``ExopedBatch.step`` at several N.

    python -m benchmarks.profile_tick [--sizes 1 32 128] [--ticks 400] [--top 25]
        [--env Exoped-v2] [--out profile.md]

For each N it builds the batched env (``ExopedVectorEnv``), warms it up, then profiles
``--ticks`` ticks of random actions (autoresets included) and prints, per tick: the wall time,
the share spent inside MuJoCo's batch step (``mujoco.batch``), the number of Python-level
function calls (cProfile's count: numpy functions and methods called from Python, not the
ufuncs behind operators), and the functions that cost most by own time, grouped by module of
the package. Profiling adds overhead to every Python call, so the per-tick times here are
above the benchmark's; what counts is their split, and how it changes with N (what does not
grow with N is the tick's fixed cost).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from benchmarks.harness import check_at_least, publish


def _where(filename: str) -> str:
    """The part of the code a profiled function belongs to."""
    if "exoped_env" in filename:
        part = filename.split("exoped_env/", 1)[1]
        return "exoped_env/" + part.rsplit("/", 1)[0] if "/" in part else "exoped_env"
    if "numpy" in filename:
        return "numpy (Python)"
    if "mujoco" in filename:
        return "mujoco (Python)"
    if filename.startswith("~") or filename == "<built-in>":
        return "C functions called from Python"
    return "other"


def profile(env_id: str, n: int, ticks: int, seed: int = 0) -> tuple[pstats.Stats, float]:
    """cProfile of ``ticks`` steps of an ``ExopedVectorEnv`` of ``n`` envs; its wall time."""
    import gymnasium as gym

    venv = gym.make_vec(env_id, num_envs=n)
    venv.reset(seed=seed)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, (ticks + 50, n, *venv.single_action_space.shape))
    for a in actions[:50]:  # warm-up: caches, first resets
        venv.step(a)
    profiler = cProfile.Profile()
    start = time.perf_counter()
    profiler.enable()
    for a in actions[50:]:
        venv.step(a)
    profiler.disable()
    wall = time.perf_counter() - start
    venv.close()
    return pstats.Stats(profiler), wall


def report(env_id: str, n: int, ticks: int, top: int) -> str:
    stats, wall = profile(env_id, n, ticks)
    raw = stats.stats  # {(file, line, name): (primitive calls, calls, own, cumulative, callers)}
    calls = sum(v[1] for v in raw.values())
    physics = sum(v[2] for k, v in raw.items() if "mujoco" in k[0] or "mujoco" in k[2])
    own = sum(v[2] for v in raw.values())
    groups: dict[str, float] = defaultdict(float)
    for (filename, _, _), v in raw.items():
        groups[_where(filename)] += v[2]
    lines = [
        f"## N = {n}: {ticks} ticks",
        "",
        f"- wall time per tick (profiled): {1e3 * wall / ticks:.3f} ms, "
        f"{1e6 * wall / ticks / n:.1f} us per env tick",
        f"- inside MuJoCo (own time of its functions): {100 * physics / max(own, 1e-12):.1f} %",
        f"- Python-level calls per tick: {calls / ticks:,.0f}",
        "",
        "| part | own time per tick (ms) | share |",
        "|---|---:|---:|",
    ]
    for part, t in sorted(groups.items(), key=lambda kv: -kv[1]):
        lines.append(f"| {part} | {1e3 * t / ticks:.3f} | {100 * t / max(own, 1e-12):.1f} % |")
    lines += [
        "",
        "| function | calls per tick | own ms per tick | cumulative ms per tick |",
        "|---|---:|---:|---:|",
    ]
    ranked = sorted(raw.items(), key=lambda kv: -kv[1][2])[:top]
    for (filename, line, name), v in ranked:
        short = filename.split("site-packages/")[-1].split("/work/")[-1]
        where = f"{short}:{line} {name}" if line else name
        lines.append(
            f"| `{where}` | {v[1] / ticks:.1f} | {1e3 * v[2] / ticks:.4f} | "
            f"{1e3 * v[3] / ticks:.4f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.profile_tick", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 32, 128])
    parser.add_argument("--ticks", type=int, default=400)
    parser.add_argument("--top", type=int, default=25)
    parser.add_argument("--env", default="Exoped-v2")
    parser.add_argument("--out", type=Path, help="also write the report here (Markdown)")
    args = parser.parse_args(argv)
    check_at_least(parser, 1, ticks=args.ticks, top=args.top, sizes=args.sizes)
    import exoped_env  # noqa: F401  (registers the ids)

    text = f"# One batch tick of {args.env}, profiled\n\n" + "\n".join(
        report(args.env, n, args.ticks, args.top) for n in args.sizes
    )
    publish(text, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
