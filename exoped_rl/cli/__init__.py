"""The command lines: ``exoped-train``, ``exoped-evaluate``, ``exoped-job``, ``exoped-paper``,
``exoped-study``, ``exoped-benchmark`` (``[project.scripts]``); ``train.py``, ``evaluate.py``,
``reproduce_paper.py`` and ``scripts/main_job.py`` at the repo's root call the same ``main``."""
