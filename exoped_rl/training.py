"""Train PPO, SAC or TD3 on an Exoped env from a validated ``Config``; resume a run.

Each run gets its own folder ``<out>/<env id>_<algo>_s<seed>_<YYYYmmdd-HHMMSS>/``::

    config.yaml                   the resolved config (every env kwarg spelled out)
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
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import os
import re
import shutil
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback
from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import (
    DummyVecEnv,
    SubprocVecEnv,
    VecEnv,
    VecMonitor,
    VecNormalize,
)

from exoped_rl.config import (
    OWN_HYPERPARAMS,
    Config,
    ConfigError,
    ResidualConfig,
    TD3Params,
    apply_overrides,
    check_env_kwargs,
    config_from_dict,
    dump_yaml,
    load_yaml,
    resolved,
    to_dict,
    validate_env,
)
from exoped_rl.envs import make_env
from exoped_rl.provenance import package_versions

ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC, "td3": TD3}
ACTIVATIONS = {
    "tanh": torch.nn.Tanh,
    "relu": torch.nn.ReLU,
    "elu": torch.nn.ELU,
    "leaky_relu": torch.nn.LeakyReLU,
}
#: Keys ``resume`` may change: how long to train and how to report, not what is trained.
RESUMABLE_KEYS = (
    "total_timesteps",
    "train.progress_bar",
    "train.verbose",
    "train.log_interval",
    "train.checkpoint_freq",
    "train.keep_checkpoints",
)
_CHECKPOINT = re.compile(r"step_(\d+)")
VECNORMALIZE_SUFFIX = "_vecnormalize.pkl"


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


@dataclasses.dataclass(frozen=True)
class RunPaths:
    """The files of one run folder."""

    root: Path

    @property
    def config(self) -> Path:
        return self.root / "config.yaml"

    @property
    def command(self) -> Path:
        return self.root / "command.txt"

    @property
    def versions(self) -> Path:
        return self.root / "versions.json"

    @property
    def status(self) -> Path:
        return self.root / "status.json"

    @property
    def final_model(self) -> Path:
        return self.root / "final_model.zip"

    @property
    def best_model(self) -> Path:
        return self.root / "best_model.zip"

    @property
    def best(self) -> Path:
        return self.root / "best.json"

    @property
    def checkpoints(self) -> Path:
        return self.root / "checkpoints"

    @property
    def eval(self) -> Path:
        return self.root / "eval"

    @property
    def tensorboard(self) -> Path:
        return self.root / "tb"


def interrupt_on_sigterm() -> None:
    """Make SIGTERM (a job scheduler's stop, ``kill``) raise KeyboardInterrupt like Ctrl-C,
    so a command line stops through the same path: checkpoint saved, workers closed."""

    def handler(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, handler)


def vecnormalize_path(model_path: Path) -> Path:
    """Where the VecNormalize statistics of a model file live: beside it."""
    return model_path.with_name(model_path.stem + VECNORMALIZE_SUFFIX)


# ---------------------------------------------------------------------------------- envs
def make_vec_env(
    config: Config, seed: int, n_envs: int | None = None, vec_env: str | None = None
) -> VecEnv:
    """Monitored vector env of ``config.env`` (env ``i`` seeded ``seed + i``), unnormalised."""
    n = config.env.n_envs if n_envs is None else n_envs
    kind = config.env.vec_env if vec_env is None else vec_env
    if kind == "batched":
        from exoped_rl.vec_env import ExopedVecEnv

        batched: VecEnv = VecMonitor(
            ExopedVecEnv(config.env.id, n, dict(config.env.kwargs), config.env.max_episode_steps)
        )
        batched.seed(seed)
        residual = config.env.residual
        return batched if residual is None else residual.wrap_vec(batched)
    factory = _EnvFactory(
        config.env.id, dict(config.env.kwargs), config.env.max_episode_steps, config.env.residual
    )
    cls = SubprocVecEnv if kind == "subproc" else DummyVecEnv
    return sb3_make_vec_env(factory, n_envs=n, seed=seed, vec_env_cls=cls)


class _EnvFactory:
    """Picklable ``() -> env`` for (subprocess) vector envs."""

    def __init__(
        self,
        env_id: str,
        kwargs: dict[str, Any],
        max_episode_steps: int | None,
        residual: ResidualConfig | None = None,
    ):
        self.env_id, self.kwargs, self.max_episode_steps = env_id, kwargs, max_episode_steps
        self.residual = residual

    def __call__(self) -> gym.Env:
        env = make_env(self.env_id, self.kwargs, self.max_episode_steps)
        return env if self.residual is None else self.residual.wrap(env)


def _normalized(config: Config, venv: VecEnv, training: bool) -> VecEnv:
    if not config.normalize.enabled:
        return venv
    norm = config.normalize
    return VecNormalize(
        venv,
        training=training,
        norm_obs=norm.obs,
        norm_reward=norm.reward and training,
        clip_obs=norm.clip_obs,
        clip_reward=norm.clip_reward,
        gamma=config.hyperparams.gamma,
    )


# ---------------------------------------------------------------------------------- models
class LinearSchedule:
    """Learning rate falling linearly from ``initial`` to 0 over the run (picklable)."""

    def __init__(self, initial: float) -> None:
        self.initial = float(initial)

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial


def algorithm_kwargs(config: Config, n_actions: int) -> dict[str, Any]:
    """SB3 constructor kwargs of the config's algorithm (hyperparameters + policy)."""
    hp = config.hyperparams
    kwargs = {
        f.name: getattr(hp, f.name)
        for f in dataclasses.fields(hp)
        if f.name not in OWN_HYPERPARAMS and f.name != "action_noise"
    }
    if hp.lr_schedule == "linear":
        kwargs["learning_rate"] = LinearSchedule(hp.learning_rate)
    if isinstance(hp, TD3Params) and hp.action_noise is not None:
        mean, sigma = np.zeros(n_actions), hp.action_noise.sigma * np.ones(n_actions)
        noise_cls = (
            NormalActionNoise if hp.action_noise.kind == "normal" else OrnsteinUhlenbeckActionNoise
        )
        kwargs["action_noise"] = noise_cls(mean=mean, sigma=sigma)
    policy: dict[str, Any] = {}
    p = config.policy
    if p.net_arch is not None:
        arch = p.net_arch
        policy["net_arch"] = (
            {k: list(v) for k, v in arch.items()} if isinstance(arch, dict) else list(arch)
        )
    if p.activation_fn is not None:
        policy["activation_fn"] = ACTIVATIONS[p.activation_fn]
    for name in ("log_std_init", "ortho_init", "n_critics"):
        if getattr(p, name) is not None:
            policy[name] = getattr(p, name)
    kwargs["policy_kwargs"] = policy
    return kwargs


def build_model(config: Config, venv: VecEnv, tensorboard: Path | None) -> BaseAlgorithm:
    """A fresh model of ``config.algo`` on ``venv``."""
    return ALGORITHMS[config.algo](
        "MlpPolicy",
        venv,
        seed=config.seed,
        device=config.train.device,
        verbose=config.train.verbose,
        tensorboard_log=None if tensorboard is None else str(tensorboard),
        **algorithm_kwargs(config, int(np.prod(venv.action_space.shape))),
    )


# ---------------------------------------------------------------------------------- callbacks
class Checkpoints(BaseCallback):
    """Every ``freq`` env steps: model (+ VecNormalize, + replay buffer) into ``step_<N>/``.

    Written into ``step_<N>.tmp`` and renamed, so only complete checkpoints exist. Keeps the
    newest ``keep`` checkpoints, and the replay buffer only in the newest.
    """

    def __init__(self, folder: Path, freq: int, keep: int) -> None:
        super().__init__()
        self.folder, self.freq, self.keep = folder, freq, keep
        self.last_saved = -1

    def _on_training_start(self) -> None:
        self._interval = self.num_timesteps // self.freq

    def _on_step(self) -> bool:
        if self.num_timesteps // self.freq > self._interval:
            self._interval = self.num_timesteps // self.freq
            self.save()
        return True

    def save(self) -> Path:
        """Write a checkpoint of the current step now; return its folder."""
        step = int(self.model.num_timesteps)
        final = self.folder / f"step_{step:012d}"
        if step == self.last_saved and final.is_dir():
            return final
        tmp = final.with_name(final.name + ".tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        self.model.save(tmp / "model.zip")
        venv = self.model.get_vec_normalize_env()
        if venv is not None:
            venv.save(str(tmp / f"model{VECNORMALIZE_SUFFIX}"))
        if isinstance(self.model, OffPolicyAlgorithm):
            self.model.save_replay_buffer(tmp / "replay_buffer.pkl")
        shutil.rmtree(final, ignore_errors=True)
        os.replace(tmp, final)
        self.last_saved = step
        self._prune()
        return final

    def _prune(self) -> None:
        found = list_checkpoints(self.folder)
        for _, path in found[: -self.keep]:
            shutil.rmtree(path, ignore_errors=True)
        for _, path in found[-self.keep : -1]:
            (path / "replay_buffer.pkl").unlink(missing_ok=True)


class SaveBestStatistics(BaseCallback):
    """On a new best evaluation: save the VecNormalize statistics and ``best.json``."""

    def __init__(self, paths: RunPaths) -> None:
        super().__init__()
        self.paths = paths

    def _on_step(self) -> bool:
        venv = self.model.get_vec_normalize_env()
        if venv is not None:
            venv.save(str(vecnormalize_path(self.paths.best_model)))
        record = {"mean_reward": float(self.parent.best_mean_reward), "step": self.num_timesteps}
        _write_json(self.paths.best, record)
        return True


class SeededEvalCallback(EvalCallback):
    """``EvalCallback`` that reseeds the eval env before each evaluation (the same episodes
    every time, so evaluations compare policies, not luck), evaluates once more at the end
    of training, and can continue the history of a resumed run."""

    def __init__(self, *args: Any, eval_seed: int, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.eval_seed = eval_seed
        self.last_eval_step = -1
        self._started = time.monotonic()
        self._wall_offset = 0.0  # s of training before a resume

    def _init_callback(self) -> None:
        super()._init_callback()
        self._started = time.monotonic()

    def restore(self, paths: RunPaths, up_to: int) -> None:
        """Continue from a resumed run's best reward and its evaluations up to ``up_to``."""
        if paths.best.is_file():
            self.best_mean_reward = float(json.loads(paths.best.read_text())["mean_reward"])
        history = paths.eval / "evaluations.npz"
        if history.is_file():
            with np.load(history) as data:
                keep = data["timesteps"] <= up_to
                self.evaluations_timesteps = data["timesteps"][keep].tolist()
                self.evaluations_results = data["results"][keep].tolist()
                self.evaluations_length = data["ep_lengths"][keep].tolist()
        curve = paths.eval / "curve.csv"
        if curve.is_file():  # keep the rows up to the checkpoint; wall time continues
            lines = curve.read_text().splitlines()
            kept = [lines[0]] + [ln for ln in lines[1:] if int(ln.split(",")[0]) <= up_to]
            curve.write_text("\n".join(kept) + "\n")
            if len(kept) > 1:
                self._wall_offset = float(kept[-1].split(",")[1])

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            return self._evaluate()
        return True

    def _evaluate(self) -> bool:
        self.eval_env.seed(self.eval_seed)
        every = self.eval_freq
        self.eval_freq = 1  # EvalCallback._on_step evaluates when n_calls % eval_freq == 0
        wall = self._wall_offset + time.monotonic() - self._started  # before the evaluation
        done_before = len(self.evaluations_results)
        try:
            return super()._on_step()
        finally:
            self.eval_freq = every
            self.last_eval_step = self.num_timesteps
            # a row only for an evaluation that completed (not one a Ctrl-C cut short)
            if self.log_path is not None and len(self.evaluations_results) > done_before:
                returns = np.asarray(self.evaluations_results[-1], dtype=np.float64)
                curve = Path(self.log_path).parent / "curve.csv"
                new = not curve.is_file()
                with curve.open("a") as f:
                    if new:
                        f.write("step,wall_clock_s,mean_return,std_return\n")
                    f.write(
                        f"{self.num_timesteps},{wall:.2f},{returns.mean():.6g},"
                        f"{returns.std():.6g}\n"
                    )

    def _on_training_end(self) -> None:
        if self.last_eval_step != self.num_timesteps:
            self._evaluate()


# ---------------------------------------------------------------------------------- runs
def run_name(config: Config, now: dt.datetime) -> str:
    """``<env id>_<algo>_s<seed>_<YYYYmmdd-HHMMSS>``."""
    return f"{config.env.id}_{config.algo}_s{config.seed}_{now:%Y%m%d-%H%M%S}"


def create_run_dir(out: Path, config: Config, now: dt.datetime | None = None) -> RunPaths:
    """Make a new, empty run folder under ``out`` (a suffix avoids name clashes)."""
    now = dt.datetime.now() if now is None else now
    base = out / run_name(config, now)
    root, i = base, 1
    while True:
        try:
            root.mkdir(parents=True)
            break
        except FileExistsError:
            i += 1
            root = base.with_name(f"{base.name}_{i}")
    return RunPaths(root)


def list_checkpoints(folder: Path) -> list[tuple[int, Path]]:
    """Complete checkpoints ``(step, folder)`` in ``folder``, oldest first."""
    if not folder.is_dir():
        return []
    found = []
    for path in folder.iterdir():
        match = _CHECKPOINT.fullmatch(path.name)
        if match and path.is_dir() and (path / "model.zip").is_file():
            found.append((int(match.group(1)), path))
    return sorted(found)


def _write_json(path: Path, data: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, path)


def _write_status(paths: RunPaths, state: str, steps: int, total: int) -> None:
    best = json.loads(paths.best.read_text())["mean_reward"] if paths.best.is_file() else None
    _write_json(
        paths.status,
        {
            "state": state,
            "num_timesteps": steps,
            "total_timesteps": total,
            "best_mean_reward": best,
            "updated": dt.datetime.now().isoformat(timespec="seconds"),
        },
    )


def _append_command(paths: RunPaths, command: Sequence[str] | None) -> None:
    import shlex

    line = shlex.join(command if command is not None else sys.argv)
    with paths.command.open("a") as f:
        f.write(line + "\n")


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
    _write_json(paths.versions, package_versions())
    _append_command(paths, command)
    _setup_torch(config)
    venv = _normalized(config, make_vec_env(config, seed=config.seed), training=True)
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
    config = config_from_dict(new)
    kwargs = check_env_kwargs(config.env.id, config.env.kwargs)
    config = dataclasses.replace(config, env=dataclasses.replace(config.env, kwargs=kwargs))
    return config, new != data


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
    _append_command(paths, command)
    if found[-1][0] >= config.total_timesteps:
        step = found[-1][0]
        print(f"{paths.root}: already at step {step} of {config.total_timesteps}; nothing to do")
        best = json.loads(paths.best.read_text())["mean_reward"] if paths.best.is_file() else None
        return TrainResult(paths.root, step, best)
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
        model = ALGORITHMS[config.algo].load(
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
    return model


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
        eval_env = _normalized(
            config,
            # the training env's wrapper structure (VecNormalize syncs through it): one env
            make_vec_env(
                config,
                seed=config.train.eval_seed,
                n_envs=1,
                vec_env="batched" if config.env.vec_env == "batched" else "dummy",
            ),
            training=False,
        )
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
        )
        if resumed:
            evaluation.restore(paths, model.num_timesteps)
        callbacks.append(evaluation)
    callbacks.extend(extra)
    remaining = config.total_timesteps - model.num_timesteps
    _write_status(paths, "running", model.num_timesteps, config.total_timesteps)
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
        _write_status(paths, "interrupted", steps, config.total_timesteps)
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
    _write_status(paths, "complete", steps, config.total_timesteps)
    _close(venv, eval_env)
    best = json.loads(paths.best.read_text())["mean_reward"] if paths.best.is_file() else None
    return TrainResult(paths.root, steps, best)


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


def _close(*envs: VecEnv | None) -> None:
    for env in envs:
        if env is not None:
            try:
                env.close()
            except (EOFError, BrokenPipeError, ConnectionError, OSError):
                pass
