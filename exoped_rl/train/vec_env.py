"""Stable-Baselines3 ``VecEnv`` over the batched Exoped tick (one process, N envs).

SB3's conventions: a finished env is reset in the same step, its last observation is in
``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` says whether the
time limit ended it. Works under ``VecNormalize`` and ``VecMonitor``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from exoped_env.envs.vector import ExopedVectorEnv


def _vector_env_class(env_id: str) -> type[ExopedVectorEnv]:
    """The batched vector env registered for ``env_id`` (its ``vector_entry_point``)."""
    known = sorted(i for i in gym.registry if i.startswith("Exoped"))
    spec = gym.registry.get(env_id)
    creator = None if spec is None else spec.vector_entry_point
    cls = None if creator is None else load_env_creator(creator)
    if not (isinstance(cls, type) and issubclass(cls, ExopedVectorEnv)):
        raise ValueError(f"env_id must be one of {known}, got {env_id!r}")
    return cls


class ExopedVecEnv(VecEnv):
    """N envs of ``env_id`` stepped as one batch; kwargs are the single env's.

    Args:
        env_id: an Exoped id (``"Exoped-v2"``, ``"ExopedObstacles-v2"``, ...).
        num_envs: N.
        env_kwargs: keyword arguments of the single env, one to one.
        max_episode_steps: time limit (default: the registered 1000 ticks).
        nthread: MuJoCo batch threads (default: the cores this process may use).
        render_mode: None or "rgb_array".
    """

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        env_kwargs: dict[str, Any] | None = None,
        max_episode_steps: int | None = None,
        nthread: int | None = None,
        render_mode: str | None = None,
    ) -> None:
        vector_env = _vector_env_class(env_id)
        kwargs = dict(env_kwargs or {})
        kwargs.pop("render_mode", None)
        if max_episode_steps is None:
            max_episode_steps = gym.spec(env_id).max_episode_steps
        self.venv = vector_env(
            num_envs,
            max_episode_steps=max_episode_steps,
            nthread=nthread,
            autoreset_mode=AutoresetMode.SAME_STEP,
            render_mode=render_mode,
            render_envs=tuple(range(num_envs)),
            **kwargs,
        )
        self.env_id = env_id
        self.env_kwargs = kwargs  # the single env's kwargs (a search builds its own envs)
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        super().__init__(
            num_envs, self.venv.single_observation_space, self.venv.single_action_space
        )
        self._actions: np.ndarray | None = None

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> np.ndarray:
        seeds = [s for s in self._seeds] if any(s is not None for s in self._seeds) else None
        obs, _ = self.venv.reset(seed=seeds)
        self._reset_seeds()
        self._reset_options()
        return obs

    def seed_each(self, seeds: Sequence[int]) -> None:
        """The seed of each env's next reset (``seed(s)`` gives env ``i`` the seed ``s + i``)."""
        if len(seeds) != self.num_envs:
            raise ValueError(f"seeds must be {self.num_envs}, one per env, got {len(seeds)}")
        self._seeds = [int(s) for s in seeds]

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        assert self._actions is not None, "step_async must come first"
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        done = terminated | truncated
        infos = self._infos(info, done, terminated, truncated)
        return obs, reward.astype(np.float32), done, infos

    def _infos(
        self,
        info: dict[str, Any],
        done: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
    ) -> list[dict[str, Any]]:
        """Gymnasium's dict of arrays as SB3's list of dicts, one per env."""
        source = info.get("final_info", info)
        keys = [k for k in source if not k.startswith("_") and k not in ("final_obs",)]
        columns = {k: source[k] for k in keys}
        out: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for key, values in columns.items():
            if isinstance(values, np.ndarray) and values.ndim == 1 and values.dtype != object:
                for d, v in zip(out, values.tolist(), strict=True):
                    d[key] = v
            else:
                for i, d in enumerate(out):
                    d[key] = values[i]
        for i in np.flatnonzero(done).tolist():
            out[i]["terminal_observation"] = info["final_obs"][i]
            out[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return out

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return [None] * self.num_envs if frames is None else list(frames)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """An attribute of the envs: shared by all (the action map, dt, the model, ...)."""
        value = self._shared(attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"ExopedVecEnv cannot set {attr_name!r}: the envs share one batched tick; "
            "pass env kwargs at construction"
        )

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        method = self._shared(method_name)
        return [method(*method_args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def _shared(self, name: str) -> Any:
        for owner in (self.venv, self.venv.core):
            if hasattr(owner, name):
                return getattr(owner, name)
        if name == "obstacle_depth":  # the level task has none
            obstacles = self.venv.core.tasks.get("obstacles")
            return None if obstacles is None else obstacles.settings.obstacle_depth
        if name == "index":
            return self.venv.core.index
        raise AttributeError(f"Exoped envs have no attribute {name!r}")
