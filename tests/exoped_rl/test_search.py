"""The paired search (exoped_rl.search): pairing, bit-for-bit populations, the zero residual,
the ARS step on a known optimum, and a run killed mid-generation resumed to the same end."""

import numpy as np
import pytest
from stable_baselines3.common.callbacks import BaseCallback

from exoped_rl.config import config_from_dict
from exoped_rl.config.validation import ConfigError
from exoped_rl.search import PairedARS, PairedCMAES, ars_step, exoped_vec_env, paired_returns
from exoped_rl.train.algorithms import make_vec_env
from exoped_rl.train.training import TrainingInterrupted, resume, train
from exoped_rl.train.vec_env import ExopedVecEnv
from policies import make_baseline

TICKS = 150  # episodes of 3 s: a few strides each


def _config(n_directions=1, episodes=2, algo="ars", **overrides):
    hyperparams = {"n_directions": n_directions, "episodes": episodes, "noise_std": 0.3}
    if algo == "cmaes":  # a population of the same size
        hyperparams = {"popsize": 2 * n_directions, "episodes": episodes, "sigma0": 0.3}
    data = {
        "algo": algo,
        "total_timesteps": 4 * 2 * n_directions * episodes * TICKS,
        "seed": 3,
        "env": {
            "id": "Exoped-v2",
            "n_envs": 2 * n_directions * episodes,
            "max_episode_steps": TICKS,
            "kwargs": {"decision": "stride"},
            "residual": {"base": "gait_library", "scale": 0.3},
        },
        "normalize": {"obs": False, "reward": False},
        "hyperparams": hyperparams,
        "train": {"eval_freq": 0, "checkpoint_freq": 10**6, "progress_bar": False, "verbose": 0},
    }
    data.update(overrides)
    return config_from_dict(data)


def _model(config):
    venv = make_vec_env(config, seed=config.seed)
    return PairedARS("MlpPolicy", venv, seed=config.seed, **_hp(config))


def _hp(config):
    hp = config.hyperparams
    return {"n_directions": hp.n_directions, "episodes": hp.episodes, "noise_std": hp.noise_std}


def _thetas(model, n, scale=0.3, seed=0):
    return scale * np.random.default_rng(seed).standard_normal((n, model.policy.n_params))


def test_a_candidate_and_its_mirror_walk_the_same_episodes():
    config = _config(n_directions=1, episodes=2)
    model = _model(config)
    seen = []
    batch = exoped_vec_env(model.env)

    def first_tick():
        if not seen:  # after the first tick: the patients and the commands drawn at reset
            core = batch.venv.core
            command = core.tasks["command"]
            seen.append((core.patients.height.copy(), core.patients.mass.copy()))
            seen.append((command.speed_command.copy(), command.next_command.copy()))
        return True

    returns, _ = paired_returns(model.env, model.policy, _thetas(model, 2), [11, 12], first_tick)
    (height, mass), (speed, next_draw) = seen
    # rows: candidate 0 on episodes 11, 12, then its mirror on 11, 12
    for episode in (height, mass, speed, next_draw):
        assert np.array_equal(episode[:2], episode[2:])
    assert height[0] != height[1]
    assert returns.shape == (2, 2) and not np.array_equal(returns[0], returns[1])


def test_a_population_returns_what_each_candidate_returns_alone():
    config = _config(n_directions=1, episodes=2)
    model = _model(config)
    thetas = _thetas(model, 2)
    together, _ = paired_returns(model.env, model.policy, thetas, [5, 6])
    alone_env = make_vec_env(config, seed=0, n_envs=2)
    for c in range(2):
        alone, _ = paired_returns(alone_env, model.policy, thetas[c : c + 1], [5, 6])
        assert np.array_equal(alone[0], together[c]), c


def test_the_zero_residual_is_the_gait_library_bit_for_bit():
    config = _config(n_directions=1, episodes=2)
    model = _model(config)
    zero = np.zeros((2, model.policy.n_params))
    returns, _ = paired_returns(model.env, model.policy, zero, [7, 8])
    # the library alone on the tick interface, the same episodes
    venv = ExopedVecEnv("Exoped-v2", 2, {}, TICKS)
    venv.seed_each([7, 8])
    obs = venv.reset()
    library = make_baseline("gait_library", venv)
    total, running, start = np.zeros(2), np.ones(2, dtype=bool), np.ones(2, dtype=bool)
    while running.any():
        action, _ = library.predict(obs, episode_start=start)
        obs, reward, done, _ = venv.step(action)
        total += np.where(running, reward.astype(np.float64), 0.0)
        running &= ~done
        start = done
    assert np.array_equal(returns[0], total) and np.array_equal(returns[1], total)


def test_the_ars_step_climbs_to_a_known_optimum():
    # a tiny problem: the return -|theta - optimum|^2, evaluated exactly per candidate
    optimum = np.array([0.7, -0.4, 0.2])
    theta, rng = np.zeros(3), np.random.default_rng(0)
    for _ in range(300):
        directions = rng.standard_normal((4, 3))

        def value(t):
            return -((t - optimum) ** 2).sum(axis=-1)

        plus, minus = value(theta + 0.05 * directions), value(theta - 0.05 * directions)
        theta, _ = ars_step(theta, directions, plus, minus, n_top=2, alpha=0.02)
    assert np.abs(theta - optimum).max() < 0.02


def test_configs_of_the_paired_search_name_what_does_not_fit():
    with pytest.raises(ConfigError, match=r"env.n_envs must be 2 \* hyperparams.n_directions"):
        _config(env={"n_envs": 5, "kwargs": {"decision": "stride"}, "residual": {}})
    with pytest.raises(ConfigError, match="env.kwargs.decision must be 'stride'"):
        _config(env={"n_envs": 4, "residual": {}})
    with pytest.raises(ConfigError, match="normalize must be disabled"):
        _config(normalize={})
    with pytest.raises(ConfigError, match="hyperparams.n_top must be <="):
        _config(hyperparams={"n_directions": 1, "episodes": 2, "n_top": 2})
    with pytest.raises(ConfigError, match=r"hyperparams.popsize \(2\) \* hyperparams.episodes"):
        _config(algo="cmaes", env={"n_envs": 5, "kwargs": {"decision": "stride"}, "residual": {}})


def test_features_choose_the_policy_s_columns_and_unknown_ones_are_named():
    config = _config(n_directions=1, episodes=2)
    venv = make_vec_env(config, seed=0)
    model = PairedARS(
        "MlpPolicy", venv, n_directions=1, episodes=2, features=["speed_command", "pilot_height"]
    )
    structure = exoped_vec_env(venv).venv.observation_structure
    expected = [structure["speed_command"].index.start, structure["pilot_height"].index.start]
    assert model.policy.columns == expected and model.policy.weights.shape == (3, 2)
    with pytest.raises(ValueError, match=r"features \['no_such'\] are not observed"):
        PairedARS("MlpPolicy", venv, n_directions=1, episodes=2, features=["no_such"])


class _StopAt(BaseCallback):
    """Ctrl-C at env step ``at`` (inside a generation)."""

    def __init__(self, at):
        super().__init__()
        self.at = at

    def _on_step(self):
        if self.num_timesteps >= self.at:
            raise KeyboardInterrupt
        return True


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ars", "cmaes"])
def test_a_run_killed_mid_generation_resumes_to_the_unkilled_result(tmp_path, algo):
    config = _config(n_directions=1, episodes=2, algo=algo)
    cls = {"ars": PairedARS, "cmaes": PairedCMAES}[algo]
    whole = train(config, tmp_path / "whole", command=["test"])
    generation = 2 * 2 * TICKS  # env steps of one generation (no episode ends early)
    with pytest.raises(TrainingInterrupted):
        train(config, tmp_path / "killed", command=["test"], callbacks=[_StopAt(generation + 99)])
    (killed,) = (tmp_path / "killed").iterdir()
    resumed = resume(killed, command=["test"])
    a = cls.load(whole.run_dir / "final_model.zip", device="cpu")
    b = cls.load(resumed.run_dir / "final_model.zip", device="cpu")
    assert a.generation == b.generation >= 3
    assert np.array_equal(a.policy.flat(), b.policy.flat())
    assert np.array_equal(a.policy.obs_mean.numpy(), b.policy.obs_mean.numpy())
    assert not np.array_equal(a.policy.flat(), np.zeros(a.policy.n_params))


@pytest.mark.slow
def test_a_trained_run_evaluates_as_its_candidate_walked(tmp_path):
    # the run folder through the evaluation's loading (per-stride holding, the residual over
    # its baseline) returns what the search's own rollout of the same parameters returns
    from exoped_rl.agents.loading import resolve_policy
    from exoped_rl.evaluate.episodes import run_episodes
    from exoped_rl.evaluate.evaluation import policy_on
    from exoped_rl.train.envs import make_env

    config = _config(n_directions=1, episodes=2, total_timesteps=2 * 2 * 2 * TICKS)
    run = train(config, tmp_path, command=["test"])
    env = make_env("Exoped-v2", {}, TICKS)
    loaded = resolve_policy(str(run.run_dir), env, "Exoped-v2", which="final")
    assert loaded.kind == "model" and loaded.residual.base == "gait_library"
    results = run_episodes(
        "Exoped-v2",
        {},
        None,
        [21, 22],
        max_episode_steps=TICKS,
        make_policy=lambda venv: policy_on(loaded, loaded.policy, venv),
    )
    model = PairedARS.load(run.run_dir / "final_model.zip", device="cpu")
    alone = make_vec_env(config, seed=0, n_envs=2)
    returns, _ = paired_returns(alone, model.policy, model.policy.flat()[None], [21, 22])
    walked = [r.metrics["return"] for r in results]
    # the same ticks; SB3's VecEnv hands rewards over as float32 (relative rounding 6e-8 a
    # tick, 150 ticks of rewards below 10): within 1e-4 of each other, not bit for bit
    assert walked == pytest.approx(returns[0].tolist(), abs=1e-4, rel=0)


def test_the_labels_replay_the_hindsight_search_s_best_episode():
    from exoped_rl.gaits.ceiling import hindsight_search
    from exoped_rl.search.from_search import stride_labels

    kwargs = {"max_episode_ticks": TICKS}
    found = hindsight_search(
        "Exoped-v2", 5, population=8, iterations=2, elite=2, scale=0.3, env_kwargs=kwargs
    )
    obs, offsets, total = stride_labels("Exoped-v2", {}, "gait_library", 5, found.best_offsets,
                                        0.3, TICKS)  # fmt: skip
    assert total == found.best_return  # the same strides, offsets and episode
    assert len(obs) == len(offsets) >= 2
    np.testing.assert_array_equal(offsets, found.best_offsets[: len(offsets)])


@pytest.mark.slow
def test_learning_from_search_fits_the_policy_before_the_first_generation(tmp_path):
    config = _config(n_directions=1, episodes=2, total_timesteps=1)
    model = _model(config)
    model.init, model.init_episodes, model.initialised = "search", 1, False
    model.learn(1)  # the fit, then one generation
    assert model.generation == 1 and model.initialised
    assert not np.array_equal(model.policy.flat(), np.zeros(model.policy.n_params))
