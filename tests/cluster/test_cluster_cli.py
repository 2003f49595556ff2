"""exoped-study's command line: its subcommands and the report over a folder of runs."""

from __future__ import annotations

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
