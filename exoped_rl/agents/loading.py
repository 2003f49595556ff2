"""Name a policy, get something with SB3's ``predict``: run folders, model files, shipped
policies and baselines (``resolve_policy``).

- a run folder of ``train.py`` (its ``best_model.zip``, else ``final_model.zip``, else its
  newest checkpoint; ``which="final"`` prefers the final model);
- a model file ``*.zip`` (loaded as the learner its run's config names, else as the one
  the file's saved keys tell, ``exoped_rl.config.learners.recognise``; VecNormalize
  statistics are taken from ``<stem>_vecnormalize.pkl`` beside it, and the run's config
  from the folders above it if there is one);
- ``pretrained:<env id>``: the policy shipped for that task in ``policies/pretrained/``
  (model, normalisation statistics, config, provenance; ``docs/study3.md``);
- a baseline: ``experiment1``, ``experiment2``, ``constant[:key=value,...]``,
  ``obstacle_aware[:...]``, ``gait_library``, ``scaling`` (see ``policies``).
"""

from __future__ import annotations

import json
import pickle
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from exoped_rl.config import config_from_dict
from exoped_rl.config.env_kwargs import check_env_kwargs
from exoped_rl.config.learners import algorithm_class, learners, recognise
from exoped_rl.config.sources import load_yaml
from exoped_rl.config.validation import ConfigError
from exoped_rl.train.run_folder import vecnormalize_path
from policies import is_baseline, make_baseline


class EvaluationError(RuntimeError):
    """Bad evaluation input: missing or corrupt model, run of another env, unknown policy."""


@dataclass
class LoadedPolicy:
    """A policy ready to evaluate: anything with ``predict`` + where it came from."""

    label: str
    kind: str  # "baseline" | "model"
    source: str
    policy: Any
    env_id: str | None = None  # the env a run was trained on (None: unknown)
    env_kwargs: dict[str, Any] | None = None  # a run's env kwargs (None: unknown)
    run_dir: Path | None = None
    notes: list[str] = field(default_factory=list)
    residual: Any = None  # a run's ResidualConfig: the model corrects that baseline


class ModelWrapper:
    """A model's ``predict`` (SB3's signature) with its observations or its actions changed
    on the way: subclasses override ``_observation`` and ``_action``."""

    def __init__(self, model: Any) -> None:
        self.model = model

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        action, state = self.model.predict(
            self._observation(observation),
            state=state,
            episode_start=episode_start,
            deterministic=deterministic,
        )
        return self._action(observation, action, episode_start), state

    def _observation(self, observation: np.ndarray) -> np.ndarray:
        """What the model sees of ``observation``."""
        return observation

    def _action(
        self, observation: np.ndarray, action: np.ndarray, episode_start: np.ndarray | None
    ) -> np.ndarray:
        """What the env gets of the model's ``action`` on ``observation``."""
        return action


class NormalizedModel(ModelWrapper):
    """An SB3 model with the VecNormalize statistics it was trained with: ``predict``
    normalises the observations first, as the training env did."""

    def __init__(self, model: Any, normalizer: Any | None) -> None:
        super().__init__(model)
        self.normalizer = normalizer

    def _observation(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation)
        return obs if self.normalizer is None else self.normalizer.normalize_obs(obs)


# ---------------------------------------------------------------------------------- loading
def detect_algorithm(model_path: Path) -> str:
    """The registered learner whose model ``model_path`` is, from the keys of its ``data``
    (no unpickling; ``exoped_rl.config.learners.recognise``)."""
    try:
        with zipfile.ZipFile(model_path) as archive:
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, KeyError, ValueError, OSError) as e:
        raise EvaluationError(f"{model_path} is not a Stable-Baselines3 model file: {e}") from None
    found = recognise(data)
    if found is None:
        raise EvaluationError(
            f"{model_path}: cannot tell the algorithm (not one of the registered learners: "
            f"{', '.join(learners())})"
        )
    return found.name


def _run_config(folder: Path) -> Any:
    try:
        return config_from_dict(load_yaml(folder / "config.yaml"))
    except ConfigError as e:
        raise EvaluationError(f"{folder}: bad config.yaml: {e}") from None


def _find_run(model_path: Path) -> Path | None:
    """The run folder a model file belongs to (up to three folders up), if any."""
    for folder in list(model_path.resolve().parents)[:3]:
        if (folder / "config.yaml").is_file():
            return folder
    return None


def _model_in_run(run_dir: Path, which: str) -> tuple[Path, list[str]]:
    order = [run_dir / "best_model.zip", run_dir / "final_model.zip"]
    if which == "final":
        order.reverse()
    for candidate in order:
        if candidate.is_file():
            note = [] if candidate == order[0] else [f"no {order[0].name}; used {candidate.name}"]
            return candidate, note
    found = sorted(
        (int(m.group(1)), p.parent)
        for p in (run_dir / "checkpoints").glob("step_*/model.zip")
        if (m := re.fullmatch(r"step_(\d+)", p.parent.name))
    )
    if found:
        step, folder = found[-1]
        return folder / "model.zip", [f"no final or best model; used the checkpoint of step {step}"]
    raise EvaluationError(
        f"run folder {run_dir} has no model (best_model.zip, final_model.zip or a checkpoint)"
    )


def load_model(
    model_path: Path, observation_shape: tuple[int, ...], algo: str | None = None
) -> NormalizedModel:
    """Load a model file as the registered learner ``algo`` (None: the one its saved keys
    tell) and the VecNormalize statistics beside it (if any)."""
    if not model_path.is_file():
        raise EvaluationError(f"model file {model_path} not found")
    if algo is None:
        algo = detect_algorithm(model_path)
    import torch

    torch.set_num_threads(1)
    try:
        model = algorithm_class(algo).load(model_path, device="cpu")
    except Exception as e:  # noqa: BLE001 (corrupt files fail in many ways)
        raise EvaluationError(f"cannot load model {model_path}: {type(e).__name__}: {e}") from None
    if tuple(model.observation_space.shape) != tuple(observation_shape):
        raise EvaluationError(
            f"{model_path} expects observations of shape {model.observation_space.shape}, "
            f"the env gives {observation_shape}"
        )
    stats = vecnormalize_path(model_path)  # <stem>_vecnormalize.pkl
    normalizer = None
    if stats.is_file():
        try:
            with stats.open("rb") as f:
                normalizer = pickle.load(f)  # the VecNormalize.save format
        except Exception as e:  # noqa: BLE001
            raise EvaluationError(f"cannot load {stats}: {type(e).__name__}: {e}") from None
        mean = getattr(getattr(normalizer, "obs_rms", None), "mean", None)
        if mean is None or np.shape(mean) != tuple(observation_shape):
            raise EvaluationError(f"{stats} does not match the model's observations")
    return NormalizedModel(model, normalizer)


PRETRAINED = Path(__file__).resolve().parents[2] / "policies" / "pretrained"

#: Ids no longer registered, each with the id that replaced it: a run trained on one evaluates
#: on its successor (the same observation and action spaces; the dynamics differ).
SUCCESSORS = {"Exoped-v1": "Exoped-v2", "ExopedObstacles-v1": "ExopedObstacles-v2"}


def pretrained_path(spec: str) -> Path:
    """The model file of ``pretrained:<env id>`` (``policies/pretrained/<env id>/model.zip``)."""
    name = spec.partition(":")[2]
    folder = PRETRAINED / name
    if not name or not (folder / "model.zip").is_file():
        known = sorted(p.name for p in PRETRAINED.glob("*") if (p / "model.zip").is_file())
        raise EvaluationError(
            f"no pretrained policy {name!r}; known: {', '.join(f'pretrained:{k}' for k in known)}"
        )
    return folder / "model.zip"


def resolve_policy(spec: str, env: gym.Env, env_id: str, which: str = "best") -> LoadedPolicy:
    """Turn a policy string (run folder, model file, ``pretrained:<env id>``, baseline) into
    a ``LoadedPolicy``."""
    if spec.startswith("pretrained:"):
        loaded = resolve_policy(str(pretrained_path(spec)), env, env_id, which)
        loaded.label = spec
        return loaded
    path = Path(spec)
    shape = tuple(env.observation_space.shape)
    if path.is_dir() or path.suffix == ".zip" or (path.exists() and not is_baseline(spec)):
        if path.is_dir():
            run_dir: Path | None = path
            if not (path / "config.yaml").is_file():
                raise EvaluationError(f"{path} is not a run folder (no config.yaml)")
            model_path, notes = _model_in_run(path, which)
        else:
            run_dir, model_path, notes = _find_run(path), path, []
        if not model_path.is_file():
            raise EvaluationError(f"model file {model_path} not found")
        env_kwargs = None
        trained_on = None
        residual = None
        algo = None
        if run_dir is not None:
            config = _run_config(run_dir)
            algo = config.algo
            trained_on = config.env.id
            residual = config.env.residual
            if SUCCESSORS.get(trained_on) == env_id:
                notes = [*notes, f"trained on {trained_on}, evaluated on its successor {env_id}"]
            elif trained_on != env_id:
                successor = SUCCESSORS.get(trained_on, trained_on)
                raise EvaluationError(
                    f"{spec} was trained on {trained_on}, not {env_id} (use --env {successor})"
                )
            env_kwargs = check_env_kwargs(env_id, config.env.kwargs)
            stats = model_path.with_name(model_path.stem + "_vecnormalize.pkl")
            if config.normalize.obs and not stats.is_file():
                raise EvaluationError(
                    f"{model_path}: the run normalised observations but "
                    f"{model_path.stem}_vecnormalize.pkl is missing"
                )
        model = load_model(model_path, shape, algo)
        label = _label_of(path, run_dir, model_path)
        if residual is not None:
            scale = f"scale {residual.scale:g}"
            if residual.step_time_scale is not None:
                scale += f", step time {residual.step_time_scale:g}"
            notes = [*notes, f"residual on {residual.base} ({scale})"]
        return LoadedPolicy(
            label,
            "model",
            str(model_path),
            model,
            trained_on,
            env_kwargs,
            run_dir,
            notes,
            residual,
        )
    if is_baseline(spec):
        try:
            baseline = make_baseline(spec, env)
        except ValueError as e:
            raise EvaluationError(f"baseline {spec!r}: {e}") from None
        return LoadedPolicy(spec, "baseline", spec, baseline)
    raise EvaluationError(
        f"{spec!r} is neither a run folder, a model file (.zip) nor a baseline "
        "(experiment1, experiment2, constant[:...], obstacle_aware[:...])"
    )


def _label_of(path: Path, run_dir: Path | None, model_path: Path) -> str:
    if run_dir is None:
        return model_path.stem
    name = run_dir.resolve().name
    inside = model_path.resolve().relative_to(run_dir.resolve())
    tag = {"best_model.zip": "best", "final_model.zip": "final"}.get(str(inside))
    return f"{name} ({tag or inside.parent.name})"
