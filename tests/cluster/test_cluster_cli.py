"""exoped-study's command line: its subcommands and the report over a folder of runs."""

from __future__ import annotations

import os

import pytest

import exoped_rl.studies.heldout
from exoped_rl.cli.study import main


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["heldout", "--runs", "R", "--out", "O", "--episodes", "3"], ("R", "O", 3)),
        (["heldout", "--runs=R", "--out=O", "--env", "Exoped-v2"], ("R", "O", 100)),
    ],
)
def test_heldout_is_the_test_of_a_folder_of_runs(monkeypatch, tmp_path, argv, expected):
    seen = []

    def report_runs(runs, out, episodes, seed, env_ids, baselines):
        seen.append((str(runs), str(out), episodes))
        (tmp_path / "results.md").write_text("table\n")

    monkeypatch.setattr(exoped_rl.studies.heldout, "report_runs", report_runs)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "O").mkdir()
    (tmp_path / "O" / "results.md").write_text("table\n")
    assert main(argv) == 0
    assert seen == [expected]


def test_heldout_needs_runs_or_restate():
    with pytest.raises(SystemExit) as stop:
        main(["heldout", "--out", "O"])
    assert stop.value.code == 2


def test_a_bad_study_file_exits_1_naming_the_key(tmp_path, capsys):
    path = tmp_path / "study.yaml"
    path.write_text("name: x\nout: o\nconfigs: [smoke.yaml]\nseeds: [0]\nbudget: {steps: 5}\n")
    assert main(["run", str(path)]) == 1
    assert "budget.steps: unknown key" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["run"], ["tune"], ["run", "x.yaml", "--adress", "auto"]])
def test_a_bad_command_line_exits_2(argv):
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2


def test_node_help_names_ray_start(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["node", "--help"])
    assert stop.value.code == 0
    assert "ray start" in capsys.readouterr().out


def test_a_report_walks_again_only_what_changed(tmp_path):
    """The key of a task's test episodes: the same for the same files, seeds and baselines;
    another when a run's selected model, the test seeds or the baselines change."""
    from exoped_rl.studies.cluster.run import episodes_key

    runs = []
    for name in ("r0", "r1"):
        run = tmp_path / name
        run.mkdir()
        (run / "config.yaml").write_text(f"seed: {name}\n")
        (run / "best_model.zip").write_bytes(b"model " + name.encode())
        runs.append(run)
    key = episodes_key("Exoped-v2", runs, ["gait_library"], range(2_000_000, 2_000_002), 100)
    assert key == episodes_key(
        "Exoped-v2", runs, ["gait_library"], range(2_000_000, 2_000_002), 100
    )
    assert key != episodes_key(
        "Exoped-v2", runs, ["gait_library"], range(2_000_000, 2_000_003), 100
    )
    assert key != episodes_key("Exoped-v2", runs, ["scaling"], range(2_000_000, 2_000_002), 100)
    assert key != episodes_key(
        "Exoped-v2", runs, ["gait_library"], range(2_000_000, 2_000_002), None
    )
    (runs[1] / "best_model.zip").write_bytes(b"a better model")
    assert key != episodes_key(
        "Exoped-v2", runs, ["gait_library"], range(2_000_000, 2_000_002), 100
    )


def test_a_local_instance_is_set_up_for_loopback(monkeypatch):
    from exoped_rl.studies.cluster.connection import LOCAL_ONLY, prepare

    monkeypatch.delenv(LOCAL_ONLY, raising=False)
    monkeypatch.setenv("RAY_USAGE_STATS_ENABLED", "0")
    prepare(None)
    assert os.environ[LOCAL_ONLY] == "0"


@pytest.mark.parametrize("env_id", ["Exoped-v2", "ExopedObstacles-v2"])
def test_pretrained_ships_what_policies_pretrained_holds(monkeypatch, tmp_path, env_id):
    """``exoped-study pretrained`` over study 4's runs and report writes the shipped
    ``policies/pretrained/<env id>/`` again, file for file."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    monkeypatch.chdir(root)  # the provenance's paths are relative to the checkout
    argv = ["pretrained", "--runs", f"docs/study4/runs/{env_id}"]
    argv += ["--study", f"docs/study4/report/{env_id}", "--out", str(tmp_path)]
    assert main(argv) == 0
    shipped = root / "policies" / "pretrained" / env_id
    names = sorted(p.name for p in shipped.iterdir())
    assert sorted(p.name for p in (tmp_path / env_id).iterdir()) == names
    for name in names:
        assert (tmp_path / env_id / name).read_bytes() == (shipped / name).read_bytes(), name


def test_reward_terms_prints_each_term_per_policy(capsys):
    argv = ["reward-terms", "zero", "gait_library", "--episodes", "2"]
    assert main([*argv, "--kwarg", "max_episode_steps=20"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == ["zero", "gait_library"]
    assert all("tracking" in line and "return" in line and "falls" in line for line in lines)
