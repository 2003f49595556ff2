"""exoped_rl.gaits.ceiling: a hindsight search per episode over per-stride offsets on a base."""

import gymnasium as gym
import numpy as np
import pytest

import exoped_env  # noqa: F401
from exoped_rl.gaits.ceiling import episode_returns, hindsight_search
from policies import make_baseline

KW = dict(max_episode_ticks=150)


def test_every_env_replays_the_same_episode_and_zero_offsets_are_the_base():
    venv = gym.make_vec(
        "Exoped-v2", num_envs=3, vectorization_mode="vector_entry_point", decision="stride", **KW
    )
    base = make_baseline("gait_library", venv)
    returns = episode_returns(venv, base, np.zeros((3, 10, 3)), seed=5, scale=1.0)
    venv.close()
    assert returns[0] == returns[1] == returns[2]
    env = gym.make("Exoped-v2", decision="stride", **KW)
    single = make_baseline("gait_library", env)
    obs, _ = env.reset(seed=5)
    total, done, start = 0.0, False, True
    while not done:
        action, _ = single.predict(obs, episode_start=np.array([start]))
        start = False
        obs, reward, terminated, truncated, _ = env.step(action)
        total += reward
        done = terminated or truncated
    assert total == returns[0]


def test_the_search_never_reports_less_than_its_base():
    result = hindsight_search(
        "Exoped-v2", 5, population=4, iterations=2, elite=2, strides=6, env_kwargs=KW
    )
    assert result.episodes == 8
    assert result.best_return >= result.base_return
    assert result.curve == sorted(result.curve)
    assert result.best_offsets.shape == (6, 3)


@pytest.mark.parametrize(("key", "value"), [("population", 1), ("elite", 9), ("scale", 0.0)])
def test_bad_search_arguments_name_the_parameter(key, value):
    with pytest.raises(ValueError, match=key):
        hindsight_search("Exoped-v2", 0, **{"population": 8, key: value})


def test_the_fine_librarys_return_for_a_command_is_the_episode_return_under_it():
    """The return computed from a command-free episode for command v is the return of the
    same gait in an env whose command is held at v (the same ticks; the terms summed in
    another order: 1e-9 for returns below 1e3)."""
    from exoped_rl.gaits.gait_library import returns_by_command

    gait, v, ticks = (0.6, 0.06, 1.0), 0.2, 300
    returns, speeds, walked = returns_by_command(1.75, [gait], [0.15, v], ticks)
    env = gym.make(
        "Exoped-v2",
        pilot_height=1.75,
        pilot_mass=24.0 * 1.75**2,
        speed_command_range=(v, v),
        stop_probability=0.0,
        reset_noise_scale=0.0,
    )
    env.reset(seed=0)
    action = env.unwrapped.action_map.to_action(walked[0], env.unwrapped.step_length_scale)
    total = sum(env.step(action)[1] for _ in range(ticks))
    assert returns[0, 1] == pytest.approx(total, abs=1e-9)
    assert returns[0, 0] != returns[0, 1] and speeds[0] > 0.1


def test_the_fine_library_keeps_the_best_gait_of_each_band():
    from exoped_rl.gaits import gait_library

    gaits = [(0.6, 0.06, 1.0), (0.3, 0.06, 2.0)]
    library = gait_library.build(ticks=150, gaits=gaits)
    assert len(library["gaits"]) == 7 and len(library["gaits"][0]) == 10  # a stop, 9 speeds
    row = library["gaits"][0]
    returns, _, _ = gait_library.returns_by_command(
        sum(library["height_bands"][0]) / 2, gaits, gait_library.SPEED_CENTRES, 150
    )
    for j, chosen in enumerate(row):
        assert chosen["return"] == returns[:, j].max()


def test_obstacle_aware_walks_over_another_library_file(tmp_path):
    """``obstacle_aware:library=FILE`` takes its nominal gaits from FILE (the finer library
    on the obstacle task); ``library`` with another ``over`` is refused, naming both."""
    import json

    from exoped_rl.gaits import gait_library

    path = tmp_path / "library.json"
    path.write_text(json.dumps(gait_library.build(ticks=60, gaits=[(0.5, 0.06, 1.2)])))
    env = gym.make("ExopedObstacles-v2")
    aware = make_baseline(f"obstacle_aware:library={path}", env)
    from policies.libraries import load_gait_library

    assert aware._inner.gaits.shape == (7, 10, 3)  # the finer library, not the shipped 3 x 3
    np.testing.assert_array_equal(aware._inner.gaits, load_gait_library(str(path)).gaits)
    with pytest.raises(ValueError, match=r"library applies to over='gait_library'.*scaling"):
        make_baseline(f"obstacle_aware:over=scaling,library={path}", env)


def test_the_ceiling_table_puts_the_learner_beside_the_stored_gaits(tmp_path):
    """``exoped-gaits ceiling --table``: mean, min and max return over the searched episodes of
    each stored-gait policy, the search and the study's learner (mean of runs, best run)."""
    import json

    from exoped_rl.gaits.ceiling_report import table

    (tmp_path / "Exoped-v2_hindsight.csv").write_text(
        "seed,best_return\n2000000,12.0\n2000001,14.0\n"
    )
    (tmp_path / "Exoped-v2_baselines.csv").write_text(
        "policy,seed,return\ngait_library,2000000,10.0\ngait_library,2000001,11.0\n"
        "scaling,2000000,1.0\n"  # not on every searched episode: left out
    )
    returns = (9.0, 13.0)
    runs = [
        [{"seed": 2000000 + i, "metrics": {"return": r + shift}} for i, r in enumerate(returns)]
        for shift in (0.0, 2.0)
    ]
    study = tmp_path / "study.json"
    task = {"learner": "CMAES", "episodes": {"CMAES": runs}}
    study.write_text(json.dumps({"tasks": {"Exoped-v2": task}}))
    assert table("Exoped-v2", tmp_path, study) == "\n".join(
        [
            "Exoped-v2, test episodes 2000000-2000001 (2):",
            "",
            "| policy | mean return | min | max |",
            "|---|---|---|---|",
            "| gait_library | 10.5 | 10.0 | 11.0 |",
            "| hindsight search (best per episode) | 13.0 | 12.0 | 14.0 |",
            "| CMAES, mean of 2 runs | 12.0 | 10.0 | 14.0 |",
            "| CMAES, best run on these episodes | 13.0 | 11.0 | 15.0 |",
        ]
    )
