"""The ``hyperparams:`` section: keyword arguments of the learner's constructor.

The names are those of the constructor of the class of ``algo``, a registered learner
(``exoped_rl.config.learners``: PPO, SAC, TD3, TQC, CrossQ, the paired searches), read by
``inspect.signature``, and a value the config does not set is the constructor's default.
Every name is checked against the signature (an unknown one is an error with a
did-you-mean); the ones the learner's entry knows are also checked for type and range
(``Learner.hyperparams``), the others for the type of their annotation. Arguments the
training code sets itself (``SET_BY_TRAINING``: policy, env, seed, device, ...) are refused
with where they go instead, and so are arguments only Python objects can give
(``replay_buffer_class``).

Our own keys (``OWN_HYPERPARAMS``): ``warmup``, ``warmup_std``, ``initial_std`` and
``actor_delay`` repair an off-policy residual's start (``exoped_rl.train.warm_start``). Two
entries are not taken as they are: ``lr_schedule`` (our own key)
turns ``learning_rate`` into a linear decay, and ``action_noise`` is written as
``{kind: normal | ornstein_uhlenbeck, sigma}`` and becomes SB3's noise object in training.
"""

from __future__ import annotations

import functools
import inspect
import types
from collections.abc import Mapping
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import create_model

from exoped_rl.config.learners import Learner, learner
from exoped_rl.config.validation import (
    Bool,
    ConfigError,
    Float,
    Int,
    Section,
    Str,
    interval,
    validated,
)


@functools.cache
def _parameters(entry: Learner) -> dict[str, inspect.Parameter]:
    """The constructor's keyword parameters; through a ``**kwargs`` it passes on, those of the
    next constructor up the class's MRO too (the parent's, for arguments it does not set)."""
    variadic = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    found: dict[str, inspect.Parameter] = {}
    for cls in entry.algorithm_class().__mro__:
        if "__init__" not in vars(cls):
            continue
        parameters = inspect.signature(cls.__init__, eval_str=True).parameters
        for name, p in parameters.items():
            if name != "self" and p.kind not in variadic:
                found.setdefault(name, p)
        if all(p.kind != inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
            break
    return found


def constructor_parameters(algo: str) -> dict[str, inspect.Parameter]:
    """The keyword parameters of the constructor of ``algo``'s class, with those it passes
    on through ``**kwargs`` (its parent's)."""
    return _parameters(learner(algo))


class Hyperparams(Section):
    """Base of the models of ``hyperparams_model``: our own keys, then SB3's arguments."""

    lr_schedule: Literal["constant", "linear"] = "constant"  # linear: learning_rate -> 0
    # off-policy residuals (exoped_rl.train.warm_start): the warm-up on the base, the actor's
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


def hyperparams_model(algo: str) -> type[Hyperparams]:
    """The model of ``algo``'s hyperparameters: one field per constructor argument that a
    config may set, with the constructor's default."""
    return _model(learner(algo))


@functools.cache
def _model(entry: Learner) -> type[Hyperparams]:
    fields: dict[str, Any] = {}
    for name, p in _parameters(entry).items():
        hint = entry.hyperparams.get(name) or _yaml_type(p.annotation)
        if name not in SET_BY_TRAINING and hint is not None:
            fields[name] = (hint, p.default)
    cls = entry.algorithm_class()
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
