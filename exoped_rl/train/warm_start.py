"""Residual off-policy RL without its known failure modes at the start.

An off-policy learner of Stable-Baselines3 (SAC, TD3, TQC, CrossQ) acts uniformly at random
for its first ``learning_starts`` steps. For a residual, that fills the replay buffer with
noise over the whole action range instead of the base's behaviour. SAC's actor, without
gSDE, starts at a standard deviation of about 1 (a state-dependent log std of about 0), and
an untrained critic moves the actor first. Residual Policy Learning (Silver et al. 2018)
stages the actor after the critic. ``warm_start`` repairs all three on a built model
(``hyperparams``: ``warmup``, ``warmup_std``, ``initial_std``, ``actor_delay``):

- ``warmup: base``: the warm-up steps take the zero residual (the base's action) plus
  Gaussian noise of ``warmup_std``, in the scaled action space;
- ``initial_std``: the actor's log-std layer starts at zero weights and ``log(initial_std)``;
- ``actor_delay``: the actor's learning rate is 0 until the model has taken this many
  gradient steps, so the critic learns the base's values first.

The learner is built (and loaded) as its ``warm_class``, which saves and loads as the
learner's own class does.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm

_CLASSES: dict[type, type] = {}


class _WarmStart:
    """Mixed in before the learner's own class by ``warm_start``."""

    warmup: str = "uniform"
    warmup_std: float = 0.05
    actor_delay: int = 0

    def _sample_action(
        self, learning_starts: int, action_noise: Any = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        if self.warmup == "base" and self.num_timesteps < learning_starts:
            shape = (n_envs, *self.action_space.shape)
            scaled = np.clip(self._warm_rng.normal(0.0, self.warmup_std, shape), -1.0, 1.0)
            return self.policy.unscale_action(scaled), scaled
        return super()._sample_action(learning_starts, action_noise, n_envs)

    def _update_learning_rate(self, optimizers: Any) -> None:
        super()._update_learning_rate(optimizers)
        if self._n_updates < self.actor_delay:
            for group in self.actor.optimizer.param_groups:
                group["lr"] = 0.0


def warm_class(cls: type[BaseAlgorithm]) -> type[BaseAlgorithm]:
    """``cls`` (an off-policy SB3 learner) with the repairs mixed in (made once per class)."""
    if cls not in _CLASSES:
        _CLASSES[cls] = type(f"WarmStart{cls.__name__}", (_WarmStart, cls), {})
    return _CLASSES[cls]


def warm_start(
    model: BaseAlgorithm,
    warmup: str = "uniform",
    warmup_std: float = 0.05,
    initial_std: float | None = None,
    actor_delay: int = 0,
    seed: int | None = None,
) -> BaseAlgorithm:
    """Set the repairs of ``model`` (an instance of a ``warm_class``)."""
    if not isinstance(model, _WarmStart):
        raise TypeError(f"{type(model).__name__} is not a warm_class; build it from one")
    model.warmup, model.warmup_std, model.actor_delay = warmup, float(warmup_std), int(actor_delay)
    model._warm_rng = np.random.default_rng(seed)
    if initial_std is not None:
        layer = getattr(model.policy.actor, "log_std", None)
        if not isinstance(layer, torch.nn.Linear):
            raise ValueError(f"initial_std needs an actor with a log-std layer ({type(model)})")
        with torch.no_grad():
            layer.weight.zero_()
            layer.bias.fill_(math.log(initial_std))
    return model
