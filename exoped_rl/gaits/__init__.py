"""Offline gait searches: gaits held constant in batched envs, and the tables they make.

- ``held``: constant gaits held in a batched env (the walks every search makes);
- ``grid``: the grid search over constant gaits (``exoped-gaits grid``);
- ``gait_library``, ``speed_matched_library``, ``distance_gait``: the builds of the tables of
  the baselines of the same names (``policies/data/``, ``exoped-gaits library``);
- ``ceiling``: the hindsight search per episode; ``ceiling_report`` a task's ceiling
  beside the stored gaits (``exoped-gaits ceiling``);
- ``long_walks``, ``reward_scales``: six-minute walks across the action ranges, and the
  reward terms of a few gaits.
"""
