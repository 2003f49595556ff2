"""Studies: the jobs that train and compare many runs.

- ``job``: the main job (train a config, evaluate it against the baselines; ``exoped-job``);
- ``heldout``: the learning study's test of a folder of runs against the baselines;
- ``cluster``: learning studies and sweeps on Ray Tune, the one scheduler of training runs
  (``exoped-study run``, ``tune``);
- ``keep``: a study's finished runs copied into the repository; ``pretrained``: the selected
  run of each task shipped as ``pretrained:<env id>``.
"""
