"""RL Baselines3 Zoo (the optional extra ``zoo``) trains on the Exoped envs: docs/rl_zoo.md."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from torch import nn

ROOT = Path(__file__).resolve().parents[2]
ZOO_CONFIG = ROOT / "configs" / "zoo" / "ppo.yml"
PROJECT_CONFIGS = {
    "Exoped-v2": ROOT / "configs" / "ppo_exoped.yaml",
    "ExopedObstacles-v2": ROOT / "configs" / "ppo_obstacles.yaml",
}


@pytest.mark.parametrize("env_id", sorted(PROJECT_CONFIGS))
def test_zoo_hyperparameters_match_the_project_ppo_config(env_id):
    zoo = yaml.safe_load(ZOO_CONFIG.read_text())[env_id]
    project = yaml.safe_load(PROJECT_CONFIGS[env_id].read_text())
    assert project["algo"] == "ppo" and project["env"]["id"] == env_id
    assert zoo["n_envs"] == project["env"]["n_envs"]
    assert zoo["policy"] == "MlpPolicy"
    for name, value in project["hyperparams"].items():
        assert zoo[name] == value, name
    # `normalize: true` is VecNormalize on observations and rewards, default clips of 10.
    norm = project["normalize"]
    assert zoo["normalize"] is True
    assert norm["obs"] and norm["reward"] and norm["clip_obs"] == norm["clip_reward"] == 10.0
    # The zoo evaluates policy_kwargs as Python with `nn` (torch.nn) in scope.
    policy_kwargs = eval(zoo["policy_kwargs"], {"nn": nn})
    policy = project["policy"]
    assert policy_kwargs == {
        "log_std_init": policy["log_std_init"],
        "activation_fn": {"tanh": nn.Tanh}[policy["activation_fn"]],
        "net_arch": policy["net_arch"],
    }


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_zoo_train_command_saves_a_model(tmp_path):
    pytest.importorskip("rl_zoo3")
    logs = tmp_path / "logs"
    done = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "Exoped-v2"]
        + ["--gym-packages", "exoped_env", "-conf", str(ZOO_CONFIG)]
        + ["-n", "256", "--eval-freq", "-1", "--seed", "0", "--device", "cpu"]
        + ["--num-threads", "1", "--log-folder", str(logs)]
        # 2 envs x 128 steps: one PPO rollout of 256 steps, minibatches of 64.
        + ["--hyperparams", "n_envs:2", "n_steps:128", "batch_size:64"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-4000:]
    run = logs / "ppo" / "Exoped-v2_1"
    assert (run / "Exoped-v2.zip").is_file(), sorted(p.name for p in run.iterdir())
    assert (run / "Exoped-v2" / "vecnormalize.pkl").is_file()
    assert "Using 2 environments" in done.stdout

    from stable_baselines3 import PPO

    model = PPO.load(run / "Exoped-v2.zip", device="cpu")
    assert model.n_envs == 2 and model.n_steps == 128 and model.batch_size == 64
    assert model.use_sde and model.sde_sample_freq == 50 and model.gamma == 0.995
    assert model.policy_kwargs["log_std_init"] == -3.5
    assert model.policy_kwargs["activation_fn"] is nn.Tanh
    assert model.policy_kwargs["net_arch"] == {"pi": [128, 128], "vf": [128, 128]}
