"""The stride interface (decision="stride"): one env step per stride of the gait."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import exoped_env  # noqa: F401
from exoped_env.sim.strides import aggregate_of
from policies import make_baseline

SEED = 21
KW = dict(pilot_height_range=(1.55, 1.95))


class _Random:
    """A policy of uniform random actions, one per call."""

    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)

    def predict(self, obs, deterministic=True):
        return self.rng.uniform(-1, 1, 3).astype(np.float32), None


def _policy(name, env):
    return _Random(5) if name == "random" else make_baseline(name, env.unwrapped)


def _ticks_held(name, max_ticks):
    """The tick interface, the policy asked at each stride's first tick only and its action
    held: per stride, the tick rewards' sum, the reward terms' sums, the tick count."""
    env = gym.make("Exoped-v2", max_episode_ticks=max_ticks, **KW)
    policy = _policy(name, env)
    obs, _ = env.reset(seed=SEED)
    core = env.unwrapped.core
    strides, start, ended = [], None, False
    while not ended:
        if start is None or core.gait.stride[0] != start:
            action = policy.predict(obs, deterministic=True)[0]
            start = core.gait.stride[0]
            strides.append({"reward": 0.0, "ticks": 0, "terms": {}, "last": None})
        obs, reward, terminated, truncated, info = env.step(action)
        row = strides[-1]
        row["reward"] += reward
        row["ticks"] += 1
        for key, value in info.items():
            if key.startswith("reward_"):
                row["terms"][key] = row["terms"].get(key, 0.0) + value
        row["last"] = (obs.copy(), terminated, truncated, info)
        ended = terminated or truncated
    env.close()
    return strides


@pytest.mark.parametrize("name", ["gait_library", "random"])
def test_a_stride_step_sums_the_ticks_of_its_stride(name):
    max_ticks = 600
    ticks = _ticks_held(name, max_ticks)
    env = gym.make("Exoped-v2", decision="stride", max_episode_ticks=max_ticks, **KW)
    policy = _policy(name, env)
    obs, _ = env.reset(seed=SEED)
    episode_return, tick_return = 0.0, 0.0
    for k, row in enumerate(ticks):
        action = policy.predict(obs, deterministic=True)[0]
        obs, reward, terminated, truncated, info = env.step(action)
        last_obs, last_term, last_trunc, last_info = row["last"]
        # the same additions in the same order: exact
        assert reward == row["reward"], k
        assert info["ticks"] == row["ticks"]
        for key, value in row["terms"].items():
            assert info[key] == value, key
        np.testing.assert_array_equal(obs, last_obs)
        assert (terminated, truncated) == (last_term, last_trunc)
        assert info["x_position"] == last_info["x_position"]  # a state: its last value
        assert info["stride"] == last_info["stride"]
        episode_return += reward
        tick_return += row["reward"]
    assert terminated or truncated
    assert len(ticks) >= 5
    # the episode's sum: strides summed first, then the episode; the same numbers added in
    # another grouping differ by rounding only (|return| < 1e3, < 100 terms: 1e-10 is ample)
    assert episode_return == pytest.approx(sum(r["reward"] for r in ticks), abs=1e-10)
    env.close()


def test_the_stride_interface_truncates_at_the_tick_limit_in_mid_stride():
    env = gym.make("Exoped-v2", decision="stride", max_episode_ticks=130, pilot_height=1.75)
    env.reset(seed=0)
    total, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, info = env.step(np.array([0.0, 0.0, 1.0], np.float32))
        assert not terminated
        total += info["ticks"]
    assert total == 130
    env.close()


def test_a_fall_ends_the_stride_step_at_once():
    # a pelvis that must stay above 0.99 of its standing height falls within the first stride
    env = gym.make("Exoped-v2", decision="stride", fall_height=0.99, pilot_height=1.75)
    env.reset(seed=0)
    _, _, terminated, truncated, info = env.step(np.array([1.0, 1.0, 1.0], np.float32))
    assert terminated and not truncated
    ticks = gym.make("Exoped-v2", fall_height=0.99, pilot_height=1.75)
    ticks.reset(seed=0)
    n = 0
    while not ticks.step(np.array([1.0, 1.0, 1.0], np.float32))[2]:
        n += 1
    assert info["ticks"] == n + 1 and info["fallen"]


def test_stride_info_combines_each_key_as_aggregates_say():
    assert aggregate_of("reward_progress") == "sum"
    assert aggregate_of("winding_temperature") == "max"
    assert aggregate_of("torque_limit") == "min"
    assert aggregate_of("x_position") == "last"
    env = gym.make("Exoped-v2", pilot_height=1.75)
    senv = gym.make("Exoped-v2", decision="stride", pilot_height=1.75)
    env.reset(seed=3)
    senv.reset(seed=3)
    a = np.array([0.3, -0.2, -0.4], np.float32)
    _, _, _, _, sinfo = senv.step(a)
    infos = [env.step(a)[4] for _ in range(sinfo["ticks"])]
    np.testing.assert_array_equal(
        sinfo["winding_temperature"], np.max([i["winding_temperature"] for i in infos], axis=0)
    )
    np.testing.assert_array_equal(
        sinfo["torque_limit"], np.min([i["torque_limit"] for i in infos], axis=0)
    )
    # a mean: the sum over ticks (in tick order) divided by the count
    power = 0.0
    for i in infos:
        power += i["electrical_power"]
    assert sinfo["electrical_power"] == power / len(infos)
    squares = 0.0
    for i in infos:
        squares += i["tracking_error"] ** 2
    assert sinfo["tracking_error"] == np.sqrt(squares / len(infos))
    assert sinfo["fallen"] is False or sinfo["fallen"] == any(i["fallen"] for i in infos)


def test_a_batch_of_different_step_times_equals_its_single_envs():
    """Each env runs its own stride; env i equals a single env reset with seed s + i, through
    falls, truncations and autoresets (NEXT_STEP)."""
    n, steps = 4, 20
    kw = dict(decision="stride", max_episode_ticks=260, fall_height=0.985, **KW)
    rng = np.random.default_rng(2)
    actions = rng.uniform(-1, 1, (steps, n, 3)).astype(np.float32)
    actions[:, 0, 2], actions[:, 1, 2] = -1.0, 1.0  # the shortest and the longest step time
    venv = gym.make_vec("Exoped-v2", num_envs=n, vectorization_mode="vector_entry_point", **kw)
    venv.reset(seed=40)
    rows = [venv.step(actions[k]) for k in range(steps)]
    venv.close()
    ends = {"terminated": 0, "truncated": 0}
    for i in range(n):
        env = gym.make("Exoped-v2", **kw)
        env.reset(seed=40 + i)
        restart = False
        for k in range(steps):
            obs, reward, terminated, truncated, infos = rows[k]
            if restart:  # the vector env's NEXT_STEP: reset, no step, reward 0
                single_obs, _ = env.reset()
                assert reward[i] == 0.0 and not infos["_ticks"][i]
                np.testing.assert_array_equal(obs[i], single_obs)
                restart = False
                continue
            single = env.step(actions[k, i])
            np.testing.assert_array_equal(obs[i], single[0])
            assert (reward[i], terminated[i], truncated[i]) == single[1:4], (i, k)
            assert infos["ticks"][i] == single[4]["ticks"]
            if terminated[i] or truncated[i]:
                ends["terminated" if terminated[i] else "truncated"] += 1
                restart = True
        env.close()
    assert ends["terminated"] >= 1 and ends["truncated"] >= 1, ends


def test_the_stride_interface_passes_gymnasiums_and_sb3s_checkers():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("Exoped-v2", decision="stride", max_episode_ticks=200).unwrapped
    check_env(env, skip_render_check=True)
    sb3_check_env(gym.make("Exoped-v2", decision="stride", max_episode_ticks=200).unwrapped)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"decision": "strides"}, "decision"), ({"max_episode_ticks": 0}, "max_episode_ticks")],
)
def test_bad_decision_arguments_name_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make("Exoped-v2", **kwargs)
    with pytest.raises(ValueError, match=name):
        gym.make_vec("Exoped-v2", num_envs=2, vectorization_mode="vector_entry_point", **kwargs)


class _Linear:
    """A deterministic stand-in for a trained model: a fixed linear map of the observation."""

    def __init__(self, n_obs):
        self.w = np.random.default_rng(3).normal(0.0, 0.3, (n_obs, 3))

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.tanh(np.asarray(obs) @ self.w).astype(np.float32), state


def test_a_stride_policy_on_the_tick_interface_runs_the_stride_interfaces_ticks():
    """PerStride asks the policy at each stride's first tick and holds its action: a tick
    env then runs what the stride env runs, stride for stride, across episodes."""
    from exoped_rl.agents.stride_policy import PerStride

    kw = dict(max_episode_ticks=150, **KW)
    stride = gym.make("Exoped-v2", decision="stride", **kw)
    ticks = gym.make("Exoped-v2", **kw)
    model = _Linear(stride.observation_space.shape[0])
    held = PerStride(model, ticks)
    obs_s, _ = stride.reset(seed=70)
    obs_t, _ = ticks.reset(seed=70)
    episodes = 0
    for _ in range(24):
        obs_s, reward_s, term_s, trunc_s, info_s = stride.step(model.predict(obs_s)[0])
        reward_t = 0.0
        for _ in range(info_s["ticks"]):
            obs_t, r, term_t, trunc_t, _ = ticks.step(held.predict(obs_t)[0])
            reward_t += r
        assert reward_t == reward_s
        np.testing.assert_array_equal(obs_t, obs_s)
        assert (term_t, trunc_t) == (term_s, trunc_s)
        if term_s or trunc_s:
            episodes += 1
            obs_s, _ = stride.reset()
            obs_t, _ = ticks.reset()
    assert episodes >= 2


def test_a_stride_policy_evaluates_on_the_plain_env_with_its_stride_return(
    tmp_path, tiny_stride_run
):
    """evaluate() runs a run trained per stride on the tick interface through PerStride: its
    episode returns are those of the stride interface (the same ticks, summed in another
    grouping: equal to 1e-9 for returns below 1e3)."""
    from exoped_rl.agents.loading import load_model
    from exoped_rl.evaluate.evaluation import evaluate

    run = tiny_stride_run()
    result = evaluate([str(run)], "Exoped-v2", 2, tmp_path / "eval", plots=False)
    assert result.results["env_kwargs"].get("decision", "tick") == "tick"
    entry = result.results["policies"][0]
    # the stride interface, both episodes side by side as the evaluation runs them (a model
    # acts on a batch of observations, whose rows may differ in the last bits from one)
    n = len(entry["episodes"])
    venv = gym.make_vec(
        "Exoped-v2", num_envs=n, vectorization_mode="vector_entry_point", decision="stride"
    )
    model = load_model(run / "best_model.zip", venv.single_observation_space.shape)
    obs, _ = venv.reset(seed=0)
    total, live = np.zeros(n), np.ones(n, dtype=bool)
    while live.any():
        obs, reward, terminated, truncated, _ = venv.step(model.predict(obs)[0])
        total[live] += reward[live]
        live &= ~(terminated | truncated)
    for k, episode in enumerate(entry["episodes"]):
        assert episode["metrics"]["return"] == pytest.approx(total[k], abs=1e-9)


def test_sb3s_vec_env_steps_strides_and_reports_the_ticks():
    from exoped_rl.train.vec_env import ExopedVecEnv

    venv = ExopedVecEnv("Exoped-v2", 3, {"decision": "stride", "max_episode_ticks": 120})
    venv.seed(4)
    venv.reset()
    ticks = np.zeros(3)
    dones = 0
    for _ in range(8):
        _, _, done, infos = venv.step(np.zeros((3, 3), dtype=np.float32))
        ticks += [info["ticks"] for info in infos]
        dones += int(done.sum())
        for d, info in zip(done, infos, strict=True):
            if d:
                assert info["TimeLimit.truncated"] and "terminal_observation" in info
    assert dones >= 3 and ticks.min() > 120
    venv.close()
