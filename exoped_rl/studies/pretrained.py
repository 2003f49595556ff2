"""Ship the learning study's pretrained policy of each task into ``policies/pretrained/``.

    exoped-study pretrained --runs docs/study4/runs [--study REPORT]

Per env id, the run whose best validation return (``best.json``) is the highest (the rule of
``docs/learning_protocol.md``); its selected model, normalisation statistics and config go to
``policies/pretrained/<env id>/`` with ``provenance.json`` (the runs' folder, run, step, validation
return, the code's commit and package versions, and the run's test numbers when the study's
``study.json`` is given). ``evaluate.py pretrained:<env id> ...`` then loads it.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Sequence
from pathlib import Path

from exoped_rl.studies.heldout import find_runs

OUT = Path("policies") / "pretrained"  # in the checkout, relative to its root


def package_pretrained(
    runs: Path,
    studies: Sequence[Path] = (),
    env_ids: Sequence[str] | None = None,
    out: Path = OUT,
    root: Path | None = None,
) -> list[Path]:
    """Copy the selected run of each task of ``runs`` into ``out/<env id>/`` (see the module
    docstring); ``studies`` are report folders whose ``study.json`` give the test numbers,
    ``root`` the checkout the provenance's paths are relative to (default: the working
    folder). Returns the folders written."""
    root = Path.cwd() if root is None else root
    written: list[Path] = []
    tasks, test_seeds = {}, None
    for folder in studies:
        study = json.loads((folder / "study.json").read_text())
        tasks.update(study["tasks"])
        test_seeds = study["test_seeds"]
    for env_id, run_dirs in find_runs(runs).items():
        if env_ids and env_id not in env_ids:
            continue
        scored = [(json.loads((d / "best.json").read_text()), d) for d in run_dirs]
        best, run_dir = max(scored, key=lambda item: item[0]["mean_reward"])
        provenance = {
            "env_id": env_id,
            "runs": run_dir.resolve().parent.relative_to(root.resolve()).as_posix(),
            "run": run_dir.name,
            "selection": "the run of highest best validation return of the study's five",
            "validation_return": best["mean_reward"],
            "step": best["step"],
            "versions": json.loads((run_dir / "versions.json").read_text()),
            "all_runs": {d.name: s["mean_reward"] for s, d in scored},
        }
        if env_id in tasks:
            task = tasks[env_id]
            index = [Path(r).name for r in task["runs"]].index(run_dir.name)
            learner = task.get("learner", "PPO")  # the label study.json gives the runs
            returns = [e["metrics"]["return"] for e in task["episodes"][learner][index]]
            provenance["test_mean_return"] = sum(returns) / len(returns)
            provenance["test_seeds"] = test_seeds
        folder = Path(out) / env_id
        folder.mkdir(parents=True, exist_ok=True)
        for stale in folder.glob("*"):
            stale.unlink()
        shutil.copy(run_dir / "best_model.zip", folder / "model.zip")
        stats = run_dir / "best_model_vecnormalize.pkl"  # the searches keep theirs in the model
        if stats.is_file():
            shutil.copy(stats, folder / "model_vecnormalize.pkl")
        shutil.copy(run_dir / "config.yaml", folder / "config.yaml")
        (folder / "provenance.json").write_text(json.dumps(provenance, indent=1) + "\n")
        print(f"{env_id}: {run_dir.name} (validation {best['mean_reward']:.1f}) -> {folder}")
        written.append(folder)
    return written
