"""Training and evaluation of agents on the exoped environments.

- ``exoped_rl.config``: YAML configs -> validated pydantic models (``load_config``).
- ``exoped_rl.envs``: ``make_env`` by id (also in subprocess workers).
- ``exoped_rl.training``: ``train`` / ``resume`` PPO, SAC, TD3 into run folders.
- ``exoped_rl.evaluation``: evaluate run folders, model files and baselines; tables, plots.
- ``exoped_rl.grid``: grid search over constant gaits.
- ``exoped_rl.job``: the main job (train, then evaluate against the baselines).
- ``exoped_rl.provenance``: package versions and git commit recorded with results.

Only ``config`` is imported eagerly: the command lines check their arguments before the
heavy imports (torch, Stable-Baselines3, MuJoCo).
"""
