"""Studies and sweeps on a Ray cluster (the ``cluster`` extra: Ray Tune, Optuna).

``exoped-study run STUDY.yaml`` trains a study's grid (training configs x env ids x seeds)
as Ray Tune trials, one ``train.py`` run each in its own run folder, retried from its last
checkpoint when it fails, then reports it (``exoped_rl.evaluate.statistics``);
``exoped-study tune SWEEP.yaml`` searches one config's hyperparameters (Optuna's TPE, ASHA)
on validation episodes and writes the best as a training config. See ``docs/cluster.md``.

The modules, each name imported from the one that defines it: ``config`` (the study and
sweep files), ``trial`` (one trial: train.py in a subprocess, its run folder, its node),
``run`` (the study), ``tune`` (the sweep). Ray is imported only when one runs.
"""
