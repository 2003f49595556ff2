"""The control tick of N exoskeletons at once and its parts.

``tick`` runs it (``ExopedBatch``): ``setpoints`` (actions -> gait planner -> joint setpoints),
``physics`` (N MuJoCo simulations on ``mujoco.batch.Batch``), ``drives`` (housing node,
derating, the drives' audit), ``arms`` (the pilot's arms on the bars), ``patients`` (a body
per env), ``observations`` (the observation structure); ``task`` is the interface through which
the tick calls the tasks (``exoped_env.tasks``); ``strides`` decides where strides start and
runs the tick stride by stride.
"""
