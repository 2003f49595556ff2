"""Env kwargs of a config: names checked against the env constructor, values by building it.

The kwargs are passed one to one to the constructor of ``env.id``; their names are checked
against its signature (through ``**kwargs`` to its base classes) and their values by
building the env once, all before any training starts.
"""

from __future__ import annotations

import difflib
import inspect
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from exoped_rl.config.validation import ConfigError

if TYPE_CHECKING:
    from exoped_rl.config.schema import ResidualConfig


def env_parameters(env_id: str) -> dict[str, inspect.Parameter]:
    """Keyword parameters of the constructor of ``env_id`` (through ``**kwargs`` to bases)."""
    import gymnasium as gym

    import exoped_env  # noqa: F401  (registers the ids)

    try:
        spec = gym.spec(env_id)
    except gym.error.Error:
        known = [i for i in gym.registry if i.startswith("Exoped")]
        raise ConfigError(
            f"env.id: unknown environment {env_id!r}; Exoped ids: {', '.join(known)}"
        ) from None
    creator = spec.entry_point
    if isinstance(creator, str):
        creator = gym.envs.registration.load_env_creator(creator)
    chain = creator.__mro__ if inspect.isclass(creator) else (creator,)
    params: dict[str, inspect.Parameter] = {}
    for item in chain:
        init = item.__init__ if inspect.isclass(item) else item
        if inspect.isclass(item) and "__init__" not in vars(item):
            continue
        signature = inspect.signature(init)
        more = False
        for name, p in signature.parameters.items():
            if name == "self" or p.kind is p.VAR_POSITIONAL:
                continue
            if p.kind is p.VAR_KEYWORD:
                more = True
                continue
            params.setdefault(name, p)
        if not more:
            break
    return params


def check_env_kwargs(
    env_id: str, kwargs: Mapping[str, Any], source: str | None = None
) -> dict[str, Any]:
    """Names checked against the constructor; lists become tuples where the default is one.

    ``source`` names where the kwargs came from (a file) for the error message.
    """
    params = env_parameters(env_id)
    out = {}
    for name, value in kwargs.items():
        if not isinstance(name, str) or name not in params:
            close = difflib.get_close_matches(str(name), list(params), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            where = f"{source}: {name}" if source else f"env.kwargs.{name}"
            raise ConfigError(f"{where}: {env_id} has no argument {name!r}{hint}")
        default = params[name].default
        out[name] = (
            tuple(value) if isinstance(default, tuple) and isinstance(value, list) else value
        )
    return out


def resolved_env_kwargs(env_id: str, kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """Every constructor argument (defaults filled in) except ``render_mode``."""
    params = env_parameters(env_id)
    out = {
        name: p.default
        for name, p in params.items()
        if p.default is not inspect.Parameter.empty and name != "render_mode"
    }
    out.update(check_env_kwargs(env_id, kwargs))
    out.pop("render_mode", None)
    return out


def validate_env(
    env_id: str,
    kwargs: Mapping[str, Any],
    max_episode_steps: int | None,
    residual: ResidualConfig | None = None,
) -> None:
    """Build the env (and on it the baseline a residual corrects) once so that their own
    argument checks fail now, naming the argument."""
    import gymnasium as gym

    import exoped_env  # noqa: F401
    from policies import make_baseline

    try:
        env = gym.make(env_id, max_episode_steps=max_episode_steps, **kwargs)
    except (ValueError, TypeError) as e:
        raise ConfigError(f"env.kwargs: {e}") from None
    try:
        if residual is not None:
            make_baseline(residual.base, env)  # its scales are checked by ResidualConfig
    except ValueError as e:
        raise ConfigError(f"env.residual: {e}") from None
    finally:
        env.close()
