"""What every benchmark here shares: contenders measured interleaved, goals as paired ratios,
the machine a run measured, and the Markdown report.

A machine shared with other work changes speed from one second to the next. So every
contender of a measurement runs in one process, in rounds (A B C, A B C, ...) after warm-up
rounds, and a goal is the median of per-round ratios of two contenders measured back to
back: a change of load moves numerator and denominator together.
"""

from __future__ import annotations

import datetime
import gc
import importlib.metadata
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

VERSIONED = ("numpy", "mujoco", "gymnasium", "stable_baselines3", "torch")


class Contender(NamedTuple):
    """One measured thing: ``measure()`` does the work once and returns the value."""

    name: str
    description: str
    unit: str
    measure: Callable[[], float]


class Goal(NamedTuple):
    """A goal: ``measured`` compared with ``target`` (``>=`` or ``<=``)."""

    key: str
    description: str
    measured: float
    comparison: str
    target: float

    @property
    def passed(self) -> bool:
        if not math.isfinite(self.measured):
            return False
        if self.comparison == ">=":
            return self.measured >= self.target
        return self.measured <= self.target


def interleave(
    contenders: Sequence[Contender], repeats: int, warmup: int = 1
) -> dict[str, list[float]]:
    """Run ``warmup`` rounds of every contender, then ``repeats`` rounds; values per name.

    Rounds go A B C, A B C, ...: each round measures every contender once, back to back.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    for _ in range(warmup):
        for contender in contenders:
            contender.measure()
    values: dict[str, list[float]] = {c.name: [] for c in contenders}
    for _ in range(repeats):
        for contender in contenders:
            gc.collect()
            values[contender.name].append(float(contender.measure()))
    return values


def loop_rate(step: Callable[[Any], object], inputs: Sequence[Any], per_call: float) -> float:
    """Units per second of ``step`` called on each of ``inputs`` in turn, ``per_call`` units
    a call (env steps of all envs, simulated seconds): the timed loop of a rate contender."""
    start = time.perf_counter()
    for item in inputs:
        step(item)
    return len(inputs) * per_call / (time.perf_counter() - start)


def paired_ratio(numerator: Sequence[float], denominator: Sequence[float]) -> float:
    """Median of the per-round ratios (pairs measured back to back)."""
    if len(numerator) != len(denominator) or not numerator:
        raise ValueError(
            f"need two equally long, non-empty series, got {len(numerator)} and "
            f"{len(denominator)} values"
        )
    pairs = zip(numerator, denominator, strict=True)
    return statistics.median(a / b if b else math.inf for a, b in pairs)


def record(
    results: dict[str, Any], contenders: Sequence[Contender], repeats: int, warmup: int
) -> dict[str, list[float]]:
    """``interleave`` the contenders and enter each one's series and median in ``results``."""
    values = interleave(contenders, repeats, warmup)
    for c in contenders:
        results[c.name] = {
            "description": c.description,
            "unit": c.unit,
            "median": statistics.median(values[c.name]),
            "values": values[c.name],
        }
    return values


def check_at_least(parser: Any, minimum: int, **values: int | Sequence[int]) -> None:
    """``parser.error`` naming the option (``ticks`` for ``--ticks``) whose value (or one of
    whose values) is below ``minimum``."""
    for key, value in values.items():
        for v in value if isinstance(value, Sequence) else (value,):
            if v < minimum:
                parser.error(f"--{key} must be at least {minimum}, got {v}")


def publish(text: str, out: Path | None) -> None:
    """Print a command's report, and write it to ``out`` too if given."""
    print(text)
    if out is not None:
        out.write_text(text)


def progress(tag: str, message: str) -> None:
    """A progress line on stderr (the report goes to stdout)."""
    print(f"[{tag}] {message}", file=sys.stderr, flush=True)


def machine_info() -> dict[str, Any]:
    """The machine and software a run measured."""
    import psutil

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {}
    for package in VERSIONED:
        try:
            versions[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            versions[package] = "not installed"
    root = Path(__file__).resolve().parents[1]
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain"], cwd=root, capture_output=True, text=True
        ).stdout.strip()
        commit = f"{commit}{' (uncommitted changes)' if dirty else ''}" if commit else "unknown"
    except OSError:
        commit = "unknown"
    return {
        "cpu": cpu,
        "logical_cores": os.cpu_count(),
        "physical_cores": psutil.cpu_count(logical=False),
        "memory_gb": round(psutil.virtual_memory().total / 1024**3, 1),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "os": platform.platform(),
        "python": platform.python_version(),
        "versions": versions,
        "commit": commit,
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
    }


def format_report(report: dict[str, Any]) -> str:
    """The report as Markdown: the machine, every measurement with its rounds, the goals."""
    lines = [
        f"Machine: {json.dumps(report['machine'])}",
        "",
        "| measurement | median | unit | rounds |",
        "|---|---:|---|---|",
    ]
    for r in report["results"].values():
        values = ", ".join(f"{v:,.0f}" if v >= 100 else f"{v:.3g}" for v in r["values"])
        lines.append(f"| {r['description']} | {r['median']:,.1f} | {r['unit']} | {values} |")
    lines += ["", "| goal | measured | target | result |", "|---|---:|---|---|"]
    for g in report["goals"]:
        lines.append(
            f"| {g['description']} | {g['measured']:.3g} | {g['comparison']} "
            f"{g['target']:g} | {'PASS' if g['passed'] else 'FAIL'} |"
        )
    return "\n".join(lines)
