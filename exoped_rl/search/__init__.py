"""Population search on paired episodes: learners made for a few numbers decided per stride.

- ``policy``: the searched policy, a linear residual with bias over chosen observation
  columns and the statistics it normalises them by;
- ``rollout``: every candidate of a generation on the same training episodes, side by side
  in one batched env, its action held per stride;
- ``learners``: ARS (``algo: ars``) and CMA-ES (``algo: cmaes``) as SB3 algorithms, so that
  training, checkpoints, resuming, evaluation and loading treat them as any other model.
"""

from exoped_rl.search.learners import (
    TRAINING_SEEDS,
    PairedARS,
    PairedCMAES,
    PairedSearch,
    ars_step,
)
from exoped_rl.search.policy import LinearResidualPolicy, residual_actions
from exoped_rl.search.rollout import exoped_vec_env, paired_returns

__all__ = [
    "TRAINING_SEEDS",
    "LinearResidualPolicy",
    "PairedARS",
    "PairedCMAES",
    "PairedSearch",
    "ars_step",
    "exoped_vec_env",
    "paired_returns",
    "residual_actions",
]
