"""Residual policies: a learned correction on top of a baseline controller.

The agent's action ``a`` in [-1, 1]^3 corrects the action ``b`` a baseline of ``policies/``
takes on the same observation; the env receives

    clip(b + scale * a, -1, 1),   scale = (s, s, s_t)

(residual reinforcement learning: Silver et al. 2018, "Residual Policy Learning"; Johannink
et al. 2019, "Residual Reinforcement Learning for Robot Control"). Training starts from the
baseline's behaviour — a gait that already walks — and learns what the hand-written rule
misses. With ``a = 0`` the composition is the baseline, exactly.

``s`` scales the step length and clearance, ``s_t`` the step time: a change of ts re-plans
the whole stride, so tick-to-tick noise in it costs far more jerk and effort than noise in
Ls or Hs (obstacle_aware with noise of std 0.11 on one action at a time, seeds 0-1: about
-190 of return from ts, -80 from Ls, -25 from Hs per 20 s episode).

``ResidualAction`` wraps an env for training (the agent acts through it), ``ResidualVecEnv``
a vector env; ``wrap`` and ``wrap_vec`` build them from a config's ``ResidualConfig``.
``ResidualPolicy`` wraps a trained model for evaluation on the plain env. All call
:func:`compose`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from exoped_env.core.checks import check_number
from exoped_rl.agents.loading import ModelWrapper
from policies import make_baseline

if TYPE_CHECKING:
    from exoped_rl.config.schema import ResidualConfig

MAX_SCALE = 2.0  # a residual of scale 2 can reach any action from any baseline action


def check_scale(scale: Any, name: str = "residual scale") -> float:
    """The residual scale as a float in (0, MAX_SCALE], or ValueError naming it."""
    return check_number(name, scale, 0.0, MAX_SCALE, low_open=True)


def scales(scale: float, step_time_scale: float | None = None) -> np.ndarray:
    """The per-action scale (Ls, Hs, ts): ``scale`` everywhere unless ``step_time_scale``."""
    s = check_scale(scale)
    st = s if step_time_scale is None else check_scale(step_time_scale, "residual step_time_scale")
    return np.array([s, s, st])


def compose(base: np.ndarray, residual: np.ndarray, scale: float | np.ndarray) -> np.ndarray:
    """``clip(base + scale * residual, -1, 1)`` (``scale`` a number or one per action); a
    non-finite residual stays non-finite, so the env rejects it with its own ValueError."""
    residual = np.asarray(residual, dtype=np.float64)
    out = np.asarray(base, dtype=np.float64) + scale * residual
    finite = np.isfinite(out)
    return np.where(finite, np.clip(out, -1.0, 1.0), out).astype(np.float32)


class _OnBaseline:
    """What both residual wrappers hold: the baseline (built on the env they wrap), its
    spec, the per-action scale and the last observation."""

    def _set_baseline(
        self, env: Any, base: str, scale: float, step_time_scale: float | None
    ) -> None:
        self.scale = scales(scale, step_time_scale)
        self.base_spec = base
        self.base = make_baseline(base, env)
        self._obs: np.ndarray | None = None


class ResidualAction(_OnBaseline, gym.Wrapper):
    """The agent's action is a correction of ``base``'s (a baseline spec of ``policies``).

    ``info["base_action"]`` holds the baseline's action of each step.
    """

    def __init__(
        self, env: gym.Env, base: str, scale: float, step_time_scale: float | None = None
    ) -> None:
        super().__init__(env)
        self._set_baseline(env, base, scale, step_time_scale)
        self._start = True

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._obs, self._start = obs, True
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._obs is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        base, _ = self.base.predict(self._obs, episode_start=np.array([self._start]))
        self._start = False
        obs, reward, terminated, truncated, info = self.env.step(compose(base, action, self.scale))
        info["base_action"] = base
        self._obs = obs
        return obs, reward, terminated, truncated, info


class ResidualPolicy(ModelWrapper):
    """A trained residual model and its baseline as one policy with SB3's ``predict()``."""

    def __init__(
        self, model: Any, base: Any, scale: float, step_time_scale: float | None = None
    ) -> None:
        super().__init__(model)
        self.base = base
        self.scale = scales(scale, step_time_scale)

    def _action(
        self, observation: np.ndarray, action: np.ndarray, episode_start: np.ndarray | None
    ) -> np.ndarray:
        base, _ = self.base.predict(observation, episode_start=episode_start)
        return compose(base, action, self.scale)


class ResidualVecEnv(_OnBaseline, VecEnvWrapper):
    """``ResidualAction`` for a whole SB3 ``VecEnv``: the baseline sees the batch of
    observations and the agent's actions correct its actions, env by env."""

    def __init__(
        self, venv: VecEnv, base: str, scale: float, step_time_scale: float | None = None
    ) -> None:
        super().__init__(venv)
        self._set_baseline(venv, base, scale, step_time_scale)
        self._starts = np.ones(venv.num_envs, dtype=bool)

    def reset(self) -> np.ndarray:
        self._obs = self.venv.reset()
        self._starts = np.ones(self.num_envs, dtype=bool)
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        if self._obs is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        base, _ = self.base.predict(self._obs, episode_start=self._starts)
        self.venv.step_async(compose(base, actions, self.scale))

    def step_wait(self) -> Any:
        obs, reward, done, infos = self.venv.step_wait()
        self._obs, self._starts = obs, np.asarray(done, dtype=bool)
        return obs, reward, done, infos


def wrap(env: gym.Env, config: ResidualConfig) -> ResidualAction:
    """``env`` wrapped in the ``ResidualAction`` that ``config`` describes."""
    return ResidualAction(env, config.base, config.scale, config.step_time_scale)


def wrap_vec(venv: VecEnv, config: ResidualConfig) -> ResidualVecEnv:
    """An SB3 ``VecEnv`` wrapped in the ``ResidualVecEnv`` that ``config`` describes."""
    return ResidualVecEnv(venv, config.base, config.scale, config.step_time_scale)
