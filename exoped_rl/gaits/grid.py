"""Grid search over constant gaits (Ls, Hs, ts): the best fixed walking parameters per env.

Every cell of the grid is the ``constant`` baseline with those parameters, evaluated on the
same seeded episodes as ``exoped_rl.evaluate.evaluation`` (episode ``i`` from
``reset(seed=seed+i)``).
The best cell maximises the mean of ``objective`` (``"return"``, ``"distance"`` or
``"mean_speed"``); ties go to the first cell in grid order. Cells run in parallel worker
processes; the result does not depend on how many.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import multiprocessing
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np

from exoped_rl.config.env_kwargs import check_env_kwargs
from exoped_rl.config.validation import ConfigError
from exoped_rl.evaluate.episodes import METRICS, run_episodes, summarize
from exoped_rl.train.envs import make_env
from exoped_rl.train.provenance import package_versions
from policies import ConstantGait, GaitContext

Objective = Literal["return", "distance", "mean_speed"]
OBJECTIVES: tuple[str, ...] = ("return", "distance", "mean_speed")


class GridResult(NamedTuple):
    """All cells (grid order) with their summaries, and the best cell per objective."""

    env_id: str
    env_kwargs: dict[str, Any]
    episodes: int
    seed: int
    objective: str
    grid: dict[str, list[float]]
    cells: list[dict[str, Any]]
    best: dict[str, Any]
    best_by: dict[str, dict[str, Any]]


def parse_values(text: str) -> list[float]:
    """``"0.2,0.4,0.6"`` or ``"0.2:0.6:3"`` (start:stop:count, both ends included)."""
    try:
        if ":" in text:
            start, stop, count = text.split(":")
            n = int(count)
            if n < 1:
                raise ValueError
            return [round(float(v), 10) for v in np.linspace(float(start), float(stop), n)]
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(
            f"grid values must be 'a,b,c' or 'start:stop:count', got {text!r}"
        ) from None
    if not values:
        raise ConfigError(f"no grid values in {text!r}")
    return values


def policy_spec(step_length: float, clearance: float, step_time: float) -> str:
    """The ``evaluate.py`` policy string of a constant gait."""
    return f"constant:step_length={step_length:g},clearance={clearance:g},step_time={step_time:g}"


def _cell(args: tuple[str, dict[str, Any], int | None, tuple[float, float, float], list[int]]):
    """Worker: evaluate one constant gait on the given seeds, as ``evaluate`` would."""
    env_id, kwargs, max_steps, (ls, hs, ts), seeds = args
    results = run_episodes(
        env_id,
        kwargs,
        None,
        seeds,
        max_episode_steps=max_steps,
        make_policy=lambda venv: ConstantGait(GaitContext.from_env(venv), ls, hs, ts),
    )
    return summarize(results)


def grid_search(
    env_id: str,
    step_lengths: Sequence[float],
    clearances: Sequence[float],
    step_times: Sequence[float],
    *,
    episodes: int = 1,
    seed: int = 0,
    env_kwargs: Mapping[str, Any] | None = None,
    max_episode_steps: int | None = None,
    objective: str = "return",
    workers: int = 1,
) -> GridResult:
    """Evaluate every (Ls, Hs, ts) of the grid; see the module docstring."""
    if objective not in OBJECTIVES:
        raise ConfigError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    if episodes < 1 or workers < 1:
        raise ConfigError(f"episodes and workers must be >= 1, got {episodes}, {workers}")
    kwargs = check_env_kwargs(env_id, env_kwargs or {})
    try:
        probe = make_env(env_id, kwargs, max_episode_steps)
    except (ValueError, TypeError) as e:
        raise ConfigError(f"env kwargs: {e}") from None
    context = GaitContext.from_env(probe)
    probe.close()
    cells = list(itertools.product(step_lengths, clearances, step_times))
    for ls, hs, ts in cells:  # fail before running anything
        try:
            ConstantGait(context, ls, hs, ts)
        except ValueError as e:
            raise ConfigError(f"grid cell (Ls={ls}, Hs={hs}, ts={ts}): {e}") from None
    seeds = list(range(seed, seed + episodes))
    jobs = [(env_id, dict(kwargs), max_episode_steps, cell, seeds) for cell in cells]
    if workers == 1:
        summaries = [_cell(job) for job in jobs]
    else:
        context_mp = multiprocessing.get_context("forkserver")
        with ProcessPoolExecutor(max_workers=workers, mp_context=context_mp) as pool:
            summaries = list(pool.map(_cell, jobs))
    rows = [
        {
            "step_length": ls,
            "clearance": hs,
            "step_time": ts,
            "policy": policy_spec(ls, hs, ts),
            "summary": summary,
        }
        for (ls, hs, ts), summary in zip(cells, summaries, strict=True)
    ]
    best_by = {
        name: max(rows, key=lambda r, n=name: r["summary"][n]["mean"]) for name in OBJECTIVES
    }
    return GridResult(
        env_id=env_id,
        env_kwargs={k: list(v) if isinstance(v, tuple) else v for k, v in kwargs.items()},
        episodes=episodes,
        seed=seed,
        objective=objective,
        grid={
            "step_length": list(step_lengths),
            "clearance": list(clearances),
            "step_time": list(step_times),
        },
        cells=rows,
        best=best_by[objective],
        best_by=best_by,
    )


def write_grid(result: GridResult, out: Path | str) -> list[Path]:
    """``<out>/best_constant_<env id>.json`` (everything) and ``grid_<env id>.csv``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = result._asdict()
    data["seeds"] = list(range(result.seed, result.seed + result.episodes))
    data["versions"] = package_versions()
    json_path = out / f"best_constant_{result.env_id}.json"
    json_path.write_text(json.dumps(data, indent=2) + "\n")
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(
        ["step_length", "clearance", "step_time"]
        + [f"{m}_{s}" for m in METRICS for s in ("mean", "std")]
    )
    for row in result.cells:
        writer.writerow(
            [row["step_length"], row["clearance"], row["step_time"]]
            + [repr(row["summary"][m][s]) for m in METRICS for s in ("mean", "std")]
        )
    csv_path = out / f"grid_{result.env_id}.csv"
    csv_path.write_text(buffer.getvalue())
    return [json_path, csv_path]


def describe(result: GridResult) -> str:
    """A few lines for the terminal: the best cell per objective."""
    lines = [f"{result.env_id}: {len(result.cells)} constant gaits x {result.episodes} episodes"]
    for name, row in result.best_by.items():
        s = row["summary"]
        mark = " (objective)" if name == result.objective else ""
        lines.append(
            f"  best {name}{mark}: Ls={row['step_length']:g} m, Hs={row['clearance']:g} m, "
            f"ts={row['step_time']:g} s -> return {s['return']['mean']:.1f}, "
            f"distance {s['distance']['mean']:.2f} m, falls {int(s['fell']['count'])}, "
            f"trips {s['trips']['mean']:.1f}"
        )
    return "\n".join(lines)
