"""Reward terms summed over a 20 s episode of Exoped-v2 for a few gaits (README's scale table).

exoped-gaits reward-scales
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from exoped_env import MAX_EPISODE_STEPS
from exoped_env.core.body import REFERENCE_HEIGHT
from exoped_env.core.gait_params import GaitParams
from exoped_env.envs.exoped import ExopedEnv
from exoped_env.envs.rollout import Step, rollout

#: ``policy(tick, rng) -> action``
Policy = Callable[[int, np.random.Generator], np.ndarray]


def run(
    env: ExopedEnv, policy: Policy, ticks: int = MAX_EPISODE_STEPS, seed: int = 0
) -> tuple[float, dict[str, float], int, float, float]:
    """One episode of ``env`` from ``reset(seed)`` driven by ``policy`` for at most ``ticks``:
    its return, the sum of each term of the env's reward (``reward_<name>`` of its info, by
    name), its length (ticks), the pelvis x at its end (m) and the hottest winding then (deg C)."""
    rng = np.random.default_rng(seed)
    total, sums = [0.0], {}
    last: dict[str, np.ndarray] = {}

    def act(obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
        return policy(tick[0], rng)

    def on_step(step: Step) -> None:
        total[0] += step.reward[0]
        for key, value in step.info.items():
            if key.startswith("reward_"):
                name = key.removeprefix("reward_")
                sums[name] = sums.get(name, 0.0) + value[0]
        last.update(step.info)
        tick[0] += 1

    tick = [0]
    length = rollout(env, act, seed, on_step, max_ticks=ticks)
    hot = float(np.max(last["winding_temperature"][0]))
    return total[0], sums, length, last["x_position"][0], hot


def cases(env: ExopedEnv) -> dict[str, Policy]:
    """The gaits of the table, by row label."""

    def constant(ls: float, hs: float, ts: float) -> Policy:
        action = np.clip(env.action_map.to_action(GaitParams(ls, hs, ts)), -1.0, 1.0)
        return lambda k, rng: action

    def jitter(k: int, rng: np.random.Generator) -> np.ndarray:
        ts = 0.5 if k % 2 else 4.0
        return np.clip(env.action_map.to_action(GaitParams(0.6, 0.1, ts)), -1.0, 1.0)

    return {
        "stepping in place (0, 0.02, 4.0)": constant(0.0, 0.02, 4.0),
        "(0.6, 0.1, 2.0)": constant(0.6, 0.1, 2.0),
        "(0.6, 0.1, 1.2)": constant(0.6, 0.1, 1.2),
        "best constant gait of the grid (0.8, 0.1, 1.2)": constant(0.8, 0.1, 1.2),
        "v0's best gait (0.8, 0.06, 0.7)": constant(0.8, 0.06, 0.7),
        "fastest of the ranges (0.8, 0.2, 0.5)": constant(0.8, 0.2, 0.5),
        "random actions": lambda k, rng: rng.uniform(-1.0, 1.0, 3),
        "ts alternating 0.5 / 4.0 s every tick": jitter,
    }


def scale_table() -> tuple[list[str], list[list[str]]]:
    """Header and rows of the table: a row per gait of ``cases`` on the reference pilot."""
    env = ExopedEnv(pilot_height=REFERENCE_HEIGHT)  # the action map's scale is 1 for it
    rows, terms = [], None
    for name, policy in cases(env).items():
        total, sums, ticks, x, hot = run(env, policy)
        terms = list(sums) if terms is None else terms
        rows.append(
            [name, f"{total:.1f}", str(ticks), f"{x:.2f}", f"{hot:.0f}"]
            + [f"{sums[t]:.1f}" for t in terms]
        )
    env.close()
    return ["gait", "return", "ticks", "distance m", "peak winding C", *(terms or [])], rows
