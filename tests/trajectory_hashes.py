"""Digests of the trajectories every env id produces, to hold a refactoring to the same bits.

For each registered id, in the tick and the stride interface, as a single env (``gym.make``)
and as a vector env of three (``gym.make_vec``): seeded random actions across an episode's
end, every observation, reward, flag and numeric ``info`` entry hashed; then each baseline
(and ``PerStride`` over a baseline) driving a vector env of three, its actions hashed too.
Run it before and after a change; the two outputs must be equal line for line::

    python -P tests/trajectory_hashes.py > before.txt   # -P: tests/ not on sys.path
    ...
    python -P tests/trajectory_hashes.py | diff before.txt -

MuJoCo and the numeric core are deterministic on one machine; across machines the digests
need not agree (a compiler's fused multiply-adds), so this is a tool, not a test.
"""

from __future__ import annotations

import hashlib
import os
import sys
from typing import Any

import gymnasium as gym
import numpy as np

import exoped_env  # noqa: F401  (registers the ids)
from policies import BASELINES, make_baseline

IDS = ("Exoped-v2", "ExopedObstacles-v2", "ExopedWalkTest-v1")
TICKS = 1100  # past the 1,000-tick episode of the level and obstacle ids
STRIDES = 40
BASELINE_TICKS = 300


def _update(digest: Any, *values: Any) -> None:
    for value in values:
        if isinstance(value, dict):
            for key in sorted(value):
                item = value[key]
                if isinstance(item, np.ndarray) and item.dtype != object:
                    digest.update(key.encode())
                    digest.update(np.ascontiguousarray(item).tobytes())
                elif isinstance(item, (bool, int, float, np.number, np.bool_)):
                    digest.update(key.encode())
                    digest.update(np.asarray(item, dtype=np.float64).tobytes())
        else:
            digest.update(np.ascontiguousarray(np.asarray(value, dtype=np.float64)).tobytes())


def _single(env_id: str, steps: int, **kwargs: Any) -> str:
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(3)
    digest = hashlib.sha256()
    observation, info = env.reset(seed=11)
    _update(digest, observation, info)
    for _ in range(steps):
        observation, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 3))
        _update(digest, observation, reward, terminated, truncated, info)
        if terminated or truncated:
            observation, info = env.reset()
            _update(digest, observation, info)
    env.close()
    return digest.hexdigest()


def _vector(env_id: str, steps: int, **kwargs: Any) -> str:
    envs = gym.make_vec(env_id, num_envs=3, **kwargs)
    rng = np.random.default_rng(5)
    digest = hashlib.sha256()
    observation, info = envs.reset(seed=13)
    _update(digest, observation, info)
    for _ in range(steps):
        observation, reward, terminated, truncated, info = envs.step(rng.uniform(-1, 1, (3, 3)))
        _update(digest, observation, reward, terminated, truncated, info)
    envs.close()
    return digest.hexdigest()


def _baseline(env_id: str, spec: str, per_stride: bool = False) -> str:
    envs = gym.make_vec(env_id, num_envs=3)
    policy = make_baseline(spec, envs)
    if per_stride:
        from exoped_rl.agents.stride_policy import PerStride

        policy = PerStride(policy, envs)
    digest = hashlib.sha256()
    observation, _ = envs.reset(seed=17)
    starts = np.ones(3, dtype=bool)
    for _ in range(BASELINE_TICKS):
        action, _ = policy.predict(observation, episode_start=starts)
        observation, reward, terminated, truncated, info = envs.step(action)
        _update(digest, action, observation, reward, info)
        starts = terminated | truncated
    envs.close()
    return digest.hexdigest()


def main() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    only = sys.argv[1:]
    rows: list[tuple[str, str]] = []
    for env_id in IDS:
        if only and env_id not in only:
            continue
        rows.append((f"{env_id} single tick", _single(env_id, TICKS)))
        rows.append((f"{env_id} vector tick", _vector(env_id, TICKS)))
        rows.append((f"{env_id} single stride", _single(env_id, STRIDES, decision="stride")))
        rows.append((f"{env_id} vector stride", _vector(env_id, STRIDES, decision="stride")))
        for name in sorted(BASELINES):
            if name == "obstacle_aware" and env_id != "ExopedObstacles-v2":
                continue
            rows.append((f"{env_id} baseline {name}", _baseline(env_id, name)))
        rows.append((f"{env_id} per-stride gait_library", _baseline(env_id, "gait_library", True)))
    for label, value in rows:
        print(f"{label:48s} {value}")


if __name__ == "__main__":
    main()
