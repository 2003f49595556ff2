"""Training configurations: YAML files -> validated, frozen dataclasses.

A config is one YAML file (``configs/*.yaml``) whose sections map one to one onto the
dataclasses below::

    algo: ppo                  # ppo | sac | td3
    seed: 0
    total_timesteps: 1000000
    env:        EnvConfig       (id, kwargs_file, kwargs, n_envs, vec_env, max_episode_steps,
                                 residual: ResidualConfig (base, scale) or null)
    normalize:  NormalizeConfig (VecNormalize of observations and rewards)
    policy:     PolicyConfig    (network of the SB3 MlpPolicy)
    hyperparams: PPOParams | SACParams | TD3Params (chosen by ``algo``)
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
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import math
import re
import types
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

import yaml

Algorithm = Literal["ppo", "sac", "td3"]


class ConfigError(ValueError):
    """A bad configuration: the message names the key (or file) and what was expected."""


# ---------------------------------------------------------------------------------- YAML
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


def load_yaml(path: Path | str) -> Any:
    """Safe-load one YAML file; a missing or malformed file raises ``ConfigError``."""
    path = Path(path)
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


def parse_value(text: str) -> Any:
    """Parse one command-line value as YAML (``3e-4`` -> float, ``[64, 64]`` -> list)."""
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except (yaml.YAMLError, ConfigError) as e:
        raise ConfigError(f"cannot parse value {text!r}: {e}") from None


def dump_yaml(data: Any) -> str:
    """YAML text of plain data (tuples written as lists), keys in the given order."""
    return yaml.safe_dump(_plain(data), sort_keys=False, default_flow_style=None)


def _plain(data: Any) -> Any:
    if isinstance(data, Mapping):
        return {str(k): _plain(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [_plain(v) for v in data]
    return data


# ---------------------------------------------------------------------------------- schema
def _range(
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> dict[str, Any]:
    """Field metadata: the allowed interval of a number."""
    return {"range": (low, high, low_open, high_open)}


@dataclass(frozen=True)
class ResidualConfig:
    """Train a correction of a baseline's actions (``exoped_rl.residual``): the env gets
    ``clip(baseline + scale * agent, -1, 1)``."""

    base: str  # a baseline spec of policies/, e.g. obstacle_aware or constant:step_length=0.8
    scale: float = field(default=0.3, metadata=_range(0.0, 2.0, low_open=True))
    # of the step time (None: scale); a change of ts re-plans the stride, so keep it small
    step_time_scale: float | None = field(default=None, metadata=_range(0.0, 2.0, low_open=True))

    def __post_init__(self) -> None:
        from policies import parse_baseline

        try:
            parse_baseline(self.base)
        except ValueError as e:
            raise ConfigError(f"env.residual.base: {e}") from None

    def wrap(self, env: Any) -> Any:
        """``env`` wrapped in the ``ResidualAction`` these settings describe."""
        from exoped_rl.residual import ResidualAction

        return ResidualAction(env, self.base, self.scale, self.step_time_scale)

    def wrap_vec(self, venv: Any) -> Any:
        """An SB3 ``VecEnv`` wrapped in the ``ResidualVecEnv`` these settings describe."""
        from exoped_rl.residual import ResidualVecEnv

        return ResidualVecEnv(venv, self.base, self.scale, self.step_time_scale)


@dataclass(frozen=True)
class EnvConfig:
    """The environment: id, constructor kwargs, and how many run in parallel."""

    id: str = "Exoped-v1"
    kwargs_file: str | None = None  # flat YAML mapping, relative to the config file
    kwargs: dict[str, Any] = field(default_factory=dict)
    n_envs: int = field(default=16, metadata=_range(1, 1024))
    # batched: one process, one batched tick for all envs (exoped_rl.vec_env.ExopedVecEnv)
    vec_env: Literal["batched", "subproc", "dummy"] = "batched"
    max_episode_steps: int | None = field(default=None, metadata=_range(1))
    residual: ResidualConfig | None = None  # None: the agent's actions go to the env as they are


@dataclass(frozen=True)
class NormalizeConfig:
    """``VecNormalize``: running normalisation of observations and/or rewards."""

    obs: bool = True
    reward: bool = True
    clip_obs: float = field(default=10.0, metadata=_range(0.0, low_open=True))
    clip_reward: float = field(default=10.0, metadata=_range(0.0, low_open=True))

    @property
    def enabled(self) -> bool:
        return self.obs or self.reward


@dataclass(frozen=True)
class PolicyConfig:
    """The MlpPolicy's network; None keeps the algorithm's default."""

    net_arch: tuple[int, ...] | dict[str, tuple[int, ...]] | None = None
    activation_fn: Literal["tanh", "relu", "elu", "leaky_relu"] | None = None
    log_std_init: float | None = None  # ppo, sac
    ortho_init: bool | None = None  # ppo
    n_critics: int | None = field(default=None, metadata=_range(1, 10))  # sac, td3


@dataclass(frozen=True)
class PPOParams:
    """Hyperparameters of SB3's PPO (names as its constructor's)."""

    learning_rate: float = field(default=3e-4, metadata=_range(0.0, 1.0, low_open=True))
    lr_schedule: Literal["constant", "linear"] = "constant"
    n_steps: int = field(default=1024, metadata=_range(2))
    batch_size: int = field(default=256, metadata=_range(2))
    n_epochs: int = field(default=10, metadata=_range(1))
    gamma: float = field(default=0.99, metadata=_range(0.0, 1.0, low_open=True))
    gae_lambda: float = field(default=0.95, metadata=_range(0.0, 1.0))
    clip_range: float = field(default=0.2, metadata=_range(0.0, 10.0, low_open=True))
    clip_range_vf: float | None = field(default=None, metadata=_range(0.0, low_open=True))
    normalize_advantage: bool = True
    ent_coef: float = field(default=0.0, metadata=_range(0.0, 1.0))
    vf_coef: float = field(default=0.5, metadata=_range(0.0, 10.0))
    max_grad_norm: float = field(default=0.5, metadata=_range(0.0, low_open=True))
    use_sde: bool = False
    sde_sample_freq: int = field(default=-1, metadata=_range(-1))
    target_kl: float | None = field(default=None, metadata=_range(0.0, low_open=True))
    stats_window_size: int = field(default=100, metadata=_range(1))


@dataclass(frozen=True)
class NoiseConfig:
    """Exploration noise added to a deterministic policy's actions (TD3)."""

    kind: Literal["normal", "ornstein_uhlenbeck"] = "normal"
    sigma: float = field(default=0.1, metadata=_range(0.0, 2.0))


@dataclass(frozen=True)
class _OffPolicyParams:
    """Hyperparameters SB3's SAC and TD3 share (names as their constructors')."""

    learning_rate: float = field(default=3e-4, metadata=_range(0.0, 1.0, low_open=True))
    lr_schedule: Literal["constant", "linear"] = "constant"
    buffer_size: int = field(default=300_000, metadata=_range(1))
    learning_starts: int = field(default=10_000, metadata=_range(0))
    batch_size: int = field(default=256, metadata=_range(1))
    tau: float = field(default=0.005, metadata=_range(0.0, 1.0, low_open=True))
    gamma: float = field(default=0.99, metadata=_range(0.0, 1.0, low_open=True))
    train_freq: int = field(default=1, metadata=_range(1))
    gradient_steps: int = field(default=1, metadata=_range(-1))

    def __post_init__(self) -> None:
        _check_gradient_steps(self.gradient_steps)


@dataclass(frozen=True)
class SACParams(_OffPolicyParams):
    """Hyperparameters of SB3's SAC (names as its constructor's)."""

    ent_coef: float | str = "auto"  # a number > 0, "auto" or "auto_<initial value>"
    target_update_interval: int = field(default=1, metadata=_range(1))
    target_entropy: float | str = "auto"  # a number or "auto"
    use_sde: bool = False
    sde_sample_freq: int = field(default=-1, metadata=_range(-1))
    use_sde_at_warmup: bool = False
    stats_window_size: int = field(default=100, metadata=_range(1))

    def __post_init__(self) -> None:
        super().__post_init__()
        if isinstance(self.ent_coef, str):
            if not re.fullmatch(r"auto(_[0-9]*\.?[0-9]+(e[-+]?[0-9]+)?)?", self.ent_coef):
                raise ConfigError(
                    "hyperparams.ent_coef must be a number > 0, 'auto' or 'auto_<value>', "
                    f"got {self.ent_coef!r}"
                )
        elif not self.ent_coef > 0:
            raise ConfigError(f"hyperparams.ent_coef must be > 0, got {self.ent_coef!r}")
        if isinstance(self.target_entropy, str) and self.target_entropy != "auto":
            raise ConfigError(
                f"hyperparams.target_entropy must be a number or 'auto', "
                f"got {self.target_entropy!r}"
            )


@dataclass(frozen=True)
class TD3Params(_OffPolicyParams):
    """Hyperparameters of SB3's TD3 (names as its constructor's)."""

    learning_rate: float = field(default=1e-3, metadata=_range(0.0, 1.0, low_open=True))
    action_noise: NoiseConfig | None = field(default_factory=NoiseConfig)
    policy_delay: int = field(default=2, metadata=_range(1))
    target_policy_noise: float = field(default=0.2, metadata=_range(0.0))
    target_noise_clip: float = field(default=0.5, metadata=_range(0.0))
    stats_window_size: int = field(default=100, metadata=_range(1))


def _check_gradient_steps(value: int) -> None:
    if value == 0:
        raise ConfigError("hyperparams.gradient_steps must be >= 1 or -1 (as many as env steps)")


#: Our own keys of the hyperparameter sections, not SB3 constructor arguments.
OWN_HYPERPARAMS = ("lr_schedule",)
HYPERPARAMS: dict[str, type] = {"ppo": PPOParams, "sac": SACParams, "td3": TD3Params}
_POLICY_KEYS = {  # PolicyConfig fields each algorithm accepts (besides the network)
    "ppo": {"log_std_init", "ortho_init"},
    "sac": {"log_std_init", "n_critics"},
    "td3": {"n_critics"},
}
_NET_ARCH_KEYS = {"ppo": {"pi", "vf"}, "sac": {"pi", "qf"}, "td3": {"pi", "qf"}}


@dataclass(frozen=True)
class TrainConfig:
    """Checkpoints, evaluation during training, logging and compute."""

    checkpoint_freq: int = field(default=50_000, metadata=_range(1))  # env steps
    keep_checkpoints: int = field(default=3, metadata=_range(1))
    eval_freq: int = field(default=25_000, metadata=_range(0))  # env steps; 0: no evaluation
    eval_episodes: int = field(default=5, metadata=_range(1))
    eval_seed: int = field(default=1_000_000, metadata=_range(0, 2**31 - 1))
    progress_bar: bool = True
    device: Literal["cpu", "auto", "cuda"] = "cpu"
    torch_threads: int = field(default=1, metadata=_range(1, 256))
    log_interval: int = field(default=1, metadata=_range(1))
    verbose: int = field(default=1, metadata=_range(0, 2))


@dataclass(frozen=True)
class Config:
    """One training run, fully specified."""

    algo: Algorithm
    total_timesteps: int = field(metadata=_range(1))
    seed: int = field(default=0, metadata=_range(0, 2**31 - 1))
    env: EnvConfig = field(default_factory=EnvConfig)
    normalize: NormalizeConfig = field(default_factory=NormalizeConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    hyperparams: PPOParams | SACParams | TD3Params = field(default_factory=PPOParams)
    train: TrainConfig = field(default_factory=TrainConfig)

    def __post_init__(self) -> None:
        expected = HYPERPARAMS[self.algo]
        if not isinstance(self.hyperparams, expected):
            raise ConfigError(f"hyperparams must be {expected.__name__} for algo {self.algo}")
        for name in ("log_std_init", "ortho_init", "n_critics"):
            if getattr(self.policy, name) is not None and name not in _POLICY_KEYS[self.algo]:
                raise ConfigError(f"policy.{name} does not apply to {self.algo}")
        arch = self.policy.net_arch
        if isinstance(arch, dict) and set(arch) != _NET_ARCH_KEYS[self.algo]:
            raise ConfigError(
                f"policy.net_arch for {self.algo} must have the keys "
                f"{sorted(_NET_ARCH_KEYS[self.algo])}, got {sorted(arch)}"
            )
        hp = self.hyperparams
        if isinstance(hp, PPOParams):
            rollout = hp.n_steps * self.env.n_envs
            if hp.batch_size > rollout:
                raise ConfigError(
                    f"hyperparams.batch_size ({hp.batch_size}) must be <= hyperparams.n_steps "
                    f"* env.n_envs ({hp.n_steps} * {self.env.n_envs} = {rollout})"
                )


# ---------------------------------------------------------------------------------- parsing
def _describe(hint: Any) -> str:
    origin = get_origin(hint)
    if hint is type(None):
        return "null"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(hint))
    if origin in (Union, types.UnionType):
        return " or ".join(_describe(a) for a in get_args(hint))
    if origin is tuple:
        return f"a list of {_describe(get_args(hint)[0])}s"
    if origin is dict:
        return "a mapping"
    if dataclasses.is_dataclass(hint):
        return "a mapping"
    return {bool: "true or false", int: "an integer", float: "a number", str: "a string"}.get(
        hint, str(hint)
    )


def _check_range(key: str, value: float, meta: Mapping[str, Any]) -> None:
    if "range" not in meta:
        return
    low, high, low_open, high_open = meta["range"]
    ok = (low is None or (value > low if low_open else value >= low)) and (
        high is None or (value < high if high_open else value <= high)
    )
    if not ok:
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        raise ConfigError(f"{key} must be in {left}{lo}, {hi}{right}, got {value!r}")


def _convert(hint: Any, value: Any, key: str, meta: Mapping[str, Any]) -> Any:
    """Check ``value`` against the type ``hint`` (and range) and return it converted."""
    origin = get_origin(hint)
    if origin in (Union, types.UnionType):
        options = get_args(hint)
        if value is None:
            if type(None) in options:
                return None
            raise ConfigError(f"{key} must be {_describe(hint)}, got null")
        sections = [o for o in options if dataclasses.is_dataclass(o)]
        if isinstance(value, Mapping) and len(sections) == 1:  # a section: its own errors
            return _convert(sections[0], value, key, meta)
        errors = []
        for option in options:
            if option is type(None):
                continue
            try:
                return _convert(option, value, key, meta)
            except ConfigError as e:
                errors.append(str(e))
        range_errors = [e for e in errors if " must be in " in e]
        raise ConfigError(
            range_errors[0] if range_errors else f"{key} must be {_describe(hint)}, got {value!r}"
        )
    if origin is Literal:
        if value not in get_args(hint) or isinstance(value, bool):
            raise ConfigError(f"{key} must be {_describe(hint)}, got {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple) or not value:
            raise ConfigError(f"{key} must be {_describe(hint)}, got {value!r}")
        item = get_args(hint)[0]
        return tuple(
            _convert(item, v, f"{key}[{i}]", {"range": (1, None, False, False)})
            for i, v in enumerate(value)
        )
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{key} must be a mapping, got {value!r}")
        value_hint = get_args(hint)[1]
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise ConfigError(f"{key} keys must be strings, got {k!r}")
            out[k] = v if value_hint is Any else _convert(value_hint, v, f"{key}.{k}", {})
        return out
    if dataclasses.is_dataclass(hint):
        return from_dict(hint, value, key)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} must be true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            value = int(value)  # 1e6 in YAML is a float
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key} must be an integer, got {value!r}")
        _check_range(key, value, meta)
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{key} must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{key} must be finite, got {value!r}")
        _check_range(key, value, meta)
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} must be a string, got {value!r}")
        return value
    if hint is Any:
        return value
    raise TypeError(f"unsupported config type {hint!r} for {key}")  # a bug in the schema


def _unknown(key: str, name: str, allowed: Sequence[str]) -> ConfigError:
    close = difflib.get_close_matches(name, allowed, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return ConfigError(f"{key}: unknown key{hint}; allowed: {', '.join(allowed)}")


def from_dict(
    cls: type, data: Any, prefix: str = "", types_: Mapping[str, Any] | None = None
) -> Any:
    """Build the dataclass ``cls`` from a mapping, strictly (see the module docstring).

    ``types_`` replaces the declared type of some fields (used for ``hyperparams``).
    """
    where = prefix or "config"
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where} must be a mapping, got {data!r}")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for name in data:
        if name not in fields:
            raise _unknown(f"{prefix}.{name}" if prefix else str(name), str(name), list(fields))
    values = {}
    for name, f in fields.items():
        key = f"{prefix}.{name}" if prefix else name
        if name not in data:
            no_default = f.default is dataclasses.MISSING
            if no_default and f.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{key} is required")
            if types_ and name in types_:
                values[name] = from_dict(types_[name], {}, key)
            continue
        hint = types_[name] if types_ and name in types_ else hints[name]
        values[name] = _convert(hint, data[name], key, f.metadata)
    return cls(**values)


def to_dict(obj: Any) -> dict[str, Any]:
    """Plain data of a config dataclass (tuples as lists), ready for ``dump_yaml``."""
    return _plain(dataclasses.asdict(obj))


def config_from_dict(data: Any) -> Config:
    """Validate a whole config mapping (hyperparams checked against ``algo``'s schema)."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"config must be a mapping, got {data!r}")
    if "algo" not in data:
        raise ConfigError("algo is required (one of 'ppo', 'sac', 'td3')")
    algo = _convert(Algorithm, data["algo"], "algo", {})
    return from_dict(Config, data, "", {"hyperparams": HYPERPARAMS[algo]})


# ---------------------------------------------------------------------------------- overrides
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


# ---------------------------------------------------------------------------------- env kwargs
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
    """Build the env (and its residual baseline) once so that their own argument checks
    fail now, naming the argument."""
    import gymnasium as gym

    import exoped_env  # noqa: F401

    try:
        env = gym.make(env_id, max_episode_steps=max_episode_steps, **kwargs)
    except (ValueError, TypeError) as e:
        raise ConfigError(f"env.kwargs: {e}") from None
    if residual is not None:
        try:
            env = residual.wrap(env)
        except ValueError as e:
            raise ConfigError(f"env.residual: {e}") from None
    env.close()


# ---------------------------------------------------------------------------------- loading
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
    data = apply_overrides(data, overrides, settings)
    env = data.get("env")
    if isinstance(env, Mapping) and env.get("kwargs_file") is not None:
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
        check_env_kwargs(str(env.get("id", EnvConfig.id)), from_file, source=str(file))
        env["kwargs"] = {**from_file, **inline}
        env["kwargs_file"] = str(file)
        data = {**data, "env": env}
    config = config_from_dict(data)
    kwargs = check_env_kwargs(config.env.id, config.env.kwargs)
    config = dataclasses.replace(config, env=dataclasses.replace(config.env, kwargs=kwargs))
    if check_env:
        validate_env(
            config.env.id, config.env.kwargs, config.env.max_episode_steps, config.env.residual
        )
    return config


def resolved(config: Config) -> dict[str, Any]:
    """The config as plain data with every env kwarg spelled out (defaults included).

    Written into each run folder: loading it again gives the same run even if the env's
    defaults change later. ``env.kwargs_file`` is dropped (its values are in ``kwargs``).
    """
    data = to_dict(config)
    data["env"]["kwargs"] = _plain(resolved_env_kwargs(config.env.id, config.env.kwargs))
    data["env"]["kwargs_file"] = None
    return data
