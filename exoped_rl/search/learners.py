"""The population searches: ARS and CMA-ES over a ``LinearResidualPolicy``, every candidate of
a generation on the same training episodes (``algo: ars`` and ``algo: cmaes`` in a config,
registered at the end of this module: ``exoped_rl.config.learners``).

A generation draws its candidates and ``episodes`` training seeds, runs every candidate on
every seed side by side in the run's batched env (``paired_returns``), updates the search from
the candidates' mean returns and then the policy's observation statistics from the features
seen (frozen within a generation, so every candidate sees the same normalisation). Every draw
of generation ``g`` comes from ``numpy.random.default_rng([seed, g])``, and a saved model holds
the state at its generation's start (its ``num_timesteps`` included), so a run killed
mid-generation and resumed redoes that generation exactly.

- ``PairedARS``: augmented random search V2-t (Mania, Guy and Recht 2018): directions ``d_i``,
  candidates ``theta +- nu d_i``, a step along the return differences of the ``n_top`` best
  directions scaled by the kept returns' spread. sb3-contrib's ARS is not used: it scores
  each candidate on the episodes that follow the previous candidate's in its env (no
  pairing), and its linear policy has no bias.
- ``PairedCMAES``: CMA-ES (the ``cma`` package, Hansen) with population ``popsize``; the
  policy is the search distribution's mean.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.vec_env import VecEnv

from exoped_rl.config.learners import RATE, Learner, at_least, float_in, register
from exoped_rl.config.validation import ConfigError, Str
from exoped_rl.search.policy import LinearResidualPolicy
from exoped_rl.search.rollout import exoped_vec_env, paired_returns

if TYPE_CHECKING:
    from exoped_rl.config.schema import Config

#: training episodes' seeds are below this (validation and test seeds start at 1,000,000)
TRAINING_SEEDS = 1_000_000


def ars_step(
    theta: np.ndarray,
    directions: np.ndarray,
    plus: np.ndarray,
    minus: np.ndarray,
    n_top: int,
    alpha: float,
) -> tuple[np.ndarray, float]:
    """ARS V2-t's step from the mean returns ``plus`` and ``minus`` of ``theta +- nu d_i``
    (``directions`` (n, p) holds the ``d_i``): the ``n_top`` directions whose better side
    returned most, their return differences weighted by ``alpha / (n_top sigma_R)``.
    Returns the new parameters and ``sigma_R``, the standard deviation of the kept returns."""
    kept = np.argsort(-np.maximum(plus, minus), kind="stable")[:n_top]
    spread = float(np.concatenate([plus[kept], minus[kept]]).std())
    gradient = (plus[kept] - minus[kept]) @ directions[kept]
    return theta + alpha / (n_top * spread + 1e-8) * gradient, spread


class PairedSearch(BaseAlgorithm):
    """What both searches share: the policy, the paired generation, saving at the
    generation's start, the training loop. Subclasses draw candidates and update."""

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": LinearResidualPolicy}

    def __init__(
        self,
        policy: str | type[BasePolicy],
        env: VecEnv | None,
        episodes: int = 4,
        obs_clip: float = 5.0,
        features: list[str] | None = None,
        init: str = "zero",
        init_episodes: int = 8,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        seed: int | None = None,
        verbose: int = 0,
        device: str = "cpu",
    ) -> None:
        # the hyperparameters both searches take; a subclass passes them on as ``**kwargs``
        # (the config reads them from here) and sets a learning rate of its own if it has one
        super().__init__(
            policy,
            env,
            learning_rate=0.0,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=True,
            seed=seed,
            supported_action_spaces=(spaces.Box,),
        )
        self.episodes, self.obs_clip = int(episodes), float(obs_clip)
        self.features = None if features is None else [str(f) for f in features]
        if init not in ("zero", "search"):
            raise ValueError(f"init must be 'zero' or 'search', got {init!r}")
        self.init, self.init_episodes = init, int(init_episodes)
        self.initialised = init == "zero"
        self.generation = 0
        self.generation_start_timesteps = 0

    #: candidates per generation (the run's env holds ``candidates x episodes`` envs)
    @property
    def n_candidates(self) -> int:
        raise NotImplementedError

    def _setup_model(self) -> None:
        needed = self.n_candidates * self.episodes
        if self.env is not None and self.n_envs != needed:
            raise ValueError(
                f"env.n_envs must be {self.n_candidates} candidates x {self.episodes} episodes "
                f"= {needed} for {type(self).__name__}, got {self.n_envs}"
            )
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        if self.features is not None and "columns" not in self.policy_kwargs:
            self.policy_kwargs = {**self.policy_kwargs, "columns": self._columns(self.features)}
        kwargs = {"obs_clip": self.obs_clip, **self.policy_kwargs}
        self.policy = self.policy_class(self.observation_space, self.action_space, **kwargs)

    def _columns(self, features: Sequence[str]) -> list[int]:
        """The observation columns of the named entries of the env's observation."""
        if self.env is None:
            raise ValueError("features need the env to find their columns")
        structure = exoped_vec_env(self.env).venv.observation_structure
        unknown = [f for f in features if f not in structure]
        if unknown:
            raise ValueError(f"features {unknown} are not observed; the entries: {list(structure)}")
        index = [structure[f].index for f in features]
        return [c for i in index for c in range(i.start, i.stop)]

    def save(self, path: Any, exclude: Any = None, include: Any = None) -> None:
        """The state at the generation's start (a generation is redone whole on resume)."""
        now = self.num_timesteps
        self.num_timesteps = self.generation_start_timesteps
        try:
            super().save(path, exclude=exclude, include=include)
        finally:
            self.num_timesteps = now

    def generation_rng(self, generation: int) -> np.random.Generator:
        """The random stream of a generation: its candidates' draws, then its seeds."""
        return np.random.default_rng([int(self.seed or 0), int(generation)])

    def _draw(self, rng: np.random.Generator) -> np.ndarray:
        """This generation's candidates (n_candidates, n_params)."""
        raise NotImplementedError

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> dict[str, float]:
        """Update the search from each candidate's mean return; what to log."""
        raise NotImplementedError

    def _generation(self, callback: BaseCallback) -> bool:
        """One generation; False if a callback stopped training within it."""
        self.generation_start_timesteps = self.num_timesteps
        rng = self.generation_rng(self.generation)
        thetas = self._draw(rng)
        seeds = rng.integers(0, TRAINING_SEEDS, self.episodes)
        callback.on_rollout_start()

        def on_step() -> bool:
            self.num_timesteps += self.n_envs
            return bool(callback.on_step())

        started = time.perf_counter()
        result = paired_returns(self.env, self.policy, thetas, seeds, on_step)
        if result is None:
            return False
        returns, sums = result
        seconds = time.perf_counter() - started
        callback.on_rollout_end()
        mean = returns.mean(axis=1)
        logged = self._update(thetas, mean)
        self.policy.update_statistics(sums["total"], sums["squares"], sums["count"])
        self.generation += 1
        self.generation_start_timesteps = self.num_timesteps
        self.logger.record("train/generation", self.generation)
        for key, value in logged.items():
            self.logger.record(f"train/{key}", value)
        self.logger.record("rollout/candidates_mean_return", float(mean.mean()))
        self.logger.record("rollout/best_candidate_return", float(mean.max()))
        self.logger.record("time/decisions_per_s", sums["decisions"] / max(seconds, 1e-9))
        elapsed = max(time.time_ns() - self.start_time, 1) / 1e9
        steps = self.num_timesteps - self._num_timesteps_at_start
        self.logger.record("time/fps", int(steps / elapsed))
        self.logger.dump(step=self.num_timesteps)
        return True

    def _initialise_from_search(self) -> None:
        """``init: search``: the policy fitted to the hindsight search on training episodes
        (``exoped_rl.search.from_search``), before the first generation; its time counts in
        the run's wall-clock."""
        from exoped_rl.search.from_search import fit_to_search

        batch = exoped_vec_env(self.env)
        residual = getattr(self.env, "base_spec", None)
        if residual is None:
            raise ValueError("init: search needs a residual run (env.residual)")
        scale = np.asarray(self.env.scale)
        if not np.all(scale == scale[0]):
            raise ValueError("init: search needs one residual scale (no step_time_scale)")
        seeds = np.random.default_rng([int(self.seed or 0), 1 << 30]).integers(
            0, TRAINING_SEEDS, self.init_episodes
        )
        started = time.perf_counter()
        found = fit_to_search(
            self.policy,
            batch.env_id,
            batch.env_kwargs,
            residual,
            float(scale[0]),
            seeds.tolist(),
            max_episode_steps=batch.max_episode_steps,
        )
        self._restart_search()
        self.initialised = True
        self.logger.record("init/seconds", time.perf_counter() - started)
        for key, value in found.items():
            self.logger.record(f"init/{key}", value)

    def _restart_search(self) -> None:
        """The search's own state after the policy was set from outside (CMA-ES: its mean)."""

    def learn(
        self,
        total_timesteps: int,
        callback: Any = None,
        log_interval: int = 1,
        tb_log_name: str = "search",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> PairedSearch:
        if not reset_num_timesteps:  # a resumed run redoes its interrupted generation
            self.num_timesteps = self.generation_start_timesteps
        total, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        callback.on_training_start(locals(), globals())
        if not self.initialised:
            self._initialise_from_search()
        while self.num_timesteps < total:
            self._update_current_progress_remaining(self.num_timesteps, total)
            if not self._generation(callback):
                break
        callback.on_training_end()
        return self


class PairedARS(PairedSearch):
    """ARS V2-t on paired episodes.

    Args (the config's ``hyperparams``):
        learning_rate: the step size alpha.
        n_directions: directions per generation (candidates: ``2 n_directions``).
        n_top: directions kept for the step (default all).
        noise_std: nu, the perturbation's size in parameter units (normalised observations,
            actions in [-1, 1]).
        episodes: training episodes per candidate per generation.
        obs_clip: normalised observations are clipped to +- this.
        features: the observation entries the policy reads (default all), e.g.
            ``[speed_command, walking_speed, pilot_height, pilot_mass]``.
        init: ``zero`` (the base exactly) or ``search``: first fit the policy to the
            hindsight search's choices on ``init_episodes`` training episodes
            (``exoped_rl.search.from_search``; learning from search).
    """

    def __init__(
        self,
        policy: str | type[BasePolicy],
        env: VecEnv | None,
        learning_rate: float = 0.02,
        n_directions: int = 8,
        n_top: int | None = None,
        noise_std: float = 0.03,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        super().__init__(policy, env, **kwargs)
        self.learning_rate = learning_rate
        self.n_directions = int(n_directions)
        self.n_top = self.n_directions if n_top is None else int(n_top)
        if not 1 <= self.n_top <= self.n_directions:
            raise ValueError(f"n_top must be in [1, n_directions = {n_directions}], got {n_top}")
        self.noise_std = float(noise_std)
        self._theta = self._directions = np.zeros(0)  # the generation's centre and directions
        if _init_setup_model:
            self._setup_model()

    @property
    def n_candidates(self) -> int:
        return 2 * self.n_directions

    def _draw(self, rng: np.random.Generator) -> np.ndarray:
        self._theta = self.policy.flat()
        self._directions = rng.standard_normal((self.n_directions, self.policy.n_params))
        step = self.noise_std * self._directions
        return np.concatenate([self._theta + step, self._theta - step])

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> dict[str, float]:
        plus, minus = returns[: self.n_directions], returns[self.n_directions :]
        alpha = self.lr_schedule(self._current_progress_remaining)
        new, spread = ars_step(self._theta, self._directions, plus, minus, self.n_top, alpha)
        self.policy.set_flat(new)
        return {"return_spread": spread}

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_theta", "_directions"]


class _Normal:
    """``cma``'s ``randn`` option: standard normals from a generator that the learner reseeds
    each generation (picklable, unlike a global ``numpy.random`` state)."""

    def __init__(self) -> None:
        self.rng = np.random.default_rng(0)

    def __call__(self, lam: int, n: int) -> np.ndarray:
        return self.rng.standard_normal((lam, n))


class PairedCMAES(PairedSearch):
    """CMA-ES on paired episodes; the policy is the search distribution's mean.

    Args (the config's ``hyperparams``):
        popsize: candidates per generation (lambda).
        sigma0: the initial step size in parameter units.
        episodes, obs_clip, features, init, init_episodes: as for ``PairedARS``.
    """

    def __init__(
        self,
        policy: str | type[BasePolicy],
        env: VecEnv | None,
        popsize: int = 12,
        sigma0: float = 0.1,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        super().__init__(policy, env, **kwargs)
        self.popsize, self.sigma0 = int(popsize), float(sigma0)
        self.es: Any = None  # the search's state at the generation's start
        self._asked: Any = None  # the copy a generation asks and tells
        if _init_setup_model:
            self._setup_model()

    @property
    def n_candidates(self) -> int:
        return self.popsize

    def _setup_model(self) -> None:
        super()._setup_model()
        if self.es is None:
            self._restart_search()

    def _restart_search(self) -> None:
        """A new search distribution around the policy's parameters."""
        import cma

        options = {
            "popsize": self.popsize,
            "randn": _Normal(),
            "seed": np.nan,  # no global numpy seeding: randn draws every sample
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
        }
        self.es = cma.CMAEvolutionStrategy(self.policy.flat(), self.sigma0, options)

    def _draw(self, rng: np.random.Generator) -> np.ndarray:
        # ask on a copy: ``es`` (what a checkpoint saves) stays as the generation found it,
        # since asking changes the state that the next ask starts from
        self._asked = copy.deepcopy(self.es)
        self._asked.opts["randn"].rng = rng
        return np.asarray(self._asked.ask(), dtype=np.float64)

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> dict[str, float]:
        self._asked.tell(list(thetas), (-returns).tolist())  # cma minimises
        self.es, self._asked = self._asked, None
        self.policy.set_flat(np.asarray(self.es.mean, dtype=np.float64))
        return {"sigma": float(self.es.sigma)}

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_asked"]


# ---------------------------------------------------------------------- the registry's entries
def fits_the_paired_search(config: Config, candidates: int, text: str) -> None:
    """One batched env of every candidate's episodes (``text`` says how many candidates), a
    residual decided per stride, the policy's observation statistics its own."""
    hp, algo = config.hyperparams, config.algo
    needed = candidates * hp.episodes
    if config.env.n_envs != needed:
        raise ConfigError(
            f"env.n_envs must be {text} * hyperparams.episodes ({hp.episodes}) = {needed} "
            f"for {algo}, got {config.env.n_envs}"
        )
    if config.env.vec_env != "batched":
        raise ConfigError(f"env.vec_env must be 'batched' for {algo}, got {config.env.vec_env!r}")
    if config.env.kwargs.get("decision") != "stride":
        raise ConfigError(
            f"env.kwargs.decision must be 'stride' for {algo} (it decides once per stride)"
        )
    if config.normalize.enabled:
        raise ConfigError(
            f"normalize must be disabled for {algo} (normalize.obs: false, normalize.reward: "
            "false): its policy keeps its own observation statistics"
        )
    if config.env.residual is None:
        raise ConfigError(f"env.residual must name the baseline that {algo} corrects")


def _fits_ars(config: Config) -> None:
    hp = config.hyperparams
    if hp.n_top is not None and hp.n_top > hp.n_directions:
        raise ConfigError(
            f"hyperparams.n_top must be <= hyperparams.n_directions ({hp.n_directions}), "
            f"got {hp.n_top}"
        )
    text = f"2 * hyperparams.n_directions ({hp.n_directions})"
    fits_the_paired_search(config, 2 * hp.n_directions, text)


def _fits_cmaes(config: Config) -> None:
    hp = config.hyperparams
    fits_the_paired_search(config, hp.popsize, f"hyperparams.popsize ({hp.popsize})")


#: Type and range of the arguments every paired search takes (``PairedSearch``).
SEARCH_HYPERPARAMS = {
    "episodes": at_least(1),
    "obs_clip": float_in(0.0, low_open=True),
    "features": list[Str] | None,
    "init": Literal["zero", "search"],
    "init_episodes": at_least(1),
}
register(
    Learner(
        name="ars",
        cls=PairedARS,
        saved_keys=("n_directions", "noise_std"),
        kind="search",
        hyperparams={
            "learning_rate": RATE,
            "n_directions": at_least(1),
            "n_top": at_least(1) | None,
            "noise_std": float_in(0.0, 1.0, low_open=True),
            **SEARCH_HYPERPARAMS,
        },
        check=_fits_ars,
    )
)
register(
    Learner(
        name="cmaes",
        cls=PairedCMAES,
        saved_keys=("popsize", "sigma0", "es"),
        kind="search",
        hyperparams={
            "popsize": at_least(2),
            "sigma0": float_in(0.0, 2.0, low_open=True),
            **SEARCH_HYPERPARAMS,
        },
        check=_fits_cmaes,
    )
)
