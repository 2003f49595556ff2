"""The paper's planner and walking-pattern figures, and its experiments simulated in Exoped-v2.

``reproduce`` writes Figs. 10-13 (T_x and T_y, fixed and changing boundary conditions; Fig.
13's unstated changes are ours, see ``exoped_rl.paper.experiments.FIG13_CHANGES``), Figs.
14-16 (experiment 1: parameters, x and y of the joints), Figs. 21-23 (experiment 2, values
chosen in ``exoped_env.core.experiments``) and the planned joint angles of both experiments;
the leg lengths come from the pilot model (Winter's anthropometric fractions of the
height). ``simulate`` drives both experiments through ``Exoped-v2`` and writes the paper's
per-joint figures (reference and real angle, control signal, motor current: Figs. 17-20 and
24-27) from the simulation, with a table of how well the exoskeleton followed them.
``exoped-paper`` (``reproduce_paper.py``) is the command line.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from exoped_env.core.body import REFERENCE_HEIGHT, PilotParams, leg_lengths
from exoped_env.core.gait import GaitGenerator
from exoped_env.core.gait_sample import JOINTS
from exoped_rl.evaluate import plots
from exoped_rl.evaluate.tables import markdown
from exoped_rl.paper import experiments as paper


def reproduce(out: Path, height: float = REFERENCE_HEIGHT) -> list[Path]:
    """Write every figure into ``out``; return the paths written."""
    thigh, shank, _ = leg_lengths(PilotParams(height=height))
    written = []
    for changes, fig in ((False, 10), (True, 11)):
        run = paper.tx_run(changes)
        title = f"Fig. {fig}: T_x, {'changing' if changes else 'fixed'} boundary conditions"
        written.append(
            plots.planner_state(
                run.time, run.state, run.jerk, title, out / f"fig{fig}_tx.png", run.events
            )
        )
    for changes, fig in ((False, 12), (True, 13)):
        run = paper.ty_run(changes, method="exact")
        printed = paper.ty_run(changes, method="paper")
        title = f"Fig. {fig}: T_y, {'changing' if changes else 'fixed'} boundary conditions"
        written.append(
            plots.planner_state(
                run.time,
                run.state,
                run.jerk,
                title + " (k exact; dashed: eq. 20 as printed)",
                out / f"fig{fig}_ty.png",
                run.events,
                overlay={"k from eq. (20) as printed": printed.state},
            )
        )
    for experiment, figs in (("experiment1", (14, 15, 16)), ("experiment2", (21, 22, 23))):
        run = paper.gait_run(experiment, GaitGenerator(thigh, shank))
        label = experiment.replace("experiment", "experiment ")
        written.append(
            plots.gait_parameters(
                {label: (run.time, run.params)},
                f"Fig. {figs[0]}: walking parameters, {label}",
                out / f"fig{figs[0]}_{experiment}_parameters.png",
            )
        )
        for axis, fig in (("x", figs[1]), ("y", figs[2])):
            written.append(
                plots.joint_positions(
                    {label: (run.time, run.sample.position)},
                    axis,
                    f"Fig. {fig}: {axis} of the joints, {label}",
                    out / f"fig{fig}_{experiment}_{axis}.png",
                )
            )
        written.append(
            plots.joint_angles(
                {label: (run.time, run.sample.joints)},
                f"Planned joint angles, {label} (lT = {thigh:.3f} m, lS = {shank:.3f} m)",
                out / f"{experiment}_joint_angles.png",
            )
        )
    return written


#: Figure numbers of the paper's joint plots (reference, real angle, control, current).
_TRACKING_FIGS = {"experiment1": (17, 18, 19, 20), "experiment2": (24, 25, 26, 27)}
TRACKING_HEADER = (
    "experiment",
    "fell",
    "pelvis x (m)",
    "planned x (m)",
    "RMS error hip_r/knee_r/hip_l/knee_l (deg)",
    "max abs torque (N m)",
    "limit (N m)",
    "RMS torque / rating",
    "peak winding (deg C)",
)


def simulate(out: Path) -> tuple[list[Path], list[str]]:
    """Both experiments through Exoped-v2: Figs. 17-20 and 24-27, and the lines of a
    markdown table of how well the exoskeleton followed them."""
    written, rows = [], []
    for experiment, figs in _TRACKING_FIGS.items():
        run = paper.simulate_experiment(experiment)
        rms = np.degrees(np.sqrt(np.mean((run.reference - run.measured) ** 2, axis=0)))
        torque = np.abs(run.torque).max(axis=0)
        ratio = np.sqrt(np.mean(run.torque**2, axis=0)) / run.continuous_torque
        rows.append(
            [
                experiment,
                str(run.fell),
                f"{run.pelvis[-1, 0]:.3f}",
                f"{run.planned[-1, 0]:.3f}",
                " / ".join(f"{v:.2f}" for v in rms),
                " / ".join(f"{v:.0f}" for v in torque),
                f"{run.torque_limit[0]:.1f}",
                " / ".join(f"{v:.2f}" for v in ratio),
                f"{run.winding_temperature.max():.1f}",
            ]
        )
        # order of the paper's figures: right hip, right knee, left hip, left knee
        for j, (name, fig) in enumerate(zip(JOINTS, figs, strict=True)):
            written.append(
                plots.joint_tracking(
                    {
                        "sim": (
                            run.time,
                            run.reference[:, j],
                            run.measured[:, j],
                            run.torque[:, j],
                            run.current[:, j],
                        )
                    },
                    f"Fig. {fig}: {name.replace('_', ' ')}, {experiment} in Exoped-v2",
                    out / f"fig{fig}_{experiment}_{name}.png",
                )
            )
    return written, markdown(TRACKING_HEADER, rows).split("\n")
