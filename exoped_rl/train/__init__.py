"""Training: a config -> a run folder with checkpoints, the best and final models.

- ``training``: ``train`` and ``resume`` (the learning loop, interruption, the run's status);
- ``algorithms``: the learner of a config built on its envs (SB3's, sb3-contrib's and the
  searches of ``exoped_rl.search``), action noise, residual wrapping;
- ``envs``: ``make_env`` by id (light: also in subprocess workers);
- ``vec_env``: the batched Exoped vector env as an SB3 ``VecEnv``;
- ``callbacks``: checkpoints, validation evaluations and the learning curve;
- ``run_folder``: the run folder's layout and files; ``provenance``: package versions and the
  git commit recorded with results;
- ``warm_start``: a policy's start fitted to a baseline's actions.
"""
