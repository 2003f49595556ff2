"""Tests of exoped_rl.config.learners: a learner registered here (a stub subclass of PPO) is
accepted by configs, trained through ``exoped_rl.train.training``, resumed, and loaded back by
``exoped_rl.agents.loading`` by its name; the registry's own rules; recognising saved files."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest
from stable_baselines3 import PPO

import exoped_env  # noqa: F401 (registers the ids)
from exoped_rl.agents.loading import detect_algorithm, load_model, resolve_policy
from exoped_rl.config import config_from_dict, load_config
from exoped_rl.config.hyperparams import hyperparams_model
from exoped_rl.config.learners import (
    Learner,
    algorithm_class,
    at_least,
    float_in,
    learner,
    learners,
    recognise,
    register,
    unregister,
)
from exoped_rl.config.validation import ConfigError
from exoped_rl.train.training import resume, train

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "configs" / "smoke.yaml"
BUILT_IN = ("ppo", "sac", "td3", "tqc", "crossq", "ars", "cmaes")


class StubPPO(PPO):
    """PPO with a hyperparameter of its own (kept and saved, not used); PPO's other
    arguments pass through ``**kwargs``, so a config may set them too."""

    def __init__(
        self,
        policy: Any,
        env: Any,
        stub_gain: float = 1.0,
        n_steps: int = 2048,
        batch_size: int = 64,
        n_epochs: int = 10,
        **kwargs: Any,
    ) -> None:
        super().__init__(
            policy, env, n_steps=n_steps, batch_size=batch_size, n_epochs=n_epochs, **kwargs
        )
        self.stub_gain = stub_gain


class NoGammaPPO(PPO):
    """PPO whose signature names a few arguments and passes nothing else on (no gamma)."""

    def __init__(self, policy: Any, env: Any, n_steps: int = 2048, batch_size: int = 64) -> None:
        super().__init__(policy, env, n_steps=n_steps, batch_size=batch_size)


@pytest.fixture
def stub():
    """The stub registered as ``algo: stub`` for one test."""
    entry = register(
        Learner(
            name="stub",
            cls=StubPPO,
            saved_keys=("clip_range", "stub_gain"),  # PPO's and one of its own
            hyperparams={"stub_gain": float_in(0.0, 1.0), "n_steps": at_least(2)},
            policy_keys=("log_std_init",),
            net_arch_keys=("pi", "vf"),
            check=learner("ppo").check,  # PPO's minibatch within a rollout
        )
    )
    yield entry
    unregister("stub")


def _error(data: dict[str, Any]) -> str:
    with pytest.raises(ConfigError) as e:
        config_from_dict(data)
    return str(e.value)


STUB = {"algo": "stub", "total_timesteps": 100, "normalize": {"obs": False, "reward": False}}


def test_a_registered_learner_is_accepted_by_configs(stub):
    config = config_from_dict({**STUB, "hyperparams": {"stub_gain": 0.5, "n_steps": 32}})
    hp = config.hyperparams
    assert type(hp) is hyperparams_model("stub")
    # its constructor's arguments and their defaults, then PPO's that it passes on through
    # **kwargs (PPO's defaults), our own keys beside
    assert (hp.stub_gain, hp.n_steps, hp.batch_size, hp.n_epochs) == (0.5, 32, 64, 10)
    assert (hp.gae_lambda, hp.clip_range) == (0.95, 0.2)
    ppo = set(hyperparams_model("ppo").model_fields)
    assert set(type(hp).model_fields) == ppo | {"stub_gain"}
    assert "'cmaes', 'stub', got 'stubb'" in _error({**STUB, "algo": "stubb"})


@pytest.mark.parametrize(
    "hyperparams, expected",
    [
        ({"stub_gain": 1.5}, "hyperparams.stub_gain must be in [0, 1], got 1.5"),
        ({"stub_gain": "high"}, "hyperparams.stub_gain must be a number, got 'high'"),
        ({"n_steps": 1}, "hyperparams.n_steps must be >= 2, got 1"),
        ({"batch_size": 2.5}, "hyperparams.batch_size must be an integer, got 2.5"),
        ({"gae_lambda": "x"}, "hyperparams.gae_lambda must be a number"),  # through **kwargs
        ({"gae_lambda_": 0.9}, "hyperparams.gae_lambda_: unknown key"),
        ({"n_steps": 8}, "hyperparams.batch_size (64) must be <= hyperparams.n_steps * env.n_envs"),
    ],
)
def test_bad_hyperparameters_of_a_registered_learner_name_the_key_and_range(
    stub, hyperparams, expected
):
    data = {**STUB, "env": {"n_envs": 2}, "hyperparams": hyperparams}
    assert _error(data).startswith(expected)


def test_the_entry_decides_the_policy_keys_and_the_normalisation(stub):
    assert _error({**STUB, "policy": {"ortho_init": False}}) == (
        "policy.ortho_init does not apply to stub"
    )
    message = _error({**STUB, "policy": {"net_arch": {"pi": [8], "qf": [8]}}})
    assert message == "policy.net_arch for stub must have the keys ['pi', 'vf'], got ['pi', 'qf']"
    # VecNormalize discounts with the learner's gamma, which a signature without it lacks
    register(Learner(name="stub_no_gamma", cls=NoGammaPPO, saved_keys=("no_gamma",)))
    try:
        assert _error({**STUB, "algo": "stub_no_gamma", "normalize": {"obs": True}}).startswith(
            "normalize needs the discount hyperparams.gamma, which stub_no_gamma has not"
        )
    finally:
        unregister("stub_no_gamma")
    assert _error({**STUB, "hyperparams": {"warmup": "base"}}) == (
        "hyperparams.warmup applies to the off-policy learners (sac, td3, tqc, crossq), not stub"
    )


@pytest.mark.slow
def test_a_registered_learner_trains_resumes_and_loads_back_by_name(stub, tmp_path):
    overrides = ["algo=stub", "normalize.obs=false", "normalize.reward=false"]
    overrides += ["hyperparams.stub_gain=0.25", "total_timesteps=128"]
    config = load_config(SMOKE, overrides)
    assert config.algo == "stub" and config.hyperparams.stub_gain == 0.25
    run = train(config, tmp_path / "runs", command=["test"])
    assert run.num_timesteps == 128  # one rollout of 64 steps in each of 2 envs
    assert resume(run.run_dir, ["total_timesteps=256"], command=["test"]).num_timesteps == 256

    env = gym.make("Exoped-v2")
    shape = env.observation_space.shape
    model_file = run.run_dir / "final_model.zip"
    # by name: the run's config says stub
    loaded = resolve_policy(str(run.run_dir), env, "Exoped-v2", which="final")
    assert loaded.kind == "model" and loaded.source == str(model_file)
    model = loaded.policy.model
    assert type(model) is StubPPO and model.stub_gain == 0.25 and model.num_timesteps == 256
    assert load_model(model_file, shape, "stub").model.stub_gain == 0.25
    # a bare file: its saved keys tell the stub from PPO
    assert detect_algorithm(model_file) == "stub"
    assert type(load_model(model_file, shape).model) is StubPPO
    action, _ = loaded.policy.predict(env.reset(seed=0)[0])
    assert env.action_space.contains(action)
    env.close()


def test_an_unregistered_learner_is_unknown_again():
    entry = register(Learner(name="stub", cls=StubPPO, saved_keys=("clip_range", "stub_gain")))
    assert learner("stub") is entry and algorithm_class("stub") is StubPPO
    unregister("stub")
    assert tuple(learners()) == BUILT_IN
    assert _error({**STUB, "algo": "stub"}) == (
        "algo must be one of 'ppo', 'sac', 'td3', 'tqc', 'crossq', 'ars', 'cmaes', got 'stub'"
    )
    with pytest.raises(ValueError, match="unknown learner 'stub'; registered: ppo, sac"):
        learner("stub")
    with pytest.raises(ValueError, match="no learner 'stub' is registered"):
        unregister("stub")


@pytest.mark.parametrize(
    "entry, message",
    [
        (Learner(name="ppo", cls=StubPPO, saved_keys=("x",)), "a learner 'ppo' is registered"),
        (Learner(name="new", cls=StubPPO, saved_keys=()), "saved_keys must name at least one"),
        (
            Learner(name="new", cls=StubPPO, saved_keys=("es", "sigma0", "popsize")),
            "saved_keys ['es', 'sigma0', 'popsize'] are 'cmaes''s; its model files could not",
        ),
    ],
)
def test_register_refuses_a_taken_name_and_files_it_could_not_tell_apart(entry, message):
    with pytest.raises(ValueError) as e:
        register(entry)
    assert message in str(e.value)
    assert tuple(learners()) == BUILT_IN


@pytest.mark.parametrize(
    "keys, expected",
    [
        ({"clip_range"}, "ppo"),
        ({"target_entropy"}, "sac"),
        ({"policy_delay"}, "td3"),
        # SAC's key and its own: TQC's include SAC's, CrossQ's SAC's and TD3's
        ({"target_entropy", "top_quantiles_to_drop_per_net"}, "tqc"),
        ({"policy_delay", "target_entropy"}, "crossq"),
        ({"n_directions", "noise_std", "learning_rate"}, "ars"),
        ({"popsize", "sigma0", "es"}, "cmaes"),
        ({"popsize", "sigma0"}, None),  # not all of CMA-ES's keys
        ({"policy_delay", "top_quantiles_to_drop_per_net", "target_entropy"}, None),  # 2 ways
        (set(), None),
    ],
)
def test_saved_keys_recognise_the_built_in_learners(keys, expected):
    found = recognise(dict.fromkeys(keys))
    assert (found and found.name) == expected


def test_the_built_in_learners_and_their_classes():
    from sb3_contrib import TQC, CrossQ
    from stable_baselines3 import SAC, TD3

    from exoped_rl.search import PairedARS, PairedCMAES

    classes = [PPO, SAC, TD3, TQC, CrossQ, PairedARS, PairedCMAES]
    assert [algorithm_class(name) for name in BUILT_IN] == classes
    kinds = {name: entry.kind for name, entry in learners().items()}
    assert kinds == {
        "ppo": "on_policy", "sac": "off_policy", "td3": "off_policy", "tqc": "off_policy",
        "crossq": "off_policy", "ars": "search", "cmaes": "search",
    }  # fmt: skip
