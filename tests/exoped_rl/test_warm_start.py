"""The off-policy start repairs (exoped_rl.train.warm_start): a warm-up on the base, the actor's
initial std, the actor staged after the critic; configs name what does not apply."""

import copy

import numpy as np
import pytest
import torch

from exoped_rl.config import config_from_dict
from exoped_rl.config.validation import ConfigError
from exoped_rl.train.algorithms import build_model, make_vec_env


def _config(**hyperparams):
    return config_from_dict(
        {
            "algo": "sac",
            "total_timesteps": 200,
            "env": {
                "id": "Exoped-v2",
                "n_envs": 2,
                "max_episode_steps": 100,
                "residual": {"base": "gait_library", "scale": 0.3},
            },
            "hyperparams": {"learning_starts": 40, "batch_size": 16, "buffer_size": 1000}
            | hyperparams,
            "train": {"progress_bar": False, "verbose": 0},
        }
    )


def _model(config):
    return build_model(config, make_vec_env(config, seed=0), None)


def test_the_warm_up_walks_the_base_with_small_noise_instead_of_uniform_actions():
    warm = _model(_config(warmup="base", warmup_std=0.05))
    warm.learn(40)  # the warm-up only
    actions = warm.replay_buffer.actions[: warm.replay_buffer.pos].reshape(-1, 3)
    assert len(actions) == 40 and abs(actions.mean()) < 0.02 and 0.03 < actions.std() < 0.07
    plain = _model(_config())
    plain.learn(40)
    uniform = plain.replay_buffer.actions[: plain.replay_buffer.pos].reshape(-1, 3)
    assert uniform.std() > 0.4  # SB3's warm-up: uniform over [-1, 1]


def test_the_actor_starts_at_the_initial_std():
    model = _model(_config(initial_std=0.1))
    obs = torch.as_tensor(model.env.reset(), dtype=torch.float32)
    _, log_std, _ = model.policy.actor.get_action_dist_params(obs)
    np.testing.assert_allclose(log_std.exp().detach().numpy(), 0.1, rtol=1e-6)


def test_the_actor_waits_for_the_critic():
    model = _model(_config(actor_delay=10_000, learning_starts=20, train_freq=1))
    actor, critic = (copy.deepcopy(m.state_dict()) for m in (model.actor, model.critic))
    model.learn(60)
    assert model._n_updates > 0
    assert all(torch.equal(v, model.actor.state_dict()[k]) for k, v in actor.items())
    assert not all(torch.equal(v, model.critic.state_dict()[k]) for k, v in critic.items())


def test_the_repairs_belong_to_the_off_policy_learners():
    with pytest.raises(ConfigError, match="hyperparams.actor_delay applies to the off-policy"):
        config_from_dict({"algo": "ppo", "total_timesteps": 10, "hyperparams": {"actor_delay": 5}})
    with pytest.raises(ConfigError, match="initial_std does not apply to td3"):
        config_from_dict(
            {"algo": "td3", "total_timesteps": 10, "hyperparams": {"initial_std": 0.1}}
        )
