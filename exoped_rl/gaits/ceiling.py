"""How much any policy could gain on a task: a hindsight search per episode.

A policy sees only the past; a search that may replay one episode (its seed fixes the
patient, the commands and the start) as often as it likes bounds from above what a policy
of the same action set could reach on it. ``hindsight_search`` runs the cross-entropy
method over one offset per stride added to a base policy's actions (the stride interface,
``decision="stride"``; the env gets ``clip(base + scale * offset_k, -1, 1)`` for its k-th
stride): a population of offset sequences side by side in one batched vector env, every
env reset with the episode's seed, the elite's mean and spread the next population's.
Candidate 0 of the first population is the zero offset, i.e. the base itself.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from exoped_env.core.checks import check_integer, check_number
from exoped_env.envs.rollout import Step, rollout
from exoped_rl.agents.residual import compose
from policies import make_baseline


class SearchResult(NamedTuple):
    """One episode's hindsight search."""

    seed: int
    base_return: float  # the base policy's return on the episode (offset 0)
    best_return: float  # the best candidate's
    best_offsets: np.ndarray  # (strides, 3) its offsets, in action units before ``scale``
    curve: list[float]  # the best return so far after each iteration
    episodes: int  # episodes simulated


def episode_returns(
    venv: Any,
    base: Any,
    offsets: np.ndarray,
    seed: int,
    scale: float,
    on_stride: Callable[[np.ndarray, np.ndarray, np.ndarray], None] | None = None,
) -> np.ndarray:
    """The return of each env's episode from ``reset(seed)`` with its row of ``offsets``
    (N, strides, 3) on ``base``'s actions, stride by stride (the last offset held).
    ``on_stride(obs, offset, live)``, when given, sees each stride's first observation, the
    offset about to be applied (N, 3) and which envs are still walking."""
    n, strides = offsets.shape[:2]
    total = np.zeros(n)
    live = np.ones(n, dtype=bool)
    stride = [0]  # the stride about to be walked

    def act(obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
        offset = offsets[:, min(stride[0], strides - 1)]
        if on_stride is not None:
            on_stride(obs, offset, live)
        action, _ = base.predict(obs, episode_start=starts)
        stride[0] += 1
        return compose(action, offset, scale)

    def on_step(step: Step) -> None:
        total[step.live] += step.reward[step.live]
        live[step.done] = False

    rollout(venv, act, [int(seed)] * n, on_step)
    return total


def hindsight_search(
    env_id: str,
    seed: int,
    *,
    base: str = "gait_library",
    population: int = 64,
    iterations: int = 8,
    elite: int = 8,
    strides: int = 30,
    scale: float = 1.0,
    initial_std: float = 0.3,
    min_std: float = 0.02,
    search_seed: int = 0,
    env_kwargs: Mapping[str, Any] | None = None,
) -> SearchResult:
    """The cross-entropy method over per-stride offsets on ``base`` for the episode of
    ``seed`` of ``env_id`` (see the module docstring)."""
    population = check_integer("population", population, 2)
    iterations = check_integer("iterations", iterations, 1)
    elite = check_integer("elite", elite, 1, population)
    strides = check_integer("strides", strides, 1)
    scale = check_number("scale", scale, 0.0, 2.0, low_open=True)
    kwargs = {**dict(env_kwargs or {}), "decision": "stride"}
    venv = gym.make_vec(
        env_id,
        num_envs=population,
        vectorization_mode="vector_entry_point",
        autoreset_mode="NextStep",
        **kwargs,
    )
    rng = np.random.default_rng(search_seed)
    try:
        policy = make_baseline(base, venv)
        mean = np.zeros((strides, 3))
        std = np.full((strides, 3), float(initial_std))
        best_return, best = -np.inf, mean.copy()
        base_return = float("nan")
        curve: list[float] = []
        for it in range(iterations):
            candidates = np.clip(
                mean + std * rng.standard_normal((population, strides, 3)), -1.0, 1.0
            )
            candidates[0] = mean  # the current mean (first: the base itself)
            returns = episode_returns(venv, policy, candidates, seed, scale)
            if it == 0:
                base_return = float(returns[0])
            top = np.argsort(returns)[-elite:]
            if returns[top[-1]] > best_return:
                best_return, best = float(returns[top[-1]]), candidates[top[-1]].copy()
            mean = candidates[top].mean(axis=0)
            std = np.maximum(candidates[top].std(axis=0), min_std)
            curve.append(best_return)
    finally:
        venv.close()
    return SearchResult(int(seed), base_return, best_return, best, curve, population * iterations)
