"""Real-time minimum-jerk trajectory planners T_x and T_y (Kazemi & Ozgoli, Section III-A/B).

The paper drives each coordinate of each joint with a triple integrator (eq. 4, 13) whose
input is an optimal feedback law: Theorem 1 (eq. 10) for x, Theorem 2 (eq. 18) for y. Both
laws are the initial jerk of the open-loop optimum (Lemma 1, eq. 6; Lemma 2, eq. 15)
re-planned from the current state at every instant (eq. 11, 19). With the target and t_f
held fixed the closed loop therefore follows the open-loop polynomial exactly (Bellman's
principle), so one exact step of the feedback law over ``dt`` is: build that polynomial from
the current state over the remaining time ``T = t_f - t`` and evaluate it at ``dt``. This is
stable up to t = t_f, unlike Euler integration of eq. (10), whose gains grow like 1/T^3.

The polynomials are built in normalised time ``tau = t / T`` on the quintic Hermite basis of
``(x0, v0 T, a0 T^2, x_f, v_f T, a_f T^2)`` (``exoped_env.core.minimum_jerk``) and their
derivatives are divided by ``T`` and ``T^2``, so they stay accurate for T from 1e-9 s to 100 s:

- T_x (Lemma 1): the minimum-jerk quintic through the current and the target state.
- T_y (Lemma 2): the same quintic towards ``(y_f, 0, 0)`` plus
  ``(k T^6 / 1440) tau^3 (tau - 1)^3``; its t^6 coefficient is k/1440, as eq. (15)
  integrated three times gives, and its initial jerk is the last term of eq. (18).

Conventions: a state is array-like with last axis ``(position, velocity, acceleration)``,
shape ``(3,)`` or ``(..., 3)``; every other argument broadcasts against the batch shape
``state.shape[:-1]``. SI units: m, m/s, m/s^2, s; ``k`` in m/s^6 (eq. 14).

The peak weight k (eq. 20 and the exact search) is in ``exoped_env.core.peak`` and the gait
generator's batched kernels in ``exoped_env.core.planner_batch``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exoped_env.core.checks import check_array
from exoped_env.core.minimum_jerk import BUMP_WEIGHT, STATE_BASIS, check_state, combine, horner

__all__ = [
    "trajectory",
    "tx_jerk",
    "tx_step",
    "tx_trajectory",
    "ty_jerk",
    "ty_step",
    "ty_trajectory",
]

FloatArray = NDArray[np.float64]
_DERIVATIVE_ORDERS = np.arange(3)


def _boundary(
    state: FloatArray,
    displacement: ArrayLike,
    final_velocity: ArrayLike,
    final_acceleration: ArrayLike,
    bump: ArrayLike,
    remaining: FloatArray,
    shape: tuple[int, ...],
) -> FloatArray:
    """Boundary values ``(x0, v0 T, a0 T^2, x_f - x0, v_f T, a_f T^2, k T^6/1440)``."""
    squared = remaining * remaining
    boundary = np.empty(shape + (7,))
    boundary[..., 0] = state[..., 0]
    boundary[..., 1] = state[..., 1] * remaining
    boundary[..., 2] = state[..., 2] * squared
    boundary[..., 3] = displacement
    boundary[..., 4] = np.multiply(final_velocity, remaining)
    boundary[..., 5] = np.multiply(final_acceleration, squared)
    boundary[..., 6] = bump
    return boundary


def _evaluate(
    boundary: FloatArray, remaining: FloatArray, final: FloatArray, t: FloatArray
) -> FloatArray:
    """State of the planned polynomial at offsets ``t``; exactly ``final`` for t >= T."""
    safe = np.where(remaining > 0.0, remaining, 1.0)
    coefficients = combine(boundary, STATE_BASIS).reshape(boundary.shape[:-1] + (7, 3))
    coefficients *= (1.0 / safe)[..., None, None] ** _DERIVATIVE_ORDERS  # d/dt = d/dtau / T
    tau = np.minimum(t / safe, 1.0)
    out = horner(coefficients, tau[..., None])
    return np.where((t >= remaining)[..., None], final, out)


def tx_trajectory(
    state: ArrayLike, target: ArrayLike, remaining: ArrayLike, t: ArrayLike
) -> FloatArray:
    """Closed-loop motion of T_x (Theorem 1, eq. 10) with target and t_f held fixed.

    This is the minimum-jerk quintic of Lemma 1 (eq. 6, with t0 = now) from ``state`` to
    ``target`` over ``remaining``, evaluated at offsets ``t`` from now.

    Parameters
    ----------
    state : array_like, shape (..., 3)
        Current (x, xdot, xddot).
    target : array_like, shape (..., 3)
        Final (x_f, xdot_f, xddot_f) at t_f.
    remaining : array_like
        t_f - now in s, >= 0.
    t : array_like
        Offsets from now in s, >= 0; broadcasts against the batch shape, e.g. state (6, 3),
        remaining (6,), t (20, 1) give (20, 6, 3).

    Returns
    -------
    ndarray, shape (..., 3)
        (x, xdot, xddot) at each offset; exactly ``target`` where t >= remaining.
    """
    state = check_state("state", state)
    target = check_state("target", target)
    remaining = check_array("remaining", remaining, 0.0, unit="s")
    t = check_array("t", t, 0.0, unit="s")
    shape = np.broadcast_shapes(state.shape[:-1], target.shape[:-1], remaining.shape)
    boundary = _boundary(
        state, target[..., 0] - state[..., 0], target[..., 1], target[..., 2], 0.0, remaining, shape
    )
    return _evaluate(boundary, remaining, target, t)


def trajectory(
    state: ArrayLike, target: ArrayLike, k: ArrayLike, remaining: ArrayLike, t: ArrayLike
) -> FloatArray:
    """T_x and T_y in one call, for planning many coordinates at once.

    The optimum of the cost (14) from ``state`` to the full target state
    ``(x_f, xdot_f, xddot_f)`` over ``remaining``: the quintic of Lemma 1 plus
    ``(k T^6 / 1440) tau^3 (tau - 1)^3``. With ``k = 0`` it is :func:`tx_trajectory`
    (Theorem 1); with a target of ``(y_f, 0, 0)`` it is :func:`ty_trajectory` (Theorem 2).
    ``planner_batch`` evaluates the same polynomials for the gait generator's coordinates.

    Parameters are those of :func:`tx_trajectory`, plus ``k`` (m/s^6) broadcasting against
    the batch shape.
    """
    state = check_state("state", state)
    target = check_state("target", target)
    k = check_array("k", k, unit="m/s^6")
    remaining = check_array("remaining", remaining, 0.0, unit="s")
    t = check_array("t", t, 0.0, unit="s")
    shape = np.broadcast_shapes(
        state.shape[:-1], target.shape[:-1], np.shape(k), np.shape(remaining)
    )
    bump = k * remaining**6 / BUMP_WEIGHT
    boundary = _boundary(
        state,
        target[..., 0] - state[..., 0],
        target[..., 1],
        target[..., 2],
        bump,
        remaining,
        shape,
    )
    return _evaluate(boundary, remaining, np.broadcast_to(target, shape + (3,)), t)


def tx_step(state: ArrayLike, target: ArrayLike, remaining: ArrayLike, dt: ArrayLike) -> FloatArray:
    """One exact step of duration ``dt`` of the closed loop (4) + (10).

    Equal to ``tx_trajectory(state, target, remaining, dt)``; where remaining <= dt the new
    state is exactly ``target``. Call it every tick with the current parameters: a change of
    target or t_f between calls keeps position, velocity and acceleration continuous.
    """
    dt = check_array("dt", dt, 0.0, unit="s", low_open=True)
    return tx_trajectory(state, target, remaining, dt)


def ty_trajectory(
    state: ArrayLike, y_final: ArrayLike, k: ArrayLike, remaining: ArrayLike, t: ArrayLike
) -> FloatArray:
    """Closed-loop motion of T_y (Theorem 2, eq. 18) with y_f, k and t_f held fixed.

    This is the optimum of Lemma 2 (eq. 15, t0 = now): the quintic from ``state`` to
    ``(y_final, 0, 0)`` over ``remaining`` plus ``(k T^6 / 1440) tau^3 (tau - 1)^3``.

    Parameters
    ----------
    state : array_like, shape (..., 3)
        Current (y, ydot, yddot).
    y_final : array_like
        Final height y_f in m (final velocity and acceleration are zero).
    k : array_like
        Peak weight of the cost (14) in m/s^6; k < 0 raises a bump (see :func:`peak_weight`).
    remaining : array_like
        t_f - now in s, >= 0.
    t : array_like
        Offsets from now in s, >= 0, broadcasting as in :func:`tx_trajectory`.

    Returns
    -------
    ndarray, shape (..., 3)
        (y, ydot, yddot) at each offset; exactly ``(y_final, 0, 0)`` where t >= remaining.
    """
    state = check_state("state", state)
    y_final = check_array("y_final", y_final, unit="m")
    k = check_array("k", k, unit="m/s^6")
    remaining = check_array("remaining", remaining, 0.0, unit="s")
    t = check_array("t", t, 0.0, unit="s")
    shape = np.broadcast_shapes(state.shape[:-1], y_final.shape, k.shape, remaining.shape)
    bump = k * remaining**6 / BUMP_WEIGHT
    boundary = _boundary(state, y_final - state[..., 0], 0.0, 0.0, bump, remaining, shape)
    final = np.zeros(shape + (3,))
    final[..., 0] = y_final
    return _evaluate(boundary, remaining, final, t)


def ty_step(
    state: ArrayLike, y_final: ArrayLike, k: ArrayLike, remaining: ArrayLike, dt: ArrayLike
) -> FloatArray:
    """One exact step of duration ``dt`` of the closed loop (13) + (18).

    Equal to ``ty_trajectory(state, y_final, k, remaining, dt)``; where remaining <= dt the
    new state is exactly ``(y_final, 0, 0)``.
    """
    dt = check_array("dt", dt, 0.0, unit="s", low_open=True)
    return ty_trajectory(state, y_final, k, remaining, dt)


def tx_jerk(state: ArrayLike, target: ArrayLike, remaining: ArrayLike) -> FloatArray:
    """Feedback law u_x of Theorem 1, eq. (10), as printed (m/s^3); needs remaining > 0."""
    state = check_state("state", state)
    target = check_state("target", target)
    remaining = check_array("remaining", remaining, 0.0, unit="s", low_open=True)
    x, v, a = state[..., 0], state[..., 1], state[..., 2]
    xf, vf, af = target[..., 0], target[..., 1], target[..., 2]
    jerk = (
        60.0 * (xf - x) / remaining**3
        - 12.0 * (2.0 * vf + 3.0 * v) / remaining**2
        + 3.0 * (af - 3.0 * a) / remaining
    )
    return jerk[()]


def ty_jerk(state: ArrayLike, y_final: ArrayLike, k: ArrayLike, remaining: ArrayLike) -> FloatArray:
    """Feedback law u_y of Theorem 2, eq. (18), as printed (m/s^3); needs remaining > 0."""
    state = check_state("state", state)
    y_final = check_array("y_final", y_final, unit="m")
    k = check_array("k", k, unit="m/s^6")
    remaining = check_array("remaining", remaining, 0.0, unit="s", low_open=True)
    y, v, a = state[..., 0], state[..., 1], state[..., 2]
    jerk = (
        60.0 * (y_final - y) / remaining**3
        - 36.0 * v / remaining**2
        - 9.0 * a / remaining
        - k * remaining**3 / 240.0
    )
    return jerk[()]
