"""A hyperparameter sweep on Ray Tune: Optuna's TPE search, ASHA early stopping.

    exoped-study tune configs/studies/tiny_sweep.yaml [--address auto] [--out DIR]

Each trial trains one run of the sweep's config with the sampled keys (``space``), evaluated
during training on the validation episodes alone (``validation``: ``train.eval_seed``; the
test seeds are checked not to meet them, and no test episode is run). Each evaluation is
reported to Tune; ASHA compares the trials at ``grace_period``, ``reduction_factor`` times
that, ... env steps and stops the worst, and Optuna's TPE sampler proposes the next trial
from the best validation returns so far. The sweep folder::

    trials/<trial id>/<run folder>/   each trial's train.py run folder (node.json beside)
    logs/<trial id>.log               train.py's output
    tune/                             Tune's experiment state
    best.yaml                         the best trial's training config (train.py --config)
    best.json                         its sampled values, validation return, run folder

``best.yaml`` is the sweep's config with its ``set`` overrides and the best values applied;
the budget and validation episodes are the config's own, not the sweep's.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

from exoped_rl.studies.cluster.config import Param, SweepConfig, sweep_overrides
from exoped_rl.studies.cluster.connection import fit, prepare
from exoped_rl.studies.cluster.trial import find_run, run_trial

__all__ = ["METRIC", "SweepOutcome", "best_config", "run_sweep", "search_space", "sweep_trial"]

#: What the trials are compared on: the best mean validation return so far (the run's
#: selected model, docs/learning_protocol.md).
METRIC = "best_validation_return"


class SweepOutcome(NamedTuple):
    """The best trial of a sweep and where its config was written."""

    config_path: Path
    params: dict[str, Any]
    best_validation_return: float
    run_dir: Path
    trials: int
    errors: int


def search_space(space: Mapping[str, Param]) -> dict[str, Any]:
    """Tune's samplers of the sweep's ``space`` (``randint``'s high end included)."""
    from ray import tune

    out: dict[str, Any] = {}
    for key, p in space.items():
        if p.uniform is not None:
            out[key] = tune.uniform(*p.uniform)
        elif p.loguniform is not None:
            out[key] = tune.loguniform(*p.loguniform)
        elif p.randint is not None:
            out[key] = tune.randint(p.randint[0], p.randint[1] + 1)
        else:
            out[key] = tune.choice(list(p.choice or ()))
    return out


def _plain(value: Any) -> Any:
    """numpy scalars (Optuna's draws) as Python numbers."""
    return value.item() if hasattr(value, "item") else value


def sweep_trial(params: Mapping[str, Any], sweep: SweepConfig) -> dict[str, Any]:
    """Tune's function trainable of a sweep: one run with the sampled ``params``."""
    from ray import tune

    trial = tune.get_context().get_trial_id()
    out = Path(sweep.out)
    overrides = sweep_overrides(sweep, {k: _plain(v) for k, v in params.items()})
    return run_trial(
        name=trial,
        parent=out / "trials" / trial,
        env_id=_env_id(sweep),
        seed=sweep.seed,
        train_args=["--config", sweep.config, *(a for o in overrides for a in ("--set", o))],
        total_timesteps=sweep.budget.total_timesteps,
        threads=sweep.resources.n_threads,
        logs=out / "logs",
        set_aside=out / "abandoned",
        report=tune.report,
    )


def _env_id(sweep: SweepConfig) -> str:
    """The env id of the sweep's runs: its ``env``, else its config's."""
    from exoped_rl.config.sources import apply_overrides, load_yaml

    if sweep.env is not None:
        return sweep.env
    data = apply_overrides(load_yaml(sweep.config), sweep.set)
    return str((data.get("env") or {}).get("id", "Exoped-v2"))


def best_config(sweep: SweepConfig, params: Mapping[str, Any]) -> str:
    """YAML text of the sweep's config with its ``set`` and ``params`` applied."""
    from exoped_rl.config import load_config, to_dict
    from exoped_rl.config.sources import dump_yaml

    overrides = [*sweep.set] + ([f"env.id={sweep.env}"] if sweep.env else [])
    settings = {k: _plain(v) for k, v in params.items()}
    config = load_config(sweep.config, overrides, settings=settings, check_env=False)
    data = to_dict(config)
    data["env"]["kwargs_file"] = None  # its values are in env.kwargs
    header = (
        f"# The best configuration of sweep {sweep.name} ({sweep.config}), by the best mean "
        f"validation return\n# (seeds {sweep.validation.seed}-{sweep.validation.last}) of "
        f"{sweep.trials} trials of {sweep.budget.total_timesteps:,} env steps: "
        + ", ".join(f"{k}={v}" for k, v in settings.items())
        + "\n"
    )
    return header + dump_yaml(data)


def run_sweep(
    sweep: SweepConfig, address: str | None = None, num_cpus: int | None = None
) -> SweepOutcome:
    """Run the sweep's trials and write the best config (``best.yaml``, ``best.json``)."""
    prepare(address)  # before Ray is imported; a missing token fails before anything is written
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler
    from ray.tune.search.optuna import OptunaSearch

    out = Path(sweep.out)
    out.mkdir(parents=True, exist_ok=True)
    scheduler = ASHAScheduler(
        time_attr="timesteps",
        max_t=sweep.budget.total_timesteps,
        grace_period=sweep.scheduler.grace_period,
        reduction_factor=sweep.scheduler.reduction_factor,
    )
    results = fit(
        tune.with_resources(
            tune.with_parameters(sweep_trial, sweep=sweep), {"cpu": sweep.resources.cpus}
        ),
        name=sweep.name,
        out=out,
        retries=sweep.retries,
        address=address,
        num_cpus=num_cpus,
        param_space=search_space(sweep.space),
        tune_config=tune.TuneConfig(
            metric=METRIC,
            mode="max",
            search_alg=OptunaSearch(seed=sweep.search.seed),
            scheduler=scheduler,
            num_samples=sweep.trials,
        ),
    )
    best = results.get_best_result(metric=METRIC, mode="max", scope="all")
    params = {k: _plain(best.config[k]) for k in sweep.space}
    value = float(best.metrics_dataframe[METRIC].max())
    trial = best.metrics["trial_id"]
    run_dir = find_run(out / "trials" / trial, _env_id(sweep), sweep.seed) or out / "trials" / trial
    path = out / "best.yaml"
    path.write_text(best_config(sweep, params))
    summary = {
        "params": params,
        METRIC: value,
        "run_dir": str(run_dir),
        "trials": len(results),
        "errors": results.num_errors,
        "validation_seeds": [sweep.validation.seed, sweep.validation.last],
    }
    (out / "best.json").write_text(json.dumps(summary, indent=1) + "\n")
    return SweepOutcome(path, params, value, run_dir, len(results), results.num_errors)
