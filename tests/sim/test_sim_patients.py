"""Patients (exoped_env.sim.patients): a pilot per env, drawn from its generator or fixed.

Winter's fractions (exoped_env.core.body): thigh 0.245 H, shank 0.246 H, ankle 0.039 H, so
the standing hip is 0.530 H high; the pilot's segments add up to M, the exoskeleton adds 20 kg.
"""

from __future__ import annotations

import numpy as np
import pytest

from exoped_env.core.body import PilotParams
from exoped_env.model.index import ModelIndex
from exoped_env.sim.patients import Patients, check_pilot

HEIGHTS, BMIS = (1.5, 1.9), (18.0, 30.0)  # m, kg/m^2
G = 9.81  # m/s^2


def _patients(n: int, **kwargs) -> Patients:
    settings = dict(
        pilot_height=None,
        pilot_mass=None,
        height_range=HEIGHTS,
        bmi_range=BMIS,
        spec_kwargs={},
        arm_support=0.2,
        arm_damping=20.0,
    )
    return Patients(n, **{**settings, **kwargs})


class _Uses:
    """The ``use`` callback: remembers which env got which model."""

    def __init__(self) -> None:
        self.calls: list[tuple[int, float]] = []

    def __call__(self, i: int, model, index: ModelIndex) -> None:
        assert index.thigh_length == ModelIndex.from_model(model).thigh_length  # the model's
        self.calls.append((i, index.thigh_length))


def test_draws_lie_in_their_ranges_and_follow_the_seed():
    patients, uses = _patients(3), _Uses()
    rngs = [np.random.default_rng(seed) for seed in (5, 6, 7)]
    patients.draw(np.array([0, 2]), rngs, uses)
    assert [i for i, _ in uses.calls] == [0, 2]
    # env i: height then body mass index, each uniform, from its own generator
    for i, seed in ((0, 5), (2, 7)):
        rng = np.random.default_rng(seed)
        height = rng.uniform(*HEIGHTS)
        assert patients.height[i] == height
        assert patients.mass[i] == rng.uniform(*BMIS) * height * height
    assert patients.height[1] == 1.75 and patients.mass[1] == 75.0  # not drawn: the base
    many = _patients(50)
    many.draw(np.arange(50), [np.random.default_rng(s) for s in range(50)], _Uses())
    bmi = many.mass / many.height**2
    assert ((many.height >= 1.5) & (many.height <= 1.9)).all()
    assert ((bmi >= 18.0) & (bmi <= 30.0)).all()
    assert many.height.std() > 0.05 and bmi.std() > 1.0  # spread over the ranges
    again = _patients(50)
    again.draw(np.arange(50), [np.random.default_rng(s) for s in range(50)], _Uses())
    np.testing.assert_array_equal(again.height, many.height)
    np.testing.assert_array_equal(again.mass, many.mass)
    np.testing.assert_array_equal(again.standing_qpos, many.standing_qpos)


def test_put_fixes_a_pilot_and_everything_that_follows_from_the_body():
    patients, uses = _patients(2), _Uses()
    patients.put(1, PilotParams(height=2.0, mass=80.0), uses)
    assert uses.calls == [(1, pytest.approx(0.49))]  # thigh 0.245 x 2 m
    assert patients.height.tolist() == [1.75, 2.0]
    assert patients.mass.tolist() == [75.0, 80.0]
    np.testing.assert_allclose(patients.step_length_scale, [1.0, 2.0 / 1.75])
    np.testing.assert_allclose(patients.standing_height, [0.53 * 1.75, 0.53 * 2.0])
    np.testing.assert_allclose(patients.body_mass, [95.0, 100.0])  # pilot + 20 kg
    np.testing.assert_allclose(patients.arm_limit, 0.2 * G * np.array([95.0, 100.0]))
    np.testing.assert_allclose(patients.arm_damping, 20.0 * np.array([95.0, 100.0]))
    np.testing.assert_array_equal(patients.standing_qpos[0], patients.model.qpos0)


@pytest.mark.parametrize("height", [1.5, 1.75, 2.0])
def test_the_standing_pose_and_the_legs_scale_with_height(height):
    patients = _patients(1)
    patients.put(0, PilotParams(height=height, mass=22.0 * height**2), _Uses())
    model = patients.compile(PilotParams(height=height, mass=22.0 * height**2))
    index = ModelIndex.from_model(model)
    assert index.thigh_length == pytest.approx(0.245 * height, rel=1e-12)
    assert index.shank_length == pytest.approx(0.246 * height, rel=1e-12)
    assert index.ankle_height == pytest.approx(0.039 * height, rel=1e-12)
    assert patients.standing_height[0] == pytest.approx(0.530 * height, rel=1e-12)
    root_z = index.root_qpos[1]
    assert patients.standing_qpos[0, root_z] == patients.standing_height[0]
    others = np.delete(patients.standing_qpos[0], root_z)
    np.testing.assert_array_equal(others, 0.0)  # legs straight, torso upright, at x = 0


def test_the_arms_limits_are_a_share_of_each_pilots_weight():
    patients = _patients(1, arm_support=0.25, arm_damping=10.0)
    model = patients.compile(PilotParams(height=1.6, mass=60.0))
    weight = (60.0 + 20.0) * G  # N
    brake, hold, steady = (
        model.actuator(name).id for name in ("arm_brake", "arm_hold", "arm_steady")
    )
    np.testing.assert_allclose(model.actuator_forcerange[brake], [-0.25 * weight, 0.0])
    np.testing.assert_allclose(model.actuator_forcerange[hold], [0.0, 0.25 * weight])
    np.testing.assert_allclose(model.actuator_forcerange[steady], [0.0, 0.25 * weight])
    np.testing.assert_allclose(model.actuator_biasprm[[brake, hold], 2], -10.0 * 80.0)
    without = _patients(1, arm_support=0.0).compile(PilotParams())
    assert [without.actuator(i).name for i in range(len(without.actuator_gear))] == [
        "hip_r",
        "knee_r",
        "hip_l",
        "knee_l",
    ]  # no arms


def test_a_fixed_pilot_is_not_drawn_and_takes_the_reference_bmi():
    fixed = _patients(2, pilot_height=1.6)
    assert not fixed.drawn and fixed.height_range is None
    assert fixed.base.height == 1.6
    assert fixed.base.mass == pytest.approx(75.0 * (1.6 / 1.75) ** 2, rel=1e-12)
    np.testing.assert_allclose(fixed.standing_height, 0.53 * 1.6)
    assert _patients(1, pilot_height=1.6, pilot_mass=90.0).base.mass == 90.0
    assert _patients(1).drawn


def test_bad_pilots_raise_saying_what_was_expected():
    with pytest.raises(ValueError, match="pilot_mass needs pilot_height"):
        _patients(1, pilot_mass=70.0)
    with pytest.raises(
        ValueError, match=r"must keep the mass in \[40, 150\] kg, got 31.4 - 40.5 kg"
    ):
        _patients(1, height_range=(1.4, 1.5), bmi_range=(16.0, 18.0))
    with pytest.raises(ValueError, match=r"pilot_height must be in \[1.4, 2.1\] m, got 2.3"):
        check_pilot(2.3, 80.0)
    with pytest.raises(ValueError, match=r"pilot_mass must be in \[40, 150\] kg, got 30"):
        check_pilot(1.7, 30.0)
