"""The walk of a clinical walk test: every patient of a grid side by side in one vector env.

Every patient walks in one env of ONE vector env (``gym.make_vec``, one batched tick for
all), env ``i`` reset with ``seed + i``; its pilot is fixed (``ExopedBatch.set_patient``: env
``i`` equals a single env made with that ``pilot_height`` and ``pilot_mass = bmi x
height^2``, bit for bit), the start has no noise (``reset_noise_scale=0``, unless
``env_kwargs`` set it) and, for an id with a speed command, the command is constant for the
whole test (``speed_command_range=(v, v)``, no stops). The episode loop is
``exoped_env.envs.rollout.rollout``; the log holds what the protocols of
``exoped_rl.evaluate.walk_tests`` measure, from the tick's ``info``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from exoped_env.core.checks import check_positive
from exoped_env.envs.rollout import Step, rollout
from exoped_env.sim.tick import CONTROL_DT
from exoped_rl.agents.loading import LoadedPolicy, resolve_policy
from exoped_rl.config.env_kwargs import resolved_env_kwargs
from exoped_rl.evaluate.episodes import acting


class Patient(NamedTuple):
    """A patient of the grid: height (m) and body mass index (kg/m^2)."""

    height: float
    bmi: float

    @property
    def mass(self) -> float:
        """kg."""
        return self.bmi * self.height * self.height


class WalkLog(NamedTuple):
    """Per tick of N envs (rows: ticks; NaN or False once an env's episode ended)."""

    dt: float  # s per tick
    x0: np.ndarray  # (N,) m, pelvis x at the reset
    x: np.ndarray  # (T, N) m, pelvis x after each tick
    winding: np.ndarray  # (T, N) deg C, the hottest winding after each tick
    torque_limit: np.ndarray  # (T, N) N m, the lowest derated limit after each tick
    fallen: np.ndarray  # (T, N) bool, fell (or the physics failed) in this tick


def patient_grid(heights: Sequence[float], bmis: Sequence[float]) -> list[Patient]:
    """Every height with every body mass index, heights outer: env ``i`` walks patient ``i``."""
    return [Patient(float(h), float(b)) for h, b in itertools.product(heights, bmis)]


def env_defaults(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Every keyword argument of ``env_id`` as the env will use it: the constructor's defaults,
    updated by the id's registered kwargs, then by ``env_kwargs``."""
    out = resolved_env_kwargs(env_id, {})
    out.update(gym.spec(env_id).kwargs)
    out.update(env_kwargs or {})
    return out


def check_patients(patients: Sequence[Patient], settings: Mapping[str, Any], env_id: str) -> None:
    """ValueError unless there is a patient and every height and body mass index is within
    the env's pilot ranges (``settings``: ``env_defaults``)."""
    if not patients:
        raise ValueError("heights and bmis must each name at least one value, got none")
    for name, value, key, unit in (
        ("heights", [p.height for p in patients], "pilot_height_range", "m"),
        ("bmis", [p.bmi for p in patients], "pilot_bmi_range", "kg/m^2"),
    ):
        low, high = settings.get(key) or (-math.inf, math.inf)
        bad = [v for v in value if not (math.isfinite(v) and low <= v <= high)]
        if bad:
            raise ValueError(
                f"{name} must be in [{low:g}, {high:g}] {unit} (the {key} of {env_id}), "
                f"got {bad[0]!r}"
            )


def protocol_env_kwargs(
    env_id: str,
    patient: Patient,
    speed_command: float | None,
    env_kwargs: Mapping[str, Any] | None = None,
) -> tuple[dict[str, Any], float]:
    """The env kwargs of a walk test of ``patient`` and the speed command in force (m/s, NaN:
    the id has no command): ``env_kwargs`` with the pilot fixed, no start noise and a
    constant command (default: the top of the id's range)."""
    settings = env_defaults(env_id, env_kwargs)
    kwargs = dict(env_kwargs or {})
    kwargs.update(pilot_height=patient.height, pilot_mass=patient.mass, reset_noise_scale=0.0)
    command_range = settings.get("speed_command_range")
    if command_range is None:
        if speed_command is not None:
            raise ValueError(
                f"speed_command must be None: {env_id} has no speed command, got {speed_command!r}"
            )
        return kwargs, math.nan
    v = float(command_range[1] if speed_command is None else speed_command)
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"speed_command must be a finite speed >= 0 m/s, got {speed_command!r}")
    kwargs.update(speed_command_range=(v, v), stop_probability=0.0)
    return kwargs, v


def policy_label(policy: Any) -> str:
    """The name a policy's rows carry: a loaded policy's label, a policy string, else the
    policy's ``label`` or its class name."""
    if isinstance(policy, LoadedPolicy):
        return policy.label
    if isinstance(policy, str):
        return policy
    return str(getattr(policy, "label", type(policy).__name__))


def _driver(policy: Any, venv: Any, env_id: str, kwargs: Mapping[str, Any]) -> Any:
    """What drives ``venv``: baselines (and residual runs) are built on it, as they read the
    env they drive; a policy string is resolved first."""
    from exoped_rl.evaluate.evaluation import policy_on  # torch, SB3

    if isinstance(policy, str):
        probe = gym.make(env_id, **kwargs)
        try:
            policy = resolve_policy(policy, probe, env_id)
        finally:
            probe.close()
    if isinstance(policy, LoadedPolicy):
        return policy_on(policy, policy.policy, venv)
    if not callable(getattr(policy, "predict", None)):
        raise ValueError(f"policy must have a predict method, got {type(policy).__name__}")
    return policy


class _Finished(Exception):  # noqa: N818  (not an error: every patient is done)
    """Raised by the observer to end the walk early."""


def walk(
    env_id: str,
    policy: Any,
    patients: Sequence[Patient],
    ticks: int,
    *,
    speed_command: float | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    seed: int = 0,
    deterministic: bool = True,
    done: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[WalkLog, float]:
    """All ``patients`` side by side in one vector env for at most ``ticks`` ticks (each
    episode ends there, at a fall or a physics error); the log and the speed command (m/s).

    ``done(walked)``, if given, gets after each tick the distance of every pelvis from its
    start ``(N,)`` (m; NaN once an episode ended) and says which envs have finished their
    test, ``(N,)`` bool; the walk stops when all have (or have ended their episode).
    """
    if not patients:
        raise ValueError("patients must name at least one patient, got none")
    kwargs, command = protocol_env_kwargs(env_id, patients[0], speed_command, env_kwargs)
    n = len(patients)
    venv = gym.make_vec(
        env_id,
        num_envs=n,
        vectorization_mode="vector_entry_point",
        max_episode_steps=int(ticks),
        **kwargs,
    )
    try:
        core = venv.unwrapped.core
        for i, p in enumerate(patients):
            core.set_patient(i, p.height, p.mass)
        act = acting(_driver(policy, venv, env_id, kwargs), deterministic)
        x0 = np.zeros(n)
        rows: dict[str, list[np.ndarray]] = {k: [] for k in WalkLog._fields[2:]}
        ended = np.zeros(n, dtype=bool)

        def on_reset(info: Mapping[str, np.ndarray]) -> None:
            x0[:] = info["x_position"]

        def on_step(step: Step) -> None:
            info, live = step.info, step.live
            error = np.asarray(info.get("physics_error", np.full(n, ""))) != ""
            rows["x"].append(np.where(live, info["x_position"], np.nan))
            rows["winding"].append(np.where(live, info["winding_temperature"].max(axis=1), np.nan))
            rows["torque_limit"].append(np.where(live, info["torque_limit"].min(axis=1), np.nan))
            rows["fallen"].append(live & (np.asarray(info["fallen"], dtype=bool) | error))
            ended[step.done] = True
            if done is not None and np.all(ended | done(rows["x"][-1] - x0)):
                raise _Finished

        try:
            rollout(venv, act, [seed + i for i in range(n)], on_step, on_reset=on_reset)
        except _Finished:
            pass
        return _log(core.dt, x0, rows), command
    finally:
        venv.close()


def _log(dt: float, x0: np.ndarray, rows: Mapping[str, list[np.ndarray]]) -> WalkLog:
    n = x0.shape[0]
    arrays = {
        k: np.array(v).reshape(len(v), n)
        if v
        else np.zeros((0, n), bool if k == "fallen" else float)
        for k, v in rows.items()
    }
    return WalkLog(dt, x0.copy(), **arrays)


def passing_time(x0: float, x: np.ndarray, dt: float, mark: float) -> float:
    """s from the start when the pelvis (x0 at the start, ``x`` after each tick of ``dt``)
    first gets ``mark`` metres from its start, linear within the tick; NaN if it never does."""
    walked = np.asarray(x, dtype=np.float64) - x0
    past = np.flatnonzero(walked >= mark)  # NaN (episode over) compares False
    if past.size == 0:
        return math.nan
    k = int(past[0])
    before = walked[k - 1] if k > 0 else 0.0
    return float(dt * (k + (mark - before) / (walked[k] - before)))


def first_fall(fallen: np.ndarray, dt: float) -> tuple[bool, float, int]:
    """Whether an env fell, when (s, end of the tick) and in which tick (its log length)."""
    ticks = np.flatnonzero(fallen)
    if ticks.size == 0:
        return False, math.nan, fallen.shape[0]
    return True, dt * (int(ticks[0]) + 1), int(ticks[0]) + 1


def prepare(
    env_id: str,
    heights: Sequence[float],
    bmis: Sequence[float],
    env_kwargs: Mapping[str, Any] | None,
    name: str,
    seconds: float,
) -> tuple[int, float, list[Patient], dict[str, Any]]:
    """Ticks of ``seconds`` (checked as ``name``), the tick, the patients (checked against the
    env's pilot ranges) and the env's settings."""
    seconds = check_positive(name, seconds, "s")
    settings = env_defaults(env_id, env_kwargs)
    patients = patient_grid(heights, bmis)
    check_patients(patients, settings, env_id)
    dt = float(settings.get("control_dt", CONTROL_DT))
    return max(1, int(round(seconds / dt))), dt, patients, settings
