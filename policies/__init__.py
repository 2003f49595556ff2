"""Baseline controllers: the paper's gaits and hand-written gaits, with SB3's ``predict()``.

Registry: a name -> a factory ``(context: GaitContext, **params) -> BaselinePolicy``.

- ``experiment1``, ``experiment2``: the schedules of the paper's two experiments
  (``exoped_env.core.experiments``; experiment 2's values are our documented choice).
- ``constant``: one gait throughout, by default Ls 0.6 m, Hs 0.1 m, ts 1.2 s (a prototype's
  gait, ``docs/paper.md``); ``step_length``, ``clearance``, ``step_time`` may be given.
- ``obstacle_aware``: the gait of another baseline (``over=gait_library`` by default,
  ``scaling`` or ``constant``) with the clearance raised and the landing of each stride
  moved around the obstacles it sees (``ExopedObstacles-v2`` only).
- ``gait_library``: stored constant gaits by band of pilot height and commanded speed,
  switched at stride starts: per band the gait of the highest return of the level task's
  reward (``policies/data/gait_library.json``, built by grid search).
- ``speed_matched_library``: the same with the 3 x 3 table of the gait walking closest to each
  band's speed within the drives' rating (``policies/data/speed_matched_library.json``; the
  ``gait_library`` of versions before 0.6).
- ``scaling``: step length in proportion to the pilot's leg length, step time from the
  commanded speed (dynamic similarity).
- ``fastest_gait``: the speed-matched table's fastest gait of the pilot's height band, held
  per stride (``ExopedWalkTest-v1``'s distance walk; no speed command needed).
- ``distance_gait``: per height band the constant gait that walked farthest in a
  six-minute walk test without a fall (``policies/data/distance_gait.json``, built by
  ``python -m exoped_rl.walk_library``), held per stride.
- ``thermal_pacing``: ``fastest_gait`` that steps down to the band's slower gaits when the
  hottest winding passes ``slow_above`` (90 deg C) and back up below ``speed_up_below``
  (80 deg C), at stride starts.

On the command line a baseline is written ``name`` or ``name:key=value,key=value``, e.g.
``constant:step_length=0.5,clearance=0.08,step_time=1.0``.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from typing import Any

from policies.baselines import (
    DEFAULT_CONSTANT_GAIT,
    DISTANCE_FILE,
    SPEED_MATCHED_FILE,
    BaselinePolicy,
    ConstantGait,
    FastestGait,
    GaitContext,
    GaitLibrary,
    ScalingRule,
    SchedulePolicy,
    ThermalPacing,
    experiment_policy,
)
from policies.obstacle_aware import ObstacleAwareGait

Factory = Callable[..., BaselinePolicy]

BASELINES: dict[str, Factory] = {
    "experiment1": functools.partial(experiment_policy, experiment="experiment1"),
    "experiment2": functools.partial(experiment_policy, experiment="experiment2"),
    "constant": ConstantGait,
    "obstacle_aware": ObstacleAwareGait,
    "scaling": ScalingRule,
    "gait_library": GaitLibrary,
    "speed_matched_library": functools.partial(GaitLibrary, library=str(SPEED_MATCHED_FILE)),
    "fastest_gait": FastestGait,
    "distance_gait": functools.partial(FastestGait, library=str(DISTANCE_FILE)),
    "thermal_pacing": ThermalPacing,
}

__all__ = [
    "BASELINES",
    "DEFAULT_CONSTANT_GAIT",
    "BaselinePolicy",
    "ConstantGait",
    "FastestGait",
    "GaitContext",
    "ObstacleAwareGait",
    "SchedulePolicy",
    "ThermalPacing",
    "is_baseline",
    "make_baseline",
    "parse_baseline",
]


def _parameters(name: str) -> list[str]:
    """Keyword parameters a baseline accepts (besides its context)."""
    factory = BASELINES[name]
    if isinstance(factory, functools.partial):
        fixed = set(factory.keywords)
        params = inspect.signature(factory.func).parameters
    else:
        fixed = set()
        params = inspect.signature(factory).parameters
    return [p for p in params if p not in ("self", "context") and p not in fixed]


def is_baseline(spec: str) -> bool:
    """True if ``spec`` names a registered baseline (with or without parameters)."""
    return spec.split(":", 1)[0] in BASELINES


#: the text parameters: obstacle_aware's nominal baseline, a gait library's JSON file
_TEXT_PARAMETERS = ("over", "library")


def parse_baseline(spec: str) -> tuple[str, dict[str, Any]]:
    """Split ``"name:key=value,..."`` into the name and its numeric parameters.

    Values are parsed with ``float`` (never evaluated; ``_TEXT_PARAMETERS`` stay text);
    unknown names and parameters raise
    ``ValueError`` naming them.
    """
    name, _, rest = spec.partition(":")
    if name not in BASELINES:
        raise ValueError(f"unknown baseline {name!r}; known: {', '.join(sorted(BASELINES))}")
    allowed = _parameters(name)
    params: dict[str, Any] = {}
    for item in filter(None, (part.strip() for part in rest.split(","))):
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep:
            raise ValueError(f"baseline parameter must be key=value, got {item!r} in {spec!r}")
        if key not in allowed:
            raise ValueError(
                f"baseline {name!r} has no parameter {key!r}; it takes: {', '.join(allowed)}"
            )
        if key in _TEXT_PARAMETERS:
            params[key] = value.strip()
            continue
        try:
            number = float(value)
        except ValueError:
            raise ValueError(f"baseline parameter {key} must be a number, got {value!r}") from None
        params[key] = int(number) if key == "n_candidates" and number.is_integer() else number
    return name, params


def make_baseline(spec: str, context: GaitContext | Any, **params: Any) -> BaselinePolicy:
    """Build the baseline ``spec`` (``name`` or ``name:key=value,...``) for an env.

    ``context`` is a ``GaitContext`` or an env / VecEnv to read one from; ``params`` are
    added to those in ``spec``.
    """
    name, parsed = parse_baseline(spec)
    parsed.update(params)
    if not isinstance(context, GaitContext):
        context = GaitContext.from_env(context)
    policy = BASELINES[name](context, **parsed)
    policy.label = spec
    return policy
