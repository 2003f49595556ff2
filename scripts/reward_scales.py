"""Reward terms summed over a 20 s episode of Exoped-v2 for a few gaits (README's scale table).

python scripts/reward_scales.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from exoped_env.core.gait_params import GaitParams
from exoped_env.envs.exoped import ExopedEnv  # noqa: E402

TERMS = ("progress", "smoothness", "effort", "heat", "overload", "slip", "fall")


def run(env: ExopedEnv, policy, ticks: int = 1000, seed: int = 0):
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    total, sums = 0.0, dict.fromkeys(TERMS, 0.0)
    for k in range(ticks):
        _, reward, terminated, _, info = env.step(policy(k, rng))
        total += reward
        for name in TERMS:
            sums[name] += info[f"reward_{name}"]
        if terminated:
            break
    return total, sums, k + 1, info["x_position"], float(np.max(info["winding_temperature"]))


def main() -> int:
    env = ExopedEnv(pilot_height=1.75)  # the reference pilot: the action map's scale is 1

    def constant(ls: float, hs: float, ts: float):
        action = np.clip(env.action_map.to_action(GaitParams(ls, hs, ts)), -1.0, 1.0)
        return lambda k, rng: action

    def jitter(k, rng):
        ts = 0.5 if k % 2 else 4.0
        return np.clip(env.action_map.to_action(GaitParams(0.6, 0.1, ts)), -1.0, 1.0)

    cases = {
        "stepping in place (0, 0.02, 4.0)": constant(0.0, 0.02, 4.0),
        "(0.6, 0.1, 2.0)": constant(0.6, 0.1, 2.0),
        "(0.6, 0.1, 1.2)": constant(0.6, 0.1, 1.2),
        "best constant gait of the grid (0.8, 0.1, 1.2)": constant(0.8, 0.1, 1.2),
        "v0's best gait (0.8, 0.06, 0.7)": constant(0.8, 0.06, 0.7),
        "fastest of the ranges (0.8, 0.2, 0.5)": constant(0.8, 0.2, 0.5),
        "random actions": lambda k, rng: rng.uniform(-1.0, 1.0, 3),
        "ts alternating 0.5 / 4.0 s every tick": jitter,
    }
    print("| gait | return | ticks | distance m | peak winding C | " + " | ".join(TERMS) + " |")
    for name, policy in cases.items():
        total, sums, ticks, x, hot = run(env, policy)
        terms = " | ".join(f"{sums[t]:.1f}" for t in TERMS)
        print(f"| {name} | {total:.1f} | {ticks} | {x:.2f} | {hot:.0f} | {terms} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
