"""The sections of a training config, as frozen pydantic models (unknown keys are errors)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, SerializeAsAny, ValidationInfo, field_validator, model_validator

from exoped_rl.config.hyperparams import (
    Algorithm,
    Hyperparams,
    hyperparams_from_dict,
    hyperparams_model,
)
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
    """Train a correction of a baseline's actions (``exoped_rl.residual``: ``wrap``,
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
    # batched: one process, one batched tick for all envs (exoped_rl.vec_env.ExopedVecEnv)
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


POLICY_KEYS = {  # PolicyConfig fields each algorithm accepts (besides the network)
    "ppo": {"log_std_init", "ortho_init"},
    "sac": {"log_std_init", "n_critics"},
    "td3": {"n_critics"},
    "tqc": {"log_std_init", "n_critics"},
    "crossq": {"log_std_init", "n_critics"},
    "ars": set(),
    "cmaes": set(),
}
_NET_ARCH_KEYS = {
    "ppo": {"pi", "vf"},
    **{algo: {"pi", "qf"} for algo in ("sac", "td3", "tqc", "crossq")},
    "ars": set(),
    "cmaes": set(),
}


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


class Config(Section):
    """One training run, fully specified. ``hyperparams`` is the model of ``algo``'s
    hyperparameters (``exoped_rl.config.hyperparams``)."""

    algo: Algorithm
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
        for name in ("log_std_init", "ortho_init", "n_critics"):
            if getattr(self.policy, name) is not None and name not in POLICY_KEYS[self.algo]:
                raise ConfigError(f"policy.{name} does not apply to {self.algo}")
        arch = self.policy.net_arch
        if isinstance(arch, dict) and set(arch) != _NET_ARCH_KEYS[self.algo]:
            raise ConfigError(
                f"policy.net_arch for {self.algo} must have the keys "
                f"{sorted(_NET_ARCH_KEYS[self.algo])}, got {sorted(arch)}"
            )
        hp = self.hyperparams
        if self.algo == "ppo":
            rollout = hp.n_steps * self.env.n_envs
            if hp.batch_size > rollout:
                raise ConfigError(
                    f"hyperparams.batch_size ({hp.batch_size}) must be <= hyperparams.n_steps "
                    f"* env.n_envs ({hp.n_steps} * {self.env.n_envs} = {rollout})"
                )
        if self.algo in ("ars", "cmaes"):
            self._fits_the_paired_search()
        warm = {"warmup": "uniform", "warmup_std": 0.05, "initial_std": None, "actor_delay": 0}
        changed = [k for k, default in warm.items() if getattr(hp, k) != default]
        if changed and self.algo not in ("sac", "td3", "tqc", "crossq"):
            raise ConfigError(
                f"hyperparams.{changed[0]} applies to the off-policy learners (sac, td3, tqc, "
                f"crossq), not {self.algo}"
            )
        if hp.initial_std is not None and self.algo == "td3":
            raise ConfigError("hyperparams.initial_std does not apply to td3 (no actor std)")
        return self

    def _fits_the_paired_search(self) -> None:
        """The paired searches (``exoped_rl.search``): one batched env of every candidate's
        episodes, a residual decided per stride, their observation statistics their own."""
        hp, algo = self.hyperparams, self.algo
        if algo == "ars":
            candidates, text = (
                2 * hp.n_directions,
                f"2 * hyperparams.n_directions ({hp.n_directions})",
            )
            if hp.n_top is not None and hp.n_top > hp.n_directions:
                raise ConfigError(
                    f"hyperparams.n_top must be <= hyperparams.n_directions ({hp.n_directions}), "
                    f"got {hp.n_top}"
                )
        else:
            candidates, text = hp.popsize, f"hyperparams.popsize ({hp.popsize})"
        needed = candidates * hp.episodes
        if self.env.n_envs != needed:
            raise ConfigError(
                f"env.n_envs must be {text} * hyperparams.episodes ({hp.episodes}) = {needed} "
                f"for {algo}, got {self.env.n_envs}"
            )
        if self.env.vec_env != "batched":
            raise ConfigError(f"env.vec_env must be 'batched' for {algo}, got {self.env.vec_env!r}")
        if self.env.kwargs.get("decision") != "stride":
            raise ConfigError(
                f"env.kwargs.decision must be 'stride' for {algo} (it decides once per stride)"
            )
        if self.normalize.enabled:
            raise ConfigError(
                f"normalize must be disabled for {algo} (normalize.obs: false, normalize.reward: "
                "false): its policy keeps its own observation statistics"
            )
        if self.env.residual is None:
            raise ConfigError(f"env.residual must name the baseline that {algo} corrects")
