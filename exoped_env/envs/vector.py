"""Gymnasium vector envs: N Exoped envs in one process, one batched tick per step.

``gym.make_vec("Exoped-v2", num_envs=N)`` returns an ``ExopedVectorEnv`` (the registered
``vector_entry_point``): the planner, the drives, MuJoCo (``mujoco.batch.Batch`` on
``nthread`` threads) and the rewards run once per step for all N envs, no Python loop over
envs inside a tick. Env i of a vector env reset with seed s equals a single env reset with
seed s + i, bit for bit, for the same actions, through autoresets.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from exoped_env import MAX_EPISODE_STEPS, WALK_TEST_MAX_EPISODE_STEPS
from exoped_env.core.checks import check_integer
from exoped_env.envs.exoped import ExopedEnv, ExopedObstaclesEnv, ExopedWalkTestEnv
from exoped_env.envs.face import check_decision, episode_tick_limit, make_core
from exoped_env.sim.observations import OBS_LIMIT
from exoped_env.sim.strides import run_strides
from exoped_env.sim.tick import ExopedBatch

__all__ = ["ExopedObstaclesVectorEnv", "ExopedVectorEnv", "ExopedWalkTestVectorEnv"]


class ExopedVectorEnv(VectorEnv):
    """``Exoped-v2`` x N as one ``gymnasium.vector.VectorEnv`` (see ``ExopedEnv`` for the task).

    Args:
        num_envs: number of envs N.
        max_episode_steps: truncation after this many steps of an episode (the registered
            time limit, 1000 ticks; with ``decision="stride"`` a step is a stride, and the
            envs truncate at ``max_episode_ticks`` ticks, 1000 by default).
        nthread: threads of MuJoCo's batch (default: the cores this process may use).
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` (Gymnasium's default: the step after an
            episode's end resets that env, ignores its action and returns reward 0) or
            ``AutoresetMode.SAME_STEP`` (the ending step resets at once and returns the new
            episode's first observation; the last one is in ``info["final_obs"]`` and its
            info in ``info["final_info"]``).
        render_mode: None or "rgb_array"; ``render()`` renders ``render_envs``.
        render_envs: indices of the envs that ``render()`` renders (default: env 0).
        **env_kwargs: the keyword arguments of the single env (``ExopedEnv``), one to one;
            with ``decision="stride"`` each env runs until its own stride ends in every step
            (those whose stride ended first wait for the others, unstepped).

    Infos are Gymnasium's dict of arrays, each key with its ``_key`` mask. ``model`` is the
    MuJoCo model and ``physics`` the live state of the N simulations as ``(N, ...)`` arrays
    (``physics.qpos``, ``physics.xfrc_applied``, ...): what a user writes there acts from the
    next step on, as ``env.data`` does for a single env; ``get_data(i)`` gives env i's MjData.
    """

    env_cls: type[ExopedEnv] = ExopedEnv
    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
        *,
        max_episode_steps: int | None = MAX_EPISODE_STEPS,
        nthread: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        render_envs: tuple[int, ...] = (0,),
        width: int = 480,
        height: int = 480,
        **env_kwargs: Any,
    ) -> None:
        mode = AutoresetMode(autoreset_mode)
        if mode == AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode must be NEXT_STEP or SAME_STEP, got DISABLED")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if max_episode_steps is not None:
            max_episode_steps = check_integer("max_episode_steps", max_episode_steps, 1)
        self.num_envs = check_integer("num_envs", int(num_envs), 1)
        self.decision = check_decision(env_kwargs.get("decision", "tick"))
        self.core: ExopedBatch = make_core(self.env_cls, env_kwargs, self.num_envs, nthread)
        self.max_episode_ticks = episode_tick_limit(env_kwargs, self.core)
        self.env_kwargs = dict(env_kwargs)
        if self.core.task_ticks is not None:  # a task's end (the walk test) comes first
            ticks = self.core.task_ticks
            steps = max_episode_steps
            max_episode_steps = ticks if steps is None else min(steps, ticks)
        self.max_episode_steps = max_episode_steps
        self.autoreset_mode = mode
        self.metadata = {
            **self.metadata,
            "autoreset_mode": mode,
            "render_fps": int(round(1.0 / self.core.dt)),
        }
        self.render_mode = render_mode
        self.render_envs = tuple(int(i) for i in render_envs)
        for i in self.render_envs:
            if not 0 <= i < self.num_envs:
                raise ValueError(f"render_envs must lie in [0, {self.num_envs}), got {i}")
        self._size = (int(width), int(height))
        self._renderers: dict[int, Any] = {}
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.single_observation_space = spaces.Box(
            -OBS_LIMIT, OBS_LIMIT, shape=(self.core.n_obs,), dtype=np.float64
        )
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.dt = self.core.dt
        self.model = self.core.model
        self.index = self.core.index
        self.pilot = self.core.pilot  # the base model's pilot
        self.drive = self.core.drive
        if "obstacles" in self.core.tasks:  # m, for baselines that plan steps
            self.obstacle_depth = self.core.tasks["obstacles"].settings.obstacle_depth
        self.physics = self.core.physics
        self.action_map = self.core.action_map
        self.observation_structure = self.core.observation_structure
        self._all = np.arange(self.num_envs)
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)

    # ------------------------------------------------------------------ API
    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every env; ``seed=s`` seeds env i with s + i (or give one seed per env)."""
        if isinstance(seed, int | np.integer):
            super().reset(seed=int(seed))
            seeds: list[int | None] = [int(seed) + i for i in range(self.num_envs)]
        elif seed is None:
            seeds = [None] * self.num_envs
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must give {self.num_envs} seeds, got {len(seeds)}")
        obs = self.core.reset(self._all, seeds)
        self._elapsed[:] = 0
        self._autoreset[:] = False
        return obs.copy(), self._reset_infos(self._all)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        actions = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 3)
        resetting = self._autoreset.copy()
        limit = self.max_episode_ticks
        if self.decision == "stride":
            result = run_strides(self.core, actions, ~resetting, limit)
            truncated = result.truncated.copy()
        else:
            if resetting.any():  # NEXT_STEP: these envs start over and are not stepped
                result = self.core.step(actions, active=~resetting)
            else:
                result = self.core.step(actions)
            truncated = np.zeros(self.num_envs, dtype=bool)
            if limit is not None:
                truncated = self.core.episode_ticks >= limit
        obs = result.observation.copy()
        reward = result.reward.copy()
        terminated = result.terminated.copy()
        self._elapsed += 1
        if self.max_episode_steps is not None:  # as TimeLimit: even if terminated
            truncated = truncated | (self._elapsed >= self.max_episode_steps)
        infos = self._step_infos(result.info, ~resetting)
        done = terminated | truncated
        if resetting.any():
            ids = np.flatnonzero(resetting)
            obs[ids] = self.core.reset(ids)
            reward[ids] = 0.0
            terminated[ids] = truncated[ids] = False
            self._elapsed[ids] = 0
            done[ids] = False
            infos = self._merge(infos, self._reset_infos(ids), ids)
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._autoreset = done
        elif done.any():  # SAME_STEP
            ids = np.flatnonzero(done)
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in ids:
                final_obs[i] = obs[i].copy()
            final_info = dict(infos)
            obs[ids] = self.core.reset(ids)
            self._elapsed[ids] = 0
            infos = self._merge(infos, self._reset_infos(ids), ids)
            infos["final_obs"], infos["_final_obs"] = final_obs, done.copy()
            infos["final_info"], infos["_final_info"] = final_info, done.copy()
        return obs, reward, terminated, truncated, infos

    def get_data(self, i: int) -> Any:
        """Env i's whole MjData, a copy (for rendering and inspection)."""
        return self.core.physics.get_data(int(i))

    def render(self) -> tuple[np.ndarray, ...] | None:
        """Frames of the envs in ``render_envs`` (rgb_array), or None without a render_mode."""
        if self.render_mode is None:
            return None
        from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

        frames = []
        physics = self.core.physics
        core = self.core
        for i in self.render_envs:
            patient = (float(core.pilot_height[i]), float(core.pilot_mass[i]))
            if i in self._renderers and self._renderers[i][2] != patient:
                self._renderers.pop(i)[0].close()  # another patient in env i
            if i not in self._renderers:
                model = physics.get_model(i)  # env i's patient
                data = physics.get_data(i)
                renderer = MujocoRenderer(
                    model, data, width=self._size[0], height=self._size[1], camera_name="track"
                )
                self._renderers[i] = (renderer, data, patient)
            renderer, data, _ = self._renderers[i]
            physics.get_data(i, data)
            mujoco.mj_forward(renderer.model, data)
            frames.append(renderer.render("rgb_array"))
        return tuple(frames)

    def close_extras(self, **kwargs: Any) -> None:
        for renderer, *_ in self._renderers.values():
            renderer.close()
        self._renderers = {}

    # ------------------------------------------------------------------ infos
    def _reset_infos(self, ids: np.ndarray) -> dict[str, Any]:
        x = np.zeros(self.num_envs)
        x[ids] = self.core.physics.qpos[ids, self.core.index.root_qpos[0]]
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[ids] = True
        return {"x_position": x, "_x_position": mask}

    def _step_infos(self, info: dict[str, np.ndarray], stepped: np.ndarray) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in info.items():  # the tick's info arrays are new every step
            out[key] = value
            out[f"_{key}"] = stepped.copy()
        return out

    def _merge(self, infos: dict[str, Any], reset: dict[str, Any], ids: np.ndarray) -> dict:
        """Infos of a step, with the reset envs' entries replaced by their reset infos."""
        kept = ~np.isin(self._all, ids)
        for key in list(infos):
            if key.startswith("_") or key in reset:
                continue
            infos[f"_{key}"] = infos[f"_{key}"] & kept  # new arrays: final_info keeps its own
        for key in ("x_position",):
            infos[key] = np.where(reset[f"_{key}"], reset[key], infos[key])
            infos[f"_{key}"] = infos[f"_{key}"] | reset[f"_{key}"]
        return infos

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderers"] = {}
        return state


class ExopedObstaclesVectorEnv(ExopedVectorEnv):
    """``ExopedObstacles-v2`` x N (see ``ExopedObstaclesEnv`` for the task)."""

    env_cls = ExopedObstaclesEnv


class ExopedWalkTestVectorEnv(ExopedVectorEnv):
    """``ExopedWalkTest-v1`` x N (see ``ExopedWalkTestEnv`` for the task).

    An episode is truncated at the shorter of ``max_episode_steps`` (the registered 18,000
    ticks; None: no time limit) and the test (``round(test_duration / control_dt)`` ticks),
    as for any task that ends its episodes after a number of ticks.
    """

    env_cls = ExopedWalkTestEnv

    def __init__(
        self,
        num_envs: int,
        *,
        max_episode_steps: int | None = WALK_TEST_MAX_EPISODE_STEPS,
        **kwargs: Any,
    ) -> None:
        super().__init__(num_envs, max_episode_steps=max_episode_steps, **kwargs)
        self.test_duration = self.core.tasks["walk_test"].settings.test_duration  # s
        self.test_ticks = self.core.task_ticks
