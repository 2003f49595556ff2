"""The command lines of ``[project.scripts]``: ``exoped-train``, ``exoped-evaluate``,
``exoped-job``, ``exoped-paper``, and two commands of subcommands: ``exoped-study`` (``run``,
``report``, ``tune``, ``node``, ``keep``, ``heldout``, ``pretrained``, ``reward-terms``) and
``exoped-gaits`` (``grid``, ``library``, ``ceiling``, ``long-walks``, ``reward-scales``).
``train.py``, ``evaluate.py`` and ``reproduce_paper.py`` in the checkout call the same
``main`` as ``exoped-train``, ``exoped-evaluate`` and ``exoped-paper``."""
