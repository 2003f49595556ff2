"""The shipped gait tables are what their build commands compute today: one entry of each,
walked again by the function its build uses, equals the stored numbers bit for bit (the same
computation: the envs step bit for bit alike on every BLAS kernel, as the trajectory hashes
show, and a gait walks alike alone or in a batch), the gait library excepted: it was built by
an earlier commit (see its test)."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import pytest

from exoped_rl.gaits import distance_gait, gait_library, speed_matched_library

DATA = Path(__file__).resolve().parents[2] / "policies" / "data"


def _table(name: str) -> dict:
    return json.loads((DATA / name).read_text())


def _middle(band: list[float]) -> float:
    return 0.5 * (band[0] + band[1])


def test_the_gait_librarys_first_entry_is_its_build_again():
    """``gait_library.json`` (``exoped-gaits library gait_library``): height band 0, speed band
    0, its gait's return under the band's command and its speed."""
    table = _table("gait_library.json")
    stored = table["gaits"][0][0]
    height = _middle(table["height_bands"][0])
    command = _middle(table["speed_bands"][0])
    # the grid's step lengths are a 1.75 m pilot's: walk every one with the stored Hs and ts
    gaits = [(L, stored["clearance"], stored["step_time"]) for L in gait_library.STEP_LENGTHS]
    returns, speeds, walked = gait_library.returns_by_command(height, gaits, [command])
    (row,) = [i for i, w in enumerate(walked) if w[0] == stored["step_length"]]
    # The table was built at commit 5f25ab5. Today's code walks its gaits with arithmetic that
    # differs in the last bits (the return by 1 ulp, the speed by 2e-16 relative, measured):
    # the same mathematics, not the same bits. 1,000 ticks of contact dynamics can grow a
    # last-bit difference, so the bound is 1e-9 relative, far below the 0.0125 m/s of a speed
    # band and the return differences between the gaits the build chose among.
    assert speeds[row] == pytest.approx(stored["speed"], rel=1e-9, abs=0)
    assert returns[row, 0] == pytest.approx(stored["return"], rel=1e-9, abs=0)


def test_the_speed_matched_librarys_first_entry_is_its_build_again():
    """``speed_matched_library.json`` (``exoped-gaits library speed_matched_library``): height
    band 0, speed band 0, its gait measured as the build measures every gait of the grid."""
    table = _table("speed_matched_library.json")
    stored = table["gaits"][0][0]
    height = _middle(table["height_bands"][0])
    grid = list(
        itertools.product(
            speed_matched_library.STEP_LENGTHS,
            speed_matched_library.CLEARANCES,
            speed_matched_library.STEP_TIMES,
        )
    )
    gait = (stored["step_length"], stored["clearance"], stored["step_time"])
    (measured,) = speed_matched_library.evaluate_grid(height, [gait], seed=grid.index(gait))
    for key in ("speed", "torque_ratio", "energy", "fell"):
        assert measured[key] == stored[key], key


@pytest.mark.slow
def test_the_distance_gaits_first_entry_is_its_build_again():
    """``distance_gait.json`` (``exoped-gaits library distance_gait``): height band 0, its
    six-minute walk test."""
    table = _table("distance_gait.json")
    (stored,) = table["gaits"][0]
    height = _middle(table["height_bands"][0])
    gaits = [(L, stored["clearance"], stored["step_time"]) for L in distance_gait.STEP_LENGTHS]
    walked = distance_gait.walk_distances(height, gaits)
    (same,) = [w for w in walked if w["step_length"] == stored["step_length"]]
    assert same == stored
