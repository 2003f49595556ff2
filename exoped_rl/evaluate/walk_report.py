"""The walk tests' tables, CSV, plots and report, and ``evaluate_protocol``, their writer.

``evaluate_protocol`` runs a protocol of ``exoped_rl.evaluate.walk_tests`` for several
policies and writes a CSV, a markdown report with the clinical reference figures
(``CLINICAL_REFERENCES``) beside the simulated ones, and plots; ``evaluate.py --protocol
10mwt|6mwt`` is its command line.
"""

from __future__ import annotations

import csv
import io
import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from exoped_rl.evaluate.tables import aligned, markdown
from exoped_rl.evaluate.walk_tests import (
    DEFAULT_BMIS,
    DEFAULT_HEIGHTS,
    PROTOCOLS,
    figure,
    references,
    run_protocol,
)
from exoped_rl.evaluate.walking import Patient, patient_grid

#: protocol -> (field, column title, format) of its table
_COLUMNS: dict[str, tuple[tuple[str, str, str], ...]] = {
    "10mwt": (
        ("speed", "speed m/s", "{:.3f}"),
        ("start_time", "t(start) s", "{:.1f}"),
        ("end_time", "t(end) s", "{:.1f}"),
        ("peak_winding", "winding max C", "{:.0f}"),
    ),
    "6mwt": (
        ("distance", "distance m", "{:.1f}"),
        ("split_distances", "per minute m", "{:.1f}"),
        ("peak_winding", "winding max C", "{:.0f}"),
        ("time_hot", "> 100 C s", "{:.0f}"),
        ("lowest_torque_limit", "lowest limit N m", "{:.0f}"),
    ),
}


def _text(value: Any, fmt: str) -> str:
    if isinstance(value, tuple):
        return ", ".join(fmt.format(v) for v in value)
    return "-" if isinstance(value, float) and math.isnan(value) else fmt.format(value)


def table_rows(protocol: str, results: Sequence[NamedTuple]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of a protocol's table, a row per policy and patient."""
    columns = _COLUMNS[protocol]
    header = ["policy", "height m", "BMI", "command m/s", *(t for _, t, _ in columns), "fell"]
    rows = []
    for r in results:
        fell = f"at {r.fall_time:.1f} s" if r.fell else "no"
        row = [r.policy, f"{r.height:.2f}", f"{r.bmi:g}", _text(r.speed_command, "{:.2f}")]
        row += [_text(getattr(r, f), fmt) for f, _, fmt in columns]
        if protocol == "10mwt" and not r.completed and not r.fell:
            fell = "no (not completed)"
        rows.append([*row, fell])
    return header, rows


def results_csv(protocol: str, results: Sequence[NamedTuple]) -> str:
    """One row per policy and patient; every field (splits as ``split_<k>_m`` columns)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    fields = list(type(results[0])._fields) if results else []
    n_splits = (
        max((len(r.split_distances) for r in results), default=0) if protocol == "6mwt" else 0
    )
    scalar = [f for f in fields if f != "split_distances"]
    writer.writerow(["protocol", *scalar, "mass"] + [f"split_{k + 1}_m" for k in range(n_splits)])
    for r in results:
        values = [repr(v) if isinstance(v, float) else v for v in (getattr(r, f) for f in scalar)]
        splits = [repr(d) for d in getattr(r, "split_distances", ())]
        writer.writerow([protocol, *values, repr(Patient(r.height, r.bmi).mass), *splits])
    return out.getvalue()


def _measure(protocol: str, r: NamedTuple) -> float:
    """What a reference compares with: 10MWT speed (m/s), 6MWT distance (m)."""
    return r.speed if protocol == "10mwt" else r.distance


def comparison_rows(
    protocol: str, results: Sequence[NamedTuple]
) -> tuple[list[str], list[list[str]]]:
    """Per policy: the simulated range over its patients beside each reference figure, and
    how many patients reach it."""
    unit = "m/s" if protocol == "10mwt" else "m"
    header = ["policy", f"simulated {unit} (min-max over patients)"]
    header += [f"{r.population}: {figure(r)}" for r in references(protocol)]
    rows = []
    for policy in dict.fromkeys(r.policy for r in results):
        values = np.array([_measure(protocol, r) for r in results if r.policy == policy])
        done = values[~np.isnan(values)]
        span = "-" if done.size == 0 else f"{done.min():.3g}-{done.max():.3g}"
        row = [policy, span]
        for ref in references(protocol):
            reach = int(np.count_nonzero(done >= ref.low))
            row.append(f"{reach}/{values.size} reach {ref.low:g}")
        rows.append(row)
    return header, rows


def write_plots(protocol: str, results: Sequence[NamedTuple], folder: Path) -> list[Path]:
    """10MWT: speed per height per policy; 6MWT: distance per minute per height per policy
    and the distance per height; the references as a band and a line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    policies = list(dict.fromkeys(r.policy for r in results))
    bmis = list(dict.fromkeys(r.bmi for r in results))
    styles = ("-", "--", "-.", ":")
    written = []

    def by_height(ax: Any, unit: str, title: str, name: str) -> None:
        for k, policy in enumerate(policies):
            for j, bmi in enumerate(bmis):
                rs = [r for r in results if r.policy == policy and r.bmi == bmi]
                ax.plot(
                    [r.height for r in rs],
                    [_measure(protocol, r) for r in rs],
                    styles[j % 4],
                    marker="o",
                    color=f"C{k % 10}",
                    label=policy if len(bmis) == 1 else f"{policy}, BMI {bmi:g}",
                )
        for ref in references(protocol):
            if math.isinf(ref.high):
                ax.axhline(ref.low, color="k", ls="--", lw=1, label=f"{ref.population}")
            else:
                ax.axhspan(ref.low, ref.high, color="grey", alpha=0.25, label=ref.population)
        ax.set_xlabel("patient height (m)")
        ax.set_ylabel(unit)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        ax.set_title(title)
        fig = ax.figure
        fig.tight_layout()
        fig.savefig(folder / name, dpi=120)
        plt.close(fig)
        written.append(folder / name)

    if protocol == "10mwt":
        _, ax = plt.subplots(figsize=(7, 4))
        by_height(ax, "speed over the timed 10 m (m/s)", "10-metre walk test", "10mwt_speed.png")
        return written
    fig, axes = plt.subplots(
        1, len(policies), figsize=(4.5 * len(policies), 3.8), sharey=True, squeeze=False
    )
    for ax, policy in zip(axes[0], policies, strict=True):
        for r in (r for r in results if r.policy == policy):
            minutes = np.arange(1, len(r.split_distances) + 1)
            ls = styles[bmis.index(r.bmi) % 4]
            ax.plot(minutes, r.split_distances, ls, marker="o", ms=3, label=f"{r.height:.2f} m")
        ax.set_xlabel("minute")
        ax.set_title(policy, fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, title="height" if len(bmis) == 1 else "height (BMI: style)")
    axes[0][0].set_ylabel("distance in the minute (m)")
    fig.suptitle("Six-minute walk test: distance per minute")
    fig.tight_layout()
    fig.savefig(folder / "6mwt_per_minute.png", dpi=120)
    plt.close(fig)
    written.append(folder / "6mwt_per_minute.png")
    _, ax = plt.subplots(figsize=(7, 4))
    by_height(ax, "distance in six minutes (m)", "Six-minute walk test", "6mwt_distance.png")
    return written


# ---------------------------------------------------------------------------- evaluate
class ProtocolEvaluation(NamedTuple):
    """What ``evaluate_protocol`` produced: results per patient, the table, the files and the
    wall-clock of each policy's test (s, all its patients side by side)."""

    results: list[NamedTuple]
    table: str
    files: list[Path]
    wall_clock: dict[str, float]


def evaluate_protocol(
    protocol: str,
    specs: Sequence[str],
    env_id: str,
    out: Path | str,
    *,
    heights: Sequence[float] = DEFAULT_HEIGHTS,
    bmis: Sequence[float] = DEFAULT_BMIS,
    env_kwargs: Mapping[str, Any] | None = None,
    which: str = "best",
    plots: bool = True,
    **protocol_kwargs: Any,
) -> ProtocolEvaluation:
    """Run ``protocol`` for every policy of ``specs`` on the same patients; write into ``out``
    ``<protocol>.csv``, ``<protocol>.md`` (table, references, command, wall-clock) and
    ``plots/<protocol>_*.png``. Env kwargs as ``exoped_rl.evaluate.evaluation.evaluate``
    takes them."""
    from exoped_rl.evaluate.evaluation import load_policies  # torch, SB3

    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {protocol!r}")
    loaded, kwargs, source = load_policies(specs, env_id, env_kwargs, which)
    seen: dict[str, int] = {}
    for p in loaded:  # the same policy twice gets two labels
        seen[p.label] = seen.get(p.label, 0) + 1
        p.label += f" #{seen[p.label]}" if seen[p.label] > 1 else ""
    results: list[NamedTuple] = []
    wall: dict[str, float] = {}
    for p in loaded:
        t0 = time.perf_counter()
        results += run_protocol(
            protocol,
            env_id,
            p,
            heights=heights,
            bmis=bmis,
            env_kwargs=kwargs,
            **protocol_kwargs,
        )
        wall[p.label] = time.perf_counter() - t0
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    header, rows = table_rows(protocol, results)
    table = aligned(header, rows)
    files = [out / f"{protocol}.csv", out / f"{protocol}.txt"]
    files[0].write_text(results_csv(protocol, results))
    files[1].write_text(table + "\n")
    figures = write_plots(protocol, results, out / "plots") if plots else []
    n = len(patient_grid(heights, bmis))
    report = _report(protocol, env_id, results, source, wall, n, protocol_kwargs, figures, out)
    files += figures + [report]
    return ProtocolEvaluation(results, table, files, wall)


_TITLES = {"10mwt": "10-metre walk test", "6mwt": "Six-minute walk test"}


def _report(
    protocol: str,
    env_id: str,
    results: Sequence[NamedTuple],
    source: str,
    wall: Mapping[str, float],
    n_patients: int,
    settings: Mapping[str, Any],
    figures: Sequence[Path],
    out: Path,
) -> Path:
    """``<protocol>.md``: the table, the simulated figures beside the clinical ones, the
    wall-clock, the figures."""
    header, rows = table_rows(protocol, results)
    compare = comparison_rows(protocol, results)
    given = ", ".join(f"{k}={v!r}" for k, v in settings.items() if v is not None) or "defaults"
    lines = [
        f"# {_TITLES[protocol]} on {env_id}",
        "",
        f"Settings: {given}; env kwargs from {source}, each patient fixed, no start noise, a "
        "constant speed command where the id has one (see `exoped_rl/evaluate/walk_tests.py`).",
        "",
        markdown(header, rows),
        "",
        "## Beside the clinical figures",
        "",
        markdown(*compare),
        "",
    ]
    lines += [f"- {r.population}, {figure(r)}: {r.source}." for r in references(protocol)]
    lines += ["", "## Wall-clock", ""]
    lines += [f"- {k}: {v:.1f} s for {n_patients} patients side by side" for k, v in wall.items()]
    lines.append("")
    for fig in figures:
        lines += [f"![{fig.stem}]({fig.relative_to(out).as_posix()})", ""]
    path = out / f"{protocol}.md"
    path.write_text("\n".join(lines))
    return path
