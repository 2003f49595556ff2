"""The study and sweep files: validation, the grid, the overrides (no Ray, no training)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from exoped_rl.config.validation import ConfigError
from exoped_rl.studies.cluster.config import grid, load_study, load_sweep, study_overrides

ROOT = Path(__file__).resolve().parents[2]
SMOKE = str(ROOT / "configs" / "smoke.yaml")


def study_data(**changes) -> dict:
    data = {
        "name": "t",
        "out": "study",
        "configs": [SMOKE, {"name": "slow", "config": SMOKE, "set": ["hyperparams.n_epochs=1"]}],
        "envs": ["Exoped-v2"],
        "seeds": [0, 1],
        "budget": {"total_timesteps": 2048},
        "validation": {"seed": 1_000_000, "episodes": 2},
        "test": {"seed": 2_000_000, "episodes": 3},
    }
    data.update(changes)
    return data


def sweep_data(**changes) -> dict:
    data = {
        "name": "s",
        "out": "sweep",
        "config": SMOKE,
        "budget": {"total_timesteps": 1024},
        "validation": {"seed": 1_000_000, "episodes": 1},
        "space": {
            "hyperparams.learning_rate": {"loguniform": [1e-5, 1e-3]},
            "hyperparams.n_epochs": {"randint": [1, 3]},
            "policy.activation_fn": {"choice": ["tanh", "relu"]},
        },
        "trials": 4,
        "scheduler": {"grace_period": 256},
    }
    data.update(changes)
    return data


def write(tmp_path: Path, data: dict, name: str = "file.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_grid_is_configs_by_envs_by_seeds_with_the_study_settings(tmp_path):
    study = load_study(write(tmp_path, study_data()), out=tmp_path / "here")
    points = grid(study)
    assert [p.name for p in points] == [
        "smoke_Exoped-v2_s0",
        "smoke_Exoped-v2_s1",
        "slow_Exoped-v2_s0",
        "slow_Exoped-v2_s1",
    ]
    assert study.out == str((tmp_path / "here").resolve())
    slow = points[2]
    assert slow.config == SMOKE
    assert slow.overrides[0] == "hyperparams.n_epochs=1"  # the entry's own first
    assert {"seed=0", "env.id=Exoped-v2", "total_timesteps=2048"} <= set(slow.overrides)
    assert {"train.eval_seed=1000000", "train.eval_episodes=2"} <= set(slow.overrides)
    assert "train.torch_threads=1" in slow.overrides


def test_relative_config_paths_are_beside_the_file_or_shipped(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "mine.yaml").write_text(Path(SMOKE).read_text())
    data = study_data(configs=["sub/mine.yaml", "smoke.yaml"], out="rel")
    study = load_study(write(tmp_path, data))
    assert [c.config for c in study.configs] == [str(tmp_path / "sub" / "mine.yaml"), SMOKE]
    assert [c.label for c in study.configs] == ["mine", "smoke"]
    assert Path(study.out) == Path.cwd() / "rel"  # out: relative to the working folder


def test_time_limit_and_threads_become_train_py_overrides(tmp_path):
    data = study_data(budget={"total_timesteps": 4096, "time_limit": 30}, resources={"cpus": 2})
    study = load_study(write(tmp_path, data))
    assert "train.time_limit=30.0" in study_overrides(study)
    assert "train.torch_threads=2" in study_overrides(study)  # threads default: the CPUs
    assert study.resources.n_threads == 2


def test_the_shipped_example_study_and_sweep_load():
    study = load_study(ROOT / "configs" / "studies" / "tiny.yaml")
    assert len(grid(study)) == 4
    sweep = load_sweep(ROOT / "configs" / "studies" / "tiny_sweep.yaml")
    assert sweep.trials == 4
    level = load_study(ROOT / "configs" / "studies" / "study3_level.yaml")
    points = grid(level)  # each run's training config checked with the study's overrides
    assert [p.seed for p in points] == [0, 1, 2, 3, 4] and level.test.episodes == 100
    assert {p.env_id for p in points} == {"Exoped-v2"}


def test_study3s_pilots_and_runs_are_study_files():
    """The pilots and runs of study 3 (once scripts of their own) are study files of the one
    scheduler: each task's changes of the configs are the entries' overrides."""
    studies = ROOT / "configs" / "studies"
    pilot = grid(load_study(studies / "study3_pilot_level.yaml"))
    assert [p.label for p in pilot] == [
        "ppo_stride",
        "sac_stride_residual",
        "ppo_stride_residual",
        "ppo_tick_residual",
        "tqc_stride_residual",
        "crossq_stride_residual",
    ]
    obstacles = grid(load_study(studies / "study3_pilot_obstacles.yaml"))
    for p in obstacles:
        assert "env.kwargs_file=../env/exoped_obstacles.yaml" in p.overrides
        assert ("env.residual.base=obstacle_aware" in p.overrides) == ("residual" in p.label)
    walk = {p.label: p for p in grid(load_study(studies / "study3_pilot_walk_test.yaml"))}
    assert "train.eval_freq=1000" in walk["tqc_stride_residual"].overrides
    assert "train.eval_freq=3072" in walk["ppo_stride_residual"].overrides
    assert all("train.eval_episodes=5" in p.overrides for p in walk.values())
    runs = grid(load_study(studies / "study3_walk_test.yaml"))
    assert [p.seed for p in runs] == [0, 1, 2, 3, 4]
    assert {p.label for p in runs} == {"tqc_stride_residual_distance"}
    assert "env.kwargs.heat_weight=0" in runs[0].overrides


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"seedz": [0]}, "seedz: unknown key (did you mean 'seeds'?)"),
        ({"budget": {"total_timesteps": 10, "steps": 1}}, "budget.steps: unknown key"),
        ({"resources": {"cpu": 1}}, "resources.cpu: unknown key (did you mean 'cpus'?)"),
        ({"seeds": []}, "seeds"),
        ({"seeds": [0, 1, 0]}, "seeds: each value once, got [0] repeated"),
        ({"seeds": [-1]}, "seeds[0] must be in [0, 2.14748e+09], got -1"),
        ({"seeds": [1.5]}, "seeds[0] must be an integer, got 1.5"),
        ({"seeds": [1_000_001]}, "training seed 1000001 is one of the validation seeds"),
        (
            {"validation": {"seed": 1_999_999, "episodes": 5}},
            "validation seeds 1999999-2000003 overlap the test seeds 2000000-2000002",
        ),
        ({"validation": {"seed": 5}}, "validation.episodes is required"),
        ({"budget": {"total_timesteps": 0}}, "budget.total_timesteps must be >= 1, got 0"),
        ({"resources": {"cpus": 0}}, "resources.cpus must be > 0"),
        ({"retries": -1}, "retries must be in [0, 100], got -1"),
        ({"configs": [SMOKE, SMOKE]}, "labels must differ, got ['smoke'] twice"),
        ({"configs": ["nowhere.yaml"]}, "configs[0].config: config file nowhere.yaml not found"),
        (
            {"configs": [{"config": SMOKE, "set": ["seed=3"]}]},
            "configs[0].set: seed is set by the study",
        ),
        (
            {"configs": [{"config": SMOKE, "set": ["hyperparams.gama=0.9"]}]},
            "hyperparams.gama: unknown key (did you mean 'gamma'?)",
        ),
        ({"budget": {"total_timesteps": 64}}, "train.eval_freq (128) exceeds budget"),
        ({"name": "a b"}, "name must be letters, digits, '_' or '-', got 'a b'"),
    ],
)
def test_a_bad_study_fails_naming_the_key(tmp_path, changes, message):
    with pytest.raises(ConfigError) as error:
        load_study(write(tmp_path, study_data(**changes)))
    assert message in str(error.value)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"trails": 4}, "trails: unknown key (did you mean 'trials'?)"),
        (
            {"space": {"hyperparams.gamma": {"uniform": [0.9, 0.99], "choice": [0.9]}}},
            "exactly one of uniform, loguniform, randint, choice",
        ),
        ({"space": {"hyperparams.gamma": {"uniform": [0.99, 0.9]}}}, "low < high"),
        ({"space": {"hyperparams.learning_rate": {"loguniform": [0.0, 1.0]}}}, "low > 0"),
        ({"space": {"seed": {"randint": [0, 9]}}}, "space.seed: the sweep sets seed itself"),
        (
            {"space": {"hyperparams.gama": {"uniform": [0.9, 0.99]}}},
            "hyperparams.gama: unknown key (did you mean 'gamma'?)",
        ),
        ({"space": {"hyperparams.gamma": {"uniform": [0.5, 1.5]}}}, "hyperparams.gamma must be"),
        ({"space": {}}, "space"),
        ({"scheduler": {"grace_period": 4096}}, "scheduler.grace_period (4096) must be <="),
        ({"test": {"seed": 1_000_000, "episodes": 10}}, "overlap the test seeds"),
        (
            {"budget": {"total_timesteps": 100}, "scheduler": {"grace_period": 50}},
            "train.eval_freq (128) must be in (0,",
        ),
    ],
)
def test_a_bad_sweep_fails_naming_the_key(tmp_path, changes, message):
    with pytest.raises(ConfigError) as error:
        load_sweep(write(tmp_path, sweep_data(**changes)))
    assert message in str(error.value)


def test_the_sweep_samplers_become_tune_domains(tmp_path):
    pytest.importorskip("ray.tune")
    from exoped_rl.studies.cluster.tune import search_space

    sweep = load_sweep(write(tmp_path, sweep_data()))
    space = search_space(sweep.space)
    assert space["hyperparams.n_epochs"].lower == 1
    assert space["hyperparams.n_epochs"].upper == 4  # randint's high end included
    assert space["hyperparams.learning_rate"].lower == pytest.approx(1e-5)
    assert space["policy.activation_fn"].categories == ["tanh", "relu"]


def test_keep_copies_the_finished_runs_small_outputs(tmp_path, monkeypatch):
    """``exoped-study keep``: each finished run of the grid into <into>/<env id>/<label>_s<seed>/,
    only ``KEPT`` of it, the command's paths relative to the working folder; unfinished runs
    are not kept."""
    from exoped_rl.cli.study import main
    from exoped_rl.studies.keep import KEPT

    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, study_data(seeds=[0, 1]))
    study = load_study(path)
    for seed, state in ((0, "complete"), (1, "running")):
        run = Path(study.out) / "runs" / "smoke" / f"Exoped-v2_ppo_s{seed}_x"
        (run / "eval").mkdir(parents=True)
        (run / "checkpoints").mkdir()
        (run / "config.yaml").write_text(yaml.safe_dump({"env": {"id": "Exoped-v2"}, "seed": seed}))
        status = {"state": state, "num_timesteps": 2048, "total_timesteps": 2048}
        (run / "status.json").write_text(json.dumps(status))
        (run / "command.txt").write_text(f"{tmp_path}/train.py --config x\n")
        (run / "best_model.zip").write_bytes(b"model")
        (run / "eval" / "curve.csv").write_text("step\n")
        (run / "replay_buffer.pkl").write_bytes(b"large")
    assert main(["keep", str(path), "--into", "kept"]) == 0
    kept = tmp_path / "kept" / "Exoped-v2"
    assert [p.name for p in kept.iterdir()] == ["smoke_s0"]
    files = {p.relative_to(kept / "smoke_s0").as_posix() for p in kept.rglob("*") if p.is_file()}
    assert files == {
        "config.yaml",
        "status.json",
        "command.txt",
        "best_model.zip",
        "eval/curve.csv",
    }
    assert files <= set(KEPT)
    assert (kept / "smoke_s0" / "command.txt").read_text() == "train.py --config x\n"
