"""Training and evaluation of agents on the exoped environments, in subpackages by job.

- ``exoped_rl.config``: YAML configs -> validated pydantic models (``load_config``).
- ``exoped_rl.train``: ``train`` / ``resume`` a learner into a run folder (SB3's PPO, SAC,
  TD3, sb3-contrib's TQC and CrossQ, the population searches of ``exoped_rl.search``), the
  envs they train on (``make_env``, the batched SB3 VecEnv), callbacks, warm starts.
- ``exoped_rl.search``: the population-search learners (ARS, CMA-ES on paired episodes).
- ``exoped_rl.agents``: what drives an env with ``predict()``: loading run folders, model
  files and baselines, the residual over a baseline, a stride policy asked once per stride.
- ``exoped_rl.evaluate``: seeded episodes and their metrics, evaluation of policies, the
  statistics, the clinical walk tests, tables and plots.
- ``exoped_rl.gaits``: offline gait searches: the grid of constant gaits, the baselines' gait
  tables, the hindsight ceiling.
- ``exoped_rl.paper``: the paper's figures.
- ``exoped_rl.studies``: the main job, the learning study's held-out test, the Ray studies
  and sweeps (``exoped_rl.studies.cluster``), keeping runs and shipping pretrained policies.
- ``exoped_rl.cli``: every command line (``[project.scripts]``).

Only ``config`` is imported eagerly: the command lines check their arguments before the
heavy imports (torch, Stable-Baselines3, MuJoCo).
"""
