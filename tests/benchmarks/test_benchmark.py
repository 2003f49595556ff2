"""The benchmarks' harness (benchmarks/harness.py), and tiny runs of the two benchmarks."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:  # benchmarks/ is run from the checkout
    sys.path.insert(0, str(ROOT))

from benchmarks import batch, harness, reference  # noqa: E402


def _contender(name, values, calls):
    values = iter(values)

    def measure():
        calls.append(name)
        return next(values)

    return harness.Contender(name, f"{name} described", "u", measure)


def test_interleave_runs_warmup_then_rounds_of_every_contender():
    calls = []
    a = _contender("a", [9.0, 1.0, 2.0, 3.0], calls)
    b = _contender("b", [9.0, 4.0, 5.0, 6.0], calls)
    values = harness.interleave([a, b], repeats=3, warmup=1)
    assert calls == ["a", "b"] * 4  # A B (warm-up), then A B, A B, A B
    assert values == {"a": [1.0, 2.0, 3.0], "b": [4.0, 5.0, 6.0]}
    with pytest.raises(ValueError, match="repeats"):
        harness.interleave([a], repeats=0)


def test_paired_ratio_is_the_median_of_the_per_round_ratios():
    # ratios 2, 3, 10: median 3, where the ratio of the medians would be 6 / 1 = 6
    assert harness.paired_ratio([2.0, 6.0, 10.0], [1.0, 2.0, 1.0]) == 3.0
    assert harness.paired_ratio([4.0, 1.0], [1.0, 1.0]) == 2.5
    with pytest.raises(ValueError, match="equally long"):
        harness.paired_ratio([1.0], [1.0, 2.0])


def test_goals_compare_in_their_direction_and_nan_fails():
    assert harness.Goal("k", "d", 0.8, ">=", 0.8).passed
    assert not harness.Goal("k", "d", 0.79, ">=", 0.8).passed
    assert harness.Goal("k", "d", 20.0, "<=", 20.0).passed
    assert not harness.Goal("k", "d", 20.1, "<=", 20.0).passed
    assert not harness.Goal("k", "d", float("nan"), "<=", 20.0).passed


def test_record_and_report_hold_every_round_and_verdict():
    calls, results = [], {}
    values = harness.record(results, [_contender("a", [5.0, 1.0, 3.0], calls)], 3, 0)
    assert values == {"a": [5.0, 1.0, 3.0]}
    assert results["a"]["median"] == 3.0 and results["a"]["unit"] == "u"
    goal = harness.Goal("k", "a over nothing", 3.0, ">=", 4.0)
    text = harness.format_report(
        {
            "machine": {"cpu": "x"},
            "results": results,
            "goals": [goal._asdict() | {"passed": goal.passed}],
        }
    )
    assert "| a described | 3.0 | u | 5, 1, 3 |" in text
    assert "| a over nothing | 3 | >= 4 | FAIL |" in text


def test_machine_info_names_the_software():
    info = harness.machine_info()
    assert info["logical_cores"] >= 1 and info["versions"]["mujoco"] != "not installed"


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_the_batch_benchmark_measures_every_contender_and_goal(monkeypatch):
    # the wiring of every contender and goal, not their numbers: one PPO rollout of 512 steps
    monkeypatch.setattr(batch, "ROLLOUT", 512)
    sizes = batch.BatchSizes(
        vector_steps=5,
        subproc_steps=5,
        ppo_steps=batch.ROLLOUT,
        repeats=1,
        warmup=0,
        memory_steps=640,
        sim_seconds=0.2,
        stride_seconds=0.2,
    )
    worktrees = set(reference.ROOT.glob(".git/worktrees/*"))
    report = batch.run(sizes, memory=True, reference="HEAD")
    names = {f"{kind}_{n}" for kind in ("vector", "bare", "rtf_vector") for n in batch.SIZES_N}
    names |= {"subproc_exoped", "subproc_walker", "exoped_rtf", "walker_rtf"}
    names |= {f"ppo_batched_{n}" for n in batch.PPO_N_ENVS} | {"ppo_subproc_2"}
    names |= {"tick_interface_32", "stride_interface_32", f"reference_{batch.REFERENCE_N}"}
    assert set(report["results"]) == names
    for name, entry in report["results"].items():
        assert len(entry["values"]) == 1 and entry["median"] > 0, name
    assert {g["key"] for g in report["goals"]} == {
        "vector_vs_bare",
        "vector_vs_bare_64",
        "stride_vs_tick",
        "vector_vs_reference",
        "vector_vs_subproc",
        "vector_vs_walker",
        "ppo_vs_subproc",
        "single_rtf",
        "memory",
    }
    assert report["memory"]["steps"] == 640
    assert set(reference.ROOT.glob(".git/worktrees/*")) == worktrees, "its worktree is removed"


def test_a_reference_that_git_does_not_know_is_refused_by_name():
    with pytest.raises(RuntimeError, match="--reference no-such-commit: git worktree add"):
        reference.ReferenceEnv("no-such-commit", 1, 1, 1)


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_the_stride_benchmark_prints_its_ratio():
    done = subprocess.run(
        [sys.executable, "-m", "benchmarks.strides", "--envs", "4", "--seconds", "0.5"]
        + ["--repeats", "1"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=280,
    )
    assert done.returncode == 0, done.stderr
    assert "median ratio stride/tick" in done.stdout


def test_loop_rate_calls_each_input_in_turn_and_divides_by_the_clock(monkeypatch):
    ticks = iter([10.0, 12.0])  # s: the loop takes 2 s
    monkeypatch.setattr(harness.time, "perf_counter", lambda: next(ticks))
    seen = []
    assert harness.loop_rate(seen.append, [3, 1, 2], per_call=8.0) == 3 * 8.0 / 2.0
    assert seen == [3, 1, 2]


def test_the_tick_profile_reports_each_size_and_its_parts(tmp_path, capsys):
    from benchmarks import profile_tick

    out = tmp_path / "profile.md"
    assert (
        profile_tick.main(["--sizes", "1", "2", "--ticks", "5", "--top", "3", "--out", str(out)])
        == 0
    )
    text = out.read_text()
    assert text in capsys.readouterr().out  # printed, and written
    for n in (1, 2):
        assert f"## N = {n}: 5 ticks" in text
    assert "inside MuJoCo" in text and "| exoped_env/sim |" in text
    with pytest.raises(SystemExit):
        profile_tick.main(["--ticks", "0"])


def test_the_sizes_benchmark_reports_rate_and_memory_of_each_n(capsys):
    from benchmarks import sizes

    assert sizes.main(["--sizes", "1", "2", "--ticks", "3", "--repeats", "1"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ")]
    assert [r.split("|")[1].strip() for r in rows[1:]] == ["1", "2"]
    with pytest.raises(SystemExit):
        sizes.main(["--sizes", "0"])
