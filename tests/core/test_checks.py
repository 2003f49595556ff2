"""The shared argument checks: what they accept, and errors that name parameter and range."""

import math

import numpy as np
import pytest

from exoped_env.core.checks import (
    check_array,
    check_integer,
    check_number,
    check_positive,
    check_range,
)


def test_check_number_returns_float_inside_closed_bounds():
    assert check_number("ts", 0.7, 0.7, 4.0, "s") == 0.7
    assert check_number("ts", np.float32(4.0), 0.7, 4.0, "s") == 4.0
    assert isinstance(check_number("n", np.int64(3), 0, 5), float)


@pytest.mark.parametrize("bad", [9.0, 0.69, math.nan, math.inf, True, "1.0", None])
def test_check_number_names_parameter_range_and_value(bad):
    with pytest.raises(ValueError, match=r"step_time must be .*in \[0\.7, 4\] s\)?, got"):
        check_number("step_time", bad, 0.7, 4.0, "s")


def test_open_bounds_exclude_the_bound():
    with pytest.raises(ValueError, match=r"kp must be > 0, got 0.0"):
        check_number("kp", 0.0, 0.0, low_open=True)
    with pytest.raises(ValueError, match=r"x must be in \[0, 1\)"):
        check_number("x", 1.0, 0.0, 1.0, high_open=True)
    assert check_number("x", 0.999, 0.0, 1.0, high_open=True) == 0.999
    with pytest.raises(ValueError, match=r"w must be finite, got nan"):
        check_number("w", math.nan)
    with pytest.raises(ValueError, match=r"d must be <= 2 m, got 3"):
        check_number("d", 3, high=2, unit="m")


def test_check_positive():
    assert check_positive("mass", 3, "kg") == 3.0
    assert check_positive("damping", 0.0, allow_zero=True) == 0.0
    with pytest.raises(ValueError, match=r"mass must be > 0 kg, got 0"):
        check_positive("mass", 0, "kg")
    with pytest.raises(ValueError, match="damping"):
        check_positive("damping", -1e-9, allow_zero=True)


def test_check_range():
    assert check_range("h", [1.55, 1.95], 1.4, 2.1, "m") == (1.55, 1.95)
    for bad in [(1.95, 1.55), (1.0, 1.5), 1.7, (1.5,), (1.5, "x"), (1.5, math.nan), (True, 2.0)]:
        with pytest.raises(ValueError, match=r"h must be a pair \(low, high\) with 1\.4 <= low"):
            check_range("h", bad, 1.4, 2.1, "m")


def test_check_integer():
    assert check_integer("n", np.int64(3), 1) == 3
    for bad in (0, 2.0, True, "3", None):
        with pytest.raises(ValueError, match=r"n must be an integer >= 1, got"):
            check_integer("n", bad, 1)
    with pytest.raises(ValueError, match=r"k must be an integer in \[0, 4\], got 5"):
        check_integer("k", 5, 0, 4)


def test_check_array_returns_floats_and_names_the_first_bad_element():
    out = check_array("ts", [0.7, 4], 0.7, 4.0, "s")
    assert out.dtype == np.float64 and out.tolist() == [0.7, 4.0]
    assert check_array("k", np.zeros((2, 0))).shape == (2, 0)  # nothing to check
    with pytest.raises(ValueError, match=r"^ts must be in \[0\.7, 4\] s, got 9\.0 for env 1$"):
        check_array("ts", [1.0, 9.0, math.nan], 0.7, 4.0, "s", axis_name="env")
    with pytest.raises(ValueError, match=r"^dt must be > 0 s, got 0\.0 at index \(1, 0\)$"):
        check_array("dt", [[1.0], [0.0]], 0.0, unit="s", low_open=True)
    with pytest.raises(ValueError, match=r"^y must be finite \(m\), got inf$"):
        check_array("y", math.inf, unit="m")
    with pytest.raises(ValueError, match=r"^x must be finite, got nan$"):
        check_array("x", math.nan)
    for bad in ("long", [1.0, [2.0]], True):
        with pytest.raises(ValueError, match=r"^l must be numbers \(> 0 m\), got"):
            check_array("l", bad, 0.0, unit="m", low_open=True)
