"""Tests of exoped_rl.config: strict YAML configs, overrides, env kwargs, shipped configs."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest
import yaml

from exoped_rl import config as cfg
from exoped_rl.config import config_from_dict, load_config
from exoped_rl.config.env_kwargs import env_parameters
from exoped_rl.config.hyperparams import OWN_HYPERPARAMS, SET_BY_TRAINING, hyperparams_model
from exoped_rl.config.sources import dump_yaml
from exoped_rl.config.validation import ConfigError

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
TRAINING_CONFIGS = sorted(p for p in CONFIGS.glob("*.yaml") if p.name != "main.yaml")

MINIMAL = {"algo": "ppo", "total_timesteps": 1000}


def _write(tmp_path: Path, data: object, name: str = "c.yaml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def _error(data: dict) -> str:
    with pytest.raises(ConfigError) as info:
        config_from_dict(data)
    return str(info.value)


# --- shipped configs ------------------------------------------------------------------------


@pytest.mark.parametrize("path", TRAINING_CONFIGS, ids=lambda p: p.name)
def test_shipped_training_configs_validate(path):
    config = load_config(path)  # builds the env once, too
    assert config.algo in ("ppo", "sac", "td3", "tqc", "crossq")
    assert config.env.id in ("Exoped-v2", "ExopedObstacles-v2")


def test_the_requested_configs_exist():
    names = {p.name for p in CONFIGS.glob("*.yaml")}
    assert {
        "ppo_exoped.yaml",
        "ppo_obstacles.yaml",
        "sac_exoped.yaml",
        "smoke.yaml",
        "main.yaml",
    } <= names


def test_main_job_config_validates():
    from exoped_rl.studies.job import load_job

    job = load_job(CONFIGS / "main.yaml")
    config = load_config(CONFIGS / job.train.config, settings=job.train.overrides)
    assert config.total_timesteps == job.train.overrides["total_timesteps"]
    assert job.evaluate.policies, "the main job compares against baselines"


# --- strictness -----------------------------------------------------------------------------


def test_minimal_config_gets_defaults():
    config = config_from_dict(MINIMAL)
    assert config.seed == 0
    assert config.env.id == "Exoped-v2"
    assert isinstance(config.hyperparams, hyperparams_model("ppo"))
    assert config.hyperparams.gamma == 0.99


def test_unknown_top_level_key_is_named_with_a_suggestion():
    message = _error({**MINIMAL, "total_timestep": 5})
    assert message.startswith("total_timestep: unknown key")
    assert "did you mean 'total_timesteps'" in message


def test_unknown_nested_key_is_named_by_its_path():
    message = _error({**MINIMAL, "hyperparams": {"learning_rat": 1e-3}})
    assert message.startswith("hyperparams.learning_rat: unknown key")
    assert "learning_rate" in message


def test_hyperparams_are_checked_against_the_chosen_algorithm():
    # gae_lambda is PPO's, not SAC's
    message = _error({"algo": "sac", "total_timesteps": 10, "hyperparams": {"gae_lambda": 0.9}})
    assert message.startswith("hyperparams.gae_lambda: unknown key")


@pytest.mark.parametrize(
    "data, expected",
    [
        ({"hyperparams": {"n_steps": "many"}}, "hyperparams.n_steps must be an integer"),
        ({"hyperparams": {"gamma": 1.5}}, "hyperparams.gamma must be in (0, 1], got 1.5"),
        ({"hyperparams": {"gamma": 0.0}}, "hyperparams.gamma must be in (0, 1]"),
        ({"hyperparams": {"learning_rate": -1e-4}}, "hyperparams.learning_rate must be in"),
        ({"env": {"n_envs": True}}, "env.n_envs must be an integer, got True"),
        ({"env": {"n_envs": 0}}, "env.n_envs must be in [1, 1024], got 0"),
        (
            {"env": {"vec_env": "threads"}},
            "env.vec_env must be one of 'batched', 'subproc', 'dummy'",
        ),
        ({"normalize": {"obs": "yes please"}}, "normalize.obs must be true or false"),
        ({"policy": {"net_arch": [64, 0]}}, "policy.net_arch[1] must be >= 1, got 0"),
        ({"policy": {"net_arch": "big"}}, "policy.net_arch must be"),
        ({"total_timesteps": 0}, "total_timesteps must be >= 1, got 0"),
        ({"total_timesteps": 1.5}, "total_timesteps must be an integer, got 1.5"),
        ({"seed": -1}, "seed must be in [0, 2.14748e+09], got -1"),
        ({"train": {"device": "tpu"}}, "train.device must be one of"),
        ({"env": "Exoped-v2"}, "env must be a mapping"),
    ],
)
def test_wrong_types_and_ranges_name_the_key(data, expected):
    message = _error({**MINIMAL, **data})
    assert expected in message


def test_required_keys():
    assert _error({"total_timesteps": 10}).startswith("algo is required")
    assert _error({"algo": "ppo"}) == "total_timesteps is required"
    assert "algo must be one of 'ppo', 'sac', 'td3'" in _error({**MINIMAL, "algo": "a2c"})


def test_cross_field_checks():
    message = _error({**MINIMAL, "env": {"n_envs": 1}, "hyperparams": {"n_steps": 32}})
    assert "hyperparams.batch_size (64) must be <= hyperparams.n_steps * env.n_envs" in message
    assert "policy.ortho_init does not apply to sac" in _error(
        {"algo": "sac", "total_timesteps": 10, "policy": {"ortho_init": False}}
    )
    assert "policy.net_arch for ppo must have the keys ['pi', 'vf']" in _error(
        {**MINIMAL, "policy": {"net_arch": {"pi": [8], "qf": [8]}}}
    )


@pytest.mark.parametrize("value", ["auto", "auto_0.1", 0.05])
def test_sac_entropy_coefficient_accepts(value):
    config = config_from_dict(
        {"algo": "sac", "total_timesteps": 10, "hyperparams": {"ent_coef": value}}
    )
    assert config.hyperparams.ent_coef == value


@pytest.mark.parametrize("value", ["automatic", 0.0, -1])
def test_sac_entropy_coefficient_rejects(value):
    message = _error({"algo": "sac", "total_timesteps": 10, "hyperparams": {"ent_coef": value}})
    assert "hyperparams.ent_coef" in message


def test_gradient_steps_zero_is_rejected():
    message = _error({"algo": "td3", "total_timesteps": 10, "hyperparams": {"gradient_steps": 0}})
    assert "hyperparams.gradient_steps" in message


def test_schema_fields_are_constructor_arguments_of_sb3():
    """Every hyperparameter and policy key we accept is a real SB3 argument, and every
    constructor argument is accepted, set by the training code or a Python object."""
    from sb3_contrib.crossq.policies import CrossQPolicy
    from sb3_contrib.tqc.policies import TQCPolicy
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy
    from stable_baselines3.td3.policies import TD3Policy

    from exoped_rl.config import hyperparams as hp
    from exoped_rl.config.learners import learner

    for algo, policy in (
        ("ppo", ActorCriticPolicy),
        ("sac", SACPolicy),
        ("td3", TD3Policy),
        ("tqc", TQCPolicy),
        ("crossq", CrossQPolicy),
    ):
        accepted = set(hp.constructor_parameters(algo))
        ours = set(hyperparams_model(algo).model_fields) - set(OWN_HYPERPARAMS)
        assert set(learner(algo).hyperparams) <= ours <= accepted, algo
        python_only = accepted - ours - set(SET_BY_TRAINING)
        assert python_only == {"rollout_buffer_class", "replay_buffer_class"} & accepted, algo
        policy_args = set(inspect.signature(policy.__init__).parameters)
        assert {*learner(algo).policy_keys, "net_arch", "activation_fn"} <= policy_args, algo


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3", "tqc", "crossq"])
def test_unset_hyperparameters_are_sb3s_defaults(algo):
    from exoped_rl.config.learners import algorithm_class
    from exoped_rl.train.algorithms import algorithm_kwargs

    config = config_from_dict({"algo": algo, "total_timesteps": 10, "env": {"n_envs": 64}})
    defaults = {
        name: p.default
        for name, p in inspect.signature(algorithm_class(algo).__init__).parameters.items()
        if name not in SET_BY_TRAINING and p.default is not p.empty
    }
    kwargs = algorithm_kwargs(config, n_actions=3)
    assert kwargs.pop("policy_kwargs") == {}
    assert kwargs == {k: v for k, v in defaults.items() if k in kwargs}
    assert set(defaults) - set(kwargs) <= {"rollout_buffer_class", "replay_buffer_class"}
    if algo == "ppo":  # not the values of the former schema (1024, 256)
        assert (kwargs["n_steps"], kwargs["batch_size"]) == (2048, 64)


@pytest.mark.parametrize(
    "name, where",
    [
        ("seed", "use the top-level seed"),
        ("device", "use train.device"),
        ("verbose", "use train.verbose"),
        ("policy", "always 'MlpPolicy'"),
        ("policy_kwargs", "the policy section"),
        ("env", "the env section"),
        ("tensorboard_log", "the run folder's tb/"),
    ],
)
def test_keys_the_training_code_sets_are_refused_with_where_they_go(name, where):
    message = _error({**MINIMAL, "hyperparams": {name: 1}})
    assert message.startswith(f"hyperparams.{name}: set by the training code")
    assert where in message


def test_python_only_arguments_are_refused():
    message = _error({**MINIMAL, "hyperparams": {"rollout_buffer_class": "RolloutBuffer"}})
    assert "hyperparams.rollout_buffer_class: takes a Python object" in message


def test_arguments_without_our_range_pass_through_checked_by_their_annotation():
    from exoped_rl.train.algorithms import algorithm_kwargs

    data = {"algo": "sac", "total_timesteps": 10}
    config = config_from_dict(
        {**data, "hyperparams": {"optimize_memory_usage": True, "replay_buffer_kwargs": {}}}
    )
    kwargs = algorithm_kwargs(config, 3)
    assert kwargs["optimize_memory_usage"] is True and kwargs["replay_buffer_kwargs"] == {}
    message = _error({**data, "hyperparams": {"optimize_memory_usage": "yes"}})
    assert message == "hyperparams.optimize_memory_usage must be true or false, got 'yes'"


def test_train_frequency_number_or_pair():
    data = {"algo": "td3", "total_timesteps": 10}
    config = config_from_dict({**data, "hyperparams": {"train_freq": [2, "episode"]}})
    assert config.hyperparams.train_freq == (2, "episode")
    message = _error({**data, "hyperparams": {"train_freq": [2, "epoch"]}})
    assert message == "hyperparams.train_freq[1] must be one of 'step', 'episode', got 'epoch'"
    assert "hyperparams.train_freq must be an integer >= 1 or a pair" in _error(
        {**data, "hyperparams": {"train_freq": "often"}}
    )


def test_learning_rate_schedule_and_action_noise_become_sb3_objects():
    from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise

    from exoped_rl.train.algorithms import LinearSchedule, algorithm_kwargs

    noise = {"kind": "ornstein_uhlenbeck", "sigma": 0.2}
    config = config_from_dict(
        {
            "algo": "td3",
            "total_timesteps": 10,
            "hyperparams": {"lr_schedule": "linear", "learning_rate": 1e-3, "action_noise": noise},
        }
    )
    kwargs = algorithm_kwargs(config, n_actions=3)
    assert isinstance(kwargs["learning_rate"], LinearSchedule)
    assert kwargs["learning_rate"](0.5) == pytest.approx(5e-4)
    assert "lr_schedule" not in kwargs
    assert isinstance(kwargs["action_noise"], OrnsteinUhlenbeckActionNoise)
    assert kwargs["action_noise"]._sigma.tolist() == [0.2, 0.2, 0.2]


# --- YAML -----------------------------------------------------------------------------------


def test_yaml_12_floats_and_integral_floats(tmp_path):
    path = _write(
        tmp_path,
        "algo: ppo\ntotal_timesteps: 1e4\nhyperparams:\n  learning_rate: 3e-4\n",
    )
    config = load_config(path, check_env=False)
    assert config.total_timesteps == 10_000 and isinstance(config.total_timesteps, int)
    assert config.hyperparams.learning_rate == pytest.approx(3e-4)


def test_duplicate_keys_are_errors(tmp_path):
    path = _write(tmp_path, "algo: ppo\ntotal_timesteps: 10\nseed: 1\nseed: 2\n")
    with pytest.raises(ConfigError, match="duplicate key 'seed' \\(line 4\\)"):
        load_config(path, check_env=False)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(_write(tmp_path, "algo: [ppo\n"))
    with pytest.raises(ConfigError, match="must hold a mapping"):
        load_config(_write(tmp_path, "- ppo\n"))


def test_unsafe_yaml_tags_are_refused(tmp_path):
    path = _write(tmp_path, "algo: !!python/object/apply:os.getcwd []\ntotal_timesteps: 1\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(path)


# --- overrides ------------------------------------------------------------------------------


def test_overrides_set_dotted_keys_with_yaml_values(tmp_path):
    path = _write(tmp_path, MINIMAL)
    config = load_config(
        path,
        [
            "hyperparams.gamma=0.98",
            "hyperparams.learning_rate=1e-4",
            "policy.net_arch=[32, 16]",
            "env.kwargs.fall_penalty=20",
            "train.progress_bar=false",
            "seed=7",
        ],
    )
    assert config.hyperparams.gamma == 0.98
    assert config.hyperparams.learning_rate == pytest.approx(1e-4)
    assert config.policy.net_arch == (32, 16)
    assert config.env.kwargs == {"fall_penalty": 20}
    assert config.train.progress_bar is False
    assert config.seed == 7


def test_override_values_are_never_evaluated(tmp_path):
    path = _write(tmp_path, MINIMAL)
    with pytest.raises(ConfigError) as info:
        load_config(path, ["seed=__import__('os').getcwd()"], check_env=False)
    assert "seed must be an integer, got \"__import__('os').getcwd()\"" in str(info.value)


@pytest.mark.parametrize(
    "override, expected",
    [
        ("gamma", "override must be KEY=VALUE"),
        ("=3", "override must be KEY=VALUE"),
        ("hyper params.gamma=1", "override must be KEY=VALUE"),
        ("algo.x=1", "override algo.x: algo is not a section"),
        ("hyperparams.gama=0.9", "hyperparams.gama: unknown key"),
        ("policy.net_arch=[1, 2", "override policy.net_arch: cannot parse value"),
    ],
)
def test_bad_overrides(tmp_path, override, expected):
    path = _write(tmp_path, MINIMAL)
    with pytest.raises(ConfigError) as info:
        load_config(path, [override], check_env=False)
    assert expected in str(info.value)


# --- env kwargs -----------------------------------------------------------------------------


def test_env_kwargs_names_come_from_the_constructor_signature():
    names = set(env_parameters("ExopedObstacles-v2"))
    assert {"n_obstacles", "trip_penalty"} <= names  # the subclass's own
    assert {"fall_penalty", "kp", "render_mode"} <= names  # the base's, through **kwargs
    assert "n_obstacles" not in env_parameters("Exoped-v2")


def test_unknown_env_kwarg_is_named_before_training(tmp_path):
    path = _write(tmp_path, {**MINIMAL, "env": {"kwargs": {"fall_penalt": 1.0}}})
    with pytest.raises(ConfigError) as info:
        load_config(path)
    message = str(info.value)
    assert message.startswith("env.kwargs.fall_penalt: Exoped-v2 has no argument")
    assert "did you mean 'fall_penalty'" in message
    path = _write(tmp_path, {**MINIMAL, "env": {"kwargs": {"n_obstacles": 3}}})
    with pytest.raises(ConfigError, match="env.kwargs.n_obstacles: Exoped-v2 has no argument"):
        load_config(path)


def test_bad_env_kwarg_value_fails_with_the_envs_message(tmp_path):
    path = _write(tmp_path, {**MINIMAL, "env": {"kwargs": {"fall_penalty": -1.0}}})
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value).startswith("env.kwargs: fall_penalty must be in")


def test_unknown_env_id(tmp_path):
    path = _write(tmp_path, {**MINIMAL, "env": {"id": "Exoped-v9"}})
    with pytest.raises(ConfigError, match="env.id: unknown environment 'Exoped-v9'"):
        load_config(path)


def test_env_kwargs_file_is_relative_to_the_config_and_inline_wins(tmp_path):
    (tmp_path / "env").mkdir()
    _write(tmp_path / "env", {"fall_penalty": 20.0, "kp": 3000.0}, "exoped.yaml")
    path = _write(
        tmp_path,
        {**MINIMAL, "env": {"kwargs_file": "env/exoped.yaml", "kwargs": {"kp": 3500.0}}},
    )
    config = load_config(path)
    assert config.env.kwargs == {"fall_penalty": 20.0, "kp": 3500.0}


def test_env_kwargs_file_errors_name_the_file(tmp_path):
    path = _write(tmp_path, {**MINIMAL, "env": {"kwargs_file": "missing.yaml"}})
    with pytest.raises(ConfigError, match="env.kwargs_file: .*missing.yaml not found"):
        load_config(path)
    _write(tmp_path, {"kpp": 1.0}, "bad.yaml")
    path = _write(tmp_path, {**MINIMAL, "env": {"kwargs_file": "bad.yaml"}})
    with pytest.raises(ConfigError, match="bad.yaml: kpp: Exoped-v2 has no argument 'kpp'"):
        load_config(path)


def test_env_kwargs_lists_become_tuples_where_the_default_is_one(tmp_path):
    path = _write(tmp_path, {**MINIMAL, "env": {"kwargs": {"step_length_range": [0.0, 0.7]}}})
    assert load_config(path).env.kwargs["step_length_range"] == (0.0, 0.7)


def test_resolved_config_spells_out_every_env_kwarg_and_reloads_identically(tmp_path):
    config = load_config(CONFIGS / "ppo_obstacles.yaml")
    data = cfg.resolved(config)
    kwargs = data["env"]["kwargs"]
    assert set(kwargs) == set(env_parameters("ExopedObstacles-v2")) - {"render_mode"}
    assert data["env"]["kwargs_file"] is None
    path = _write(tmp_path, dump_yaml(data))
    again = load_config(path)
    assert cfg.resolved(again) == data
    assert again.hyperparams == config.hyperparams and again.policy == config.policy
