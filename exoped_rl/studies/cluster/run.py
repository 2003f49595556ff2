"""A learning study on Ray Tune: one trial per run of the grid, then the report.

    exoped-study run configs/studies/tiny.yaml [--address auto] [--out DIR]
    exoped-study report configs/studies/tiny.yaml [--out DIR]

The study folder (``out`` of the study file; shared storage on a cluster, the same path on
every node)::

    study.yaml                   the study as run (paths absolute)
    runs/<label>/<run folder>/   train.py's run folders, one per (config, env id, seed),
                                 each with node.json: the node of each attempt
    logs/<trial>.log             train.py's output, every attempt appended
    abandoned/                   run folders that died before their first checkpoint
    tune/                        Tune's experiment state (storage_path)
    report/                      results.md, study.json, curves_<label>_<env id>.png

A run whose ``status.json`` says ``complete`` at the study's budget is skipped when the study
is started again; any other run folder with a checkpoint is continued with ``train.py
--resume`` (the same folder, a second line in its ``command.txt``). A trial that fails (its
train.py killed, a node lost) is retried ``retries`` times (Tune's ``FailureConfig``), each
retry resuming the run folder the same way.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

from exoped_rl.studies.cluster.config import GridPoint, StudyConfig, grid
from exoped_rl.studies.cluster.connection import fit, prepare
from exoped_rl.studies.cluster.trial import (
    NODE_FILE,
    find_run,
    is_finished,
    read_json,
    run_state,
    run_trial,
)

__all__ = ["StudyOutcome", "plan", "report_study", "run_study", "study_trial"]


class StudyOutcome(NamedTuple):
    """What ``run_study`` did: the names of the trials trained, skipped and failed."""

    trained: list[str]
    skipped: list[str]
    failed: list[str]


class Planned(NamedTuple):
    """A grid point and its run folder, if it has one."""

    point: GridPoint
    run_dir: Path | None
    finished: bool


def runs_folder(study: StudyConfig, label: str) -> Path:
    return Path(study.out) / "runs" / label


def plan(study: StudyConfig) -> list[Planned]:
    """Every run of the grid with its run folder and whether it is finished."""
    out = []
    for point in grid(study):
        run_dir = find_run(runs_folder(study, point.label), point.env_id, point.seed)
        done = run_dir is not None and is_finished(run_state(run_dir), study.budget.total_timesteps)
        out.append(Planned(point, run_dir, done))
    return out


def study_trial(config: Mapping[str, Any]) -> dict[str, Any]:
    """Tune's function trainable of a study: one run of the grid (``config["point"]``)."""
    from ray import tune

    p = config["point"]
    return run_trial(
        name=p["name"],
        parent=Path(p["parent"]),
        env_id=p["env_id"],
        seed=p["seed"],
        train_args=["--config", p["config"], *(a for o in p["overrides"] for a in ("--set", o))],
        total_timesteps=p["total_timesteps"],
        threads=p["threads"],
        logs=Path(p["logs"]),
        set_aside=Path(p["abandoned"]),
        report=tune.report,
    )


def _trial_name(trial: Any) -> str:
    return trial.config["point"]["name"]


def run_study(
    study: StudyConfig, address: str | None = None, num_cpus: int | None = None
) -> StudyOutcome:
    """Train the unfinished runs of ``study`` as Tune trials (on the Ray cluster at
    ``address``, or a local instance of ``num_cpus`` CPUs); finished runs are not touched."""
    from exoped_rl.config.sources import dump_yaml

    planned = plan(study)
    skipped = [p.point.name for p in planned if p.finished]
    todo = [p.point for p in planned if not p.finished]
    if todo:  # Ray is needed: a missing token fails here, before anything is written
        prepare(address)
    out = Path(study.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "study.yaml").write_text(dump_yaml(study.model_dump()))
    for name in skipped:
        print(f"{name}: finished, skipped")
    if not todo:
        return StudyOutcome([], skipped, [])
    points = [
        {
            "name": p.name,
            "label": p.label,
            "env_id": p.env_id,
            "seed": p.seed,
            "config": p.config,
            "overrides": list(p.overrides),
            "parent": str(runs_folder(study, p.label)),
            "logs": str(out / "logs"),
            "abandoned": str(out / "abandoned"),
            "total_timesteps": study.budget.total_timesteps,
            "threads": study.resources.n_threads,
        }
        for p in todo
    ]
    from ray import tune

    results = fit(
        tune.with_resources(study_trial, {"cpu": study.resources.cpus}),
        name=study.name,
        out=out,
        retries=study.retries,
        address=address,
        num_cpus=num_cpus,
        param_space={"point": tune.grid_search(points)},
        tune_config=tune.TuneConfig(
            num_samples=1, trial_name_creator=_trial_name, trial_dirname_creator=_trial_name
        ),
    )
    failed = sorted(r.config["point"]["name"] for r in results if r.error is not None)
    trained = sorted(p.name for p in todo if p.name not in failed)
    return StudyOutcome(trained, skipped, failed)


# --------------------------------------------------------------------------------- report
def trial_rows(study: StudyConfig, planned: Sequence[Planned]) -> list[dict[str, Any]]:
    """One row per run of the grid: its folder, state, steps and nodes."""
    rows = []
    for p in planned:
        row: dict[str, Any] = {
            "name": p.point.name,
            "label": p.point.label,
            "env_id": p.point.env_id,
            "seed": p.point.seed,
            "run_dir": None,
            "state": "not started",
        }
        if p.run_dir is not None:
            state = run_state(p.run_dir)
            nodes = read_json(p.run_dir / NODE_FILE) or {}
            commands = (p.run_dir / "command.txt").read_text().splitlines()
            status = read_json(p.run_dir / "status.json") or {}
            row.update(
                run_dir=str(p.run_dir.relative_to(study.out)),
                state=state.state,
                timesteps=state.num_timesteps,
                best_validation_return=status.get("best_mean_reward"),
                node_id=nodes.get("node_id"),
                node_ip=nodes.get("node_ip"),
                hostname=nodes.get("hostname"),
                attempts=[
                    {k: a.get(k) for k in ("node_id", "node_ip", "started", "returncode")}
                    for a in nodes.get("attempts", [])
                ],
                commands=len(commands),
            )
        rows.append(row)
    return rows


def _trials_table(rows: Sequence[Mapping[str, Any]]) -> str:
    from exoped_rl.evaluate.tables import markdown

    header = ["trial", "state", "steps", "best validation return", "node", "attempts", "commands"]
    cells = []
    for r in rows:
        best = r.get("best_validation_return")
        node = f"{r.get('node_ip') or '-'} ({(r.get('node_id') or '-')[:8]})"
        cells.append(
            [
                r["name"],
                r["state"],
                f"{r.get('timesteps', 0):,}",
                "-" if best is None else f"{best:.1f}",
                node,
                str(len(r.get("attempts", []))),
                str(r.get("commands", 0)),
            ]
        )
    return markdown(header, cells)


def _baseline_key(env_id: str, run_dir: Path) -> str:
    """Runs whose env kwargs (less the learner's own, parameter_updates) are equal share
    their baselines' episodes (``evaluate_task`` drives the baselines on those kwargs)."""
    from exoped_rl.config.sources import load_yaml

    kwargs = dict(load_yaml(run_dir / "config.yaml")["env"]["kwargs"])
    kwargs.pop("parameter_updates", None)
    return json.dumps([env_id, kwargs], sort_keys=True, default=str)


#: The files of a run folder that its test episodes depend on (the selected model and its
#: normalisation, else the final ones; the config).
_EVALUATED_FILES = (
    "config.yaml",
    "best_model.zip",
    "best_model_vecnormalize.pkl",
    "final_model.zip",
    "final_model_vecnormalize.pkl",
)


def _file_digest(path: Path) -> str | None:
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def episodes_key(
    env_id: str,
    run_dirs: Sequence[Path],
    baselines: Sequence[str],
    seeds: Sequence[int],
    max_episode_steps: int | None,
) -> dict[str, Any]:
    """What a task's test episodes are made of: the env id, the digests of each run's
    evaluated files, the baselines, the test seeds and time limit. A report whose key is
    unchanged reuses the episodes it evaluated before."""
    return {
        "env_id": env_id,
        "runs": [
            {"run": d.name, **{f: _file_digest(d / f) for f in _EVALUATED_FILES}} for d in run_dirs
        ],
        "baselines": list(baselines),
        "seeds": [int(seeds[0]), int(seeds[-1]), len(seeds)] if len(seeds) else [],
        "max_episode_steps": max_episode_steps,
    }


def report_study(
    study: StudyConfig, out: Path | None = None, fresh: bool = False
) -> dict[str, Any]:
    """The study's report (``exoped_rl.studies.heldout``'s test, tables and curves) for each
    training config and env id over its finished runs, the baselines on the same test
    episodes, and the trials with their nodes; written into ``out`` (default
    ``<study>/report``): ``results.md``, ``study.json``, ``curves_<label>_<env id>.png``.

    A task whose runs, baselines and test episodes are those of the ``study.json`` already in
    ``out`` (``episodes_key``) takes its episodes from there instead of walking them again;
    ``fresh`` walks every task's episodes anew."""
    from exoped_rl.evaluate.statistics import results_table, statistics  # rliable
    from exoped_rl.studies.heldout import (  # torch, SB3: imported when reporting
        BASELINES,
        episodes_from_json,
        evaluate_task,
        learner_label,
        plot_curves,
        read_curve,
        runs_table,
    )

    out = Path(study.out) / "report" if out is None else Path(out)
    out.mkdir(parents=True, exist_ok=True)
    before = {} if fresh else (read_json(out / "study.json") or {}).get("tasks", {})
    planned = plan(study)
    t = study.test
    seeds = list(range(t.seed, t.last + 1))
    report: dict[str, Any] = {
        "study": study.name,
        "test_seeds": [t.seed, t.last],
        "validation_seeds": [study.validation.seed, study.validation.last],
        "tasks": {},
    }
    lines = [
        f"# Study {study.name}",
        "",
        f"Test episodes: seeds {t.seed}-{t.last}, {t.episodes} per run and baseline; "
        f"validation (model selection): seeds {study.validation.seed}-{study.validation.last}; "
        f"budget {study.budget.total_timesteps:,} env steps per run.",
        "",
    ]
    shared: dict[str, dict[str, Any]] = {}  # baselines' episodes by env and kwargs
    for label in dict.fromkeys(p.point.label for p in planned):
        for env_id in dict.fromkeys(p.point.env_id for p in planned if p.point.label == label):
            mine = [p for p in planned if p.point.label == label and p.point.env_id == env_id]
            run_dirs = [p.run_dir for p in mine if p.finished and p.run_dir is not None]
            if not run_dirs:
                continue
            learner = learner_label(run_dirs)
            key = _baseline_key(env_id, run_dirs[0])
            baselines = study.baselines if study.baselines is not None else BASELINES[env_id]
            made_of = episodes_key(env_id, run_dirs, baselines, seeds, t.max_episode_steps)
            earlier = before.get(label, {}).get(env_id, {})
            if earlier.get("episodes_key") == made_of and earlier.get("learner") == learner:
                print(f"{label}, {env_id}: {len(run_dirs)} runs, episodes of the last report")
                episodes = episodes_from_json(earlier["episodes"])
            else:
                print(f"{label}, {env_id}: {len(run_dirs)} runs")
                episodes = evaluate_task(
                    env_id,
                    run_dirs,
                    () if key in shared else baselines,
                    seeds,
                    learner,
                    max_episode_steps=t.max_episode_steps,
                )
            episodes.update(
                shared.setdefault(key, {k: v for k, v in episodes.items() if k != learner})
            )
            stats = statistics(episodes, learner)
            curve = plot_curves(env_id, run_dirs, out / f"curves_{label}_{env_id}.png", learner)
            report["tasks"].setdefault(label, {})[env_id] = {
                "runs": [str(d.relative_to(study.out)) for d in run_dirs],
                "learner": learner,
                "episodes_key": made_of,
                "statistics": stats,
                "curves": {d.name: read_curve(d).tolist() for d in run_dirs},
                "episodes": {
                    name: [[r._asdict() for r in run] for run in runs]
                    for name, runs in episodes.items()
                },
            }
            lines += [f"## {label}: {env_id}", "", results_table(env_id, stats, learner), ""]
            lines += [runs_table(run_dirs, stats, learner), ""]
            lines += [f"![learning curves of {label}, {env_id}]({curve.name})", ""]
    rows = trial_rows(study, planned)
    report["trials"] = rows
    lines += ["## Trials", "", _trials_table(rows), ""]
    (out / "study.json").write_text(json.dumps(report, indent=1) + "\n")
    (out / "results.md").write_text("\n".join(lines))
    return report
