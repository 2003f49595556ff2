"""The study and sweep YAML files, as frozen pydantic models (unknown keys are errors).

A study (``exoped-study run``) is a grid of training runs::

    name: tiny                      # the study's name (Tune's experiment name)
    out: results/studies/tiny       # the study folder (relative: to the working folder)
    configs:                        # training configs, relative to this file or shipped
      - smoke.yaml                  # label: the file's stem
      - {name: slow_lr, config: smoke.yaml, set: [hyperparams.learning_rate=1e-4]}
    envs: [Exoped-v2]               # env ids (env.id of every config); null: each config's own
    seeds: [0, 1]                   # training seeds
    budget: {total_timesteps: 2000, time_limit: null}  # env steps; s of wall-clock per run
    validation: {seed: 1000000, episodes: 5}   # model selection during training
    test: {seed: 2000000, episodes: 100}       # the report's held-out episodes
    baselines: null                 # the report's baselines (null: heldout.BASELINES)
    resources: {cpus: 1, threads: 1}  # Ray CPUs a trial holds; threads of its train.py
    retries: 2                      # times a failed trial is retried from its checkpoint

A sweep (``exoped-study tune``) tunes one config's keys on validation episodes::

    name: tiny_sweep
    out: results/sweeps/tiny
    config: smoke.yaml
    set: []                         # overrides of the config, kept in the written best config
    env: null                       # env.id (null: the config's)
    seed: 0                         # the training seed of every trial
    budget: {total_timesteps: 2000}
    validation: {seed: 1000000, episodes: 2}
    test: {seed: 2000000, episodes: 100}  # only checked: validation never meets these seeds
    space:                          # dotted config key -> one sampler
      hyperparams.learning_rate: {loguniform: [1.0e-5, 1.0e-3]}
      hyperparams.n_epochs: {randint: [2, 5]}      # integers 2..5, both included
      hyperparams.gae_lambda: {uniform: [0.9, 0.99]}
      policy.activation_fn: {choice: [tanh, relu]}
    trials: 8
    search: {seed: 0}               # Optuna's TPE sampler seed
    scheduler: {grace_period: 500, reduction_factor: 2}  # ASHA, in env steps
    resources: {cpus: 1, threads: 1}
    retries: 1

``load_study`` and ``load_sweep`` read a file, make its paths absolute and check every
training config of it against ``exoped_rl.config`` (with the study's settings applied), so a
bad key fails before Ray starts. Errors are ``ConfigError``s naming the dotted key.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, NamedTuple

from pydantic import Field, model_validator

from exoped_rl.config import config_from_dict
from exoped_rl.config.schema import Config, TrainConfig
from exoped_rl.config.sources import apply_overrides, load_yaml, parse_override
from exoped_rl.config.validation import (
    ConfigError,
    Float,
    Int,
    Section,
    Str,
    interval,
    satisfies,
    validated,
)
from exoped_rl.studies.heldout import N_TEST, TEST_SEED

__all__ = [
    "Budget",
    "GridPoint",
    "Param",
    "Resources",
    "SeedRange",
    "StudyConfig",
    "SweepConfig",
    "TestEpisodes",
    "TrainingEntry",
    "grid",
    "load_study",
    "load_sweep",
    "sweep_overrides",
]

_SEED = Annotated[Int, interval(0, 2**31 - 1)]
_LABEL = Annotated[
    Str,
    satisfies(
        lambda s: s.replace("_", "").replace("-", "").isalnum(),
        "letters, digits, '_' or '-'",
    ),
]
#: Keys a study or sweep sets itself; a config's ``set`` may not.
_OWN_KEYS = (
    "seed",
    "total_timesteps",
    "env.id",
    "train.time_limit",
    "train.eval_seed",
    "train.eval_episodes",
    "train.torch_threads",
)


class Budget(Section):
    """How long each run trains: env steps, and optionally seconds of wall-clock."""

    total_timesteps: Annotated[Int, interval(1)]
    # s of wall-clock after which a run stops (train.time_limit); None: the steps alone
    time_limit: Annotated[Float, interval(1.0)] | None = None


class SeedRange(Section):
    """Episodes ``seed`` to ``seed + episodes - 1`` (env ``i`` reset with ``seed + i``)."""

    seed: _SEED
    episodes: Annotated[Int, interval(1)]

    @property
    def last(self) -> int:
        return self.seed + self.episodes - 1

    def meets(self, other: SeedRange) -> bool:
        return self.seed <= other.last and other.seed <= self.last


class TestEpisodes(SeedRange):
    """The report's held-out episodes; ``max_episode_steps`` a shorter time limit (ticks)
    for tiny studies (None: the env's registered limit, as the study protocol has it)."""

    max_episode_steps: Annotated[Int, interval(1)] | None = None


_VALIDATION = SeedRange(
    seed=TrainConfig.model_fields["eval_seed"].default,
    episodes=TrainConfig.model_fields["eval_episodes"].default,
)
_TEST = TestEpisodes(seed=TEST_SEED, episodes=N_TEST)


class Resources(Section):
    """What one trial holds: Ray CPUs, and the threads of its ``train.py`` (torch's threads,
    ``train.torch_threads``, and MuJoCo's batch, which takes the cores the process may use:
    the trial pins its ``train.py`` to that many cores of its node)."""

    cpus: Annotated[Float, interval(0.0, low_open=True)] = 1.0
    threads: Annotated[Int, interval(1, 256)] | None = None  # None: the CPUs, at least 1

    @property
    def n_threads(self) -> int:
        return self.threads if self.threads is not None else max(1, int(self.cpus))


class TrainingEntry(Section):
    """One training config of a study: a file, its label and overrides."""

    config: Str
    name: _LABEL | None = None  # None: the file's stem
    set: tuple[Str, ...] = ()  # KEY=VALUE overrides, as train.py --set

    @property
    def label(self) -> str:
        return self.name if self.name is not None else Path(self.config).stem


def _entry(value: Any) -> Any:
    return {"config": value} if isinstance(value, str) else value


class _Common(Section):
    """What a study and a sweep share."""

    name: _LABEL
    out: Str
    budget: Budget
    validation: SeedRange = _VALIDATION
    test: TestEpisodes = _TEST
    resources: Resources = Field(default_factory=Resources)
    retries: Annotated[Int, interval(0, 100)] = 2

    def _check_seeds(self, training: Sequence[int]) -> None:
        v, t = self.validation, self.test
        if v.meets(t):
            raise ConfigError(
                f"validation seeds {v.seed}-{v.last} overlap the test seeds {t.seed}-{t.last}: "
                "model selection must never see a test episode"
            )
        for seed in training:
            for name, r in (("validation", v), ("test", t)):
                if r.seed <= seed <= r.last:
                    raise ConfigError(
                        f"training seed {seed} is one of the {name} seeds {r.seed}-{r.last}"
                    )


class StudyConfig(_Common):
    """A learning study: every training config x env id x seed, trained as one run each."""

    configs: Annotated[tuple[TrainingEntry, ...], Field(min_length=1)]  # a path or a mapping
    envs: Annotated[tuple[Str, ...], Field(min_length=1)] | None = None
    seeds: Annotated[tuple[_SEED, ...], Field(min_length=1)]
    baselines: tuple[Str, ...] | None = None

    @model_validator(mode="before")
    @classmethod
    def _entries(cls, data: Any) -> Any:
        if isinstance(data, Mapping) and isinstance(data.get("configs"), list | tuple):
            return {**data, "configs": [_entry(c) for c in data["configs"]]}
        return data

    @model_validator(mode="after")
    def _consistent(self) -> StudyConfig:
        for name, values in (("seeds", self.seeds), ("envs", self.envs or ())):
            repeated = sorted({v for v in values if values.count(v) > 1})
            if repeated:
                raise ConfigError(f"{name}: each value once, got {list(repeated)} repeated")
        labels = [c.label for c in self.configs]
        repeated = sorted({v for v in labels if labels.count(v) > 1})
        if repeated:
            raise ConfigError(
                f"configs: labels must differ, got {repeated} twice (give each a name)"
            )
        self._check_seeds(self.seeds)
        return self


class Param(Section):
    """One hyperparameter's sampler: exactly one of the four keys."""

    uniform: tuple[Float, Float] | None = None
    loguniform: tuple[Float, Float] | None = None
    randint: tuple[Int, Int] | None = None  # both ends included
    choice: Annotated[tuple[Any, ...], Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _one(self) -> Param:
        given = [k for k in ("uniform", "loguniform", "randint", "choice") if getattr(self, k)]
        if len(given) != 1:
            raise ConfigError(
                "must give exactly one of uniform, loguniform, randint, choice, "
                f"got {given or 'none'}"
            )
        kind = given[0]
        if kind != "choice":
            low, high = getattr(self, kind)
            if not low < high:
                raise ConfigError(f"{kind} must be [low, high] with low < high, got {[low, high]}")
            if kind == "loguniform" and low <= 0:
                raise ConfigError(f"loguniform must have low > 0, got {low}")
        return self

    @property
    def kind(self) -> str:
        return next(k for k in ("uniform", "loguniform", "randint", "choice") if getattr(self, k))

    @property
    def examples(self) -> tuple[Any, ...]:
        """Values the sampler can draw that span its range (for checking the config)."""
        values = getattr(self, self.kind)
        return tuple(values)


class Search(Section):
    """Optuna's TPE sampler."""

    seed: _SEED = 0


class Scheduler(Section):
    """ASHA: trials compared after ``grace_period`` env steps, then every
    ``reduction_factor`` times as many; the worst are stopped."""

    grace_period: Annotated[Int, interval(1)]
    reduction_factor: Annotated[Float, interval(1.0, low_open=True)] = 2.0


class SweepConfig(_Common):
    """A hyperparameter sweep of one training config on validation episodes."""

    config: Str
    set: tuple[Str, ...] = ()
    env: Str | None = None
    seed: _SEED = 0
    space: Annotated[dict[Str, Param], Field(min_length=1)]
    trials: Annotated[Int, interval(1)]
    search: Search = Field(default_factory=Search)
    scheduler: Scheduler
    retries: Annotated[Int, interval(0, 100)] = 1

    @model_validator(mode="after")
    def _consistent(self) -> SweepConfig:
        self._check_seeds([self.seed])
        for key in self.space:
            if key in _OWN_KEYS:
                raise ConfigError(f"space.{key}: the sweep sets {key} itself")
        if self.scheduler.grace_period > self.budget.total_timesteps:
            raise ConfigError(
                f"scheduler.grace_period ({self.scheduler.grace_period}) must be <= "
                f"budget.total_timesteps ({self.budget.total_timesteps})"
            )
        return self


class GridPoint(NamedTuple):
    """One run of a study: its training config, env id, seed and ``train.py`` overrides."""

    label: str
    env_id: str
    seed: int
    config: str  # absolute path of the training config
    overrides: tuple[str, ...]

    @property
    def name(self) -> str:
        return f"{self.label}_{self.env_id}_s{self.seed}"


# -------------------------------------------------------------------------------- loading
def _config_path(name: str, folder: Path, key: str) -> str:
    """A training config's absolute path: relative to ``folder``, else a shipped config."""
    from exoped_rl.config.sources import shipped_config

    path = Path(name).expanduser()
    if not path.is_absolute() and (folder / path).is_file():
        path = folder / path
    elif not path.is_absolute():
        path = shipped_config(path) or path
    if not path.is_file():
        raise ConfigError(f"{key}: config file {name} not found (beside {folder} or shipped)")
    return str(path.resolve())


def _check_own_keys(overrides: Sequence[str], key: str) -> None:
    for text in overrides:
        name, _ = parse_override(text)
        if name in _OWN_KEYS:
            raise ConfigError(f"{key}: {name} is set by the study, not by an override")


def _training_config(path: str, overrides: Sequence[str], key: str) -> Config:
    """A training config with overrides, validated (the env is not built)."""
    data = load_yaml(path)
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path} must hold a mapping of config keys, got {data!r}")
    try:
        return config_from_dict(apply_overrides(data, overrides))
    except ConfigError as e:
        raise ConfigError(f"{key} ({path}): {e}") from None


def _read(path: Path | str) -> tuple[Path, dict[str, Any]]:
    """A study or sweep file's path (a shipped one by its relative name) and its mapping."""
    from exoped_rl.config.sources import shipped_config

    path = Path(path)
    if not path.exists():
        path = shipped_config(path) or path
    data = load_yaml(path)
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path} must hold a mapping, got {data!r}")
    return path, dict(data)


def study_overrides(study: StudyConfig, threads: int | None = None) -> tuple[str, ...]:
    """The overrides every run of ``study`` gets: budget, validation episodes, threads."""
    out = [
        f"total_timesteps={study.budget.total_timesteps}",
        f"train.eval_seed={study.validation.seed}",
        f"train.eval_episodes={study.validation.episodes}",
        f"train.torch_threads={threads or study.resources.n_threads}",
        "train.progress_bar=false",
    ]
    if study.budget.time_limit is not None:
        out.append(f"train.time_limit={study.budget.time_limit}")
    return tuple(out)


def grid(study: StudyConfig) -> list[GridPoint]:
    """The runs of a study, configs outermost, then env ids, then seeds; each checked."""
    points = []
    common = study_overrides(study)
    for i, entry in enumerate(study.configs):
        base = _training_config(entry.config, entry.set, f"configs[{i}]")
        for env_id in study.envs or (base.env.id,):
            for seed in study.seeds:
                overrides = (*entry.set, f"env.id={env_id}", f"seed={seed}", *common)
                config = _training_config(entry.config, overrides, f"configs[{i}]")
                if config.train.eval_freq > study.budget.total_timesteps:
                    raise ConfigError(
                        f"configs[{i}] ({entry.config}): train.eval_freq "
                        f"({config.train.eval_freq}) exceeds budget.total_timesteps "
                        f"({study.budget.total_timesteps}): no validation, no best model"
                    )
                if config.train.eval_freq == 0:
                    raise ConfigError(
                        f"configs[{i}] ({entry.config}): train.eval_freq is 0; a study selects "
                        "each run's best validation model, so it needs evaluations"
                    )
                points.append(GridPoint(entry.label, env_id, seed, entry.config, overrides))
    return points


def load_study(path: Path | str, out: Path | str | None = None) -> StudyConfig:
    """Read a study file (``out`` replaces its ``out``); paths made absolute; grid checked."""
    path, data = _read(path)
    study = validated(StudyConfig, data)
    entries = []
    for i, entry in enumerate(study.configs):
        _check_own_keys(entry.set, f"configs[{i}].set")
        config = _config_path(entry.config, path.parent, f"configs[{i}].config")
        entries.append(entry.model_copy(update={"config": config, "name": entry.label}))
    folder = Path(out if out is not None else study.out).expanduser().resolve()
    study = study.model_copy(update={"configs": tuple(entries), "out": str(folder)})
    grid(study)
    return study


def sweep_overrides(sweep: SweepConfig, params: Mapping[str, Any] | None = None) -> list[str]:
    """The overrides of a sweep's trial: the sweep's ``set``, its env, seed, budget and
    validation episodes, then the sampled ``params`` (dotted key -> value)."""
    out = list(sweep.set)
    if sweep.env is not None:
        out.append(f"env.id={sweep.env}")
    out += [
        f"seed={sweep.seed}",
        f"total_timesteps={sweep.budget.total_timesteps}",
        f"train.eval_seed={sweep.validation.seed}",
        f"train.eval_episodes={sweep.validation.episodes}",
        f"train.torch_threads={sweep.resources.n_threads}",
        "train.progress_bar=false",
    ]
    if sweep.budget.time_limit is not None:
        out.append(f"train.time_limit={sweep.budget.time_limit}")
    for key, value in (params or {}).items():
        out.append(f"{key}={_yaml_scalar(value)}")
    return out


def _yaml_scalar(value: Any) -> str:
    """A value as a ``KEY=VALUE`` override's YAML text (read back as the same value)."""
    import yaml

    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("\n...").strip()


def load_sweep(path: Path | str, out: Path | str | None = None) -> SweepConfig:
    """Read a sweep file (``out`` replaces its ``out``), its config path made absolute, and
    the config checked at each end of every sampler's range."""
    path, data = _read(path)
    sweep = validated(SweepConfig, data)
    _check_own_keys(sweep.set, "set")
    config = _config_path(sweep.config, path.parent, "config")
    folder = Path(out if out is not None else sweep.out).expanduser().resolve()
    sweep = sweep.model_copy(update={"config": config, "out": str(folder)})
    base = _training_config(config, sweep_overrides(sweep), "config")
    if not 0 < base.train.eval_freq <= sweep.budget.total_timesteps:
        raise ConfigError(
            f"config ({config}): train.eval_freq ({base.train.eval_freq}) must be in "
            f"(0, budget.total_timesteps = {sweep.budget.total_timesteps}]: the trials are "
            "compared on their validation evaluations"
        )
    for key, param in sweep.space.items():
        for value in param.examples:
            _training_config(config, sweep_overrides(sweep, {key: value}), f"space.{key}")
    return sweep
