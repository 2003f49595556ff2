"""Where config data comes from: YAML files and command-line ``KEY=VALUE`` overrides.

YAML is safe-loaded with YAML 1.2 floats (``3e-4`` is a number) and duplicate keys are
errors. An override sets one dotted key; its VALUE is parsed as a YAML scalar or flow
collection, never evaluated as code.

A relative path that names no file is looked up among the shipped configs (``shipped_configs``:
the checkout's ``configs/``, or ``<prefix>/share/exoped/configs`` installed from the wheel), with
or without its leading ``configs/``: ``exoped-train --config smoke.yaml`` works from anywhere.
"""

from __future__ import annotations

import importlib.metadata
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from exoped_rl.config.validation import ConfigError


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads YAML 1.2 floats (``1e-4``) and rejects duplicate keys."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise ConfigError(f"duplicate key {key!r} (line {key_node.start_mark.line + 1})")
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


_CHECKOUT = Path(__file__).resolve().parents[2]  # the repository root, when run from one
_SHARE = ("share", "exoped", "configs")  # where the wheel installs configs/ (pyproject.toml)


def shipped_configs() -> Path | None:
    """The folder of the configs that ship with exoped: the checkout's ``configs/`` when the
    package runs from one, else ``<prefix>/share/exoped/configs`` as installed from the wheel
    (found through the distribution's file list, whatever the install scheme); None if neither.
    """
    if (_CHECKOUT / "pyproject.toml").is_file() and (_CHECKOUT / "configs").is_dir():
        return _CHECKOUT / "configs"
    try:
        files = importlib.metadata.distribution("exoped").files or ()
    except importlib.metadata.PackageNotFoundError:
        return None
    for file in files:
        parts = file.parts
        for i in range(len(parts) - len(_SHARE)):
            if parts[i : i + len(_SHARE)] == _SHARE:
                folder = Path(file.locate()).resolve().parents[len(parts) - i - len(_SHARE) - 1]
                return folder if folder.is_dir() else None
    return None


def shipped_config(path: Path | str) -> Path | None:
    """The shipped config a relative ``path`` names (``smoke.yaml``, ``env/exoped.yaml`` or
    ``configs/smoke.yaml``), or None."""
    path = Path(path)
    folder = shipped_configs()
    if path.is_absolute() or folder is None:
        return None
    names = [path] + ([Path(*path.parts[1:])] if path.parts[0:1] == ("configs",) else [])
    for name in names:
        if name.parts and (folder / name).is_file():
            return folder / name
    return None


def load_yaml(path: Path | str) -> Any:
    """Safe-load one YAML file; a missing or malformed file raises ``ConfigError``.

    A relative path that names no file loads the shipped config of that name, if any
    (``shipped_config``); its relative ``env.kwargs_file`` is then made absolute (relative to the
    shipped file), since the config's reader resolves it relative to the path it was given.
    """
    path = Path(path)
    shipped = None if path.exists() else shipped_config(path)
    if shipped is not None:
        return _kwargs_file_beside(load_yaml(shipped), shipped)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(f"config file {path} not found") from None
    except OSError as e:
        raise ConfigError(f"cannot read config file {path}: {e.strerror}") from None
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"{path} is not valid YAML: {e}") from None


def _kwargs_file_beside(data: Any, path: Path) -> Any:
    """``data`` with a relative ``env.kwargs_file`` made absolute, relative to ``path``'s folder."""
    env = data.get("env") if isinstance(data, Mapping) else None
    name = env.get("kwargs_file") if isinstance(env, Mapping) else None
    if not isinstance(name, str) or Path(name).is_absolute():
        return data
    return {**data, "env": {**env, "kwargs_file": str(path.parent / name)}}


def parse_value(text: str) -> Any:
    """Parse one command-line value as YAML (``3e-4`` -> float, ``[64, 64]`` -> list)."""
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except (yaml.YAMLError, ConfigError) as e:
        raise ConfigError(f"cannot parse value {text!r}: {e}") from None


def dump_yaml(data: Any) -> str:
    """YAML text of plain data (tuples written as lists), keys in the given order."""
    return yaml.safe_dump(plain(data), sort_keys=False, default_flow_style=None)


def plain(data: Any) -> Any:
    """``data`` with mappings as dicts of str keys and tuples as lists (YAML-ready)."""
    if isinstance(data, Mapping):
        return {str(k): plain(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [plain(v) for v in data]
    return data


_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")


def parse_override(text: str) -> tuple[str, Any]:
    """``"hyperparams.gamma=0.98"`` -> ``("hyperparams.gamma", 0.98)``."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not _KEY.fullmatch(key):
        raise ConfigError(f"override must be KEY=VALUE with a dotted KEY, got {text!r}")
    try:
        return key, parse_value(value)
    except ConfigError as e:
        raise ConfigError(f"override {key}: {e}") from None


def apply_overrides(
    data: Mapping[str, Any],
    overrides: Sequence[str] = (),
    settings: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """A copy of ``data`` with ``settings`` (dotted key -> value) and then each ``KEY=VALUE``
    override set, creating sections as needed."""
    out = _copy(data)
    items = [(str(k), v) for k, v in (settings or {}).items()]
    items += [parse_override(text) for text in overrides]
    for key, value in items:
        if not _KEY.fullmatch(key):
            raise ConfigError(f"override key must be dotted names, got {key!r}")
        parts = key.split(".")
        node = out
        for i, part in enumerate(parts[:-1]):
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            if not isinstance(child, dict):
                raise ConfigError(f"override {key}: {'.'.join(parts[: i + 1])} is not a section")
            node = child
        node[parts[-1]] = _copy(value)
    return out


def _copy(data: Any) -> Any:
    if isinstance(data, Mapping):
        return {k: _copy(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_copy(v) for v in data]
    return data
