"""Argument checks shared by every module: one wording for every bad number.

Each check returns the value as a float (or a pair of floats) or raises ``ValueError``
naming the parameter, the allowed range with its unit and the value it got, e.g.
``step_time must be in [0.7, 4.0] s, got 9.0``. Bools are not numbers here (``True`` is
never a step length); NaN and infinity fail every check. ``check_array`` checks every element
of an array the same way and names the first one outside (``got 0.4 for env 1``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["check_array", "check_integer", "check_number", "check_positive", "check_range"]

_NUMBER = (int, float, np.floating, np.integer)


def _with_unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def _allowed(low: float, high: float, low_open: bool, high_open: bool) -> str:
    """``in [0.7, 4]``, ``> 0``, ``<= 1`` or ``finite``: the interval in words."""
    if math.isinf(low) and math.isinf(high):
        return "finite"
    if math.isinf(high):
        return f"{'>' if low_open else '>='} {low:g}"
    if math.isinf(low):
        return f"{'<' if high_open else '<='} {high:g}"
    return f"in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"


def _as_float(name: str, value: Any, allowed: str) -> float:
    if isinstance(value, bool | np.bool_) or not isinstance(value, _NUMBER):
        raise ValueError(f"{name} must be a number ({allowed}), got {value!r}")
    return float(value)


def check_number(
    name: str,
    value: Any,
    low: float = -math.inf,
    high: float = math.inf,
    unit: str = "",
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """``value`` as a finite float in the interval from ``low`` to ``high``.

    The bounds are closed unless ``low_open``/``high_open``: ``check_number("kp", v, 0,
    low_open=True)`` accepts any finite kp > 0.
    """
    allowed = _allowed(low, high, low_open, high_open) + _with_unit(unit)
    x = _as_float(name, value, allowed)
    above = x > low if low_open else x >= low
    below = x < high if high_open else x <= high
    if not (math.isfinite(x) and above and below):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return x


def check_positive(name: str, value: Any, unit: str = "", *, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (>= 0 with ``allow_zero``)."""
    return check_number(name, value, 0.0, math.inf, unit, low_open=not allow_zero)


def check_range(
    name: str, value: Any, low: float, high: float, unit: str = ""
) -> tuple[float, float]:
    """``value`` as a pair ``(a, b)`` of finite floats with ``low <= a <= b <= high``."""
    allowed = f"a pair (low, high) with {low:g} <= low <= high <= {high:g}{_with_unit(unit)}"
    try:
        a, b = value
        a = _as_float(name, a, allowed)
        b = _as_float(name, b, allowed)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {allowed}, got {value!r}") from None
    if not (math.isfinite(a) and math.isfinite(b) and low <= a <= b <= high):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return a, b


def check_integer(name: str, value: Any, low: int = 0, high: float = math.inf) -> int:
    """``value`` as an int in ``[low, high]`` (a Python or numpy integer, not a bool)."""
    if (
        isinstance(value, bool | np.bool_)
        or not isinstance(value, int | np.integer)
        or not low <= value <= high
    ):
        raise ValueError(
            f"{name} must be an integer {_allowed(low, high, False, False)}, got {value!r}"
        )
    return int(value)


def _array_allowed(low: float, high: float, low_open: bool, high_open: bool, unit: str) -> str:
    """As for check_number, but ``finite (m)`` where any finite value is allowed."""
    if unit and math.isinf(low) and math.isinf(high):
        return f"finite ({unit})"
    return _allowed(low, high, low_open, high_open) + _with_unit(unit)


def check_array(
    name: str,
    value: ArrayLike,
    low: float = -math.inf,
    high: float = math.inf,
    unit: str = "",
    *,
    low_open: bool = False,
    high_open: bool = False,
    axis_name: str = "",
) -> NDArray[np.float64]:
    """``value`` as a float array (any shape) whose every element passes :func:`check_number`.

    The error names the first element outside: ``at index (1, 0)``, or ``for env 1`` with
    ``axis_name="env"`` for a 1-D array. An array that holds no number (a string, ragged
    lists) fails as a whole. The check is one ``min`` and one ``max`` when all is well.
    """
    try:
        if isinstance(value, bool | np.bool_):
            raise TypeError
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        allowed = _array_allowed(low, high, low_open, high_open, unit)
        raise ValueError(f"{name} must be numbers ({allowed}), got {value!r}") from None
    if array.size:
        least, most = array.min(), array.max()  # NaN fails every comparison below
        above = least > low if low_open else least >= low
        below = most < high if high_open else most <= high
        if not (above and below and -math.inf < least and most < math.inf):
            ok = np.isfinite(array)
            ok &= array > low if low_open else array >= low
            ok &= array < high if high_open else array <= high
            first = np.unravel_index(int(np.argmin(ok)), array.shape)
            if not array.ndim:
                where = ""
            elif axis_name and array.ndim == 1:
                where = f" for {axis_name} {int(first[0])}"
            else:
                where = f" at index {tuple(int(i) for i in first)}"
            allowed = _array_allowed(low, high, low_open, high_open, unit)
            raise ValueError(f"{name} must be {allowed}, got {float(array[first])}{where}")
    return array
