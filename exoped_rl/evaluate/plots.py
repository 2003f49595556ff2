"""Figures in the style of the paper's, written as PNG files with matplotlib (Agg backend).

Every function takes time series (several runs may be overlaid: pass a mapping label -> data)
and a path, and returns the path written.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from exoped_env.core.gait_sample import COORDINATES, JOINTS

_DPI = 120
_LINESTYLES = ("-", "--", "-.", ":")


def _save(fig: plt.Figure, path: Path | str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return path


def planner_state(
    time: np.ndarray,
    state: np.ndarray,
    jerk: np.ndarray,
    title: str,
    path: Path | str,
    events: Sequence[tuple[float, str]] = (),
    overlay: Mapping[str, np.ndarray] | None = None,
) -> Path:
    """Position, velocity, acceleration and jerk of one planned trajectory (Figs. 10-13).

    ``overlay`` maps a label to another ``(n, 3)`` state drawn dashed (e.g. eq. 20 as printed).
    """
    fig, axes = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    names = ("position", "velocity", "acceleration")
    for i, (ax, name) in enumerate(zip(axes[:3], names, strict=True)):
        ax.plot(time, state[:, i], label="closed loop")
        for (label, other), style in zip((overlay or {}).items(), _LINESTYLES[1:], strict=False):
            ax.plot(time, other[:, i], style, label=label)
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[3].plot(time, jerk, color="tab:red")
    axes[3].set_ylabel("jerk u")
    axes[3].grid(True, alpha=0.3)
    axes[3].set_xlabel("t (s)")
    for t, label in events:
        for ax in axes:
            ax.axvline(t, color="grey", lw=0.8, ls=":")
        axes[0].annotate(label, (t, axes[0].get_ylim()[1]), fontsize=7, va="top", rotation=90)
    if overlay:
        axes[0].legend(fontsize=8)
    axes[0].set_title(title)
    return _save(fig, path)


def gait_parameters(
    runs: Mapping[str, tuple[np.ndarray, np.ndarray]], title: str, path: Path | str
) -> Path:
    """Step length, clearance and step time over time (Figs. 14 and 21).

    ``runs`` maps a label to ``(time, params)`` with ``params`` of shape ``(n, 3)``.
    """
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    labels = ("step length Ls (m)", "clearance Hs (m)", "step time ts (s)")
    for (name, (time, params)), style in zip(runs.items(), _LINESTYLES * 8, strict=False):
        for i, ax in enumerate(axes):
            ax.step(time, params[:, i], style, where="post", label=name)
    for ax, label in zip(axes, labels, strict=True):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    if len(runs) > 1:
        axes[0].legend(fontsize=8)
    axes[0].set_title(title)
    return _save(fig, path)


def joint_positions(
    runs: Mapping[str, tuple[np.ndarray, np.ndarray]],
    axis: str,
    title: str,
    path: Path | str,
) -> Path:
    """x or y of the hip and both ankles over time (Figs. 15/16 and 22/23).

    ``runs`` maps a label to ``(time, position)`` with ``position`` ``(n, 6)`` in the order
    of ``gait.COORDINATES``.
    """
    if axis not in ("x", "y"):
        raise ValueError(f"axis must be 'x' or 'y', got {axis!r}")
    columns = [i for i, name in enumerate(COORDINATES) if name.endswith(f"_{axis}")]
    fig, ax = plt.subplots(figsize=(7, 4))
    colors = ("black", "tab:red", "tab:blue")
    for (name, (time, position)), style in zip(runs.items(), _LINESTYLES * 8, strict=False):
        for col, color in zip(columns, colors, strict=True):
            label = COORDINATES[col] if len(runs) == 1 else f"{COORDINATES[col]} ({name})"
            ax.plot(time, position[:, col], style, color=color, label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"{axis} (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    return _save(fig, path)


def joint_angles(
    runs: Mapping[str, tuple[np.ndarray, np.ndarray]], title: str, path: Path | str
) -> Path:
    """The four joint angles over time (degrees); ``runs`` maps label -> ``(time, (n, 4))``."""
    fig, axes = plt.subplots(2, 2, figsize=(9, 5), sharex=True)
    for (name, (time, joints)), style in zip(runs.items(), _LINESTYLES * 8, strict=False):
        for j, ax in enumerate(axes.flat):
            ax.plot(time, np.degrees(joints[:, j]), style, label=name)
    for j, ax in enumerate(axes.flat):
        ax.set_title(JOINTS[j].replace("_", " "), fontsize=9)
        ax.set_ylabel("angle (deg)")
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    if len(runs) > 1:
        axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def joint_tracking(
    runs: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
    title: str,
    path: Path | str,
) -> Path:
    """One joint: reference and measured angle, control signal and motor current (Figs. 17-20).

    ``runs`` maps a label to ``(time, reference, measured, torque, current)``, each ``(n,)``:
    angles in rad (drawn in degrees), the PID's torque in N m, the motor current in A. The
    reference is dashed, the measurement solid, one colour per run.
    """
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for (name, (time, reference, measured, torque, current)), color in zip(
        runs.items(), colors * 8, strict=False
    ):
        suffix = "" if len(runs) == 1 else f" ({name})"
        axes[0].plot(time, np.degrees(reference), "--", color=color, label=f"reference{suffix}")
        axes[0].plot(time, np.degrees(measured), "-", color=color, lw=1, label=f"real{suffix}")
        axes[1].plot(time, torque, color=color, lw=1, label=name)
        axes[2].plot(time, current, color=color, lw=1, label=name)
    for ax, label in zip(
        axes, ("angle (deg)", "control signal (N m)", "motor current (A)"), strict=True
    ):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(title, fontsize=10)
    return _save(fig, path)


def pelvis_progress(
    runs: Mapping[str, tuple[np.ndarray, np.ndarray]], title: str, path: Path | str
) -> Path:
    """Measured forward position of the pelvis over time; ``runs``: label -> (time, x)."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for (name, (time, x)), style in zip(runs.items(), _LINESTYLES * 8, strict=False):
        ax.plot(time, x, style, label=name)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("pelvis x (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    return _save(fig, path)


def learning_curve(
    timesteps: np.ndarray, returns: np.ndarray, title: str, path: Path | str
) -> Path:
    """Mean and min-max band of evaluation returns ``(n_evals, n_episodes)`` over env steps."""
    returns = np.asarray(returns, dtype=np.float64).reshape(len(timesteps), -1)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(timesteps, returns.mean(axis=1), marker="o", ms=3, label="mean")
    ax.fill_between(timesteps, returns.min(axis=1), returns.max(axis=1), alpha=0.25, label="range")
    ax.set_xlabel("env steps")
    ax.set_ylabel("evaluation return")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    return _save(fig, path)
