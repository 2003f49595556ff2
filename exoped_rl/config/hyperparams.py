"""The ``hyperparams:`` section: keyword arguments of the SB3 algorithm's constructor.

The names are those of the constructor of PPO, SAC, TD3, TQC or CrossQ (``inspect.signature``),
and a value the config does not set is SB3's default (from the same signature). Every name
is checked against the signature (an unknown one is an error with a did-you-mean); the
known ones are also checked for type and range (``TYPES``), the others for the type of
their annotation. Arguments the training code sets itself (``SET_BY_TRAINING``: policy,
env, seed, device, ...) are refused with where they go instead, and so are arguments only
Python objects can give (``replay_buffer_class``).

Our own keys (``OWN_HYPERPARAMS``): ``warmup``, ``warmup_std``, ``initial_std`` and
``actor_delay`` repair an off-policy residual's start (``exoped_rl.warm_start``). Two
entries are not taken as they are: ``lr_schedule`` (our own key)
turns ``learning_rate`` into a linear decay, and ``action_noise`` is written as
``{kind: normal | ornstein_uhlenbeck, sigma}`` and becomes SB3's noise object in training.
"""

from __future__ import annotations

import functools
import inspect
import math
import re
import types
from collections.abc import Mapping
from typing import TYPE_CHECKING, Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import create_model

from exoped_rl.config.validation import (
    Bool,
    ConfigError,
    Float,
    Int,
    Section,
    Str,
    by_kind,
    interval,
    satisfies,
    validated,
)

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

Algorithm = Literal["ppo", "sac", "td3", "tqc", "crossq", "ars", "cmaes"]


def algorithm_class(algo: str) -> type[BaseAlgorithm]:
    """The SB3 class of ``algo`` (imported on first use: SB3 brings torch)."""
    from sb3_contrib import TQC, CrossQ
    from stable_baselines3 import PPO, SAC, TD3

    from exoped_rl.search import PairedARS, PairedCMAES

    classes = {"ppo": PPO, "sac": SAC, "td3": TD3, "tqc": TQC, "crossq": CrossQ}
    return {**classes, "ars": PairedARS, "cmaes": PairedCMAES}[algo]


@functools.cache
def constructor_parameters(algo: str) -> dict[str, inspect.Parameter]:
    """The keyword parameters of the constructor of ``algo``'s SB3 class."""
    parameters = inspect.signature(algorithm_class(algo).__init__).parameters
    return {name: p for name, p in parameters.items() if name != "self"}


class NoiseConfig(Section):
    """Exploration noise added to a deterministic policy's actions (SB3's ``action_noise``)."""

    kind: Literal["normal", "ornstein_uhlenbeck"] = "normal"
    sigma: Annotated[Float, interval(0.0, 2.0)] = 0.1  # action units (the space is [-1, 1])


class Hyperparams(Section):
    """Base of the models of ``hyperparams_model``: our own keys, then SB3's arguments."""

    lr_schedule: Literal["constant", "linear"] = "constant"  # linear: learning_rate -> 0
    # off-policy residuals (exoped_rl.warm_start): the warm-up on the base, the actor's
    # initial std, the actor staged after the critic (gradient steps)
    warmup: Literal["uniform", "base"] = "uniform"
    warmup_std: Annotated[Float, interval(0.0, 1.0)] = 0.05
    initial_std: Annotated[Float, interval(1e-3, 1.0)] | None = None
    actor_delay: Annotated[Int, interval(0)] = 0


#: Our own keys of the hyperparameter sections, not SB3 constructor arguments.
OWN_HYPERPARAMS = tuple(Hyperparams.model_fields)
#: Constructor arguments the training code sets itself, and where a config sets them.
SET_BY_TRAINING = {
    "policy": "always 'MlpPolicy'; its network goes in the policy section",
    "policy_kwargs": "the policy section (net_arch, activation_fn, log_std_init, ...) builds it",
    "env": "the env section builds it",
    "seed": "use the top-level seed",
    "device": "use train.device",
    "verbose": "use train.verbose",
    "tensorboard_log": "the run folder's tb/",
    "_init_setup_model": "SB3's own",
}


def _at_least(low: int) -> Any:
    return Annotated[Int, interval(low)]


def _float_in(low: float, high: float = math.inf, *, low_open: bool = False) -> Any:
    return Annotated[Float, interval(low, high, low_open=low_open)]


_RATE = _float_in(0.0, 1.0, low_open=True)  # (0, 1]
_POSITIVE = _float_in(0.0, low_open=True)
_AUTO_ENTROPY = re.compile(r"auto(_[0-9]*\.?[0-9]+(e[-+]?[0-9]+)?)?")
_SHARED = {
    "learning_rate": _RATE,
    "gamma": _RATE,
    "stats_window_size": _at_least(1),
}
_PPO = {
    "n_steps": _at_least(2),
    "batch_size": _at_least(2),
    "n_epochs": _at_least(1),
    "gae_lambda": _float_in(0.0, 1.0),
    "clip_range": _float_in(0.0, 10.0, low_open=True),
    "clip_range_vf": _POSITIVE | None,
    "ent_coef": _float_in(0.0, 1.0),
    "vf_coef": _float_in(0.0, 10.0),
    "max_grad_norm": _POSITIVE,
    "sde_sample_freq": _at_least(-1),
    "target_kl": _POSITIVE | None,
}
_OFF_POLICY = {
    "buffer_size": _at_least(1),
    "learning_starts": _at_least(0),
    "batch_size": _at_least(1),
    "tau": _RATE,
    "train_freq": by_kind(
        "an integer >= 1 or a pair [n, step | episode]",
        int=_at_least(1),
        list=tuple[_at_least(1), Literal["step", "episode"]],
    ),
    "gradient_steps": Annotated[
        Int, satisfies(lambda n: n >= 1 or n == -1, ">= 1 or -1 (as many as env steps)")
    ],
    "n_steps": _at_least(1),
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
        float=_POSITIVE,
    ),
    "target_update_interval": _at_least(1),
    "target_entropy": by_kind(
        "a number or 'auto'",
        str=Annotated[Str, satisfies(lambda s: s == "auto", "a number or 'auto'")],
        float=Float,
    ),
    "sde_sample_freq": _at_least(-1),
}
_TD3 = {
    "policy_delay": _at_least(1),
    "target_policy_noise": _float_in(0.0),
    "target_noise_clip": _float_in(0.0),
}
_TARGET_NETS = ("tau", "target_update_interval")
_SEARCH = {
    "episodes": _at_least(1),
    "obs_clip": _POSITIVE,
    "features": list[Str] | None,
    "init": Literal["zero", "search"],
    "init_episodes": _at_least(1),
}  # CrossQ has no target networks
#: Type and range of the arguments we know, by algorithm (the rest: by their annotation).
TYPES: dict[str, dict[str, Any]] = {
    "ppo": {**_SHARED, **_PPO},
    "sac": {**_SHARED, **_OFF_POLICY, **_SAC},
    "td3": {**_SHARED, **_OFF_POLICY, **_TD3},
    # sb3-contrib's: TQC is SAC with distributional critics that drop their top quantiles;
    # CrossQ is SAC with batch-normalised critics and no target networks
    "tqc": {**_SHARED, **_OFF_POLICY, **_SAC, "top_quantiles_to_drop_per_net": _at_least(0)},
    "crossq": {
        **{k: v for k, v in {**_SHARED, **_OFF_POLICY, **_SAC}.items() if k not in _TARGET_NETS},
        "policy_delay": _at_least(1),
    },
    # exoped_rl.search: augmented random search and CMA-ES on paired episodes
    "ars": {
        "learning_rate": _RATE,
        "n_directions": _at_least(1),
        "n_top": _at_least(1) | None,
        "noise_std": _float_in(0.0, 1.0, low_open=True),
        **_SEARCH,
    },
    "cmaes": {"popsize": _at_least(2), "sigma0": _float_in(0.0, 2.0, low_open=True), **_SEARCH},
}
_SCALARS: dict[Any, Any] = {int: Int, float: Float, bool: Bool, str: Str}


def _yaml_type(annotation: Any) -> Any:
    """The part of a constructor annotation that a YAML value can give (None: no part).

    ``float | Callable`` -> a number; ``dict[str, Any] | None`` -> a mapping or null;
    ``type[ReplayBuffer] | None`` -> None. Several parts: ``Any`` (SB3 checks the value).
    """
    if annotation is inspect.Parameter.empty:
        return Any
    union = get_origin(annotation) in (Union, types.UnionType)
    members = get_args(annotation) if union else (annotation,)
    kept = [m for m in members if m in _SCALARS or get_origin(m) is dict]
    if len(kept) != 1:
        return Any if kept else None
    hint = _SCALARS.get(kept[0], dict[Str, Any])
    return hint | None if type(None) in members else hint


@functools.cache
def hyperparams_model(algo: str) -> type[Hyperparams]:
    """The model of ``algo``'s hyperparameters: one field per constructor argument that a
    config may set, with SB3's default."""
    fields: dict[str, Any] = {}
    for name, p in constructor_parameters(algo).items():
        hint = TYPES[algo].get(name) or _yaml_type(p.annotation)
        if name not in SET_BY_TRAINING and hint is not None:
            fields[name] = (hint, p.default)
    cls = algorithm_class(algo)
    return create_model(
        f"{cls.__name__}Params",
        __base__=Hyperparams,
        __doc__=f"Keyword arguments of SB3's {cls.__name__} (its defaults) and our own keys.",
        **fields,
    )


def hyperparams_from_dict(algo: str, data: Any) -> Hyperparams:
    """Validate a ``hyperparams`` mapping for ``algo`` (see the module docstring)."""
    model = hyperparams_model(algo)
    if isinstance(data, Mapping):
        parameters = constructor_parameters(algo)
        for name in data:
            if name in SET_BY_TRAINING:
                raise ConfigError(
                    f"hyperparams.{name}: set by the training code, not in hyperparams; "
                    f"{SET_BY_TRAINING[name]}"
                )
            if name in parameters and name not in model.model_fields:
                raise ConfigError(
                    f"hyperparams.{name}: takes a Python object "
                    f"({parameters[name].annotation}), which a YAML config cannot give"
                )
    return validated(model, data, "hyperparams")


def constructor_kwargs(hyperparams: Hyperparams) -> dict[str, Any]:
    """The SB3 constructor arguments of ``hyperparams`` (every one, SB3's defaults included),
    without our own keys; ``action_noise`` still a ``NoiseConfig``."""
    names = type(hyperparams).model_fields
    return {name: getattr(hyperparams, name) for name in names if name not in OWN_HYPERPARAMS}
