"""exoped-study's command line: its subcommands and the report over a folder of runs."""

from __future__ import annotations

import os

import pytest

import exoped_rl.study
from exoped_rl.cli.study import main


@pytest.mark.parametrize(
    "argv",
    [
        ["--runs", "R", "--out", "O", "--episodes", "3"],  # as before the subcommands
        ["report", "--runs", "R", "--out", "O", "--episodes", "3"],
        ["report", "--runs=R", "--out", "O", "--episodes", "3"],
    ],
)
def test_the_report_over_run_folders_is_exoped_rl_study(monkeypatch, argv):
    seen = []
    monkeypatch.setattr(exoped_rl.study, "main", lambda args: seen.append(list(args)) or 0)
    assert main(argv) == 0
    assert seen == [argv[1:] if argv[0] == "report" else argv]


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
    from exoped_rl.cluster.run import episodes_key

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
    from exoped_rl.cluster.connection import LOCAL_ONLY, prepare

    monkeypatch.delenv(LOCAL_ONLY, raising=False)
    monkeypatch.setenv("RAY_USAGE_STATS_ENABLED", "0")
    prepare(None)
    assert os.environ[LOCAL_ONLY] == "0"
