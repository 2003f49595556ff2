"""Learning from search: a policy fitted to the hindsight search's per-stride choices.

On ``episodes`` training episodes the hindsight search (``exoped_rl.gaits.ceiling``: the
cross-entropy method over one offset per stride on the base, replaying the episode) finds a
good offset sequence. Replayed, each stride gives a label: the features the policy would
see at its first tick and the offset the search chose. A ridge regression of the offsets on
the normalised features is the policy the population search then improves. The search may
use the future of its episode (the commands to come); the regression can only use the
present, so the fit is what a policy can keep of it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from exoped_rl.gaits.ceiling import episode_returns, hindsight_search
from exoped_rl.search.policy import LinearResidualPolicy
from policies import make_baseline


def stride_labels(
    env_id: str,
    env_kwargs: dict[str, Any],
    base: str,
    seed: int,
    offsets: np.ndarray,
    scale: float,
    max_episode_steps: int | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """The observations at each stride's first tick of the episode of ``seed`` replayed with
    ``offsets`` (strides, 3) on ``base`` in the stride interface, the offset of each stride
    (the last one held, as the search does) and the episode's return:
    ``(strides walked, n_obs)``, ``(.., 3)``, a number."""
    kwargs = {**env_kwargs, "decision": "stride"}
    if max_episode_steps is not None:
        kwargs["max_episode_ticks"] = int(max_episode_steps)
    venv = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point", **kwargs)
    seen: list[np.ndarray] = []
    chosen: list[np.ndarray] = []

    def record(obs: np.ndarray, offset: np.ndarray, live: np.ndarray) -> None:
        seen.append(obs[0].copy())
        chosen.append(offset[0].copy())

    try:
        policy = make_baseline(base, venv)
        returns = episode_returns(venv, policy, offsets[None], seed, scale, on_stride=record)
        total = float(returns[0])
    finally:
        venv.close()
    return np.array(seen), np.array(chosen), total


def fit_to_search(
    policy: LinearResidualPolicy,
    env_id: str,
    env_kwargs: dict[str, Any],
    base: str,
    scale: float,
    seeds: Sequence[int],
    population: int = 32,
    iterations: int = 4,
    ridge: float = 1.0,
    max_episode_steps: int | None = None,
) -> dict[str, float]:
    """Set ``policy`` (its statistics and its ``W``, ``b``) to the ridge fit of the hindsight
    search's offsets on ``seeds``; returns what the searches found (their mean gain over the
    base and the number of labels)."""
    features, targets, gains = [], [], []
    kwargs = dict(env_kwargs)
    if max_episode_steps is not None:
        kwargs["max_episode_ticks"] = int(max_episode_steps)
    for seed in seeds:
        found = hindsight_search(
            env_id,
            int(seed),
            base=base,
            population=population,
            iterations=iterations,
            elite=max(2, population // 8),
            scale=scale,
            search_seed=int(seed),
            env_kwargs=kwargs,
        )
        gains.append(found.best_return - found.base_return)
        obs, offsets, _ = stride_labels(
            env_id, env_kwargs, base, int(seed), found.best_offsets, scale, max_episode_steps
        )
        features.append(policy.features(obs))
        targets.append(offsets)
    x, y = np.concatenate(features), np.clip(np.concatenate(targets), -1.0, 1.0)
    policy.update_statistics(x.sum(axis=0), (x * x).sum(axis=0), float(len(x)))
    z = policy.normalise_features(x)
    design = np.hstack([z, np.ones((len(z), 1))])
    penalty = ridge * np.eye(design.shape[1])
    penalty[-1, -1] = 0.0  # the bias is not shrunk
    solution = np.linalg.solve(design.T @ design + penalty, design.T @ y)  # (d + 1, 3)
    policy.set_flat(np.concatenate([solution[:-1].T.ravel(), solution[-1]]))
    return {"search_gain": float(np.mean(gains)), "labels": float(len(x))}
