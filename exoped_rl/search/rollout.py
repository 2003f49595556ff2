"""Paired episodes: every candidate of a generation on the same training episodes, all side by
side in one batched env, each candidate's action decided at its stride's first tick and held."""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from exoped_rl.agents.stride_policy import PerStride
from exoped_rl.search.policy import LinearResidualPolicy, residual_actions
from exoped_rl.train.vec_env import ExopedVecEnv


class _Candidates:
    """Row ``i`` of the batch acts with candidate ``i // episodes`` (SB3's ``predict``)."""

    def __init__(self, policy: LinearResidualPolicy, thetas: np.ndarray, episodes: int) -> None:
        self.policy = policy
        w, b = policy.split(thetas)
        self.weights, self.bias = np.repeat(w, episodes, axis=0), np.repeat(b, episodes, axis=0)

    def predict(self, obs: np.ndarray, **_: Any) -> tuple[np.ndarray, None]:
        x = self.policy.normalise(obs)
        return residual_actions(x, self.weights, self.bias).astype(np.float32), None


def exoped_vec_env(venv: VecEnv) -> ExopedVecEnv:
    """The ``ExopedVecEnv`` under ``venv``'s wrappers (ValueError if there is none)."""
    inner: Any = venv
    while not isinstance(inner, ExopedVecEnv):
        inner = getattr(inner, "venv", None)
        if inner is None:
            raise ValueError("the paired search needs the batched env (env.vec_env: batched)")
    return inner


def paired_returns(
    venv: VecEnv,
    policy: LinearResidualPolicy,
    thetas: np.ndarray,
    seeds: np.ndarray,
    on_step: Any = None,
) -> tuple[np.ndarray, dict[str, Any]] | None:
    """The return of each candidate (rows of flat parameters ``thetas``) on each episode of
    ``seeds``, all side by side in ``venv`` (a batched env of ``len(thetas) x len(seeds)``
    envs, row ``c K + k`` candidate ``c`` on episode ``k``): ``(len(thetas), len(seeds))``.

    Each candidate's action is asked at its stride's first tick and held (``PerStride``);
    every env runs until its first episode ends. Also returns the sums of the policy's
    features over the ticks run (for its statistics) and the decisions taken. ``on_step()``
    is called after every tick; if it returns False the rollout stops and None is returned.
    """
    n = venv.num_envs
    if len(thetas) * len(seeds) != n:
        raise ValueError(f"{len(thetas)} candidates x {len(seeds)} episodes != {n} envs")
    batch = exoped_vec_env(venv)
    batch.seed_each(np.tile(np.asarray(seeds, dtype=np.int64), len(thetas)))
    obs = venv.reset()
    core = batch.venv.core
    agent = PerStride(_Candidates(policy, thetas, len(seeds)), batch.venv)
    returns = np.zeros(n)
    running = np.ones(n, dtype=bool)
    d = policy.weights.shape[1]
    total, squares, count = np.zeros(d), np.zeros(d), 0.0
    decisions = 0
    while running.any():
        live = policy.features(obs[running])
        total += live.sum(axis=0)
        squares += (live * live).sum(axis=0)
        count += len(live)
        asked = core.stride_start.copy()
        decisions += int(np.count_nonzero(running & asked))
        action, _ = agent.predict(obs)
        obs, reward, done, _ = venv.step(action)
        returns += np.where(running, reward.astype(np.float64), 0.0)
        running &= ~np.asarray(done, dtype=bool)
        if on_step is not None and not on_step():
            return None
    sums = {"total": total, "squares": squares, "count": count, "decisions": decisions}
    return returns.reshape(len(thetas), len(seeds)), sums
