"""Mean over episodes of each reward term's episode sum, for policies on seeded episodes.

    exoped-study reward-terms --env Exoped-v2 --seed 5000000 --episodes 32 \
        gait_library zero pretrained:Exoped-v2 runs/<run>/checkpoints/step_000000300000/model.zip

Shows where returns differ (tracking against overload, heat, effort...). Each episode i is
one env of a batch reset with seed + i, as in ``exoped_rl.evaluate.episodes.run_episodes``. ``zero``
is the zero action. ``--noise STD [--hold N] [--noise-on 2]`` adds Gaussian noise (action
units, drawn every N ticks, on the given action indices) to each policy's actions: what
exploration of that size costs around it. ``--kwarg parameter_updates=stride`` sets an env
keyword (over a run's own env kwargs).
"""

from __future__ import annotations

from typing import NamedTuple

import gymnasium as gym
import numpy as np

import exoped_env  # noqa: F401  (registers the ids)
from exoped_env.envs.rollout import Step, rollout
from exoped_rl.agents.loading import resolve_policy
from exoped_rl.evaluate.evaluation import policy_on


class Noise(NamedTuple):
    """Gaussian noise added to the actions."""

    std: float = 0.0  # action units
    hold: int = 1  # ticks between draws
    on: tuple[int, ...] = (0, 1, 2)  # action indices
    seed: int = 0


def reward_terms(
    env_id: str,
    spec: str,
    seeds: list[int],
    noise: Noise | None = None,
    env_kwargs: dict | None = None,
) -> dict[str, float]:
    """Mean episode sum of every ``reward_<name>``, of the return and of falls."""
    noise = Noise() if noise is None else noise
    kwargs: dict = {}
    loaded = None
    if spec != "zero":
        single = gym.make(env_id)
        loaded = resolve_policy(spec, single, env_id)
        single.close()
        kwargs = loaded.env_kwargs or {}
    kwargs = {**kwargs, **(env_kwargs or {})}
    n = len(seeds)
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    policy = None if loaded is None else policy_on(loaded, loaded.policy, venv)
    rng = np.random.default_rng(noise.seed)
    eps = np.zeros((n, 3))
    ticks = [0]
    sums: dict[str, np.ndarray] = {}

    def add(step: Step) -> None:
        m = step.live
        items = {k: v for k, v in step.info.items() if k.startswith("reward_")}
        items |= {"return": step.reward, "falls": step.info["fallen"]}
        for k, v in items.items():
            sums.setdefault(k, np.zeros(n))[m] += np.asarray(v, dtype=np.float64)[m]

    def act(obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
        if policy is None:
            actions = np.zeros((n, 3))
        else:
            actions = policy.predict(obs, episode_start=starts, deterministic=True)[0]
        if noise.std > 0.0:
            if ticks[0] % noise.hold == 0:
                eps[:, list(noise.on)] = rng.normal(0.0, noise.std, (n, len(noise.on)))
            actions = np.clip(actions + eps, -1.0, 1.0)
        ticks[0] += 1
        return np.asarray(actions, dtype=np.float32)

    try:
        rollout(venv, act, seeds, add)
    finally:
        venv.close()
    return {k: float(v.mean()) for k, v in sums.items()}
