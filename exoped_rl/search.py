"""Augmented Random Search on paired episodes: a linear residual over the gait library,
decided once per stride (``algo: ars`` in a config).

The policy (``LinearResidualPolicy``) maps the observation at a stride's first tick,
normalised by statistics it keeps, to a residual ``clip(W x + b, -1, 1)`` over the run's
baseline (``env.residual``); zero weights and bias are the baseline exactly. Its action is
held for the stride: the learner asks it at each stride's first tick and holds it on the tick
interface (``exoped_rl.stride_policy.PerStride``), so the whole batch steps every tick and no
env waits for another's stride to end. Runs are configured with ``decision: stride`` so that
evaluation, the walk tests and studies hold it the same way.

One generation (Mania, Guy and Recht 2018, "Simple random search provides a competitive
approach to reinforcement learning", ARS V2-t):

1. draw ``n_directions`` directions ``d_i`` of the flat parameters and ``episodes``
   training episodes (their seeds);
2. run every candidate ``theta + nu d_i`` and ``theta - nu d_i`` on the same episodes, all
   ``2 n_directions episodes`` envs side by side in the run's batched env (common random
   numbers: the patient, the command and the course of episode ``k`` are those of every
   candidate's episode ``k``, so a difference of returns is the candidates' alone);
3. keep the ``n_top`` directions whose better side returned most and step
   ``theta += alpha / (n_top sigma_R) sum (R+ - R-) d_i`` (``sigma_R`` the standard deviation
   of the kept returns);
4. update the observation statistics with the generation's states (frozen within it).

sb3-contrib's ARS is not used: it scores each candidate on the episodes that follow the
previous candidate's in its env (no pairing), and its linear policy has no bias.

A generation's directions and episodes come from ``numpy.random.default_rng([seed,
generation])``, and a saved model holds the state at its generation's start (its
``num_timesteps`` included), so a run killed mid-generation and resumed redoes that
generation exactly.
"""

from __future__ import annotations

import time
from typing import Any, ClassVar

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.vec_env import VecEnv

from exoped_rl.stride_policy import PerStride
from exoped_rl.vec_env import ExopedVecEnv

#: training episodes' seeds are below this (validation and test seeds start at 1,000,000)
TRAINING_SEEDS = 1_000_000
_VAR_FLOOR = 1e-8


def residual_actions(x: np.ndarray, weights: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """``clip(W x + b, -1, 1)`` row by row: ``x`` (n, d) normalised observations, ``weights``
    (n, 3, d) or (3, d), ``bias`` (n, 3) or (3,).

    Elementwise products summed along the observation axis (no matrix product), so a row's
    action is the same bits whatever the other rows are.
    """
    return np.clip((weights * x[:, None, :]).sum(axis=-1) + bias, -1.0, 1.0)


class LinearResidualPolicy(BasePolicy):
    """A linear residual with its observation statistics: ``predict`` in numpy (the same
    function the learner runs its candidates with); the parameters are torch tensors only
    so that SB3 saves and loads them."""

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Any = None,
        obs_clip: float = 5.0,
        **_: Any,
    ) -> None:
        super().__init__(observation_space, action_space)
        d, m = int(np.prod(observation_space.shape)), int(np.prod(action_space.shape))
        self.obs_clip = float(obs_clip)
        self.weights = torch.nn.Parameter(torch.zeros(m, d, dtype=torch.float64), False)
        self.bias = torch.nn.Parameter(torch.zeros(m, dtype=torch.float64), False)
        self.register_buffer("obs_mean", torch.zeros(d, dtype=torch.float64))
        self.register_buffer("obs_var", torch.ones(d, dtype=torch.float64))
        self.register_buffer("obs_count", torch.zeros((), dtype=torch.float64))

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return super()._get_constructor_parameters() | {"obs_clip": self.obs_clip}

    # the flat parameters the search moves: W row by row, then b
    @property
    def n_params(self) -> int:
        return self.weights.numel() + self.bias.numel()

    def flat(self) -> np.ndarray:
        return np.concatenate([self.weights.detach().numpy().ravel(), self.bias.detach().numpy()])

    def set_flat(self, theta: np.ndarray) -> None:
        w = self.weights.numel()
        with torch.no_grad():
            self.weights.copy_(torch.from_numpy(theta[:w].reshape(self.weights.shape)))
            self.bias.copy_(torch.from_numpy(theta[w:].copy()))

    def split(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat parameters (n, n_params) as weights (n, 3, d) and biases (n, 3)."""
        w = self.weights.numel()
        return thetas[:, :w].reshape(-1, *self.weights.shape), thetas[:, w:]

    def normalise(self, obs: np.ndarray) -> np.ndarray:
        mean = self.obs_mean.numpy()
        scale = np.sqrt(np.maximum(self.obs_var.numpy(), _VAR_FLOOR))
        return np.clip((np.asarray(obs, np.float64) - mean) / scale, -self.obs_clip, self.obs_clip)

    def update_statistics(self, total: np.ndarray, squares: np.ndarray, count: float) -> None:
        """Merge the sums of ``count`` observations (Chan et al.'s parallel variance)."""
        if count <= 0:
            return
        n0, mean0, var0 = float(self.obs_count), self.obs_mean.numpy(), self.obs_var.numpy()
        mean1 = total / count
        var1 = np.maximum(squares / count - mean1 * mean1, 0.0)
        n = n0 + count
        delta = mean1 - mean0
        mean = mean0 + delta * (count / n)
        var = (var0 * n0 + var1 * count + delta * delta * (n0 * count / n)) / n
        with torch.no_grad():
            self.obs_mean.copy_(torch.from_numpy(mean))
            self.obs_var.copy_(torch.from_numpy(var if n0 > 0 else var1))
            self.obs_count.fill_(n)

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        rows = obs.reshape(-1, obs.shape[-1])
        w, b = self.weights.detach().numpy(), self.bias.detach().numpy()
        action = residual_actions(self.normalise(rows), w, b).astype(np.float32)
        return (action[0] if single else action), state

    def _predict(self, observation: torch.Tensor, deterministic: bool = True) -> torch.Tensor:
        action, _ = self.predict(observation.detach().cpu().numpy())
        return torch.as_tensor(action)

    def forward(self, obs: torch.Tensor, deterministic: bool = True) -> torch.Tensor:
        return self._predict(obs, deterministic)


class _Candidates:
    """Row ``i`` of the batch acts with candidate ``i // episodes`` (SB3's ``predict``)."""

    def __init__(self, policy: LinearResidualPolicy, thetas: np.ndarray, episodes: int) -> None:
        self.policy = policy
        w, b = policy.split(thetas)
        self.weights, self.bias = np.repeat(w, episodes, axis=0), np.repeat(b, episodes, axis=0)

    def predict(self, obs: np.ndarray, **_: Any) -> tuple[np.ndarray, None]:
        x = self.policy.normalise(obs)
        return residual_actions(x, self.weights, self.bias).astype(np.float32), None


def ars_step(
    theta: np.ndarray,
    directions: np.ndarray,
    plus: np.ndarray,
    minus: np.ndarray,
    n_top: int,
    alpha: float,
) -> tuple[np.ndarray, float]:
    """ARS V2-t's step from the mean returns ``plus`` and ``minus`` of ``theta +- nu d_i``
    (``directions`` (n, p) holds the ``d_i``): the ``n_top`` directions whose better side
    returned most, their return differences weighted by ``alpha / (n_top sigma_R)``.
    Returns the new parameters and ``sigma_R``, the standard deviation of the kept returns."""
    kept = np.argsort(-np.maximum(plus, minus), kind="stable")[:n_top]
    spread = float(np.concatenate([plus[kept], minus[kept]]).std())
    gradient = (plus[kept] - minus[kept]) @ directions[kept]
    return theta + alpha / (n_top * spread + 1e-8) * gradient, spread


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
    every env runs until its first episode ends. Also returns the sums of the observations
    seen (for the statistics) and the decisions taken. ``on_step()`` is called after every
    tick; if it returns False the rollout stops and None is returned.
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
    total, squares, count = np.zeros(obs.shape[1]), np.zeros(obs.shape[1]), 0.0
    decisions = 0
    while running.any():
        live = obs[running].astype(np.float64)
        total += live.sum(axis=0)
        squares += (live * live).sum(axis=0)
        count += len(live)
        asked = (core.episode_ticks == 0) | (core.gait.stride != agent.stride)
        decisions += int(np.count_nonzero(running & asked))
        action, _ = agent.predict(obs)
        obs, reward, done, _ = venv.step(action)
        returns += np.where(running, reward.astype(np.float64), 0.0)
        running &= ~np.asarray(done, dtype=bool)
        if on_step is not None and not on_step():
            return None
    sums = {"total": total, "squares": squares, "count": count, "decisions": decisions}
    return returns.reshape(len(thetas), len(seeds)), sums


def exoped_vec_env(venv: VecEnv) -> ExopedVecEnv:
    """The ``ExopedVecEnv`` under ``venv``'s wrappers (ValueError if there is none)."""
    inner: Any = venv
    while not isinstance(inner, ExopedVecEnv):
        inner = getattr(inner, "venv", None)
        if inner is None:
            raise ValueError("the paired search needs the batched env (env.vec_env: batched)")
    return inner


class PairedARS(BaseAlgorithm):
    """ARS V2-t over a ``LinearResidualPolicy`` with every candidate on the same episodes.

    Args (the config's ``hyperparams``):
        learning_rate: the step size alpha.
        n_directions: directions per generation; the run's env must hold
            ``2 n_directions episodes`` envs.
        n_top: directions kept for the step (default all).
        noise_std: nu, the perturbation's size in parameter units (normalised observations,
            actions in [-1, 1]).
        episodes: training episodes per candidate per generation.
        obs_clip: normalised observations are clipped to +- this.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": LinearResidualPolicy}

    def __init__(
        self,
        policy: str | type[BasePolicy],
        env: VecEnv | None,
        learning_rate: float = 0.02,
        n_directions: int = 8,
        n_top: int | None = None,
        noise_std: float = 0.03,
        episodes: int = 4,
        obs_clip: float = 5.0,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        seed: int | None = None,
        verbose: int = 0,
        device: str = "cpu",
        _init_setup_model: bool = True,
    ) -> None:
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=True,
            seed=seed,
            supported_action_spaces=(spaces.Box,),
        )
        self.n_directions, self.episodes = int(n_directions), int(episodes)
        self.n_top = self.n_directions if n_top is None else int(n_top)
        if not 1 <= self.n_top <= self.n_directions:
            raise ValueError(f"n_top must be in [1, n_directions = {n_directions}], got {n_top}")
        self.noise_std, self.obs_clip = float(noise_std), float(obs_clip)
        self.generation = 0
        self.generation_start_timesteps = 0
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        needed = 2 * self.n_directions * self.episodes
        if self.env is not None and self.n_envs != needed:
            raise ValueError(
                f"env.n_envs must be 2 x n_directions x episodes = {needed} for the paired "
                f"search, got {self.n_envs}"
            )
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        kwargs = {"obs_clip": self.obs_clip, **self.policy_kwargs}
        self.policy = self.policy_class(self.observation_space, self.action_space, **kwargs)

    # ------------------------------------------------------------------ saving
    def save(self, path: Any, exclude: Any = None, include: Any = None) -> None:
        """The state at the generation's start (a generation is redone whole on resume)."""
        now = self.num_timesteps
        self.num_timesteps = self.generation_start_timesteps
        try:
            super().save(path, exclude=exclude, include=include)
        finally:
            self.num_timesteps = now

    # ------------------------------------------------------------------ one generation
    def generation_draws(self, generation: int) -> tuple[np.ndarray, np.ndarray]:
        """The directions (n_directions, n_params) and episode seeds (episodes,) of a
        generation: from ``default_rng([seed, generation])`` alone."""
        rng = np.random.default_rng([int(self.seed or 0), int(generation)])
        directions = rng.standard_normal((self.n_directions, self.policy.n_params))
        seeds = rng.integers(0, TRAINING_SEEDS, self.episodes)
        return directions, seeds

    def _generation(self, callback: BaseCallback) -> bool:
        """One generation; False if a callback stopped training within it."""
        self.generation_start_timesteps = self.num_timesteps
        theta = self.policy.flat()
        directions, seeds = self.generation_draws(self.generation)
        step = self.noise_std * directions
        thetas = np.concatenate([theta + step, theta - step])
        callback.on_rollout_start()

        def on_step() -> bool:
            self.num_timesteps += self.n_envs
            return bool(callback.on_step())

        result = paired_returns(self.env, self.policy, thetas, seeds, on_step)
        if result is None:
            return False
        returns, sums = result
        callback.on_rollout_end()
        mean = returns.mean(axis=1)
        plus, minus = mean[: self.n_directions], mean[self.n_directions :]
        alpha = self.lr_schedule(self._current_progress_remaining)
        new, spread = ars_step(theta, directions, plus, minus, self.n_top, alpha)
        self.policy.set_flat(new)
        self.policy.update_statistics(sums["total"], sums["squares"], sums["count"])
        self.generation += 1
        self.generation_start_timesteps = self.num_timesteps
        self.logger.record("train/generation", self.generation)
        self.logger.record("train/return_spread", float(spread))
        self.logger.record("rollout/candidates_mean_return", float(mean.mean()))
        self.logger.record("rollout/best_direction_return", float(np.maximum(plus, minus).max()))
        self.logger.record("time/decisions", sums["decisions"])
        elapsed = max(time.time_ns() - self.start_time, 1) / 1e9
        steps = self.num_timesteps - self._num_timesteps_at_start
        self.logger.record("time/fps", int(steps / elapsed))
        self.logger.dump(step=self.num_timesteps)
        return True

    def learn(
        self,
        total_timesteps: int,
        callback: Any = None,
        log_interval: int = 1,
        tb_log_name: str = "PairedARS",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> PairedARS:
        if not reset_num_timesteps:  # a resumed run redoes its interrupted generation
            self.num_timesteps = self.generation_start_timesteps
        total, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        callback.on_training_start(locals(), globals())
        while self.num_timesteps < total:
            self._update_current_progress_remaining(self.num_timesteps, total)
            if not self._generation(callback):
                break
        callback.on_training_end()
        return self
