"""The paper's two walking experiments (Section IV-B) as schedules of gait parameters.

A schedule is a tuple of ``(start_time, GaitParams)`` pieces, piecewise constant, sorted by
start time, the first starting at 0 s. ``params_at(schedule, t)`` gives the parameters in
force at ``t``. Plain numpy/no MuJoCo: the planner figures, the baseline policies and the
tests all use these.

Experiment 1 (12 s, Fig. 14) is fully stated in the paper: right half step (ts = 2 s), left
step (4 s), right step (4 s), closing left half step with Ls = 0 (2 s); Hs = 0.10 m,
Ls = 0.60 m.

Experiment 2 (Fig. 21) is stated only qualitatively: clearance and step length increase at
t = 1.8 s and t = 6 s, the walking speed decreases (ts grows) at t = 4.5 s, and the walk ends
by deciding to put the left foot down 0.20 m ahead of the right in 1.2 s, i.e. Ls = 0.4 m and
ts = 2.7 s. The values below are our choice, consistent with that text:

==========  =====================================================================
t (s)       change
==========  =====================================================================
0           Ls = 0.40 m, Hs = 0.08 m, ts = 1.5 s (strides end at 1.5, 3.0, 4.5 s)
1.8         Hs -> 0.12 m, mid-swing of the left leg
4.5         ts -> 2.0 s (slower; strides end at 6.5, 8.5 s)
6.0         Ls -> 0.60 m, mid-swing of the left leg
10.0        Ls -> 0.40 m, ts -> 2.7 s: the left foot, 1.5 s into its swing, lands
            0.20 m ahead of the right at 11.2 s
==========  =====================================================================
"""

from __future__ import annotations

import bisect

from exoped_env.core.checks import check_positive
from exoped_env.core.gait_params import GaitParams

Schedule = tuple[tuple[float, GaitParams], ...]

EXPERIMENT_1: Schedule = (
    (0.0, GaitParams(step_length=0.6, clearance=0.1, step_time=2.0)),
    (2.0, GaitParams(step_length=0.6, clearance=0.1, step_time=4.0)),
    (10.0, GaitParams(step_length=0.0, clearance=0.1, step_time=2.0)),
)
EXPERIMENT_1_DURATION = 12.0  # s

EXPERIMENT_2: Schedule = (
    (0.0, GaitParams(step_length=0.4, clearance=0.08, step_time=1.5)),
    (1.8, GaitParams(step_length=0.4, clearance=0.12, step_time=1.5)),
    (4.5, GaitParams(step_length=0.4, clearance=0.12, step_time=2.0)),
    (6.0, GaitParams(step_length=0.6, clearance=0.12, step_time=2.0)),
    (10.0, GaitParams(step_length=0.4, clearance=0.12, step_time=2.7)),
)
EXPERIMENT_2_DURATION = 11.2  # s

SCHEDULES: dict[str, tuple[Schedule, float]] = {
    "experiment1": (EXPERIMENT_1, EXPERIMENT_1_DURATION),
    "experiment2": (EXPERIMENT_2, EXPERIMENT_2_DURATION),
}


def params_at(schedule: Schedule, t: float) -> GaitParams:
    """Gait parameters in force at time ``t`` (s) of ``schedule``.

    A change at ``t_i`` is in force for every step that starts at or after ``t_i``.
    """
    check_positive("t", t, "s", allow_zero=True)
    starts = [start for start, _ in schedule]
    return schedule[bisect.bisect_right(starts, t + 1e-9) - 1][1]
