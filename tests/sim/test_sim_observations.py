"""The observation structure's helpers (exoped_env.sim.observations)."""

from __future__ import annotations

import numpy as np

from exoped_env.sim.observations import (
    BASE_OBSERVATION,
    N_BASE_OBS,
    OBS_LIMIT,
    fields,
    inverse_scale,
    normalise,
    pilot_observation,
    size,
)


def test_fields_are_consecutive_slices_with_their_scale_per_value():
    made = fields([("a", 2, "m", 0.5, "first"), ("b", 1, "s", 4.0, "second")], start=3)
    assert made["a"].index == slice(3, 5) and made["a"].scale == (0.5, 0.5)
    assert made["b"].index == slice(5, 6) and made["b"].scale == (4.0,)
    assert (made["b"].unit, made["b"].meaning) == ("s", "second")
    assert size(made) == 6
    np.testing.assert_array_equal(inverse_scale(made), [1, 1, 1, 2, 2, 0.25])  # 1 before start


def test_the_base_observation_tiles_its_range_without_gaps():
    covered = np.zeros(N_BASE_OBS, dtype=int)
    for f in BASE_OBSERVATION.values():
        covered[f.index] += 1
        assert len(f.scale) == f.index.stop - f.index.start
    np.testing.assert_array_equal(covered, 1)
    assert N_BASE_OBS == 25  # 4 + 4 + 1 + 1 + 1 + 1 + 1 + 1 + 3 + 4 + 4
    assert BASE_OBSERVATION["winding_temperature"].index == slice(21, 25)


def test_the_pilot_entries_start_where_they_are_told():
    pilot = pilot_observation(N_BASE_OBS + 3)
    assert pilot["pilot_height"].index == slice(28, 29) and pilot["pilot_height"].unit == "m"
    assert pilot["pilot_mass"].index == slice(29, 30) and pilot["pilot_mass"].scale == (100.0,)
    assert size(pilot) == 30


def test_normalise_divides_zeros_non_finite_values_and_clips_in_place():
    inverse = np.array([1.0, 0.5, 0.1, 1.0, 1.0])
    obs = np.array([[3.0, 4.0, 200.0, np.nan, -np.inf], [-30.0, -4.0, 5.0, np.inf, 0.0]])
    out = normalise(obs, inverse)
    assert out is obs
    np.testing.assert_array_equal(
        obs, [[3.0, 2.0, OBS_LIMIT, 0.0, 0.0], [-OBS_LIMIT, -2.0, 0.5, 0.0, 0.0]]
    )
