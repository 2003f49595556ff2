"""Evaluate trained runs, model files and baselines on seeded episodes; tables and plots.

A policy is named by a string (``resolve_policy``):

- a run folder of ``train.py`` (its ``best_model.zip``, else ``final_model.zip``, else its
  newest checkpoint; ``which="final"`` prefers the final model);
- a model file ``*.zip`` (the algorithm is read from the file; VecNormalize statistics are
  taken from ``<stem>_vecnormalize.pkl`` beside it, and the run's config from the folders
  above it if there is one);
- ``pretrained:<env id>``: the policy shipped for that task in ``policies/pretrained/``
  (model, normalisation statistics, config, provenance; ``docs/learning_results.md``);
- a baseline: ``experiment1``, ``experiment2``, ``constant[:key=value,...]``,
  ``obstacle_aware[:...]``, ``gait_library``, ``scaling`` (see ``policies``).

Episode ``i`` of every policy starts from ``env.reset(seed=seed + i)``, so all policies meet
the same episodes and the same call gives the same numbers. Metrics per episode (``METRICS``):
return, distance walked by the pelvis, mean speed, whether it fell (or the physics failed),
trips, RMS jerk of the six planned trajectories, electrical energy drawn by the four motors
(no credit for regeneration), RMS joint tracking error, and length in ticks.
"""

from __future__ import annotations

import csv
import io
import json
import pickle
import re
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from exoped_rl.config import ConfigError, check_env_kwargs, config_from_dict, load_yaml
from exoped_rl.episodes import METRICS, EpisodeMeter, EpisodeResult, run_episodes
from exoped_rl.residual import ResidualPolicy
from policies import is_baseline, make_baseline

ALGORITHM_KEYS = (("policy_delay", "td3"), ("target_entropy", "sac"), ("clip_range", "ppo"))


class EvaluationError(RuntimeError):
    """Bad evaluation input: missing or corrupt model, run of another env, unknown policy."""


class EpisodeTrace(NamedTuple):
    """Time series of one episode, for the paper-style plots.

    Tick arrays have one row per control tick (``tick_time`` = its start), substep arrays
    one row per physics substep (joint columns: right hip, right knee, left hip, left knee).
    """

    tick_time: np.ndarray  # s
    params: np.ndarray  # (n, 3) Ls (m), Hs (m), ts (s) in force
    time: np.ndarray  # s, substeps
    planned_position: np.ndarray  # (m, 6) m, gait.COORDINATES
    joint_reference: np.ndarray  # (m, 4) rad
    joint_position: np.ndarray  # (m, 4) rad
    torque: np.ndarray  # (m, 4) N m
    current: np.ndarray  # (m, 4) A
    pelvis: np.ndarray  # (m, 2) world x, z, m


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


class NormalizedModel:
    """An SB3 model with the VecNormalize statistics it was trained with: ``predict``
    normalises the observations first, as the training env did."""

    def __init__(self, model: Any, normalizer: Any | None) -> None:
        self.model, self.normalizer = model, normalizer

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs)
        return self.model.predict(
            obs, state=state, episode_start=episode_start, deterministic=deterministic
        )


# ---------------------------------------------------------------------------------- loading
def detect_algorithm(model_path: Path) -> str:
    """``"ppo"``, ``"sac"`` or ``"td3"`` from an SB3 model file's ``data`` (no unpickling)."""
    try:
        with zipfile.ZipFile(model_path) as archive:
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, KeyError, ValueError, OSError) as e:
        raise EvaluationError(f"{model_path} is not a Stable-Baselines3 model file: {e}") from None
    for key, algo in ALGORITHM_KEYS:
        if key in data:
            return algo
    raise EvaluationError(f"{model_path}: cannot tell the algorithm (not PPO, SAC or TD3)")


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


def load_model(model_path: Path, observation_shape: tuple[int, ...]) -> NormalizedModel:
    """Load an SB3 model file and the VecNormalize statistics beside it (if any)."""
    if not model_path.is_file():
        raise EvaluationError(f"model file {model_path} not found")
    algo = detect_algorithm(model_path)
    import torch

    from exoped_rl.training import ALGORITHMS, vecnormalize_path

    torch.set_num_threads(1)
    try:
        model = ALGORITHMS[algo].load(model_path, device="cpu")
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


PRETRAINED = Path(__file__).resolve().parent.parent / "policies" / "pretrained"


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
        if run_dir is not None:
            config = _run_config(run_dir)
            trained_on = config.env.id
            residual = config.env.residual
            if trained_on != env_id:
                raise EvaluationError(
                    f"{spec} was trained on {trained_on}, not {env_id} (use --env {trained_on})"
                )
            env_kwargs = check_env_kwargs(config.env.id, config.env.kwargs)
            stats = model_path.with_name(model_path.stem + "_vecnormalize.pkl")
            if config.normalize.obs and not stats.is_file():
                raise EvaluationError(
                    f"{model_path}: the run normalised observations but "
                    f"{model_path.stem}_vecnormalize.pkl is missing"
                )
        model = load_model(model_path, shape)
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


# ---------------------------------------------------------------------------------- episodes
def run_episode(
    env: gym.Env,
    policy: Any,
    seed: int,
    *,
    deterministic: bool = True,
    record: bool = False,
    render_every: int = 0,
) -> tuple[EpisodeResult, EpisodeTrace | None, list[np.ndarray]]:
    """Run one episode from ``env.reset(seed=seed)`` to its end.

    ``record`` keeps the time series (``EpisodeTrace``); ``render_every > 0`` renders every
    that many ticks (the env must have ``render_mode="rgb_array"``).
    """
    base = env.unwrapped
    obs, info = env.reset(seed=seed)
    meter = EpisodeMeter(1, base.dt, base.drive.continuous_torque, base.core.command is not None)
    meter.start(np.array([info["x_position"]]))
    live = np.ones(1, dtype=bool)
    ticks: dict[str, list[np.ndarray]] = {k: [] for k in EpisodeTrace._fields}
    frames = []
    if render_every > 0:
        frames.append(env.render())
    start, length = True, 0
    while True:
        action, _ = policy.predict(
            obs, episode_start=np.array([start]), deterministic=deterministic
        )
        start = False
        obs, reward, terminated, truncated, info = env.step(action)
        length += 1
        meter.add(live, np.array([reward]), {k: np.asarray(v)[None] for k, v in info.items()})
        if record:
            tick = base.last_tick
            ticks["tick_time"].append(np.array([(length - 1) * base.dt]))
            ticks["params"].append(
                np.array([[info["step_length"], info["clearance"], info["step_time"]]])
            )
            for name in EpisodeTrace._fields[2:]:
                ticks[name].append(getattr(tick, name))
        if render_every > 0 and length % render_every == 0:
            frames.append(env.render())
        if terminated or truncated:
            meter.end(live, np.array([terminated]))
            break
    trace = None
    if record:
        trace = EpisodeTrace(*(np.concatenate(ticks[name]) for name in EpisodeTrace._fields))
    return meter.results([seed])[0], trace, frames


def summarize(results: Sequence[EpisodeResult]) -> dict[str, dict[str, float]]:
    """Mean and (population) standard deviation of each metric over episodes."""
    out = {}
    for name in METRICS:
        values = np.array([r.metrics[name] for r in results], dtype=np.float64)
        out[name] = {"mean": float(values.mean()), "std": float(values.std())}
    out["fell"]["count"] = float(sum(r.metrics["fell"] for r in results))
    return out


# ---------------------------------------------------------------------------------- tables
_TABLE = (
    ("return", "return", "{:.1f}"),
    ("distance", "distance m", "{:.2f}"),
    ("mean_speed", "speed m/s", "{:.3f}"),
    ("speed_error", "speed err m/s", "{:.3f}"),
    ("fell", "falls", None),
    ("trips", "trips", "{:.1f}"),
    ("jerk_rms", "jerk m/s^3", "{:.3g}"),
    ("energy", "energy kJ", "{:.2f}"),
    ("hip_torque_ratio", "hip RMS/rated", "{:.2f}"),
    ("knee_torque_ratio", "knee RMS/rated", "{:.2f}"),
    ("at_torque_limit", "at limit", "{:.1%}"),
    ("peak_winding", "winding max C", "{:.0f}"),
    ("slip", "slip m", "{:.2f}"),
    ("ik_clamped", "IK clamped", "{:.1%}"),
    ("length", "length", "{:.0f}"),
)


def table_rows(policies: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the summary table (mean +- std where it varies)."""
    header = ["policy"] + [title for _, title, _ in _TABLE]
    rows = []
    for p in policies:
        s, n = p["summary"], len(p["episodes"])
        row = [p["label"]]
        for name, _, fmt in _TABLE:
            if fmt is None:
                row.append(f"{int(s[name]['count'])}/{n}")
                continue
            scale = 1e-3 if name == "energy" else 1.0
            mean, std = s[name]["mean"] * scale, s[name]["std"] * scale
            text = fmt.format(mean)
            if n > 1 and name != "length" and std > 1e-9 * max(1.0, abs(mean)):  # not round-off
                text += " ± " + fmt.format(std)
            row.append(text)
        rows.append(row)
    return header, rows


def format_table(policies: Sequence[Mapping[str, Any]]) -> str:
    """Plain-text table, columns aligned."""
    header, rows = table_rows(policies)
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    for row in rows:
        lines.append(
            "  ".join(
                (c.ljust(w) if i == 0 else c.rjust(w))
                for i, (c, w) in enumerate(zip(row, widths, strict=True))
            )
        )
    return "\n".join(lines)


def markdown_table(policies: Sequence[Mapping[str, Any]]) -> str:
    header, rows = table_rows(policies)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def summary_csv(policies: Sequence[Mapping[str, Any]]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(
        ["policy", "kind", "source", "episodes"]
        + [f"{m}_{s}" for m in METRICS for s in ("mean", "std")]
    )
    for p in policies:
        writer.writerow(
            [p["label"], p["kind"], p["source"], len(p["episodes"])]
            + [repr(p["summary"][m][s]) for m in METRICS for s in ("mean", "std")]
        )
    return out.getvalue()


def episodes_csv(policies: Sequence[Mapping[str, Any]]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["policy", "episode", "seed", *METRICS, "terminated", "physics_error"])
    for p in policies:
        for i, e in enumerate(p["episodes"]):
            writer.writerow(
                [p["label"], i, e["seed"]]
                + [repr(e["metrics"][m]) for m in METRICS]
                + [e["terminated"], e["physics_error"]]
            )
    return out.getvalue()


# ---------------------------------------------------------------------------------- evaluate
class Evaluation(NamedTuple):
    """What ``evaluate`` produced: the results (as written to JSON), the table, the files."""

    results: dict[str, Any]
    table: str
    files: list[Path]


def _safe(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=-]+", "_", label).strip("_") or "policy"


def _unique_labels(policies: list[LoadedPolicy]) -> None:
    seen: dict[str, int] = {}
    for p in policies:
        if p.label in seen:
            seen[p.label] += 1
            p.label = f"{p.label} #{seen[p.label]}"
        else:
            seen[p.label] = 1


def evaluation_env_kwargs(
    policies: Sequence[LoadedPolicy], given: Mapping[str, Any] | None
) -> tuple[dict[str, Any], str]:
    """The env kwargs to evaluate with, and where they came from.

    Given kwargs win; else the runs' own (all runs must agree); else the env defaults.
    """
    if given is not None:
        return dict(given), "given"
    runs = [p for p in policies if p.env_kwargs is not None]
    if not runs:
        return {}, "env defaults"
    first = runs[0].env_kwargs
    for p in runs[1:]:
        if p.env_kwargs != first:
            raise EvaluationError(
                f"{runs[0].label} and {p.label} were trained with different env kwargs; "
                "pass the kwargs to evaluate with (--env-kwargs FILE)"
            )
    return dict(first), f"the training config of {runs[0].label}"


def evaluate(
    specs: Sequence[str],
    env_id: str,
    episodes: int,
    out: Path | str,
    *,
    seed: int = 0,
    env_kwargs: Mapping[str, Any] | None = None,
    which: str = "best",
    deterministic: bool = True,
    max_episode_steps: int | None = None,
    video: bool = False,
    video_every: int = 2,
    plots: bool = True,
) -> Evaluation:
    """Evaluate every policy of ``specs`` on the same ``episodes`` seeded episodes.

    Writes into ``out``: ``results.json``, ``summary.csv``, ``episodes.csv``, ``table.txt``,
    ``report.md``, ``plots/*.png`` (episode 0 of every policy overlaid) and with ``video``
    ``videos/<policy>.mp4`` (episode 0, every ``video_every``-th tick).
    """
    from exoped_rl.envs import make_env

    if not specs:
        raise EvaluationError("no policy to evaluate")
    if not (isinstance(episodes, int) and episodes >= 1):
        raise EvaluationError(f"episodes must be an integer >= 1, got {episodes!r}")
    if which not in ("best", "final"):
        raise EvaluationError(f"which must be 'best' or 'final', got {which!r}")
    out = Path(out)
    given = None if env_kwargs is None else check_env_kwargs(env_id, env_kwargs)
    try:
        probe = make_env(env_id, given or {}, max_episode_steps)
    except ConfigError:
        raise
    except (ValueError, TypeError, gym.error.Error) as e:
        raise EvaluationError(f"cannot make {env_id}: {e}") from None
    loaded = [resolve_policy(spec, probe, env_id, which) for spec in specs]
    probe.close()
    kwargs, kwargs_source = evaluation_env_kwargs(loaded, given)
    _unique_labels(loaded)
    try:
        env = make_env(env_id, kwargs, max_episode_steps, "rgb_array" if video else None)
    except (ValueError, TypeError) as e:
        raise EvaluationError(f"cannot make {env_id} with {kwargs_source}: {e}") from None
    # Baselines read the env (action ranges, dt, foot): rebuild them on the evaluation env.
    for p in loaded:
        if p.kind == "baseline":
            p.policy = make_baseline(p.source, env)
        elif p.residual is not None:  # a residual run acts through its baseline
            base = make_baseline(p.residual.base, env)
            p.policy = ResidualPolicy(p.policy, base, p.residual.scale, p.residual.step_time_scale)
    seeds = [seed + i for i in range(episodes)]
    results: dict[str, Any] = {
        "env_id": env_id,
        "env_kwargs": _jsonable(kwargs),
        "env_kwargs_source": kwargs_source,
        "episodes": episodes,
        "seeds": seeds,
        "deterministic": deterministic,
        "max_episode_steps": env.spec.max_episode_steps if env.spec else None,
        "metrics": {k: {"unit": u, "meaning": m} for k, (u, m) in METRICS.items()},
        "policies": [],
    }
    traces: dict[str, EpisodeTrace] = {}
    files: list[Path] = []
    out.mkdir(parents=True, exist_ok=True)
    for p in loaded:
        # the metrics: every episode side by side in a batched vector env
        episode_results = run_episodes(
            env_id,
            kwargs,
            p.policy,
            seeds,
            deterministic=deterministic,
            max_episode_steps=max_episode_steps,
            make_policy=_batch_policy(p),
        )
        if plots or video:  # episode 0 once more in the single env, recorded (and rendered)
            render = video_every if video else 0
            _, trace, frames = run_episode(
                env,
                p.policy,
                seeds[0],
                deterministic=deterministic,
                record=True,
                render_every=render,
            )
            traces[p.label] = trace
            if frames:
                fps = max(1, round(1.0 / (env.unwrapped.dt * video_every)))
                files.append(write_video(frames, out / "videos" / f"{_safe(p.label)}.mp4", fps))
        results["policies"].append(
            {
                "label": p.label,
                "kind": p.kind,
                "source": p.source,
                "notes": p.notes,
                "summary": summarize(episode_results),
                "episodes": [
                    {
                        "seed": r.seed,
                        "metrics": r.metrics,
                        "terminated": r.terminated,
                        "physics_error": r.physics_error,
                    }
                    for r in episode_results
                ],
            }
        )
    env.close()
    table = format_table(results["policies"])
    for name, text in (
        ("results.json", json.dumps(results, indent=2) + "\n"),
        ("summary.csv", summary_csv(results["policies"])),
        ("episodes.csv", episodes_csv(results["policies"])),
        ("table.txt", table + "\n"),
    ):
        (out / name).write_text(text)
        files.append(out / name)
    figures = write_plots(traces, env_id, out / "plots", loaded) if plots else []
    files += figures
    files.append(write_report(out, results, table, figures, loaded))
    return Evaluation(results, table, files)


def _batch_policy(p: LoadedPolicy) -> Any:
    """How to build ``p`` on a batch's vector env (baselines read the env they drive)."""
    if p.kind == "baseline":
        return lambda venv: make_baseline(p.source, venv)
    if p.residual is not None:
        model, residual = p.policy.model, p.residual
        return lambda venv: ResidualPolicy(
            model, make_baseline(residual.base, venv), residual.scale, residual.step_time_scale
        )
    return None


def _jsonable(data: Any) -> Any:
    if isinstance(data, Mapping):
        return {str(k): _jsonable(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [_jsonable(v) for v in data]
    return data


def write_plots(
    traces: Mapping[str, EpisodeTrace],
    env_id: str,
    folder: Path,
    policies: Sequence[LoadedPolicy] = (),
) -> list[Path]:
    """The paper's figures for episode 0 of every policy, overlaid (Figs. 14-21 style)."""
    from exoped_env import plots
    from exoped_env.core.gait import JOINTS

    if not traces:
        return []
    where = f"{env_id}, episode 0"
    written = [
        plots.gait_parameters(
            {k: (t.tick_time, t.params) for k, t in traces.items()},
            f"Gait parameters ({where}; cf. Figs. 14, 21)",
            folder / "gait_parameters.png",
        )
    ]
    for axis, fig in (("x", "15"), ("y", "16")):
        written.append(
            plots.joint_positions(
                {k: (t.time, t.planned_position) for k, t in traces.items()},
                axis,
                f"Planned {axis} of the joints ({where}; cf. Fig. {fig})",
                folder / f"joints_{axis}.png",
            )
        )
    for j, (joint, fig) in enumerate(zip(JOINTS, ("17", "18", "19", "20"), strict=True)):
        written.append(
            plots.joint_tracking(
                {
                    k: (
                        t.time,
                        t.joint_reference[:, j],
                        t.joint_position[:, j],
                        t.torque[:, j],
                        t.current[:, j],
                    )
                    for k, t in traces.items()
                },
                f"{joint.replace('_', ' ')}: reference, measured, control, current "
                f"({where}; cf. Fig. {fig})",
                folder / f"joint_{joint}.png",
            )
        )
    written.append(
        plots.pelvis_progress(
            {k: (t.time, t.pelvis[:, 0]) for k, t in traces.items()},
            f"Pelvis x ({where})",
            folder / "pelvis_x.png",
        )
    )
    for p in policies:
        history = None if p.run_dir is None else p.run_dir / "eval" / "evaluations.npz"
        if history is not None and history.is_file():
            with np.load(history) as data:
                written.append(
                    plots.learning_curve(
                        data["timesteps"],
                        data["results"],
                        f"Evaluation return during training: {p.run_dir.name}",
                        folder / f"learning_curve_{_safe(p.run_dir.name)}.png",
                    )
                )
    return written


def write_video(frames: Sequence[np.ndarray], path: Path, fps: int) -> Path:
    """MP4 (H.264) of RGB frames."""
    import imageio.v2 as imageio

    path.parent.mkdir(parents=True, exist_ok=True)
    with imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=8) as w:
        for frame in frames:
            w.append_data(np.asarray(frame))
    return path


def write_report(
    out: Path,
    results: Mapping[str, Any],
    table: str,
    figures: Sequence[Path],
    policies: Sequence[LoadedPolicy],
) -> Path:
    """``report.md``: what was evaluated, the table, the figures."""
    lines = [
        f"# Evaluation on {results['env_id']}",
        "",
        f"{results['episodes']} episodes per policy, seeds {results['seeds'][0]}.."
        f"{results['seeds'][-1]}, {'deterministic' if results['deterministic'] else 'stochastic'}"
        f" actions, at most {results['max_episode_steps']} ticks; env kwargs from "
        f"{results['env_kwargs_source']}.",
        "",
        markdown_table(results["policies"]),
        "",
        "Means ± standard deviations over episodes; falls counts falls and physics errors. "
        "Metrics: " + "; ".join(f"{k} ({u}): {m}" for k, (u, m) in METRICS.items()) + ".",
        "",
    ]
    for p in policies:
        lines.append(f"- {p.label}: {p.kind} {p.source}" + "".join(f"; {n}" for n in p.notes))
    lines.append("")
    for fig in figures:
        lines += [f"![{fig.stem}]({fig.relative_to(out).as_posix()})", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path
