"""The physics step decided by measurement: a coarser ``physics_dt`` against 1 ms.

    python -m benchmarks.physics_step [--dt 0.002] [--episodes 100] [--heights H ...] [--out F]

Runs the checks registered in ``docs/physics_step.md`` (written before the first run): the
baselines on the same episodes at 1 ms and at ``--dt``, the 10-metre and six-minute walk
tests of ``speed_matched_library`` per height, and the drives (the speed-torque line, the
current's chatter, finite states). Prints every check with both values and its verdict, and
the speed of the bare physics at both steps. Exit code 0 whatever the verdict (it is a
measurement, not a test).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from benchmarks.harness import check_at_least, publish

REFERENCE_DT = 0.001  # s
SEED = 3_000_000  # episodes no study uses
BASELINES = ("speed_matched_library", "experiment2", "scaling")
WALK_TEST_POLICY = "speed_matched_library"
DRIVE_EPISODES = 5


class Check(NamedTuple):
    what: str
    reference: float
    coarse: float
    limit: str
    holds: bool


def _mean(episodes: Sequence[Any], metric: str) -> float:
    return float(np.mean([e.metrics[metric] for e in episodes]))


def _relative(limit: float) -> Callable[[float, float], bool]:
    return lambda a, b: abs(b - a) <= limit * abs(a)


def _absolute(limit: float) -> Callable[[float, float], bool]:
    return lambda a, b: abs(b - a) <= limit


def episode_checks(name: str, ref: Sequence[Any], coarse: Sequence[Any]) -> list[Check]:
    """The per-baseline rows of docs/physics_step.md."""
    returns = np.array([e.metrics["return"] for e in ref])
    se = float(returns.std(ddof=1) / math.sqrt(len(returns)))
    out = [
        Check(
            f"{name}: mean return",
            _mean(ref, "return"),
            _mean(coarse, "return"),
            f"within 1 SE ({se:.2f})",
            abs(_mean(coarse, "return") - _mean(ref, "return")) <= se,
        ),
        Check(
            f"{name}: falls",
            sum(e.metrics["fell"] for e in ref),
            sum(e.metrics["fell"] for e in coarse),
            "no more",
            sum(e.metrics["fell"] for e in coarse) <= sum(e.metrics["fell"] for e in ref),
        ),
    ]
    rows = (
        ("tracking_rms", "joint tracking RMS deg", "within 10 %", _relative(0.10)),
        ("peak_winding", "peak winding deg C", "within 2 C", _absolute(2.0)),
        ("hip_torque_ratio", "RMS hip torque / rating", "within 5 %", _relative(0.05)),
        ("knee_torque_ratio", "RMS knee torque / rating", "within 5 %", _relative(0.05)),
        ("at_torque_limit", "share of steps at a limit", "within 0.02", _absolute(0.02)),
        ("mean_speed", "mean walking speed m/s", "within 3 %", _relative(0.03)),
    )
    for metric, what, limit, holds in rows:
        a, b = _mean(ref, metric), _mean(coarse, metric)
        out.append(Check(f"{name}: {what}", a, b, limit, holds(a, b)))
    a, b = _mean(ref, "slip"), _mean(coarse, "slip")
    slip_ok = _relative(0.10)(a, b) or _absolute(0.005)(a, b)
    out.append(Check(f"{name}: foot slip m", a, b, "within 10 % or 5 mm", slip_ok))
    return out


def walk_test_checks(ref: dict[str, list], coarse: dict[str, list]) -> list[Check]:
    out = []
    for protocol, field in (("10mwt", "speed"), ("6mwt", "distance")):
        for r, c in zip(ref[protocol], coarse[protocol], strict=True):
            a, b = float(getattr(r, field)), float(getattr(c, field))
            out.append(
                Check(
                    f"{protocol} {field}, {r.height:.2f} m",
                    a,
                    b,
                    "within 3 %",
                    math.isfinite(a) and math.isfinite(b) and _relative(0.03)(a, b),
                )
            )
        falls_a = sum(r.fell for r in ref[protocol])
        falls_b = sum(c.fell for c in coarse[protocol])
        out.append(Check(f"{protocol} falls", falls_a, falls_b, "no more", falls_b <= falls_a))
    return out


def drive_record(dt: float, episodes: int) -> dict[str, float]:
    """The drives under ``speed_matched_library`` in single envs: the largest excess over the
    speed-torque line (N m), the RMS change of the motor current over 2 ms (A), whether every
    state stayed finite."""
    import gymnasium as gym

    from exoped_env.core.actuators import torque_limits
    from exoped_env.core.drive_data import DriveParams
    from policies import make_baseline

    drive = DriveParams()
    excess, changes, finite = -np.inf, [], True
    every = max(1, round(0.002 / dt))  # substeps per 2 ms
    for k in range(episodes):
        env = gym.make("Exoped-v2", physics_dt=dt)  # its time limit ends the episode
        policy = make_baseline(WALK_TEST_POLICY, env)
        obs, _ = env.reset(seed=SEED + k)
        current = []
        while True:
            action, _ = policy.predict(obs[None], deterministic=True)
            obs, _, terminated, truncated, _ = env.step(action[0])
            tick = env.unwrapped.last_tick
            lower, upper = torque_limits(tick.joint_velocity, drive)
            excess = max(excess, float(np.maximum(tick.torque - upper, lower - tick.torque).max()))
            current.append(tick.current.reshape(-1, 4))
            finite &= bool(np.isfinite(tick.current).all() and np.isfinite(obs).all())
            if terminated or truncated:
                break
        series = np.concatenate(current)[::every]
        changes.append(np.diff(series, axis=0))
        env.close()
    change = np.concatenate(changes)
    return {
        "line_excess": excess,
        "current_change_rms": float(np.sqrt(np.mean(change**2))),
        "finite": float(finite),
    }


def drive_checks(ref: dict[str, float], coarse: dict[str, float]) -> list[Check]:
    tol = 1e-6  # N m: round-off of the line and of MuJoCo's clamp
    return [
        Check(
            "speed-torque line: largest excess N m",
            ref["line_excess"],
            coarse["line_excess"],
            f"<= {tol:g}",
            coarse["line_excess"] <= tol,
        ),
        Check(
            "motor current change over 2 ms, RMS A",
            ref["current_change_rms"],
            coarse["current_change_rms"],
            "within 20 %",
            _relative(0.20)(ref["current_change_rms"], coarse["current_change_rms"]),
        ),
        Check(
            "states finite in every episode",
            ref["finite"],
            coarse["finite"],
            "holds",
            coarse["finite"] == 1.0,
        ),
    ]


def bare_physics_rate(dt: float, ticks: int = 300, n: int = 32) -> float:
    """Env ticks per second of the bare batched physics at ``dt`` (20 ms ticks), after one
    warm-up measurement."""
    from benchmarks.batch import bare_rate, vector_env

    venv = vector_env(n, physics_dt=dt)
    contender = bare_rate(venv.core, ticks)
    contender.measure()
    rate = contender.measure()
    venv.close()
    return rate


def measure(dt: float, episodes: int, heights: Sequence[float]) -> dict[str, Any]:
    from exoped_rl.evaluate.episodes import run_episodes
    from exoped_rl.evaluate.walk_tests import six_minute_walk, ten_metre_walk
    from policies import make_baseline

    seeds = list(range(SEED, SEED + episodes))
    out: dict[str, Any] = {"episodes": {}}
    for name in BASELINES:
        t = time.perf_counter()
        out["episodes"][name] = run_episodes(
            "Exoped-v2",
            {"physics_dt": dt},
            None,
            seeds,
            make_policy=lambda venv, s=name: make_baseline(s, venv),
        )
        print(f"  dt {dt * 1e3:g} ms, {name}: {time.perf_counter() - t:.0f} s", flush=True)
    kwargs = {"physics_dt": dt}
    out["walk_tests"] = {
        "10mwt": ten_metre_walk("Exoped-v2", WALK_TEST_POLICY, heights, env_kwargs=kwargs),
        "6mwt": six_minute_walk("Exoped-v2", WALK_TEST_POLICY, heights, env_kwargs=kwargs),
    }
    print(f"  dt {dt * 1e3:g} ms: walk tests done", flush=True)
    out["drives"] = drive_record(dt, DRIVE_EPISODES)
    return out


def report(dt: float, episodes: int, heights: Sequence[float]) -> tuple[str, bool]:
    ref, coarse = measure(REFERENCE_DT, episodes, heights), measure(dt, episodes, heights)
    checks: list[Check] = []
    for name in BASELINES:
        checks += episode_checks(name, ref["episodes"][name], coarse["episodes"][name])
    checks += walk_test_checks(ref["walk_tests"], coarse["walk_tests"])
    checks += drive_checks(ref["drives"], coarse["drives"])
    rates = [bare_physics_rate(REFERENCE_DT), bare_physics_rate(dt)]
    lines = [
        f"physics_dt {dt * 1e3:g} ms against {REFERENCE_DT * 1e3:g} ms, {episodes} paired "
        f"episodes per baseline (seeds {SEED}-{SEED + episodes - 1})",
        "",
        f"| check | {REFERENCE_DT * 1e3:g} ms | {dt * 1e3:g} ms | must | holds |",
        "|---|---:|---:|---|---|",
    ]
    for c in checks:
        lines.append(
            f"| {c.what} | {c.reference:.4g} | {c.coarse:.4g} | {c.limit} | "
            f"{'yes' if c.holds else '**no**'} |"
        )
    every = all(c.holds for c in checks)
    broke = [c.what for c in checks if not c.holds]
    lines += [
        "",
        f"Bare batched physics, N = 32: {rates[0]:,.0f} env ticks/s at "
        f"{REFERENCE_DT * 1e3:g} ms, {rates[1]:,.0f} at {dt * 1e3:g} ms "
        f"({rates[1] / rates[0]:.2f} x).",
        "",
        "Verdict: every check holds."
        if every
        else f"Verdict: {len(broke)} of {len(checks)} checks fail: " + "; ".join(broke) + ".",
    ]
    return "\n".join(lines) + "\n", every


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.physics_step", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--dt", type=float, default=0.002, help="the coarser step, s")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument(
        "--heights", type=float, nargs="+", help="walk-test heights, m (default: 1.55-1.95)"
    )
    parser.add_argument("--out", type=Path, help="also write the report here (Markdown)")
    args = parser.parse_args(argv)
    if not (REFERENCE_DT < args.dt <= 0.01):
        parser.error(f"--dt must be in ({REFERENCE_DT}, 0.01] s, got {args.dt}")
    check_at_least(parser, 2, episodes=args.episodes)
    import exoped_env  # noqa: F401  (registers the ids)
    from exoped_rl.evaluate.walk_tests import DEFAULT_HEIGHTS

    text, _ = report(args.dt, args.episodes, args.heights or DEFAULT_HEIGHTS)
    publish(text, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
