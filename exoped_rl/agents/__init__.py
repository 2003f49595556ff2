"""Agents: anything with SB3's ``predict()`` that drives an env.

- ``loading``: a policy string (run folder, model file, ``pretrained:<env id>``, baseline)
  resolved to a ``LoadedPolicy``;
- ``residual``: a learner's action added to a baseline's (``ResidualPolicy``, the wrappers
  that train one);
- ``stride_policy``: a policy trained per stride asked once per stride in the tick interface
  (``PerStride``).
"""
