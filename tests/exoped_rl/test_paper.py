"""The paper's figures: the data behind them and the command that writes them."""

import numpy as np
import pytest

import reproduce_paper
from exoped_env.core.body import leg_lengths
from exoped_env.core.experiments import EXPERIMENT_2, params_at
from exoped_env.core.gait import GaitGenerator
from exoped_rl.paper import experiments as paper


def test_fig10_and_fig11_end_on_their_targets():
    # end times are sums of 1 ms ticks; the closed loop lands to round-off of an O(1) state
    fig10 = paper.tx_run(changes=False)
    assert fig10.time[-1] == pytest.approx(5.0)
    np.testing.assert_allclose(fig10.state[-1], [2.0, 1.0, 1.0], atol=1e-9)
    fig11 = paper.tx_run(changes=True)
    assert fig11.time[-1] == pytest.approx(4.0)
    np.testing.assert_allclose(fig11.state[-1], [1.0, -0.5, -1.0], atol=1e-9)


def test_fig12_peaks_at_yp_and_fig13_follows_its_changes():
    # peaks: the search's accepted error, 0.1 % (peak._PEAK_RTOL); ends: the loop lands
    fig12 = paper.ty_run(changes=False)
    assert fig12.state[:, 0].max() == pytest.approx(2.0, rel=1e-3)
    np.testing.assert_allclose(fig12.state[-1], [1.0, 0.0, 0.0], atol=1e-9)
    printed = paper.ty_run(changes=False, method="paper")
    assert abs(printed.state[:, 0].max() - 2.0) > 0.004  # eq. (20, k) misses it (2.008)
    fig13 = paper.ty_run(changes=True)
    assert fig13.state[:, 0].max() == pytest.approx(2.5, rel=1e-3)  # the raised y_p
    np.testing.assert_allclose(fig13.state[-1], [0.5, 0.0, 0.0], atol=1e-9)
    assert fig13.time[-1] == pytest.approx(4.5)


def test_experiment2_ends_with_left_foot_0p2_ahead_of_right():
    thigh, shank, _ = leg_lengths()
    run = paper.gait_run("experiment2", GaitGenerator(thigh, shank))
    end = run.sample.position[-1]
    assert end[4] - end[2] == pytest.approx(0.2, abs=1e-9)  # round-off of ~1 m positions
    assert params_at(EXPERIMENT_2, 10.0).step_time == 2.7
    # the last stride (left) started at 8.5 s and ends 1.2 s after the decision at 10 s
    last = run.sample.stride == run.sample.stride[-1]
    assert run.time[last][0] == pytest.approx(8.5 + 0.001)  # a sum of 1 ms ticks


@pytest.mark.slow
def test_reproduce_command_writes_every_figure(tmp_path):
    assert reproduce_paper.main(["--out", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.glob("*.png"))
    for fig in (10, 11, 12, 13, 14, 15, 16, 21, 22, 23):
        assert any(name.startswith(f"fig{fig}_") for name in names), fig
    assert "experiment1_joint_angles.png" in names and "experiment2_joint_angles.png" in names
    assert all((tmp_path / n).stat().st_size > 10_000 for n in names)


@pytest.mark.parametrize(
    ("experiment", "pelvis_x", "rms_deg"),
    [
        ("experiment1", 0.926, (0.41, 0.25, 0.44, 0.33)),
        ("experiment2", 1.382, (0.50, 0.34, 0.48, 0.35)),
    ],
)
def test_the_experiments_table_in_the_docs_is_reproduced(experiment, pelvis_x, rms_deg):
    """docs/hardware_limits.md's table of the paper's experiments on Exoped-v2, to its digits."""
    run = paper.simulate_experiment(experiment)
    assert not run.fell
    # the table's digits: half a unit in the last; a 1-ulp change of the initial pose moves
    # these by ~3e-6, against margins of ~1e-4
    assert run.pelvis[-1, 0] == pytest.approx(pelvis_x, abs=5e-4)
    rms = np.degrees(np.sqrt(np.mean((run.reference - run.measured) ** 2, axis=0)))
    np.testing.assert_allclose(rms, rms_deg, atol=5e-3)
