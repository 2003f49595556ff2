"""The learners a config may name (``algo:``): one registry, one entry per learner.

An entry (``Learner``) is everything the rest of the code asks of a learner: its class, the
types and ranges of the constructor arguments we know (the others are checked by their
annotation, ``exoped_rl.config.hyperparams``), the policy keys it takes, its own cross-field
checks of a config, and how its saved model files are recognised. ``kind`` says what
training does differently: an off-policy learner may have its start repaired
(``exoped_rl.train.warm_start``); a search trains on the tick interface and holds its action per
stride itself (``exoped_rl.search``).

The SB3 and sb3-contrib learners are registered here. A module of our own registers its
learners at its end (``register(Learner(...))``) and is named in ``MODULES``, imported on
the registry's first use: a new learner is a new module and one line of ``MODULES``.
"""

from __future__ import annotations

import functools
import importlib
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, Any, Literal

from gymnasium.envs.registration import load_env_creator

from exoped_rl.config.validation import (
    ConfigError,
    Float,
    Int,
    Section,
    Str,
    by_kind,
    interval,
    satisfies,
)

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

    from exoped_rl.config.schema import Config

#: Modules that register learners of their own when imported.
MODULES = ("exoped_rl.search.learners",)


@dataclass(frozen=True, eq=False)
class Learner:
    """One learner: what a config, training and loading need to know of it.

    Attributes:
        name: what a config's ``algo`` calls it.
        cls: its SB3 class (a ``BaseAlgorithm``), or ``"module:Name"`` imported on first
            use (SB3 brings torch).
        saved_keys: keys of a saved model's ``data`` that tell it is this learner's, all of
            them present; a learner derived from another names the other's keys and one of
            its own (``recognise``).
        kind: ``on_policy``; ``off_policy`` (the warm-start keys apply); or ``search``
            (trains on the tick interface, holding its action per stride itself, and its
            residual starts from zero weights rather than a zeroed output layer).
        hyperparams: type and range of the constructor arguments we know, by name.
        policy_keys: the ``policy`` section's fields it takes besides the network.
        net_arch_keys: the keys of a ``policy.net_arch`` mapping (none: only a list).
        check: its own checks of a whole config (raise ``ConfigError``), after the
            sections are valid.
    """

    name: str
    cls: type[BaseAlgorithm] | str
    saved_keys: tuple[str, ...]
    kind: Literal["on_policy", "off_policy", "search"] = "on_policy"
    hyperparams: Mapping[str, Any] = field(default_factory=dict)
    policy_keys: tuple[str, ...] = ()
    net_arch_keys: tuple[str, ...] = ()
    check: Callable[[Config], None] | None = None

    def algorithm_class(self) -> type[BaseAlgorithm]:
        """The class (imported now if ``cls`` names it)."""
        if not isinstance(self.cls, str):
            return self.cls
        return load_env_creator(self.cls)  # "module:Name", as Gymnasium's entry points


_REGISTRY: dict[str, Learner] = {}


def register(learner: Learner) -> Learner:
    """Add ``learner`` to the registry (a name or saved keys taken already are errors)."""
    if learner.name in _REGISTRY:
        raise ValueError(f"a learner {learner.name!r} is registered already")
    if not learner.saved_keys:
        raise ValueError(f"learner {learner.name!r}: saved_keys must name at least one key")
    for other in _REGISTRY.values():
        if set(other.saved_keys) == set(learner.saved_keys):
            raise ValueError(
                f"learner {learner.name!r}: saved_keys {list(learner.saved_keys)} are "
                f"{other.name!r}'s; its model files could not be told apart"
            )
    _REGISTRY[learner.name] = learner
    return learner


def unregister(name: str) -> None:
    """Remove the learner ``name`` from the registry."""
    if _REGISTRY.pop(name, None) is None:
        raise ValueError(f"no learner {name!r} is registered")


@functools.cache
def _import_modules() -> None:
    for module in MODULES:
        importlib.import_module(module)


def learners() -> dict[str, Learner]:
    """Every registered learner by name, in the order they were registered."""
    _import_modules()
    return dict(_REGISTRY)


def learner(name: str) -> Learner:
    """The registered learner ``name``."""
    found = learners().get(name)
    if found is None:
        raise ValueError(f"unknown learner {name!r}; registered: {', '.join(learners())}")
    return found


def algorithm_class(name: str) -> type[BaseAlgorithm]:
    """The SB3 class of the learner ``name``."""
    return learner(name).algorithm_class()


def recognise(data: Mapping[str, Any]) -> Learner | None:
    """The learner whose ``saved_keys`` are all in ``data`` (a saved model's) and include
    those of every other learner whose keys are, if there is one."""
    found = [entry for entry in learners().values() if all(k in data for k in entry.saved_keys)]
    best = [a for a in found if all(set(b.saved_keys) <= set(a.saved_keys) for b in found)]
    return best[0] if len(best) == 1 else None


# ---------------------------------------------------------------------- types and ranges
def at_least(low: int) -> Any:
    """Type: an integer >= ``low``."""
    return Annotated[Int, interval(low)]


def float_in(low: float, high: float = math.inf, *, low_open: bool = False) -> Any:
    """Type: a number from ``low`` (excluded if ``low_open``) to ``high``."""
    return Annotated[Float, interval(low, high, low_open=low_open)]


RATE = float_in(0.0, 1.0, low_open=True)  # (0, 1]
POSITIVE = float_in(0.0, low_open=True)


class NoiseConfig(Section):
    """Exploration noise added to a deterministic policy's actions (SB3's ``action_noise``)."""

    kind: Literal["normal", "ornstein_uhlenbeck"] = "normal"
    sigma: Annotated[Float, interval(0.0, 2.0)] = 0.1  # action units (the space is [-1, 1])


_AUTO_ENTROPY = re.compile(r"auto(_[0-9]*\.?[0-9]+(e[-+]?[0-9]+)?)?")
_SHARED = {
    "learning_rate": RATE,
    "gamma": RATE,
    "stats_window_size": at_least(1),
}
_PPO = {
    "n_steps": at_least(2),
    "batch_size": at_least(2),
    "n_epochs": at_least(1),
    "gae_lambda": float_in(0.0, 1.0),
    "clip_range": float_in(0.0, 10.0, low_open=True),
    "clip_range_vf": POSITIVE | None,
    "ent_coef": float_in(0.0, 1.0),
    "vf_coef": float_in(0.0, 10.0),
    "max_grad_norm": POSITIVE,
    "sde_sample_freq": at_least(-1),
    "target_kl": POSITIVE | None,
}
_OFF_POLICY = {
    "buffer_size": at_least(1),
    "learning_starts": at_least(0),
    "batch_size": at_least(1),
    "tau": RATE,
    "train_freq": by_kind(
        "an integer >= 1 or a pair [n, step | episode]",
        int=at_least(1),
        list=tuple[at_least(1), Literal["step", "episode"]],
    ),
    "gradient_steps": Annotated[
        Int, satisfies(lambda n: n >= 1 or n == -1, ">= 1 or -1 (as many as env steps)")
    ],
    "n_steps": at_least(1),
    "action_noise": NoiseConfig | None,
}
_SAC = {
    "ent_coef": by_kind(
        "a number > 0, 'auto' or 'auto_<initial value>'",
        str=Annotated[
            Str,
            satisfies(
                lambda s: _AUTO_ENTROPY.fullmatch(s), "a number > 0, 'auto' or 'auto_<value>'"
            ),
        ],
        float=POSITIVE,
    ),
    "target_update_interval": at_least(1),
    "target_entropy": by_kind(
        "a number or 'auto'",
        str=Annotated[Str, satisfies(lambda s: s == "auto", "a number or 'auto'")],
        float=Float,
    ),
    "sde_sample_freq": at_least(-1),
}
_TD3 = {
    "policy_delay": at_least(1),
    "target_policy_noise": float_in(0.0),
    "target_noise_clip": float_in(0.0),
}
_TARGET_NETS = ("tau", "target_update_interval")
_SAC_KIN = {**_SHARED, **_OFF_POLICY, **_SAC}


def _fits_the_rollout(config: Config) -> None:
    """PPO: a minibatch no larger than a rollout."""
    hp = config.hyperparams
    rollout = hp.n_steps * config.env.n_envs
    if hp.batch_size > rollout:
        raise ConfigError(
            f"hyperparams.batch_size ({hp.batch_size}) must be <= hyperparams.n_steps "
            f"* env.n_envs ({hp.n_steps} * {config.env.n_envs} = {rollout})"
        )


def _no_initial_std(config: Config) -> None:
    if config.hyperparams.initial_std is not None:
        raise ConfigError("hyperparams.initial_std does not apply to td3 (no actor std)")


_SAC_POLICY = ("log_std_init", "n_critics")  # the policy keys of SAC and its kin
_Q = ("pi", "qf")  # actor and critic networks
register(
    Learner(
        name="ppo",
        cls="stable_baselines3:PPO",
        saved_keys=("clip_range",),
        hyperparams={**_SHARED, **_PPO},
        policy_keys=("log_std_init", "ortho_init"),
        net_arch_keys=("pi", "vf"),
        check=_fits_the_rollout,
    )
)
register(
    Learner(
        name="sac",
        cls="stable_baselines3:SAC",
        saved_keys=("target_entropy",),
        kind="off_policy",
        hyperparams=_SAC_KIN,
        policy_keys=_SAC_POLICY,
        net_arch_keys=_Q,
    )
)
register(
    Learner(
        name="td3",
        cls="stable_baselines3:TD3",
        saved_keys=("policy_delay",),
        kind="off_policy",
        hyperparams={**_SHARED, **_OFF_POLICY, **_TD3},
        policy_keys=("n_critics",),
        net_arch_keys=_Q,
        check=_no_initial_std,
    )
)
# sb3-contrib's: TQC is SAC with distributional critics that drop their top quantiles;
# CrossQ is SAC with batch-normalised critics and no target networks
register(
    Learner(
        name="tqc",
        cls="sb3_contrib:TQC",
        saved_keys=("target_entropy", "top_quantiles_to_drop_per_net"),
        kind="off_policy",
        hyperparams={**_SAC_KIN, "top_quantiles_to_drop_per_net": at_least(0)},
        policy_keys=_SAC_POLICY,
        net_arch_keys=_Q,
    )
)
register(
    Learner(
        name="crossq",
        cls="sb3_contrib:CrossQ",
        saved_keys=("policy_delay", "target_entropy"),
        kind="off_policy",
        hyperparams={
            **{k: v for k, v in _SAC_KIN.items() if k not in _TARGET_NETS},  # no target nets
            "policy_delay": at_least(1),
        },
        policy_keys=_SAC_POLICY,
        net_arch_keys=_Q,
    )
)
