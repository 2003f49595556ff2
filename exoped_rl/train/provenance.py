"""Where a result came from: Python, key package versions, git commit (no heavy imports)."""

from __future__ import annotations

import platform
import subprocess
from importlib import metadata
from pathlib import Path

#: Distributions whose versions are recorded with every run and result.
KEY_PACKAGES = (
    "exoped",
    "numpy",
    "torch",
    "stable_baselines3",
    "gymnasium",
    "mujoco",
    "PyYAML",
)


def package_versions() -> dict[str, str]:
    """Versions of Python and ``KEY_PACKAGES``, and the git commit of this code (if any)."""
    versions = {"python": platform.python_version(), "platform": platform.platform()}
    for name in KEY_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    repo = Path(__file__).resolve().parents[2]  # the checkout, when run from one
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True, timeout=10
        )
        dirty = subprocess.run(
            ["git", "status", "--porcelain"], cwd=repo, capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return versions
    if commit.returncode == 0:
        versions["git_commit"] = commit.stdout.strip()
        versions["git_dirty"] = str(bool(dirty.stdout.strip()))
    return versions
