"""What a run trains: the vector env of a config, its normalisation, and the model of its
learner (``exoped_rl.config.learners``) with the config's hyperparameters
(``exoped_rl.config.hyperparams``) and policy network."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
from stable_baselines3.common.noise import (
    ActionNoise,
    NormalActionNoise,
    OrnsteinUhlenbeckActionNoise,
)
from stable_baselines3.common.vec_env import (
    DummyVecEnv,
    SubprocVecEnv,
    VecEnv,
    VecMonitor,
    VecNormalize,
)

from exoped_rl.agents.residual import wrap, wrap_vec
from exoped_rl.agents.stride_policy import tick_interface
from exoped_rl.config.hyperparams import constructor_kwargs
from exoped_rl.config.learners import NoiseConfig, algorithm_class, learner
from exoped_rl.config.schema import Config, ResidualConfig
from exoped_rl.train.envs import make_env
from exoped_rl.train.vec_env import ExopedVecEnv

ACTIVATIONS = {
    "tanh": torch.nn.Tanh,
    "relu": torch.nn.ReLU,
    "elu": torch.nn.ELU,
    "leaky_relu": torch.nn.LeakyReLU,
}
_NOISES: dict[str, type[ActionNoise]] = {
    "normal": NormalActionNoise,
    "ornstein_uhlenbeck": OrnsteinUhlenbeckActionNoise,
}


# ---------------------------------------------------------------------------------- envs
def make_vec_env(
    config: Config,
    seed: int,
    n_envs: int | None = None,
    vec_env: str | None = None,
    training: bool = True,
) -> VecEnv:
    """Monitored vector env of ``config.env`` (env ``i`` seeded ``seed + i``), unnormalised.

    A search (a learner of kind ``search``) trains on the tick interface and holds its
    per-stride action itself (``exoped_rl.search``); its evaluation env is the config's."""
    n = config.env.n_envs if n_envs is None else n_envs
    kind = config.env.vec_env if vec_env is None else vec_env
    kwargs = dict(config.env.kwargs)
    if training and learner(config.algo).kind == "search":
        kwargs = tick_interface(kwargs)
    if kind == "batched":
        batched: VecEnv = VecMonitor(
            ExopedVecEnv(config.env.id, n, kwargs, config.env.max_episode_steps)
        )
        batched.seed(seed)
        residual = config.env.residual
        return batched if residual is None else wrap_vec(batched, residual)
    factory = _EnvFactory(config.env.id, kwargs, config.env.max_episode_steps, config.env.residual)
    cls = SubprocVecEnv if kind == "subproc" else DummyVecEnv
    return sb3_make_vec_env(factory, n_envs=n, seed=seed, vec_env_cls=cls)


class _EnvFactory:
    """Picklable ``() -> env`` for (subprocess) vector envs."""

    def __init__(
        self,
        env_id: str,
        kwargs: dict[str, Any],
        max_episode_steps: int | None,
        residual: ResidualConfig | None = None,
    ):
        self.env_id, self.kwargs, self.max_episode_steps = env_id, kwargs, max_episode_steps
        self.residual = residual

    def __call__(self) -> gym.Env:
        env = make_env(self.env_id, self.kwargs, self.max_episode_steps)
        return env if self.residual is None else wrap(env, self.residual)


def normalized(config: Config, venv: VecEnv, training: bool) -> VecEnv:
    """``venv`` in the ``VecNormalize`` of ``config.normalize`` (as it is if disabled);
    rewards are normalised only in training."""
    if not config.normalize.enabled:
        return venv
    norm = config.normalize
    return VecNormalize(
        venv,
        training=training,
        norm_obs=norm.obs,
        norm_reward=norm.reward and training,
        clip_obs=norm.clip_obs,
        clip_reward=norm.clip_reward,
        gamma=config.hyperparams.gamma,
    )


# ---------------------------------------------------------------------------------- models
class LinearSchedule:
    """Learning rate falling linearly from ``initial`` to 0 over the run (picklable)."""

    def __init__(self, initial: float) -> None:
        self.initial = float(initial)

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial


def action_noise(noise: NoiseConfig, n_actions: int) -> ActionNoise:
    """SB3's noise object of ``noise`` for actions of ``n_actions`` components."""
    mean, sigma = np.zeros(n_actions), noise.sigma * np.ones(n_actions)
    return _NOISES[noise.kind](mean=mean, sigma=sigma)


def policy_kwargs(config: Config) -> dict[str, Any]:
    """``policy_kwargs`` of the SB3 model: the set entries of ``config.policy``."""
    policy: dict[str, Any] = {}
    p = config.policy
    if p.net_arch is not None:
        arch = p.net_arch
        policy["net_arch"] = (
            {k: list(v) for k, v in arch.items()} if isinstance(arch, dict) else list(arch)
        )
    if p.activation_fn is not None:
        policy["activation_fn"] = ACTIVATIONS[p.activation_fn]
    for name in ("log_std_init", "ortho_init", "n_critics"):
        if getattr(p, name) is not None:
            policy[name] = getattr(p, name)
    return policy


def algorithm_kwargs(config: Config, n_actions: int) -> dict[str, Any]:
    """SB3 constructor kwargs of the config's algorithm (hyperparameters + policy)."""
    kwargs = constructor_kwargs(config.hyperparams)
    if config.hyperparams.lr_schedule == "linear":
        kwargs["learning_rate"] = LinearSchedule(kwargs["learning_rate"])
    if isinstance(kwargs.get("action_noise"), NoiseConfig):
        kwargs["action_noise"] = action_noise(kwargs["action_noise"], n_actions)
    kwargs["policy_kwargs"] = policy_kwargs(config)
    return kwargs


def build_model(config: Config, venv: VecEnv, tensorboard: Path | None) -> BaseAlgorithm:
    """A fresh model of ``config.algo`` on ``venv``; for a residual run its deterministic
    action starts at zero (``zero_action_output``): step 0 is its base, exactly."""
    model = learner_class(config)(
        "MlpPolicy",
        venv,
        seed=config.seed,
        device=config.train.device,
        verbose=config.train.verbose,
        tensorboard_log=None if tensorboard is None else str(tensorboard),
        **algorithm_kwargs(config, int(np.prod(venv.action_space.shape))),
    )
    if config.env.residual is not None and learner(config.algo).kind != "search":
        zero_action_output(model)  # a search's policy starts at zero weights and bias
    return with_warm_start(model, config, initial=True)


def needs_warm_start(config: Config) -> bool:
    """Whether ``config`` asks for an off-policy start repair (``exoped_rl.train.warm_start``)."""
    hp = config.hyperparams
    return learner(config.algo).kind == "off_policy" and (
        hp.warmup != "uniform" or hp.actor_delay > 0 or hp.initial_std is not None
    )


def learner_class(config: Config) -> type[BaseAlgorithm]:
    """The class a run of ``config`` is built and loaded as."""
    cls = algorithm_class(config.algo)
    if needs_warm_start(config):
        from exoped_rl.train.warm_start import warm_class

        return warm_class(cls)
    return cls


def with_warm_start(model: BaseAlgorithm, config: Config, initial: bool) -> BaseAlgorithm:
    """``model`` with the off-policy start repairs of ``config.hyperparams`` set;
    ``initial``: also the actor's initial std (a new model, not a loaded checkpoint)."""
    if not needs_warm_start(config):
        return model
    from exoped_rl.train.warm_start import warm_start

    hp = config.hyperparams
    return warm_start(
        model,
        warmup=hp.warmup,
        warmup_std=hp.warmup_std,
        initial_std=hp.initial_std if initial else None,
        actor_delay=hp.actor_delay,
        seed=config.seed,
    )


def zero_action_output(model: BaseAlgorithm) -> None:
    """Zero the last layer of the policy's action mean: its deterministic action is 0 for
    every observation (squashed or not), while its gradients still flow (residual RL starts
    at the hand-made controller this way)."""
    policy = model.policy
    if hasattr(policy, "action_net"):  # PPO's ActorCriticPolicy
        layer = policy.action_net
    else:  # SAC, TQC, CrossQ: actor.mu; TD3: the Linear before its Tanh
        mu = policy.actor.mu
        layer = (
            mu
            if isinstance(mu, torch.nn.Linear)
            else [m for m in mu if isinstance(m, torch.nn.Linear)][-1]
        )
    with torch.no_grad():
        layer.weight.zero_()
        layer.bias.zero_()
