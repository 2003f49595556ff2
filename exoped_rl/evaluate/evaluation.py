"""Evaluate trained runs, model files and baselines on seeded episodes; tables and plots.

A policy is named by a string (``exoped_rl.agents.loading.resolve_policy``): a run folder, a model
file, ``pretrained:<env id>`` or a baseline.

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
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from exoped_env.core.gait_sample import JOINTS
from exoped_rl.agents.loading import EvaluationError, LoadedPolicy, resolve_policy
from exoped_rl.agents.residual import ResidualPolicy
from exoped_rl.agents.stride_policy import PerStride, decides_per_stride, tick_interface
from exoped_rl.config.env_kwargs import check_env_kwargs
from exoped_rl.config.validation import ConfigError
from exoped_rl.evaluate.episodes import METRICS, EpisodeTrace, run_episode, run_episodes, summarize
from exoped_rl.evaluate.tables import aligned, markdown
from exoped_rl.train.envs import make_env
from policies import make_baseline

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
    ("arm_work", "arms J/stride", "{:.1f}"),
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
    return aligned(*table_rows(policies), left_columns=1)


def markdown_table(policies: Sequence[Mapping[str, Any]]) -> str:
    return markdown(*table_rows(policies))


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
    Always the tick interface: a run trained per stride is asked once per stride
    (``policy_on``), which runs the same ticks.
    """
    if given is not None:
        return tick_interface(given), "given"
    runs = [p for p in policies if p.env_kwargs is not None]
    if not runs:
        return {}, "env defaults"
    first = tick_interface(runs[0].env_kwargs)
    for p in runs[1:]:
        if tick_interface(p.env_kwargs) != first:
            raise EvaluationError(
                f"{runs[0].label} and {p.label} were trained with different env kwargs; "
                "pass the kwargs to evaluate with (--env-kwargs FILE)"
            )
    return dict(first), f"the training config of {runs[0].label}"


def load_policies(
    specs: Sequence[str],
    env_id: str,
    env_kwargs: Mapping[str, Any] | None = None,
    which: str = "best",
) -> tuple[list[LoadedPolicy], dict[str, Any], str]:
    """The policies of ``specs`` for ``env_id``, and the env kwargs to evaluate them with
    (``evaluation_env_kwargs``: the given ones, else a run's) and where those came from."""
    if not specs:
        raise EvaluationError("no policy to evaluate")
    given = None if env_kwargs is None else check_env_kwargs(env_id, env_kwargs)
    try:
        probe = make_env(env_id, given or {})
    except ConfigError:
        raise
    except (ValueError, TypeError, gym.error.Error) as e:
        raise EvaluationError(f"cannot make {env_id}: {e}") from None
    try:
        loaded = [resolve_policy(spec, probe, env_id, which) for spec in specs]
    finally:
        probe.close()
    kwargs, source = evaluation_env_kwargs(loaded, given)
    return loaded, kwargs, source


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
    if not specs:
        raise EvaluationError("no policy to evaluate")
    if not (isinstance(episodes, int) and episodes >= 1):
        raise EvaluationError(f"episodes must be an integer >= 1, got {episodes!r}")
    if which not in ("best", "final"):
        raise EvaluationError(f"which must be 'best' or 'final', got {which!r}")
    out = Path(out)
    loaded, kwargs, kwargs_source = load_policies(specs, env_id, env_kwargs, which)
    _unique_labels(loaded)
    try:
        env = make_env(env_id, kwargs, max_episode_steps, "rgb_array" if video else None)
    except (ValueError, TypeError) as e:
        raise EvaluationError(f"cannot make {env_id} with {kwargs_source}: {e}") from None
    # Baselines read the env they drive (action ranges, dt, foot): built on the evaluation env
    models = [p.policy for p in loaded]
    for p, model in zip(loaded, models, strict=True):
        p.policy = policy_on(p, model, env)
    seeds = [seed + i for i in range(episodes)]
    results: dict[str, Any] = {
        "env_id": env_id,
        "env_kwargs": json.loads(json.dumps(kwargs)),  # plain data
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
    for p, model in zip(loaded, models, strict=True):
        # the metrics: every episode side by side in a batched vector env
        episode_results = run_episodes(
            env_id,
            kwargs,
            None,
            seeds,
            deterministic=deterministic,
            max_episode_steps=max_episode_steps,
            make_policy=lambda venv, p=p, model=model: policy_on(p, model, venv),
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


def policy_on(p: LoadedPolicy, model: Any, env: Any) -> Any:
    """``p`` driving ``env`` (a single or a vector env of the tick interface): a baseline, a
    residual run through its baseline, or the loaded ``model`` itself; a run trained in the
    stride interface asked once per stride (``PerStride``)."""
    if p.kind == "baseline":
        return make_baseline(p.source, env)
    policy = model
    if p.residual is not None:
        r = p.residual
        policy = ResidualPolicy(model, make_baseline(r.base, env), r.scale, r.step_time_scale)
    if decides_per_stride(p.env_kwargs):
        policy = PerStride(policy, env)
    return policy


def write_plots(
    traces: Mapping[str, EpisodeTrace],
    env_id: str,
    folder: Path,
    policies: Sequence[LoadedPolicy] = (),
) -> list[Path]:
    """The paper's figures for episode 0 of every policy, overlaid (Figs. 14-21 style)."""
    from exoped_rl.evaluate import plots  # matplotlib, only when plotting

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
