"""Clinical walk tests as evaluation protocols: the 10-metre walk test and the six-minute walk test.

Clinics measure a powered exoskeleton's users with timed walks; ``ten_metre_walk`` and
``six_minute_walk`` put any policy (anything with SB3's ``predict``, a ``LoadedPolicy`` or a
policy string of ``exoped_rl.loading.resolve_policy``) through the same tests on any Exoped
env id, for a grid of patients (heights x body mass indices).

- 10-metre walk test (10MWT): from standing, walk 14 m; the speed is timed over the middle
  10 m, from the pelvis first passing 2 m to it first passing 12 m (distances from the pelvis
  at the start; each passing time interpolated linearly within its 20 ms tick between the
  pelvis x before and after it). The walk of a patient ends at the 12 m mark: the policy
  does not see the course, so the last 2 m (where a person slows down) change nothing. A
  patient who falls, or has not passed 12 m within ``time_cap`` (360 s), has no speed (NaN)
  and is flagged.
- Six-minute walk test (6MWT): the distance walked in 6 minutes (18,000 ticks of 20 ms), with
  the drives' voltage, current and thermal limits and the current derating in force
  (``drive_limits="full"``); reported with the distance of each minute, the peak winding
  temperature, the time with any winding above 100 deg C and falls. A patient who falls
  stops there: the distance is the pelvis x at the fall minus at the start, and the minutes
  after it walk 0 m.

Every patient of the grid walks in one env of ONE vector env (``gym.make_vec``, one batched
tick for all), env ``i`` reset with ``seed + i``; its pilot is fixed
(``ExopedBatch.set_patient``: env ``i`` equals a single env made with that ``pilot_height``
and ``pilot_mass = bmi x height^2``, bit for bit), the start has no noise
(``reset_noise_scale=0``, unless ``env_kwargs`` set it) and, for an id with a speed command,
the command is constant for the whole test (``speed_command_range=(v, v)``, no stops): by
default the top of the id's default range, the fastest the user may ask for. The episode loop
is ``exoped_env.envs.rollout.rollout``; the values come from the tick's ``info``: ``x_position``
(pelvis x, m), ``winding_temperature`` (deg C), ``torque_limit`` (N m), ``fallen`` and
``physics_error`` (a physics error counts as a fall, as in ``exoped_rl.episodes``).

``evaluate_protocol`` runs a protocol for several policies and writes a CSV, a markdown report
with the clinical reference figures (``CLINICAL_REFERENCES``) beside the simulated ones, and
plots; ``evaluate.py --protocol 10mwt|6mwt`` is its command line.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from exoped_env.core.checks import check_positive
from exoped_env.envs.rollout import Step, rollout
from exoped_env.sim.tick import CONTROL_DT
from exoped_rl.config.env_kwargs import resolved_env_kwargs
from exoped_rl.episodes import acting
from exoped_rl.loading import LoadedPolicy, resolve_policy

PROTOCOLS = ("10mwt", "6mwt")
DEFAULT_HEIGHTS = (1.55, 1.65, 1.75, 1.85, 1.95)  # m: the envs' pilot range in 10 cm steps
DEFAULT_BMIS = (24.0,)  # kg/m^2: the gait library's patient
TEN_METRE_MARKS = (2.0, 12.0)  # m from the start: the timed 10 m of a 14 m walk
TEN_METRE_TIME_CAP = 360.0  # s: not past 12 m by then, the test is not completed
SIX_MINUTES = 360.0  # s
MINUTE = 60.0  # s: the 6MWT's distance is also reported per minute
HOT_WINDING = 100.0  # deg C: the 6MWT counts the time with any winding above this


# ---------------------------------------------------------------------------- references
class ClinicalReference(NamedTuple):
    """A published figure to compare a protocol's result with (``high`` inf: at least ``low``)."""

    protocol: str  # "10mwt" (speed, m/s) or "6mwt" (distance, m)
    population: str
    low: float
    high: float
    unit: str
    source: str


HONG_2020 = (
    "Hong et al. 2020, Mobility skills with exoskeletal-assisted walking in persons with SCI: "
    "results from a three center randomized clinical trial, Front. Robot. AI 7:93, "
    "doi:10.3389/frobt.2020.00093, PMC7805715"
)
_TRIALS = "published trials of powered exoskeletons (range quoted alongside Hong et al. 2020)"

#: What users compare with: powered-exoskeleton users in trials, and the personal-use
#: benchmark used for ReWalk.
CLINICAL_REFERENCES = (
    ClinicalReference("10mwt", "powered exoskeleton users", 0.26, 0.31, "m/s", _TRIALS),
    ClinicalReference("10mwt", "personal-use benchmark (ReWalk)", 0.40, math.inf, "m/s", HONG_2020),
    ClinicalReference("6mwt", "powered exoskeleton users", 98.0, 109.0, "m", _TRIALS),
    ClinicalReference("6mwt", "personal-use benchmark (ReWalk)", 110.0, math.inf, "m", HONG_2020),
)


def references(protocol: str) -> list[ClinicalReference]:
    """The clinical reference figures of ``protocol``."""
    return [r for r in CLINICAL_REFERENCES if r.protocol == protocol]


def _figure(r: ClinicalReference) -> str:
    return f">= {r.low:g} {r.unit}" if math.isinf(r.high) else f"{r.low:g}-{r.high:g} {r.unit}"


# ---------------------------------------------------------------------------- results
class Patient(NamedTuple):
    """A patient of the grid: height (m) and body mass index (kg/m^2)."""

    height: float
    bmi: float

    @property
    def mass(self) -> float:
        """kg."""
        return self.bmi * self.height * self.height


class TenMetreResult(NamedTuple):
    """One patient's 10-metre walk test (times from the start of the walk)."""

    policy: str
    height: float  # m
    bmi: float  # kg/m^2
    speed_command: float  # m/s, NaN: the id has no command
    speed: float  # m/s over the timed section; NaN if not completed
    start_time: float  # s when the pelvis passed the first mark (NaN: never)
    end_time: float  # s when it passed the second (NaN: never)
    completed: bool
    fell: bool  # fell (or the physics failed) before the second mark
    fall_time: float  # s, NaN: no fall
    peak_winding: float  # deg C, until the end of the walk


class SixMinuteResult(NamedTuple):
    """One patient's six-minute walk test."""

    policy: str
    height: float  # m
    bmi: float  # kg/m^2
    speed_command: float  # m/s, NaN: the id has no command
    distance: float  # m, pelvis x at the end (or the fall) minus at the start
    split_distances: tuple[float, ...]  # m walked in each minute (each split)
    peak_winding: float  # deg C
    time_hot: float  # s with any winding above ``HOT_WINDING``
    lowest_torque_limit: float  # N m, the lowest derated current limit of any joint
    fell: bool
    fall_time: float  # s, NaN: no fall


class WalkLog(NamedTuple):
    """Per tick of N envs (rows: ticks; NaN or False once an env's episode ended)."""

    dt: float  # s per tick
    x0: np.ndarray  # (N,) m, pelvis x at the reset
    x: np.ndarray  # (T, N) m, pelvis x after each tick
    winding: np.ndarray  # (T, N) deg C, the hottest winding after each tick
    torque_limit: np.ndarray  # (T, N) N m, the lowest derated limit after each tick
    fallen: np.ndarray  # (T, N) bool, fell (or the physics failed) in this tick


# ---------------------------------------------------------------------------- the walk
def patient_grid(heights: Sequence[float], bmis: Sequence[float]) -> list[Patient]:
    """Every height with every body mass index, heights outer: env ``i`` walks patient ``i``."""
    return [Patient(float(h), float(b)) for h, b in itertools.product(heights, bmis)]


def env_defaults(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Every keyword argument of ``env_id`` as the env will use it: the constructor's defaults,
    updated by the id's registered kwargs, then by ``env_kwargs``."""
    out = resolved_env_kwargs(env_id, {})
    out.update(gym.spec(env_id).kwargs)
    out.update(env_kwargs or {})
    return out


def _check_patients(patients: Sequence[Patient], settings: Mapping[str, Any], env_id: str) -> None:
    if not patients:
        raise ValueError("heights and bmis must each name at least one value, got none")
    for name, value, key, unit in (
        ("heights", [p.height for p in patients], "pilot_height_range", "m"),
        ("bmis", [p.bmi for p in patients], "pilot_bmi_range", "kg/m^2"),
    ):
        low, high = settings.get(key) or (-math.inf, math.inf)
        bad = [v for v in value if not (math.isfinite(v) and low <= v <= high)]
        if bad:
            raise ValueError(
                f"{name} must be in [{low:g}, {high:g}] {unit} (the {key} of {env_id}), "
                f"got {bad[0]!r}"
            )


def protocol_env_kwargs(
    env_id: str,
    patient: Patient,
    speed_command: float | None,
    env_kwargs: Mapping[str, Any] | None = None,
) -> tuple[dict[str, Any], float]:
    """The env kwargs of a walk test of ``patient`` and the speed command in force (m/s, NaN:
    the id has no command): ``env_kwargs`` with the pilot fixed, no start noise and a
    constant command (default: the top of the id's range)."""
    settings = env_defaults(env_id, env_kwargs)
    kwargs = dict(env_kwargs or {})
    kwargs.update(pilot_height=patient.height, pilot_mass=patient.mass, reset_noise_scale=0.0)
    command_range = settings.get("speed_command_range")
    if command_range is None:
        if speed_command is not None:
            raise ValueError(
                f"speed_command must be None: {env_id} has no speed command, got {speed_command!r}"
            )
        return kwargs, math.nan
    v = float(command_range[1] if speed_command is None else speed_command)
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"speed_command must be a finite speed >= 0 m/s, got {speed_command!r}")
    kwargs.update(speed_command_range=(v, v), stop_probability=0.0)
    return kwargs, v


def _label(policy: Any) -> str:
    if isinstance(policy, LoadedPolicy):
        return policy.label
    if isinstance(policy, str):
        return policy
    return str(getattr(policy, "label", type(policy).__name__))


def _driver(policy: Any, venv: Any, env_id: str, kwargs: Mapping[str, Any]) -> Any:
    """What drives ``venv``: baselines (and residual runs) are built on it, as they read the
    env they drive; a policy string is resolved first."""
    from exoped_rl.evaluation import policy_on  # torch, SB3

    if isinstance(policy, str):
        probe = gym.make(env_id, **kwargs)
        try:
            policy = resolve_policy(policy, probe, env_id)
        finally:
            probe.close()
    if isinstance(policy, LoadedPolicy):
        return policy_on(policy, policy.policy, venv)
    if not callable(getattr(policy, "predict", None)):
        raise ValueError(f"policy must have a predict method, got {type(policy).__name__}")
    return policy


class _Finished(Exception):  # noqa: N818  (not an error: every patient is done)
    """Raised by the observer to end the walk early."""


def walk(
    env_id: str,
    policy: Any,
    patients: Sequence[Patient],
    ticks: int,
    *,
    speed_command: float | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    seed: int = 0,
    deterministic: bool = True,
    done: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[WalkLog, float]:
    """All ``patients`` side by side in one vector env for at most ``ticks`` ticks (each
    episode ends there, at a fall or a physics error); the log and the speed command (m/s).

    ``done(walked)``, if given, gets after each tick the distance of every pelvis from its
    start ``(N,)`` (m; NaN once an episode ended) and says which envs have finished their
    test, ``(N,)`` bool; the walk stops when all have (or have ended their episode).
    """
    if not patients:
        raise ValueError("patients must name at least one patient, got none")
    kwargs, command = protocol_env_kwargs(env_id, patients[0], speed_command, env_kwargs)
    n = len(patients)
    venv = gym.make_vec(
        env_id,
        num_envs=n,
        vectorization_mode="vector_entry_point",
        max_episode_steps=int(ticks),
        **kwargs,
    )
    try:
        core = venv.unwrapped.core
        for i, p in enumerate(patients):
            core.set_patient(i, p.height, p.mass)
        act = acting(_driver(policy, venv, env_id, kwargs), deterministic)
        x0 = np.zeros(n)
        rows: dict[str, list[np.ndarray]] = {k: [] for k in WalkLog._fields[2:]}
        ended = np.zeros(n, dtype=bool)

        def on_reset(info: Mapping[str, np.ndarray]) -> None:
            x0[:] = info["x_position"]

        def on_step(step: Step) -> None:
            info, live = step.info, step.live
            error = np.asarray(info.get("physics_error", np.full(n, ""))) != ""
            rows["x"].append(np.where(live, info["x_position"], np.nan))
            rows["winding"].append(np.where(live, info["winding_temperature"].max(axis=1), np.nan))
            rows["torque_limit"].append(np.where(live, info["torque_limit"].min(axis=1), np.nan))
            rows["fallen"].append(live & (np.asarray(info["fallen"], dtype=bool) | error))
            ended[step.done] = True
            if done is not None and np.all(ended | done(rows["x"][-1] - x0)):
                raise _Finished

        try:
            rollout(venv, act, [seed + i for i in range(n)], on_step, on_reset=on_reset)
        except _Finished:
            pass
        return _log(core.dt, x0, rows), command
    finally:
        venv.close()


def _log(dt: float, x0: np.ndarray, rows: Mapping[str, list[np.ndarray]]) -> WalkLog:
    n = x0.shape[0]
    arrays = {
        k: np.array(v).reshape(len(v), n)
        if v
        else np.zeros((0, n), bool if k == "fallen" else float)
        for k, v in rows.items()
    }
    return WalkLog(dt, x0.copy(), **arrays)


def passing_time(x0: float, x: np.ndarray, dt: float, mark: float) -> float:
    """s from the start when the pelvis (x0 at the start, ``x`` after each tick of ``dt``)
    first gets ``mark`` metres from its start, linear within the tick; NaN if it never does."""
    walked = np.asarray(x, dtype=np.float64) - x0
    past = np.flatnonzero(walked >= mark)  # NaN (episode over) compares False
    if past.size == 0:
        return math.nan
    k = int(past[0])
    before = walked[k - 1] if k > 0 else 0.0
    return float(dt * (k + (mark - before) / (walked[k] - before)))


def _fall(fallen: np.ndarray, dt: float) -> tuple[bool, float, int]:
    """Whether an env fell, when (s, end of the tick) and in which tick (its log length)."""
    ticks = np.flatnonzero(fallen)
    if ticks.size == 0:
        return False, math.nan, fallen.shape[0]
    return True, dt * (int(ticks[0]) + 1), int(ticks[0]) + 1


# ---------------------------------------------------------------------------- the protocols
def ten_metre_walk(
    env_id: str,
    policy: Any,
    heights: Sequence[float] = DEFAULT_HEIGHTS,
    bmis: Sequence[float] = DEFAULT_BMIS,
    *,
    speed_command: float | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    marks: tuple[float, float] = TEN_METRE_MARKS,
    time_cap: float = TEN_METRE_TIME_CAP,
    seed: int = 0,
    deterministic: bool = True,
    label: str | None = None,
) -> list[TenMetreResult]:
    """The 10-metre walk test of every patient (heights x bmis), in ``patient_grid`` order.

    ``marks`` (m from the start): the timed section, default 2 m to 12 m; ``time_cap`` (s): a
    patient not past the second mark by then has not completed the test.
    """
    start, end = (float(m) for m in marks)
    if not (math.isfinite(end) and 0.0 < start < end):
        raise ValueError(f"marks must be 0 < start < end m, got {tuple(marks)!r}")
    ticks, _, patients, _ = _prepare(env_id, heights, bmis, env_kwargs, "time_cap", time_cap)
    passed = np.zeros(len(patients), dtype=bool)

    def finished(walked: np.ndarray) -> np.ndarray:
        passed[walked >= end] = True  # NaN (episode over) compares False
        return passed

    log, command = walk(
        env_id,
        policy,
        patients,
        ticks,
        speed_command=speed_command,
        env_kwargs=env_kwargs,
        seed=seed,
        deterministic=deterministic,
        done=finished,
    )
    name, dt = label or _label(policy), log.dt
    out = []
    for i, p in enumerate(patients):
        t1 = passing_time(log.x0[i], log.x[:, i], dt, start)
        t2 = passing_time(log.x0[i], log.x[:, i], dt, end)
        # the walk of this patient ends with the tick that passed the second mark
        past = np.flatnonzero(log.x[:, i] - log.x0[i] >= end)
        last = int(past[0]) + 1 if past.size else log.x.shape[0]
        fell, fall_time, fall_ticks = _fall(log.fallen[:last, i], dt)
        completed = not math.isnan(t2)
        speed = (end - start) / (t2 - t1) if completed else math.nan
        peak = float(np.nanmax(log.winding[: min(last, fall_ticks), i], initial=-np.inf))
        out.append(
            TenMetreResult(
                name, p.height, p.bmi, command, speed, t1, t2, completed, fell, fall_time, peak
            )
        )
    return out


def six_minute_walk(
    env_id: str,
    policy: Any,
    heights: Sequence[float] = DEFAULT_HEIGHTS,
    bmis: Sequence[float] = DEFAULT_BMIS,
    *,
    speed_command: float | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    duration: float = SIX_MINUTES,
    split: float = MINUTE,
    hot_winding: float = HOT_WINDING,
    seed: int = 0,
    deterministic: bool = True,
    label: str | None = None,
) -> list[SixMinuteResult]:
    """The six-minute walk test of every patient (heights x bmis), in ``patient_grid`` order.

    ``duration`` (s, default 360) is rounded to whole ticks; ``split`` (s): the distance is
    also reported per split (default per minute; the last split may be shorter);
    ``hot_winding`` (deg C): the time with any winding hotter counts in ``time_hot``. The
    drives' limits must be in force (``drive_limits="full"`` where the id has the argument).
    """
    split = check_positive("split", split, "s")
    ticks, _, patients, settings = _prepare(env_id, heights, bmis, env_kwargs, "duration", duration)
    if settings.get("drive_limits", "full") != "full":
        raise ValueError(
            "drive_limits must be 'full' for the six-minute walk test (thermal limits and "
            f"derating in force), got {settings['drive_limits']!r}"
        )
    log, command = walk(
        env_id,
        policy,
        patients,
        ticks,
        speed_command=speed_command,
        env_kwargs=env_kwargs,
        seed=seed,
        deterministic=deterministic,
    )
    dt = log.dt
    per_split = max(1, int(round(split / dt)))
    bounds = list(range(0, ticks, per_split)) + [ticks]  # ticks walked at each split's end
    name = label or _label(policy)
    out = []
    for i, p in enumerate(patients):
        fell, fall_time, walked_ticks = _fall(log.fallen[:, i], dt)
        x = log.x[:walked_ticks, i]  # the patient's ticks, up to a fall
        walked_ticks = int(np.count_nonzero(~np.isnan(x)))  # a physics error ends it too
        # pelvis x after k ticks (k = 0: the start), held at the last one walked
        at = np.concatenate([[log.x0[i]], x[:walked_ticks]])
        ends = at[np.minimum(bounds, walked_ticks)]
        splits = tuple(float(d) for d in np.diff(ends))
        out.append(
            SixMinuteResult(
                name,
                p.height,
                p.bmi,
                command,
                float(at[-1] - log.x0[i]),
                splits,
                float(np.nanmax(log.winding[:walked_ticks, i], initial=-np.inf)),
                dt * int(np.count_nonzero(log.winding[:walked_ticks, i] > hot_winding)),
                float(np.nanmin(log.torque_limit[:walked_ticks, i], initial=np.inf)),
                fell,
                fall_time,
            )
        )
    return out


def _prepare(
    env_id: str,
    heights: Sequence[float],
    bmis: Sequence[float],
    env_kwargs: Mapping[str, Any] | None,
    name: str,
    seconds: float,
) -> tuple[int, float, list[Patient], dict[str, Any]]:
    """Ticks of ``seconds`` (checked as ``name``), the tick, the patients (checked against the
    env's pilot ranges) and the env's settings."""
    seconds = check_positive(name, seconds, "s")
    settings = env_defaults(env_id, env_kwargs)
    patients = patient_grid(heights, bmis)
    _check_patients(patients, settings, env_id)
    dt = float(settings.get("control_dt", CONTROL_DT))
    return max(1, int(round(seconds / dt))), dt, patients, settings


def run_protocol(protocol: str, env_id: str, policy: Any, **kwargs: Any) -> list[NamedTuple]:
    """``ten_metre_walk`` (``"10mwt"``) or ``six_minute_walk`` (``"6mwt"``) with ``kwargs``."""
    if protocol == "10mwt":
        return ten_metre_walk(env_id, policy, **kwargs)
    if protocol == "6mwt":
        return six_minute_walk(env_id, policy, **kwargs)
    raise ValueError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {protocol!r}")


# ---------------------------------------------------------------------------- tables, plots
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


def markdown(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in rows])


def plain_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) for row in rows]
    return "\n".join(lines)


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
    header += [f"{r.population}: {_figure(r)}" for r in references(protocol)]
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
    ``plots/<protocol>_*.png``. Env kwargs as ``exoped_rl.evaluation.evaluate`` takes them."""
    from exoped_rl.evaluation import load_policies  # torch, SB3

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
    table = plain_table(header, rows)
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
        "constant speed command where the id has one (see `exoped_rl/walk_tests.py`).",
        "",
        markdown(header, rows),
        "",
        "## Beside the clinical figures",
        "",
        markdown(*compare),
        "",
    ]
    lines += [f"- {r.population}, {_figure(r)}: {r.source}." for r in references(protocol)]
    lines += ["", "## Wall-clock", ""]
    lines += [f"- {k}: {v:.1f} s for {n_patients} patients side by side" for k, v in wall.items()]
    lines.append("")
    for fig in figures:
        lines += [f"![{fig.stem}]({fig.relative_to(out).as_posix()})", ""]
    path = out / f"{protocol}.md"
    path.write_text("\n".join(lines))
    return path
