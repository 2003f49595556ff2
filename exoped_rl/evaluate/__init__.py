"""Evaluation: policies on the same seeded episodes, what they measure, and how it is written.

- ``episodes``: episodes side by side in one batched vector env and their metrics;
- ``evaluation``: ``evaluate`` (``exoped-evaluate``): policies, tables, CSV, plots, videos;
- ``statistics``: rliable's IQM and the probability of improvement, paired by episode;
- ``walk_tests``: the clinical walk tests (10MWT, 6MWT) as protocols; ``walking`` their walk;
  ``walk_report`` their tables, plots and report (``evaluate.py --protocol``);
- ``reward_terms``: each reward term's mean episode sum per policy;
- ``tables``: the one table writer (markdown, aligned text); ``plots``: the figures.
"""
