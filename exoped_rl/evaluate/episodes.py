"""Seeded evaluation episodes of one policy, side by side in one batched vector env.

``run_episodes`` runs episode ``i`` from ``reset(seed=seeds[i])`` in env ``i`` of an Exoped
vector env (``gym.make_vec``, one batched tick for all of them) until it ends, and measures
each episode from the tick's ``info`` (``METRICS``). Env ``i`` of the batch equals a single
env reset with ``seeds[i]`` bit for bit for the same actions; a model's actions on a batch
of observations may differ from its actions on one observation in the last float bits.
``run_episode`` runs one episode in a single env and can record and render it. Both step
through ``exoped_env.envs.rollout``, the one episode loop.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from exoped_env.envs.rollout import Act, Step, TickLog, rollout

#: Metric -> (unit, description), in table order.
METRICS: dict[str, tuple[str, str]] = {
    "return": ("-", "sum of rewards"),
    "distance": ("m", "pelvis x at the end minus at the start"),
    "mean_speed": ("m/s", "distance / episode duration"),
    "speed_error": ("m/s", "RMS over ticks of the walking speed minus the command (0: none)"),
    "fell": ("-", "1 if the episode ended in a fall or a physics error"),
    "trips": ("-", "frontal contacts with obstacles"),
    "jerk_rms": ("m/s^3", "RMS over time of the norm of the six planned jerks"),
    "energy": ("J", "electrical energy drawn by the four motors"),
    "tracking_rms": ("deg", "RMS joint reference - measured angle"),
    "length": ("ticks", "episode length"),
    # what the policy asked of the hardware (audit), from the env's info
    "hip_torque_ratio": ("-", "RMS hip torque / continuous rating (the worse hip)"),
    "knee_torque_ratio": ("-", "RMS knee torque / continuous rating (the worse knee)"),
    "at_torque_limit": ("-", "share of physics steps at a current or voltage limit (worst joint)"),
    "peak_winding": ("deg C", "highest winding temperature"),
    "slip": ("m", "sliding of the feet in contact, both feet"),
    "ik_clamped": ("-", "share of ticks with a planned leg more than 1 mm out of reach"),
    "arm_work": ("J", "the arms' work per stride begun (positive: they pushed; 0: no arms)"),
}
IK_CLAMP_AUDIT = 1e-3  # m: an IK clamp beyond this counts in the audit
MAX_BATCH = 100  # envs per batch: more episodes run in consecutive batches


class EpisodeResult(NamedTuple):
    """The metrics of one episode (see ``METRICS``) and how it ended."""

    seed: int
    metrics: dict[str, float]
    terminated: bool
    physics_error: str


def run_episodes(
    env_id: str,
    env_kwargs: Mapping[str, Any],
    policy: Any,
    seeds: Sequence[int],
    *,
    deterministic: bool = True,
    max_episode_steps: int | None = None,
    make_policy: Any = None,
) -> list[EpisodeResult]:
    """One episode per seed, ``MAX_BATCH`` at a time; results in the order of ``seeds``.

    ``policy`` has SB3's ``predict`` and takes batches of observations. ``make_policy``, if
    given, is called with each batch's vector env and returns the policy to use on it (for
    baselines, which read the env they drive).
    """
    results: list[EpisodeResult] = []
    seeds = [int(s) for s in seeds]
    for start in range(0, len(seeds), MAX_BATCH):
        chunk = seeds[start : start + MAX_BATCH]
        kwargs = dict(env_kwargs)
        if max_episode_steps is not None:
            kwargs["max_episode_steps"] = int(max_episode_steps)
        venv = gym.make_vec(
            env_id, num_envs=len(chunk), vectorization_mode="vector_entry_point", **kwargs
        )
        try:
            chosen = policy if make_policy is None else make_policy(venv)
            results += measure(venv, acting(chosen, deterministic), chunk)
        finally:
            venv.close()
    return results


class EpisodeMeter:
    """The ``METRICS`` of N episodes, accumulated tick by tick from the env's ``info``.

    ``add(live, reward, info)`` takes one tick of N envs (``info`` as ``(N, ...)`` arrays,
    the batched tick's or a single env's with a leading axis of one); entries where ``live``
    is False are ignored (envs whose episode already ended).
    """

    def __init__(self, n: int, dt: float, continuous_torque: float, has_command: bool) -> None:
        self.n, self.dt, self.rating, self.has_command = n, dt, continuous_torque, has_command
        self.sums = {
            k: np.zeros(n)
            for k in ("return", "length", "jerk_sq", "tracking_sq", "energy", "speed_sq")
        }
        self.sums.update(slip=np.zeros(n), ik=np.zeros(n), arm_work=np.zeros(n))
        self.strides = np.zeros(n)
        self.torque_sq, self.at_limit = np.zeros((n, 4)), np.zeros((n, 4))
        self.peak = np.full(n, -np.inf)
        self.x0, self.x = np.zeros(n), np.zeros(n)
        self.trips, self.fell = np.zeros(n), np.zeros(n, dtype=bool)
        self.terminated = np.zeros(n, dtype=bool)
        self.errors = [""] * n

    def start(self, x_position: np.ndarray) -> None:
        """The pelvis x of every env at the reset."""
        self.x0 = np.asarray(x_position, dtype=np.float64).reshape(self.n).copy()
        self.x = self.x0.copy()

    def add(self, live: np.ndarray, reward: np.ndarray, info: Mapping[str, np.ndarray]) -> None:
        m, s = live, self.sums
        s["return"][m] += np.asarray(reward, dtype=np.float64)[m]
        s["length"][m] += 1
        s["jerk_sq"][m] += info["jerk_sq"][m]
        s["tracking_sq"][m] += np.square(info["tracking_error"])[m]
        s["energy"][m] += (info["electrical_power"] * self.dt)[m]
        s["speed_sq"][m] += np.square(info["walking_speed"] - info["speed_command"])[m]
        s["slip"][m] += info["slip"][m]
        s["ik"][m] += (info["ik_excess"] > IK_CLAMP_AUDIT)[m]
        if "arm_work" in info:
            s["arm_work"][m] += info["arm_work"][m]
        self.strides[m] = info["stride"][m]
        self.torque_sq[m] += info["joint_torque_sq"][m]
        self.at_limit[m] += info["torque_at_limit"][m]
        self.peak[m] = np.maximum(self.peak[m], info["winding_temperature"].max(axis=1)[m])
        self.x[m] = info["x_position"][m]
        if "trips" in info:
            self.trips[m] = info["trips"][m]
        error = np.asarray(info.get("physics_error", np.full(self.n, ""))) != ""
        self.fell[m] = (info["fallen"] | error)[m]
        for i in np.flatnonzero(m & error).tolist():
            self.errors[i] = str(info["physics_error"][i])

    def end(self, done: np.ndarray, terminated: np.ndarray) -> None:
        """Envs ``done`` ended their episode this tick (``terminated``: not by the time limit)."""
        self.terminated[done] = np.asarray(terminated)[done]

    def observe(self, step: Step) -> None:
        """One step of ``exoped_env.envs.rollout``: ``add`` its live envs, ``end`` those done."""
        self.add(step.live, step.reward, step.info)
        self.end(step.done, step.terminated)

    @classmethod
    def of(cls, env: Any) -> EpisodeMeter:
        """A meter for the envs of ``env`` (a single env: N = 1, or an Exoped vector env)."""
        core = env.unwrapped.core
        commanded = core.tasks["command"].settings.commanded
        return cls(core.n_envs, core.dt, core.drive.continuous_torque, commanded)

    def results(self, seeds: Sequence[int]) -> list[EpisodeResult]:
        s = self.sums
        distance = self.x - self.x0
        out = []
        for i, seed in enumerate(seeds):
            steps = max(s["length"][i], 1.0)
            metrics = {
                "return": float(s["return"][i]),
                "distance": float(distance[i]),
                "mean_speed": float(distance[i] / (steps * self.dt)),
                "speed_error": math.sqrt(s["speed_sq"][i] / steps) if self.has_command else 0.0,
                "fell": float(self.fell[i]),
                "trips": float(self.trips[i]),
                "jerk_rms": math.sqrt(s["jerk_sq"][i] / steps),
                "energy": float(s["energy"][i]),
                "tracking_rms": math.degrees(math.sqrt(s["tracking_sq"][i] / steps)),
                "length": float(s["length"][i]),
                "hip_torque_ratio": float(np.sqrt(self.torque_sq[i, [0, 2]] / steps).max())
                / self.rating,
                "knee_torque_ratio": float(np.sqrt(self.torque_sq[i, [1, 3]] / steps).max())
                / self.rating,
                "at_torque_limit": float(self.at_limit[i].max() / steps),
                "peak_winding": float(self.peak[i]),
                "slip": float(s["slip"][i]),
                "ik_clamped": float(s["ik"][i] / steps),
                "arm_work": float(s["arm_work"][i] / max(self.strides[i] + 1.0, 1.0)),
            }
            out.append(EpisodeResult(int(seed), metrics, bool(self.terminated[i]), self.errors[i]))
        return out


def acting(policy: Any, deterministic: bool = True) -> Act:
    """``policy``'s SB3 ``predict`` as ``exoped_env.envs.rollout``'s ``act``."""

    def act(observation: np.ndarray, starts: np.ndarray) -> np.ndarray:
        return policy.predict(observation, episode_start=starts, deterministic=deterministic)[0]

    return act


def measure(
    venv: Any, act: Act, seeds: list[int], max_ticks: int | None = None
) -> list[EpisodeResult]:
    """Episode ``i`` of ``seeds`` in env ``i`` of ``venv``, measured (``max_ticks``: at most
    that many ticks; envs still walking then have not terminated)."""
    meter = EpisodeMeter.of(venv)
    rollout(
        venv,
        act,
        seeds,
        meter.observe,
        on_reset=lambda info: meter.start(info["x_position"]),
        max_ticks=max_ticks,
    )
    return meter.results(seeds)


class EpisodeTrace(NamedTuple):
    """Time series of one episode, for the paper-style plots.

    Tick arrays have one row per control tick (``tick_time`` = its start), substep arrays
    one row per physics substep (joint columns: right hip, right knee, left hip, left knee).
    """

    tick_time: np.ndarray  # s
    params: np.ndarray  # (n, 3) Ls (m), Hs (m), ts (s) in force
    time: np.ndarray  # s, substeps
    planned_position: np.ndarray  # (m, 6) m, gait.COORDINATES
    joint_reference: np.ndarray  # (m, 4) rad
    joint_position: np.ndarray  # (m, 4) rad
    torque: np.ndarray  # (m, 4) N m
    current: np.ndarray  # (m, 4) A
    pelvis: np.ndarray  # (m, 2) world x, z, m


def run_episode(
    env: gym.Env,
    policy: Any,
    seed: int,
    *,
    deterministic: bool = True,
    record: bool = False,
    render_every: int = 0,
) -> tuple[EpisodeResult, EpisodeTrace | None, list[np.ndarray]]:
    """Run one episode of a single env from ``env.reset(seed=seed)`` to its end.

    ``record`` keeps the time series (``EpisodeTrace``); ``render_every > 0`` renders every
    that many ticks (the env must have ``render_mode="rgb_array"``).
    """
    dt = env.unwrapped.dt
    meter = EpisodeMeter.of(env)
    log = TickLog(EpisodeTrace._fields[2:])
    per_tick: list[list[float]] = []
    frames = []

    def on_reset(info: Mapping[str, np.ndarray]) -> None:
        meter.start(info["x_position"])
        if render_every > 0:
            frames.append(env.render())

    def on_step(step: Step) -> None:
        meter.observe(step)
        if record:
            log.add(env.unwrapped.last_tick)
            per_tick.append([step.info[k][0] for k in ("step_length", "clearance", "step_time")])
        if render_every > 0 and (step.tick + 1) % render_every == 0:
            frames.append(env.render())

    length = rollout(env, acting(policy, deterministic), seed, on_step, on_reset=on_reset)
    trace = None
    if record:
        tick_time = dt * np.arange(length, dtype=np.float64)
        trace = EpisodeTrace(tick_time, np.array(per_tick), **log.arrays())
    return meter.results([seed])[0], trace, frames


def summarize(results: Sequence[EpisodeResult]) -> dict[str, dict[str, float]]:
    """Mean and (population) standard deviation of each metric over episodes."""
    out = {}
    for name in METRICS:
        values = np.array([r.metrics[name] for r in results], dtype=np.float64)
        out[name] = {"mean": float(values.mean()), "std": float(values.std())}
    out["fell"]["count"] = float(sum(r.metrics["fell"] for r in results))
    return out
