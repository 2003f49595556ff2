"""Train a learner (PPO, SAC, TD3, TQC, CrossQ, ARS or CMA-ES) on an Exoped env from a
validated ``Config``; resume a run.

Each run gets its own folder ``<out>/<env id>_<algo>_s<seed>_<YYYYmmdd-HHMMSS>/``::

    config.yaml                   the resolved config (every env kwarg and hyperparameter
                                  spelled out, defaults included)
    command.txt                   the command line of each invocation (train, resumes)
    versions.json                 Python, key packages, git commit of the code
    status.json                   state (running | complete | interrupted), steps, best reward
    final_model.zip               the model when training ended
    final_model_vecnormalize.pkl  its VecNormalize statistics (if normalising)
    best_model.zip                the best model of the periodic evaluations
    best_model_vecnormalize.pkl   the statistics it was evaluated with
    best.json                     its mean evaluation return and step
    checkpoints/step_<N>/         model.zip, model_vecnormalize.pkl, replay_buffer.pkl
    eval/evaluations.npz          returns and lengths of every evaluation
    eval/curve.csv                step, wall-clock seconds of training, mean and std return
                                  of every evaluation (the learning curve)
    tb/                           TensorBoard logs

Checkpoints are written every ``train.checkpoint_freq`` env steps into a temporary folder
renamed into place, so a run killed at any moment leaves only complete checkpoints and loses
at most one interval; on Ctrl-C or SIGTERM (the command line turns SIGTERM into
``KeyboardInterrupt``) one more checkpoint is written before the process exits. ``resume``
continues from the newest checkpoint.

The parts: ``exoped_rl.train.algorithms`` (vector env, normalisation, the SB3 model and its
kwargs), ``exoped_rl.train.callbacks`` (checkpoints, evaluation, learning curve),
``exoped_rl.train.run_folder`` (the folder's files); import their names from them.
"""

from __future__ import annotations

import datetime as dt
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import SubprocVecEnv, VecEnv, VecNormalize

from exoped_rl.config import config_from_dict, resolved, to_dict, with_env_kwargs
from exoped_rl.config.env_kwargs import validate_env
from exoped_rl.config.schema import Config
from exoped_rl.config.sources import apply_overrides, dump_yaml, load_yaml
from exoped_rl.config.validation import ConfigError
from exoped_rl.train.algorithms import (
    build_model,
    learner_class,
    make_vec_env,
    normalized,
    with_warm_start,
)
from exoped_rl.train.callbacks import (
    Checkpoints,
    SaveBestStatistics,
    SeededEvalCallback,
    WallClockLimit,
)
from exoped_rl.train.provenance import package_versions
from exoped_rl.train.run_folder import (
    VECNORMALIZE_SUFFIX,
    RunPaths,
    append_command,
    best_reward,
    create_run_dir,
    list_checkpoints,
    vecnormalize_path,
    write_json,
    write_status,
)

__all__ = [
    "RESUMABLE_KEYS",
    "TrainResult",
    "TrainingError",
    "TrainingInterrupted",
    "interrupt_on_sigterm",
    "load_run_config",
    "make_eval_env",
    "resume",
    "train",
]

#: Keys ``resume`` may change: how long to train and how to report, not what is trained.
RESUMABLE_KEYS = (
    "total_timesteps",
    "train.progress_bar",
    "train.verbose",
    "train.log_interval",
    "train.checkpoint_freq",
    "train.keep_checkpoints",
)


class TrainingError(RuntimeError):
    """A run that cannot be started or resumed (the message says why)."""


class TrainingInterrupted(RuntimeError):
    """Training stopped early (Ctrl-C, SIGTERM, a worker died); a checkpoint was saved."""

    def __init__(self, run_dir: Path, num_timesteps: int, reason: str) -> None:
        super().__init__(
            f"training stopped at step {num_timesteps} ({reason}); checkpoint saved; "
            f"continue with: python train.py --resume {run_dir}"
        )
        self.run_dir = run_dir
        self.num_timesteps = num_timesteps
        self.reason = reason


class TrainResult(NamedTuple):
    """What a training call produced."""

    run_dir: Path
    num_timesteps: int
    best_mean_reward: float | None


def interrupt_on_sigterm() -> None:
    """Make SIGTERM (a job scheduler's stop, ``kill``) raise KeyboardInterrupt like Ctrl-C,
    so a command line stops through the same path: checkpoint saved, workers closed."""

    def handler(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, handler)


def _setup_torch(config: Config) -> None:
    torch.set_num_threads(config.train.torch_threads)


def train(
    config: Config,
    out: Path | str = "runs",
    *,
    command: Sequence[str] | None = None,
    callbacks: Sequence[BaseCallback] = (),
    now: dt.datetime | None = None,
) -> TrainResult:
    """Train a new run of ``config`` in a new folder under ``out``.

    ``command`` is recorded in the run folder (default ``sys.argv``); ``callbacks`` are
    added to the run's own (checkpoints, evaluation).

    Raises:
        TrainingInterrupted: on Ctrl-C / SIGTERM / a dead worker, after saving a checkpoint.
    """
    paths = create_run_dir(Path(out), config, now)
    paths.config.write_text(dump_yaml(resolved(config)))
    write_json(paths.versions, package_versions())
    append_command(paths, command)
    _setup_torch(config)
    venv = normalized(config, make_vec_env(config, seed=config.seed), training=True)
    model = build_model(config, venv, paths.tensorboard)
    return _learn(model, config, paths, callbacks, resumed=False)


def _changed_keys(old: Any, new: Any, prefix: str = "") -> list[str]:
    if isinstance(old, dict) and isinstance(new, dict):
        keys = sorted(set(old) | set(new))
        out = []
        for k in keys:
            out += _changed_keys(old.get(k), new.get(k), f"{prefix}.{k}" if prefix else k)
        return out
    return [] if old == new else [prefix]


def load_run_config(run_dir: Path, overrides: Sequence[str] = ()) -> tuple[Config, bool]:
    """The config of a run folder (with resumable overrides) and whether it changed."""
    paths = RunPaths(Path(run_dir))
    if not paths.root.is_dir():
        raise TrainingError(f"run folder {paths.root} not found")
    if not paths.config.is_file():
        raise TrainingError(f"{paths.root} is not a run folder (no config.yaml)")
    data = load_yaml(paths.config)
    new = apply_overrides(data, overrides)
    frozen = [k for k in _changed_keys(data, new) if k not in RESUMABLE_KEYS]
    if frozen:
        raise ConfigError(
            f"cannot change {', '.join(frozen)} when resuming; only "
            f"{', '.join(RESUMABLE_KEYS)} may change (start a new run instead)"
        )
    return with_env_kwargs(config_from_dict(new)), new != data


def resume(
    run_dir: Path | str,
    overrides: Sequence[str] = (),
    *,
    command: Sequence[str] | None = None,
    callbacks: Sequence[BaseCallback] = (),
) -> TrainResult:
    """Continue a run from its newest checkpoint up to its (possibly raised) total steps.

    ``overrides`` may only change ``RESUMABLE_KEYS``. Environments are reseeded with
    ``seed + checkpoint step`` so the resumed part does not replay the first episodes.
    """
    config, changed = load_run_config(Path(run_dir), overrides)
    paths = RunPaths(Path(run_dir))
    found = list_checkpoints(paths.checkpoints)
    if not found:
        raise TrainingError(f"{paths.root} has no checkpoint to resume from")
    validate_env(
        config.env.id, config.env.kwargs, config.env.max_episode_steps, config.env.residual
    )
    if changed:
        paths.config.write_text(dump_yaml(to_dict(config)))
    append_command(paths, command)
    if found[-1][0] >= config.total_timesteps:
        step = found[-1][0]
        print(f"{paths.root}: already at step {step} of {config.total_timesteps}; nothing to do")
        return TrainResult(paths.root, step, best_reward(paths))
    _setup_torch(config)
    for step, checkpoint in reversed(found):
        try:
            model = _load_checkpoint(config, paths, checkpoint, step)
            break
        except Exception as e:  # noqa: BLE001 (a damaged checkpoint fails in many ways)
            print(
                f"warning: cannot load {checkpoint} ({type(e).__name__}: {e}); "
                "trying an older checkpoint",
                file=sys.stderr,
            )
    else:
        raise TrainingError(f"{paths.root}: no checkpoint could be loaded")
    print(f"resuming {paths.root} from step {step}")
    return _learn(model, config, paths, callbacks, resumed=True)


def _load_checkpoint(config: Config, paths: RunPaths, checkpoint: Path, step: int) -> BaseAlgorithm:
    """The model (on fresh envs seeded ``seed + step``) of one checkpoint folder."""
    venv = make_vec_env(config, seed=config.seed + step)
    try:
        stats = checkpoint / f"model{VECNORMALIZE_SUFFIX}"
        if config.normalize.enabled:
            if not stats.is_file():
                raise TrainingError(f"checkpoint {checkpoint} lacks {stats.name}")
            venv = VecNormalize.load(str(stats), venv)
            venv.training = True
            venv.norm_reward = config.normalize.reward
        model = learner_class(config).load(
            checkpoint / "model.zip",
            env=venv,
            device=config.train.device,
            tensorboard_log=str(paths.tensorboard),
            verbose=config.train.verbose,
        )
        buffer = checkpoint / "replay_buffer.pkl"
        if isinstance(model, OffPolicyAlgorithm) and buffer.is_file():
            model.load_replay_buffer(buffer)
    except BaseException:
        _close(venv)
        raise
    model.set_random_seed(config.seed + step)
    return with_warm_start(model, config, initial=False)


def _learn(
    model: BaseAlgorithm,
    config: Config,
    paths: RunPaths,
    extra: Sequence[BaseCallback],
    resumed: bool,
) -> TrainResult:
    venv = model.get_env()
    n_envs = venv.num_envs
    checkpoints = Checkpoints(
        paths.checkpoints, config.train.checkpoint_freq, config.train.keep_checkpoints
    )
    callbacks: list[BaseCallback] = [checkpoints]
    eval_env = None
    if config.train.eval_freq > 0:
        eval_env = make_eval_env(config)
        evaluation = SeededEvalCallback(
            eval_env,
            callback_on_new_best=SaveBestStatistics(paths),
            n_eval_episodes=config.train.eval_episodes,
            eval_freq=max(1, config.train.eval_freq // n_envs),
            log_path=str(paths.eval),
            best_model_save_path=str(paths.root),
            deterministic=True,
            verbose=config.train.verbose,
            eval_seed=config.train.eval_seed,
            at_start=config.train.eval_at_start,
        )
        if resumed:
            evaluation.restore(paths, model.num_timesteps)
        callbacks.append(evaluation)
    if config.train.time_limit is not None:
        callbacks.append(WallClockLimit(config.train.time_limit))
    callbacks.extend(extra)
    remaining = config.total_timesteps - model.num_timesteps
    write_status(paths, "running", model.num_timesteps, config.total_timesteps)
    try:
        model.learn(
            total_timesteps=remaining,
            callback=CallbackList(callbacks),
            log_interval=config.train.log_interval,
            tb_log_name=config.algo.upper(),
            reset_num_timesteps=not resumed,
            progress_bar=config.train.progress_bar,
        )
    except (KeyboardInterrupt, EOFError, BrokenPipeError, ConnectionError) as e:
        checkpoints.save()
        steps = int(model.num_timesteps)
        write_status(paths, "interrupted", steps, config.total_timesteps)
        _abandon(venv)
        _close(eval_env)
        reason = "interrupted" if isinstance(e, KeyboardInterrupt) else f"{type(e).__name__}"
        raise TrainingInterrupted(paths.root, steps, reason) from None
    model.save(paths.final_model)
    normalizer = model.get_vec_normalize_env()
    if normalizer is not None:
        normalizer.save(str(vecnormalize_path(paths.final_model)))
    checkpoints.save()
    steps = int(model.num_timesteps)
    write_status(paths, "complete", steps, config.total_timesteps)
    _close(venv, eval_env)
    return TrainResult(paths.root, steps, best_reward(paths))


def _abandon(venv: VecEnv) -> None:
    """Stop a vector env after an interruption without talking to its workers.

    ``SubprocVecEnv.close()`` waits for the results of an interrupted step, which a dead
    worker never sends (SB3 2.9), so our own worker processes are terminated instead.
    """
    inner = venv
    while isinstance(getattr(inner, "venv", None), VecEnv):  # VecNormalize and other wrappers
        inner = inner.venv
    if not isinstance(inner, SubprocVecEnv):
        _close(venv)
        return
    for process in inner.processes:
        process.terminate()
    for process in inner.processes:
        process.join(timeout=10)
    inner.closed = True


def make_eval_env(config: Config) -> VecEnv:
    """The validation env: one env per evaluation episode, env ``i`` reset with seed
    ``train.eval_seed + i`` (the scheme of the held-out evaluation, ``run_episodes``).

    Each evaluation thus runs the same ``eval_episodes`` episodes, each drawn from its own
    seed: one env running consecutive episodes from one seed would see the patients and
    commands of a single random stream, not a sample of the task. The wrappers are the
    training env's (VecNormalize syncs its statistics through them), without updating.
    """
    venv = make_vec_env(
        config,
        seed=config.train.eval_seed,
        n_envs=config.train.eval_episodes,
        vec_env="batched" if config.env.vec_env == "batched" else "dummy",
        training=False,
    )
    return normalized(config, venv, training=False)


def _close(*envs: VecEnv | None) -> None:
    for env in envs:
        if env is not None:
            try:
                env.close()
            except (EOFError, BrokenPipeError, ConnectionError, OSError):
                pass
