"""The sections of a training config, as frozen pydantic models (unknown keys are errors)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    BeforeValidator,
    Field,
    SerializeAsAny,
    ValidationInfo,
    field_validator,
    model_validator,
)

from exoped_rl.config.hyperparams import Hyperparams, hyperparams_from_dict, hyperparams_model
from exoped_rl.config.learners import learner, learners
from exoped_rl.config.validation import (
    Bool,
    ConfigError,
    Float,
    Int,
    Section,
    Str,
    by_kind,
    interval,
)

_POSITIVE = Annotated[Float, interval(0.0, low_open=True)]
_SCALE = Annotated[Float, interval(0.0, 2.0, low_open=True)]
_LAYERS = Annotated[tuple[Annotated[Int, interval(1)], ...], Field(min_length=1)]


class ResidualConfig(Section):
    """Train a correction of a baseline's actions (``exoped_rl.agents.residual``: ``wrap``,
    ``wrap_vec``): the env gets ``clip(baseline + scale * agent, -1, 1)``."""

    # a baseline spec of policies/, e.g. obstacle_aware or constant:step_length=0.8; the zero
    # action is that baseline's choice exactly
    base: Str = "gait_library"
    # the residual's authority: the largest change of each action, in action units
    scale: _SCALE = 0.3
    # of the step time (None: scale); a change of ts re-plans the stride, so keep it small
    step_time_scale: _SCALE | None = None

    @field_validator("base")
    @classmethod
    def _known_baseline(cls, base: str) -> str:
        from policies import parse_baseline

        parse_baseline(base)  # a ValueError names the baseline and the known ones
        return base


class EnvConfig(Section):
    """The environment: id, constructor kwargs, and how many run in parallel."""

    id: Str = "Exoped-v2"
    kwargs_file: Str | None = None  # flat YAML mapping, relative to the config file
    kwargs: dict[Str, Any] = Field(default_factory=dict)
    n_envs: Annotated[Int, interval(1, 1024)] = 16
    # batched: one process, one batched tick for all envs (exoped_rl.train.vec_env.ExopedVecEnv)
    vec_env: Literal["batched", "subproc", "dummy"] = "batched"
    max_episode_steps: Annotated[Int, interval(1)] | None = None
    residual: ResidualConfig | None = None  # None: the agent's actions go to the env as they are


class NormalizeConfig(Section):
    """``VecNormalize``: running normalisation of observations and/or rewards."""

    obs: Bool = True
    reward: Bool = True
    clip_obs: _POSITIVE = 10.0
    clip_reward: _POSITIVE = 10.0

    @property
    def enabled(self) -> bool:
        return self.obs or self.reward


class PolicyConfig(Section):
    """The MlpPolicy's network; None keeps the algorithm's default."""

    net_arch: (
        by_kind(
            "a list of layer sizes, a mapping of such lists, or null",
            list=_LAYERS,
            mapping=dict[Str, _LAYERS],
        )
        | None
    ) = None
    activation_fn: Literal["tanh", "relu", "elu", "leaky_relu"] | None = None
    log_std_init: Float | None = None  # ppo, sac
    ortho_init: Bool | None = None  # ppo
    n_critics: Annotated[Int, interval(1, 10)] | None = None  # sac, td3


class TrainConfig(Section):
    """Checkpoints, evaluation during training, logging and compute."""

    checkpoint_freq: Annotated[Int, interval(1)] = 50_000  # env steps
    keep_checkpoints: Annotated[Int, interval(1)] = 3
    eval_freq: Annotated[Int, interval(0)] = 25_000  # env steps; 0: no evaluation
    eval_episodes: Annotated[Int, interval(1)] = 5
    eval_seed: Annotated[Int, interval(0, 2**31 - 1)] = 1_000_000
    # evaluate before the first update too (a residual's step 0 is its base's return)
    eval_at_start: Bool = False
    # s of wall-clock after which training stops (then saved and evaluated as at its end);
    # None: only total_timesteps. A resumed run counts its time afresh.
    time_limit: Annotated[Float, interval(1.0)] | None = None
    progress_bar: Bool = True
    device: Literal["cpu", "auto", "cuda"] = "cpu"
    torch_threads: Annotated[Int, interval(1, 256)] = 1
    log_interval: Annotated[Int, interval(1)] = 1
    verbose: Annotated[Int, interval(0, 2)] = 1


def _registered(algo: Any) -> Any:
    """``algo`` if it names a registered learner (``exoped_rl.config.learners``)."""
    names = learners()
    if not isinstance(algo, str) or algo not in names:
        raise ConfigError(f"algo must be one of {', '.join(map(repr, names))}, got {algo!r}")
    return algo


class Config(Section):
    """One training run, fully specified. ``algo`` names a registered learner
    (``exoped_rl.config.learners``), and ``hyperparams`` is the model of its hyperparameters
    (``exoped_rl.config.hyperparams``)."""

    algo: Annotated[Str, BeforeValidator(_registered)]
    total_timesteps: Annotated[Int, interval(1)]
    seed: Annotated[Int, interval(0, 2**31 - 1)] = 0
    env: EnvConfig = Field(default_factory=EnvConfig)
    normalize: NormalizeConfig = Field(default_factory=NormalizeConfig)
    policy: PolicyConfig = Field(default_factory=PolicyConfig)
    hyperparams: SerializeAsAny[Hyperparams] = Field(default_factory=dict, validate_default=True)
    train: TrainConfig = Field(default_factory=TrainConfig)

    @field_validator("hyperparams", mode="before")
    @classmethod
    def _for_the_algorithm(cls, value: Any, info: ValidationInfo) -> Any:
        algo = info.data.get("algo")
        if algo is None:  # algo itself failed, and its error is the one reported
            return Hyperparams()
        if isinstance(value, hyperparams_model(algo)):
            return value
        if isinstance(value, Hyperparams):  # another algorithm's: check its keys for this one
            value = value.model_dump(exclude_unset=True)
        return hyperparams_from_dict(algo, value)

    @model_validator(mode="after")
    def _fits_the_algorithm(self) -> Config:
        entry = learner(self.algo)
        for name in ("log_std_init", "ortho_init", "n_critics"):
            if getattr(self.policy, name) is not None and name not in entry.policy_keys:
                raise ConfigError(f"policy.{name} does not apply to {self.algo}")
        arch = self.policy.net_arch
        if isinstance(arch, dict) and set(arch) != set(entry.net_arch_keys):
            raise ConfigError(
                f"policy.net_arch for {self.algo} must have the keys "
                f"{sorted(entry.net_arch_keys)}, got {sorted(arch)}"
            )
        if entry.check is not None:
            entry.check(self)
        hp = self.hyperparams
        if self.normalize.enabled and "gamma" not in type(hp).model_fields:
            raise ConfigError(
                f"normalize needs the discount hyperparams.gamma, which {self.algo} has not "
                "(normalize.obs: false, normalize.reward: false)"
            )
        warm = {"warmup": "uniform", "warmup_std": 0.05, "initial_std": None, "actor_delay": 0}
        changed = [k for k, default in warm.items() if getattr(hp, k) != default]
        if changed and entry.kind != "off_policy":
            off_policy = [name for name, e in learners().items() if e.kind == "off_policy"]
            raise ConfigError(
                f"hyperparams.{changed[0]} applies to the off-policy learners "
                f"({', '.join(off_policy)}), not {self.algo}"
            )
        return self
