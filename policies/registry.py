"""The baselines by name: ``BASELINES``, and the parsing and building of a baseline spec.

Each entry names a baseline's factory ``(context: GaitContext, **params) -> BaselinePolicy``
as ``"module:attribute"`` (imported when the baseline is first built, as Gymnasium's entry
points), with the parameters the name fixes. Adding a baseline is a module with its class and
one entry here.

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
  ``exoped-gaits library distance_gait``), held per stride.
- ``thermal_pacing``: ``fastest_gait`` that steps down to the band's slower gaits when the
  hottest winding passes ``slow_above`` (90 deg C) and back up below ``speed_up_below``
  (80 deg C), at stride starts.

On the command line a baseline is written ``name`` or ``name:key=value,key=value``, e.g.
``constant:step_length=0.5,clearance=0.08,step_time=1.0``.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any, NamedTuple

from gymnasium.envs.registration import load_env_creator

from policies.base import BaselinePolicy, GaitContext
from policies.libraries import DISTANCE_FILE, SPEED_MATCHED_FILE


class Baseline(NamedTuple):
    """A registered baseline: its factory as ``"module:attribute"`` and the parameters its
    name fixes (``speed_matched_library`` is ``gait_library`` with another table)."""

    factory: str
    fixed: dict[str, Any] = {}

    def resolve(self) -> Callable[..., BaselinePolicy]:
        """The factory itself (its module imported, as Gymnasium loads an entry point)."""
        return load_env_creator(self.factory)


BASELINES: dict[str, Baseline] = {
    "experiment1": Baseline("policies.schedules:experiment_policy", {"experiment": "experiment1"}),
    "experiment2": Baseline("policies.schedules:experiment_policy", {"experiment": "experiment2"}),
    "constant": Baseline("policies.schedules:ConstantGait"),
    "obstacle_aware": Baseline("policies.obstacle_aware:ObstacleAwareGait"),
    "scaling": Baseline("policies.scaling:ScalingRule"),
    "gait_library": Baseline("policies.libraries:GaitLibrary"),
    "speed_matched_library": Baseline(
        "policies.libraries:GaitLibrary", {"library": str(SPEED_MATCHED_FILE)}
    ),
    "fastest_gait": Baseline("policies.libraries:FastestGait"),
    "distance_gait": Baseline("policies.libraries:FastestGait", {"library": str(DISTANCE_FILE)}),
    "thermal_pacing": Baseline("policies.libraries:ThermalPacing"),
}


def _parameters(name: str) -> list[str]:
    """Keyword parameters a baseline accepts (besides its context)."""
    entry = BASELINES[name]
    params = inspect.signature(entry.resolve()).parameters
    return [p for p in params if p not in ("self", "context") and p not in entry.fixed]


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
    entry = BASELINES[name]
    policy = entry.resolve()(context, **{**entry.fixed, **parsed})
    policy.label = spec
    return policy
