"""Clinical walk tests as evaluation protocols: the 10-metre walk test and the six-minute walk test.

Clinics measure a powered exoskeleton's users with timed walks; ``ten_metre_walk`` and
``six_minute_walk`` put any policy (anything with SB3's ``predict``, a ``LoadedPolicy`` or a
policy string of ``exoped_rl.agents.loading.resolve_policy``) through the same tests on any Exoped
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
``physics_error`` (a physics error counts as a fall, as in ``exoped_rl.evaluate.episodes``).

The walk itself is ``exoped_rl.evaluate.walking.walk``; ``exoped_rl.evaluate.walk_report``
runs a protocol for several policies and writes a CSV, a markdown report with the clinical
reference figures (``CLINICAL_REFERENCES``) beside the simulated ones, and plots;
``evaluate.py --protocol 10mwt|6mwt`` is its command line.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from exoped_env.core.checks import check_positive
from exoped_rl.evaluate.walking import first_fall, passing_time, policy_label, prepare, walk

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


def figure(r: ClinicalReference) -> str:
    return f">= {r.low:g} {r.unit}" if math.isinf(r.high) else f"{r.low:g}-{r.high:g} {r.unit}"


# ---------------------------------------------------------------------------- results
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
    ticks, _, patients, _ = prepare(env_id, heights, bmis, env_kwargs, "time_cap", time_cap)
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
    name, dt = label or policy_label(policy), log.dt
    out = []
    for i, p in enumerate(patients):
        t1 = passing_time(log.x0[i], log.x[:, i], dt, start)
        t2 = passing_time(log.x0[i], log.x[:, i], dt, end)
        # the walk of this patient ends with the tick that passed the second mark
        past = np.flatnonzero(log.x[:, i] - log.x0[i] >= end)
        last = int(past[0]) + 1 if past.size else log.x.shape[0]
        fell, fall_time, fall_ticks = first_fall(log.fallen[:last, i], dt)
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
    ticks, _, patients, settings = prepare(env_id, heights, bmis, env_kwargs, "duration", duration)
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
    name = label or policy_label(policy)
    out = []
    for i, p in enumerate(patients):
        fell, fall_time, walked_ticks = first_fall(log.fallen[:, i], dt)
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


def run_protocol(protocol: str, env_id: str, policy: Any, **kwargs: Any) -> list[NamedTuple]:
    """``ten_metre_walk`` (``"10mwt"``) or ``six_minute_walk`` (``"6mwt"``) with ``kwargs``."""
    if protocol == "10mwt":
        return ten_metre_walk(env_id, policy, **kwargs)
    if protocol == "6mwt":
        return six_minute_walk(env_id, policy, **kwargs)
    raise ValueError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {protocol!r}")
