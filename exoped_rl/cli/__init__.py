"""The command lines: ``exoped-train``, ``exoped-evaluate``, ``exoped-job``, ``exoped-paper``,
``exoped-study`` (``[project.scripts]``); ``train.py``, ``evaluate.py``, ``reproduce_paper.py``
and ``scripts/main_job.py`` in the checkout call the same ``main``."""
