"""Every shipped config (and shipped run folder config) resolves to the SB3 constructor
kwargs, env kwargs and training settings it had under the dataclass schema that the
pydantic models replaced: the literals below were computed with that schema (main.yaml's since
it names the study's chosen setup)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from exoped_rl.config import config_from_dict, load_config, resolved, with_env_kwargs
from exoped_rl.config.env_kwargs import env_parameters, resolved_env_kwargs
from exoped_rl.config.hyperparams import constructor_parameters
from exoped_rl.config.sources import dump_yaml, load_yaml
from exoped_rl.studies.job import load_job
from exoped_rl.train.algorithms import algorithm_kwargs

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"

# --- the values under the old schema ---------------------------------------------------------
_PPO_COMMON = {
    "n_epochs": 10,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "clip_range_vf": None,
    "normalize_advantage": True,
    "ent_coef": 0.0,
    "vf_coef": 0.5,
    "max_grad_norm": 0.5,
    "target_kl": None,
    "stats_window_size": 100,
}
_PPO_GSDE = {  # ppo_exoped, ppo_obstacles
    **_PPO_COMMON,
    "learning_rate": 0.0001,
    "n_steps": 256,
    "batch_size": 1024,
    "gamma": 0.995,
    "use_sde": True,
    "sde_sample_freq": 50,
    "policy_kwargs": {
        "net_arch": {"pi": [128, 128], "vf": [128, 128]},
        "activation_fn": "Tanh",
        "log_std_init": -3.5,
    },
}
_PPO_RESIDUAL = {  # the three residual configs
    **_PPO_COMMON,
    "learning_rate": 0.0003,
    "n_steps": 256,
    "batch_size": 256,
    "gamma": 0.99,
    "use_sde": False,
    "sde_sample_freq": -1,
    "policy_kwargs": {
        "net_arch": {"pi": [128, 128], "vf": [128, 128]},
        "activation_fn": "Tanh",
        "log_std_init": -1.5,
    },
}
_CMAES_CONTEXT = {  # main: CMA-ES over the context residual, decided once per stride
    "popsize": 16,
    "sigma0": 0.05,
    "episodes": 4,
    "features": [
        "speed_command",
        "walking_speed",
        "pilot_height",
        "pilot_mass",
        "torso_pitch",
        "pelvis_velocity",
        "winding_temperature",
    ],
    "policy_kwargs": {},
}
_OFF_POLICY = {
    "buffer_size": 300000,
    "learning_starts": 10000,
    "batch_size": 256,
    "tau": 0.005,
    "gamma": 0.99,
    "train_freq": 1,
    "gradient_steps": 1,
    "stats_window_size": 100,
    "policy_kwargs": {"net_arch": {"pi": [256, 256], "qf": [256, 256]}, "activation_fn": "ReLU"},
}
_SAC = {
    **_OFF_POLICY,
    "learning_rate": 0.0003,
    "ent_coef": "auto",
    "target_update_interval": 1,
    "target_entropy": "auto",
    "use_sde": False,
    "sde_sample_freq": -1,
    "use_sde_at_warmup": False,
}
_TD3 = {
    **_OFF_POLICY,
    "learning_rate": 0.001,
    "policy_delay": 2,
    "target_policy_noise": 0.2,
    "target_noise_clip": 0.5,
    "action_noise": ("NormalActionNoise", [0.0, 0.0, 0.0], [0.1, 0.1, 0.1]),
}
_SMOKE = {
    **_PPO_COMMON,
    "learning_rate": 0.0003,
    "n_epochs": 2,
    "n_steps": 64,
    "batch_size": 64,
    "gamma": 0.99,
    "use_sde": False,
    "sde_sample_freq": -1,
    "policy_kwargs": {"net_arch": [32, 32]},
}
_NORMALIZE = {"obs": True, "reward": True, "clip_obs": 10.0, "clip_reward": 10.0}
_NORMALIZE_OBS = {**_NORMALIZE, "reward": False}
_TRAIN = {"eval_seed": 1000000, "progress_bar": True, "device": "cpu", "torch_threads": 1}
_TRAIN |= {"eval_at_start": False, "time_limit": None}
_TRAIN |= {"log_interval": 1, "verbose": 1}
_TRAIN_STUDY = {"checkpoint_freq": 200000, "keep_checkpoints": 3, "eval_freq": 100000}
_TRAIN_STUDY |= {"eval_episodes": 50, **_TRAIN}
_LEVEL = {"id": "Exoped-v2", "n_envs": 16, "vec_env": "batched", "max_episode_steps": None}
_LEVEL |= {"residual": None, "n_kwargs": 47, "differ": {}}
_OBSTACLES = {**_LEVEL, "id": "ExopedObstacles-v2", "n_kwargs": 54}
_OFF_POLICY_ENV = {**_LEVEL, "n_envs": 1, "vec_env": "dummy"}
_ON_OBSTACLE_AWARE = ("obstacle_aware", 0.3, 0.05)
_TRAIN_OBSTACLES_RESIDUAL = {"checkpoint_freq": 50000, "keep_checkpoints": 3}
_TRAIN_OBSTACLES_RESIDUAL |= {"eval_freq": 50000, "eval_episodes": 20, **_TRAIN}
_TRAIN_OFF_POLICY = {"checkpoint_freq": 25000, "keep_checkpoints": 2, "eval_freq": 25000}
_TRAIN_OFF_POLICY |= {"eval_episodes": 3, **_TRAIN}

#: config file -> (algo, seed, total_timesteps, kwargs, env, normalize, train)
EXPECTED: dict[str, tuple[str, int, int, dict, dict, dict, dict]] = {
    "main.yaml": (  # study 4's chosen setup for Exoped-v2 (configs/study4/cmaes_context.yaml)
        "cmaes",
        0,
        2048000,
        _CMAES_CONTEXT,
        {**_LEVEL, "n_envs": 64, "residual": ("gait_library", 0.3, None)}
        | {"differ": {"decision": "stride"}},
        {"obs": False, "reward": False, "clip_obs": 10.0, "clip_reward": 10.0},
        {**_TRAIN, "checkpoint_freq": 256000, "keep_checkpoints": 2, "eval_freq": 256000}
        | {"eval_episodes": 10, "eval_at_start": True, "progress_bar": False},
    ),
    "ppo_exoped.yaml": ("ppo", 0, 1000000, _PPO_GSDE, _LEVEL, _NORMALIZE, _TRAIN_STUDY),
    "ppo_exoped_residual.yaml": (
        "ppo",
        0,
        500000,
        _PPO_RESIDUAL,
        {**_LEVEL, "residual": ("constant:step_length=0.8,clearance=0.1,step_time=1.2", 0.3, 0.05)},
        _NORMALIZE,
        {**_TRAIN_OBSTACLES_RESIDUAL, "eval_freq": 25000, "eval_episodes": 3},
    ),
    "ppo_exoped_stride.yaml": (
        "ppo",
        0,
        500000,
        _PPO_GSDE,
        {**_LEVEL, "differ": {"parameter_updates": "stride"}},
        _NORMALIZE,
        {**_TRAIN_STUDY, "checkpoint_freq": 100000, "keep_checkpoints": 6, "eval_episodes": 20},
    ),
    "ppo_obstacles.yaml": ("ppo", 0, 1000000, _PPO_GSDE, _OBSTACLES, _NORMALIZE, _TRAIN_STUDY),
    "ppo_obstacles_residual.yaml": (
        "ppo",
        1,
        999424,
        _PPO_RESIDUAL,
        {**_OBSTACLES, "residual": _ON_OBSTACLE_AWARE},
        _NORMALIZE,
        _TRAIN_OBSTACLES_RESIDUAL,
    ),
    "ppo_obstacles_residual_trips.yaml": (
        "ppo",
        1,
        999424,
        _PPO_RESIDUAL,
        {**_OBSTACLES, "residual": _ON_OBSTACLE_AWARE, "differ": {"trip_penalty": 15.0}},
        _NORMALIZE,
        _TRAIN_OBSTACLES_RESIDUAL,
    ),
    "sac_exoped.yaml": ("sac", 0, 500000, _SAC, _OFF_POLICY_ENV, _NORMALIZE_OBS, _TRAIN_OFF_POLICY),
    "smoke.yaml": (
        "ppo",
        0,
        256,
        _SMOKE,
        {**_LEVEL, "n_envs": 2, "vec_env": "dummy", "max_episode_steps": 50, "n_kwargs": 0},
        _NORMALIZE,
        {**_TRAIN, "checkpoint_freq": 128, "keep_checkpoints": 2, "eval_freq": 128}
        | {"eval_episodes": 1, "progress_bar": False, "verbose": 0},
    ),
    "td3_exoped.yaml": ("td3", 0, 500000, _TD3, _OFF_POLICY_ENV, _NORMALIZE_OBS, _TRAIN_OFF_POLICY),
}
#: the pretrained policies: study 4's selected runs (docs/study4/runs/<env id>/<run>/)
PRETRAINED = ("Exoped-v2", "ExopedObstacles-v2")


# --- comparison ------------------------------------------------------------------------------
def _plain(value: Any) -> Any:
    """Constructor values in comparable form: classes by name, noise as (class, mean, sigma)."""
    if isinstance(value, type):
        return value.__name__
    if type(value).__name__.endswith("ActionNoise"):
        return (type(value).__name__, value._mu.tolist(), value._sigma.tolist())
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _typed(kwargs: dict[str, Any]) -> dict[str, tuple[str, Any]]:
    """``{name: (type name, value)}``: 1 and 1.0 differ, as they may for SB3."""
    return {k: (type(v).__name__, v) for k, v in kwargs.items()}


def _effective(algo: str, kwargs: dict[str, Any]) -> dict[str, tuple[str, Any]]:
    """What the constructor works with: its defaults updated by ``kwargs``."""
    parameters = constructor_parameters(algo)  # with those passed on through **kwargs
    assert set(kwargs) <= set(parameters), set(kwargs) - set(parameters)
    defaults = {n: p.default for n, p in parameters.items() if p.default is not p.empty}
    return _typed({**defaults, **kwargs})


def _load(name: str):
    path = CONFIGS / name
    if name == "main.yaml":
        job = load_job(path)
        settings = job.train.overrides
        return load_config(CONFIGS / job.train.config, settings=settings, check_env=False)
    return load_config(path, check_env=False)


def _check(config, expected: tuple) -> None:
    algo, seed, total, kwargs, env, normalize, train = expected
    assert (config.algo, config.seed, config.total_timesteps) == (algo, seed, total)
    got = _plain(algorithm_kwargs(config, n_actions=3))
    assert _effective(algo, got) == _effective(algo, kwargs)
    e = config.env
    residual = None if e.residual is None else tuple(e.residual.model_dump().values())
    assert (e.id, e.n_envs, e.vec_env, e.max_episode_steps, residual) == (
        env["id"],
        env["n_envs"],
        env["vec_env"],
        env["max_episode_steps"],
        env["residual"],
    )
    defaults = {n: p.default for n, p in env_parameters(e.id).items() if n != "render_mode"}
    full = resolved_env_kwargs(e.id, e.kwargs)
    assert full == {**defaults, **env["differ"]}
    # every kwarg of the kwargs file (render_mode too), or in a run folder all but render_mode
    assert len(e.kwargs) == (len(full) if env["n_kwargs"] is None else env["n_kwargs"])
    assert all(full[k] == v for k, v in e.kwargs.items() if k != "render_mode")
    assert config.normalize.model_dump() == normalize
    if "gamma" in kwargs:  # VecNormalize's discount (the searches have neither)
        assert config.hyperparams.gamma == kwargs["gamma"]
    assert _typed(config.train.model_dump()) == _typed(train)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_shipped_configs_resolve_as_before(name):
    _check(_load(name), EXPECTED[name])


def test_every_shipped_config_is_in_the_table():
    assert {p.name for p in CONFIGS.glob("*.yaml")} == set(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_the_written_run_config_reloads_to_the_same_run(name, tmp_path):
    """config.yaml of a run folder (every default spelled out) gives the same run again."""
    config = _load(name)
    path = tmp_path / "config.yaml"
    path.write_text(dump_yaml(resolved(config)))
    again = with_env_kwargs(config_from_dict(load_yaml(path)))
    assert _plain(algorithm_kwargs(again, 3)) == _plain(algorithm_kwargs(config, 3))
    assert resolved(again) == resolved(config)


@pytest.mark.parametrize("env_id", PRETRAINED)
def test_each_pretrained_policy_is_a_study_run_of_a_shipped_config(env_id):
    """``policies/pretrained/<id>/`` holds the model and config of the study run its
    provenance names, and that config is the shipped study config with the settings of the
    run's command."""
    import json
    import shlex

    folder = ROOT / "policies" / "pretrained" / env_id
    provenance = json.loads((folder / "provenance.json").read_text())
    run = ROOT / provenance["runs"] / provenance["run"]
    assert (folder / "config.yaml").read_text() == (run / "config.yaml").read_text()
    assert (folder / "model.zip").read_bytes() == (run / "best_model.zip").read_bytes()
    words = shlex.split((run / "command.txt").read_text())
    source = ROOT / words[words.index("--config") + 1]
    overrides = [words[i + 1] for i, w in enumerate(words) if w == "--set"]
    shipped = with_env_kwargs(config_from_dict(load_yaml(folder / "config.yaml")))
    assert resolved(shipped) == resolved(load_config(source, overrides))
