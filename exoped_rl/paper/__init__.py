"""The paper's figures: ``experiments`` (the data: planner runs, the walking pattern, the
experiments simulated) and ``figures`` (the PNG files; ``exoped-paper``)."""
