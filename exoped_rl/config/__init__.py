"""Training configurations: YAML files -> validated, frozen pydantic models.

A config is one YAML file (``configs/*.yaml``) whose sections map one to one onto the
models of ``exoped_rl.config.schema``::

    algo: ppo                  # a registered learner (exoped_rl.config.learners)
    seed: 0
    total_timesteps: 1000000
    env:        EnvConfig       (id, kwargs_file, kwargs, n_envs, vec_env, max_episode_steps,
                                 residual: ResidualConfig (base, scale) or null)
    normalize:  NormalizeConfig (VecNormalize of observations and rewards)
    policy:     PolicyConfig    (network of the SB3 MlpPolicy)
    hyperparams:                keyword arguments of the learner's constructor, its
                                defaults for the rest (exoped_rl.config.hyperparams)
    train:      TrainConfig     (checkpoints, evaluation, logging, device)

Loading is strict: YAML is safe-loaded (with YAML 1.2 floats, so ``3e-4`` is a number) and
duplicate keys are errors; unknown keys, wrong types and out-of-range values raise
``ConfigError`` naming the dotted key (``hyperparams.gamma must be in (0, 1], got 1.5``).
Command-line overrides ``KEY=VALUE`` set one dotted key each; VALUE is parsed as a YAML
scalar or flow collection (never evaluated as code).

Env kwargs are passed one to one to the env constructor. They come from ``env.kwargs_file``
(a flat YAML mapping, path relative to the config file, e.g. ``env/exoped.yaml``) updated by
the inline ``env.kwargs``; their names are checked against the constructor's signature and
their values by building the env once, all before any training starts.

The package's modules, each name imported from the one that defines it: ``schema`` (the
sections), ``learners`` (the registry of the learners ``algo`` names), ``hyperparams`` (the
learners' hyperparameters), ``env_kwargs`` (checking the env kwargs), ``sources`` (YAML
files and overrides), ``validation`` (``ConfigError``, the strict field types); this module
reads whole configs (``load_config``, ``config_from_dict``, ``resolved``, ``to_dict``,
``with_env_kwargs``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from exoped_rl.config.env_kwargs import check_env_kwargs, resolved_env_kwargs, validate_env
from exoped_rl.config.learners import learners
from exoped_rl.config.schema import Config, EnvConfig
from exoped_rl.config.sources import apply_overrides, load_yaml, plain
from exoped_rl.config.validation import ConfigError, validated

__all__ = ["config_from_dict", "load_config", "resolved", "to_dict", "with_env_kwargs"]


def config_from_dict(data: Any) -> Config:
    """Validate a whole config mapping (hyperparams checked against ``algo``'s constructor)."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"config must be a mapping, got {data!r}")
    if "algo" not in data:
        raise ConfigError(f"algo is required (one of {', '.join(map(repr, learners()))})")
    return validated(Config, data)


def to_dict(obj: BaseModel) -> dict[str, Any]:
    """Plain data of a config model (tuples as lists), ready for ``dump_yaml``."""
    return plain(obj.model_dump())


def with_env_kwargs(config: Config) -> Config:
    """``config`` with its env kwargs checked against the constructor (lists -> tuples)."""
    kwargs = check_env_kwargs(config.env.id, config.env.kwargs)
    return config.model_copy(update={"env": config.env.model_copy(update={"kwargs": kwargs})})


def _merge_kwargs_file(data: dict[str, Any], path: Path) -> dict[str, Any]:
    """``data`` with the mapping of ``env.kwargs_file`` under the inline ``env.kwargs``."""
    env = data.get("env")
    if not isinstance(env, Mapping) or env.get("kwargs_file") is None:
        return data
    env = dict(env)
    name = env["kwargs_file"]
    if not isinstance(name, str):
        raise ConfigError(f"env.kwargs_file must be a string, got {name!r}")
    file = Path(name) if Path(name).is_absolute() else path.parent / name
    if not file.is_file():
        raise ConfigError(f"env.kwargs_file: {file} not found")
    from_file = load_yaml(file)
    if from_file is None:
        from_file = {}
    if not isinstance(from_file, Mapping):
        raise ConfigError(f"env.kwargs_file: {file} must hold a mapping of env kwargs")
    inline = env.get("kwargs") or {}
    if not isinstance(inline, Mapping):
        raise ConfigError(f"env.kwargs must be a mapping, got {inline!r}")
    env_id = env.get("id", EnvConfig.model_fields["id"].default)
    check_env_kwargs(str(env_id), from_file, source=str(file))
    env["kwargs"] = {**from_file, **inline}
    env["kwargs_file"] = str(file)
    return {**data, "env": env}


def load_config(
    path: Path | str,
    overrides: Sequence[str] = (),
    *,
    settings: Mapping[str, Any] | None = None,
    check_env: bool = True,
) -> Config:
    """Read, override, merge the env kwargs file, and validate a config file.

    ``settings`` (dotted key -> value) are applied before the ``KEY=VALUE`` ``overrides``.
    With ``check_env`` the env is built once to validate the kwargs' values.
    """
    path = Path(path)
    data = load_yaml(path)
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path} must hold a mapping of config keys, got {data!r}")
    data = _merge_kwargs_file(apply_overrides(data, overrides, settings), path)
    config = with_env_kwargs(config_from_dict(data))
    if check_env:
        validate_env(
            config.env.id, config.env.kwargs, config.env.max_episode_steps, config.env.residual
        )
    return config


def resolved(config: Config) -> dict[str, Any]:
    """The config as plain data with every env kwarg and every hyperparameter spelled out
    (the env's and SB3's defaults included).

    Written into each run folder: loading it again gives the same run even if those
    defaults change later. ``env.kwargs_file`` is dropped (its values are in ``kwargs``).
    """
    data = to_dict(config)
    data["env"]["kwargs"] = plain(resolved_env_kwargs(config.env.id, config.env.kwargs))
    data["env"]["kwargs_file"] = None
    return data
