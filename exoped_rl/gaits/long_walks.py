"""Six minutes of constant gaits across the action ranges: does any walk faster than its plan?

Each gait (Ls, Hs, ts) of a grid over the action ranges walks 18,000 ticks (6 min) from a still
start for patients of each height (BMI 24), all gaits of one height side by side in one
batched vector env, drives' heat and derating in force. Per gait and patient: the distance, the
highest pelvis speed over any 30 s window against the plan's Ls / (2 ts) (the swing foot lands
Ls / 2 ahead each stride of ts), the peak winding, a fall, the arms' work per stride.

    exoped-gaits long-walks [--ticks 18000] [--heights 1.55 1.75 1.95] [--out FILE.csv]
"""

from __future__ import annotations

import csv
import itertools
from pathlib import Path

import numpy as np

from exoped_env.core.actions import step_length_scale
from exoped_env.envs.rollout import Step, rollout
from exoped_env.envs.vector import ExopedVectorEnv

STEP_LENGTHS = (0.3, 0.6, 0.9)  # m, the 1.75 m pilot's (scaled with height)
CLEARANCES = (0.05, 0.15)  # m
STEP_TIMES = (0.7, 1.0, 1.5, 2.5, 4.0)  # s
WINDOW = 1500  # ticks: 30 s


def walk(height: float, ticks: int) -> list[dict[str, float]]:
    """Every gait of the grid for one patient of ``height`` (m), side by side."""
    gaits = np.array(list(itertools.product(STEP_LENGTHS, CLEARANCES, STEP_TIMES)))
    gaits[:, 0] *= step_length_scale(height)
    n = len(gaits)
    venv = ExopedVectorEnv(
        n,
        pilot_height_range=(height, height),
        pilot_bmi_range=(24.0, 24.0),
        speed_command_range=None,
        reset_noise_scale=0.0,
        max_episode_steps=None,
    )
    actions = venv.action_map.to_action(gaits, venv.core.step_length_scale)
    x = np.empty((ticks, n))
    fell = np.zeros(n, dtype=bool)
    peak, arm_work, strides = np.zeros(n), np.zeros(n), np.zeros(n)

    def on_step(step: Step) -> None:
        k, info, alive = step.tick, step.info, step.live
        x[k] = np.where(alive, info["x_position"], x[k - 1] if k else 0.0)
        peak[:] = np.where(alive, np.maximum(peak, info["winding_temperature"].max(1)), peak)
        arm_work[:] += np.where(alive, info.get("arm_work", 0.0), 0.0)
        strides[:] = np.where(alive, info["stride"] + 1.0, strides)
        fell[step.done] = True  # no time limit: an episode ends in a fall

    walked = rollout(venv, lambda obs, starts: actions, 0, on_step, max_ticks=ticks)
    if 0 < walked < ticks:  # every patient fell before the end: held where they fell
        x[walked:] = x[walked - 1]
    venv.close()
    dt = venv.core.dt
    starts = np.arange(0, ticks - WINDOW, 50)
    window_speed = (x[starts + WINDOW] - x[starts]) / (WINDOW * dt)  # (windows, n)
    rows = []
    for i, (ls, hs, ts) in enumerate(gaits.tolist()):
        plan = ls / (2.0 * ts)
        fastest = float(window_speed[:, i].max()) if len(starts) else float("nan")
        rows.append(
            {
                "height": height,
                "step_length": round(ls, 4),
                "clearance": hs,
                "step_time": ts,
                "plan_speed": plan,
                "distance": float(x[-1, i]),
                "fastest_30s": fastest,
                "ratio": fastest / plan if plan > 0 else float("nan"),
                "peak_winding": float(peak[i]),
                "fell": bool(fell[i]),
                "arm_work_per_stride": float(arm_work[i] / max(strides[i], 1.0)),
            }
        )
    return rows


def write_csv(rows: list[dict[str, float]], out: Path) -> Path:
    """Every walk of ``rows`` as a CSV row."""
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return out


def summary(rows: list[dict[str, float]]) -> list[str]:
    """A few lines for the terminal: falls, the fastest 30 s against the plan, arm work."""
    moving = [r for r in rows if r["plan_speed"] > 0]
    worst = max(moving, key=lambda r: r["ratio"])
    return [
        f"walks: {len(rows)}, falls: {sum(r['fell'] for r in rows)}",
        f"highest 30 s speed / plan: {worst['ratio']:.3f} (height {worst['height']} m, "
        f"Ls {worst['step_length']} Hs {worst['clearance']} ts {worst['step_time']})",
        f"above 1.1: {sum(r['ratio'] > 1.1 for r in moving)}",
        f"largest arm work per stride: {max(r['arm_work_per_stride'] for r in rows):.2f} J",
    ]
