"""Speed and memory of Exoped-v2 against Walker2d-v5, bare MuJoCo and Ruckig.

    python -m benchmarks.benchmark [--quick] [--repeats N] [--warmup N] [--scale S]
                                   [--only GROUP ...] [--json OUT] [--tracemalloc]

Everything runs in one process (the vector envs' workers aside). Within each group the
contenders are interleaved (A B C A B C ...) after a warm-up round, so that a change of
machine load hits them alike; a measurement is the median over the repeats and a ratio the
median of the per-repeat ratios, each pair measured back to back. The groups:

``rtf``
    Real-time factor (simulated s per wall s): ``Exoped-v2`` with a constant gait and
    ``Walker2d-v5`` with random actions, both through ``gym.make`` with their resets; bare
    MuJoCo on Exoped's own model (same timestep) with constant controls, restarted every
    0.2 s from the walking env's state so that it carries the same contacts, as
    ``mj_step(m, d, nstep)`` (the loop in C, the limit), a Python loop of ``mj_step``, and a
    Python loop of ``mj_step1`` + ``mj_step2`` (what a Python PID between them needs).
``planner``
    ``GaitGenerator.plan(physics_dt, n_substeps, params)`` per control tick (six
    trajectories and the IK), divided by the substeps: µs per physics step, with new random
    parameters every tick and with constant ones; Ruckig's online update of a 6-DoF
    trajectory (``update`` + ``pass_to_input``) with a new random target every cycle.
``vec``
    Env steps per second through SB3's ``SubprocVecEnv`` with 2 workers, random actions.
``ppo``
    ``PPO("MlpPolicy", n_steps=512, batch_size=256, device="cpu")`` training steps per second
    on that vector env.
``memory``
    RSS of one ``Exoped-v2`` over N env steps (random actions, a reset every episode):
    after a warm-up, during and at the end; the process's peak RSS.

The goals of the issue are printed with PASS or FAIL. The output is Markdown, ready for the
README; ``--json`` writes every repeat's value too. Progress goes to stderr. ``--quick``
takes about 5 minutes on a busy 2-core machine; the full run about half an hour, most of
it the 1,000,000-step memory run (``--only`` skips groups).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import functools
import gc
import importlib
import importlib.metadata
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np
import psutil

import exoped_env  # noqa: F401  (registers the ids)
from exoped_env.core.gait import GaitGenerator, GaitParams

EXOPED_ID = "Exoped-v2"
WALKER_ID = "Walker2d-v5"
GROUPS = ("rtf", "planner", "vec", "ppo", "memory")

CONSTANT_GAIT = GaitParams(step_length=0.6, clearance=0.1, step_time=1.2)  # m, m, s
BARE_RESTART = 0.2  # s: bare MuJoCo restarts from the walking env's state this often
_STATE = mujoco.mjtState.mjSTATE_INTEGRATION  # what a snapshot holds (qpos, qvel, ctrl, ...)
N_WORKERS = 2  # SubprocVecEnv workers
PPO_N_STEPS = 512  # rollout length per worker
PPO_BATCH_SIZE = 256
RUCKIG_DOFS = 6
RUCKIG_CYCLE = 0.02  # s, one control tick
RUCKIG_MAX_VELOCITY = 2.0  # m/s
RUCKIG_MAX_ACCELERATION = 10.0  # m/s^2
RUCKIG_MAX_JERK = 200.0  # m/s^3
RUCKIG_TARGET_RANGE = 0.5  # m: random targets uniform in [-range, range]
RUCKIG_TARGETS = 1000  # size of the table of random targets, cycled through
RUCKIG_CYCLES_PER_TICK = 20  # Ruckig cycles timed per planner tick: a measurement as long
MB = 1024.0 * 1024.0  # bytes

# Keys of the goals (see goals()).
GOAL_RTF_WALKER = "rtf_vs_walker"
GOAL_RTF_BARE = "rtf_vs_bare"
GOAL_PLANNER = "planner_vs_ruckig"
GOAL_MEMORY = "memory_growth"


@dataclass(frozen=True)
class Sizes:
    """How much work each measurement does; ``FULL`` and ``QUICK`` are the presets."""

    repeats: int = 5
    warmup: int = 1  # rounds of every contender before measuring
    sim_seconds: float = 20.0  # s simulated per real-time-factor measurement
    planner_ticks: int = 5000  # control ticks (gait) or cycles (Ruckig) per measurement
    vec_steps: int = 2000  # SubprocVecEnv steps (each steps every worker) per measurement
    ppo_steps: int = 8192  # PPO training steps per measurement
    memory_steps: int = 1_000_000
    memory_warmup: int = 10_000  # env steps before the first RSS sample
    memory_samples: int = 20  # RSS samples during the memory run

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sim_seconds) and self.sim_seconds > 0):
            raise ValueError(f"sim_seconds must be a number > 0 s, got {self.sim_seconds!r}")
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            low = 0 if f.name in ("warmup", "memory_warmup") else 1
            if f.name != "sim_seconds" and not (isinstance(value, int) and value >= low):
                raise ValueError(f"{f.name} must be an integer >= {low}, got {value!r}")

    def scaled(self, factor: float) -> Sizes:
        """Every work size times ``factor`` (repeats and warm-up rounds kept), at least 1."""
        if not (math.isfinite(factor) and factor > 0):
            raise ValueError(f"scale must be a finite number > 0, got {factor!r}")
        return dataclasses.replace(
            self,
            sim_seconds=max(0.2, self.sim_seconds * factor),
            planner_ticks=max(10, round(self.planner_ticks * factor)),
            vec_steps=max(10, round(self.vec_steps * factor)),
            # PPO learns in whole rollouts of N_WORKERS * PPO_N_STEPS steps
            ppo_steps=max(N_WORKERS * PPO_N_STEPS, round(self.ppo_steps * factor)),
            memory_steps=max(100, round(self.memory_steps * factor)),
            memory_warmup=round(self.memory_warmup * factor),
            memory_samples=max(2, min(self.memory_samples, round(self.memory_steps * factor))),
        )


FULL = Sizes()
QUICK = Sizes(
    repeats=3,
    sim_seconds=4.0,
    planner_ticks=1000,
    vec_steps=250,
    ppo_steps=2048,
    memory_steps=20_000,
    memory_warmup=2_000,
    memory_samples=10,
)


class Contender(NamedTuple):
    """One measured thing: ``measure()`` does the work once and returns the value."""

    name: str
    description: str
    unit: str
    measure: Callable[[], float]


class Goal(NamedTuple):
    """A goal of the issue: ``measured`` compared with ``target`` (``>=`` or ``<=``)."""

    key: str
    description: str
    measured: float
    comparison: str
    target: float
    note: str = ""

    @property
    def passed(self) -> bool:
        if not math.isfinite(self.measured):
            return False
        if self.comparison == ">=":
            return self.measured >= self.target
        return self.measured <= self.target


class MemoryResult(NamedTuple):
    """RSS of one env over a long run (MB); ``python_growth`` from tracemalloc if traced."""

    steps: int
    episodes: int
    rss_start: float  # MB, after the warm-up
    rss_end: float  # MB
    rss_max: float  # MB, largest sample during the run
    samples: list[tuple[int, float]]  # (steps done, RSS MB)
    python_growth: float | None  # MB of Python allocations still alive, or None

    @property
    def growth(self) -> float:
        return self.rss_end - self.rss_start


# ----------------------------------------------------------------------------- running


def interleave(
    contenders: Sequence[Contender], repeats: int, warmup: int = 1
) -> dict[str, list[float]]:
    """Run ``warmup`` rounds of every contender, then ``repeats`` rounds; values per name.

    Rounds go A B C, A B C, ...: each round measures every contender once, back to back.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    for _ in range(warmup):
        for contender in contenders:
            contender.measure()
    values: dict[str, list[float]] = {c.name: [] for c in contenders}
    for _ in range(repeats):
        for contender in contenders:
            gc.collect()
            values[contender.name].append(float(contender.measure()))
    return values


def paired_ratio(numerator: Sequence[float], denominator: Sequence[float]) -> float:
    """Median of the per-repeat ratios (pairs measured back to back)."""
    if len(numerator) != len(denominator) or not numerator:
        raise ValueError(
            f"need two equally long, non-empty series, got {len(numerator)} and "
            f"{len(denominator)} values"
        )
    pairs = zip(numerator, denominator, strict=True)
    return statistics.median(a / b if b else math.inf for a, b in pairs)


def _progress(message: str) -> None:
    print(f"[benchmark] {message}", file=sys.stderr, flush=True)


def _make_env(env_id: str) -> gym.Env:
    """Module-level env factory: picklable for the vector envs' worker processes."""
    importlib.import_module("exoped_env")  # registers the ids in a fresh worker
    return gym.make(env_id)


def _constant_action(env: gym.Env, params: GaitParams) -> np.ndarray:
    u = env.unwrapped
    action = u.action_map.to_action(params, u.step_length_scale)
    return np.clip(action, -1.0, 1.0).astype(np.float32)


# ----------------------------------------------------------------------------- group: rtf


def exoped_rtf(sim_seconds: float) -> Contender:
    """Exoped-v2 through gym.make, stepped with the constant gait; resets included."""
    env = gym.make(EXOPED_ID)
    dt = env.unwrapped.dt
    action = _constant_action(env, CONSTANT_GAIT)
    ticks = max(1, round(sim_seconds / dt))

    def measure() -> float:
        env.reset(seed=0)
        start = time.perf_counter()
        for _ in range(ticks):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        return ticks * dt / (time.perf_counter() - start)

    return Contender(
        "exoped_rtf",
        f"{EXOPED_ID} real-time factor, constant gait (Ls 0.6 m, Hs 0.1 m, ts 1.2 s)",
        "sim s / wall s",
        measure,
    )


def walker_rtf(sim_seconds: float) -> Contender:
    """Walker2d-v5 through gym.make, stepped with random actions; resets included."""
    env = gym.make(WALKER_ID)
    dt = env.unwrapped.dt
    steps = max(1, round(sim_seconds / dt))
    space = env.action_space
    rng = np.random.default_rng(0)
    actions = rng.uniform(space.low, space.high, (steps, *space.shape)).astype(space.dtype)

    def measure() -> float:
        env.reset(seed=0)
        start = time.perf_counter()
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        return steps * dt / (time.perf_counter() - start)

    return Contender(
        "walker_rtf",
        f"{WALKER_ID} real-time factor, random actions (dt {dt} s)",
        "sim s / wall s",
        measure,
    )


class WalkingSnapshots(NamedTuple):
    """MuJoCo states of Exoped-v2 walking the constant gait, one every ``ticks`` ticks."""

    model: mujoco.MjModel
    substeps: int  # physics steps per control tick
    ticks: int  # control ticks from one snapshot to the next
    states: list[np.ndarray]  # mj_getState(..., mjSTATE_INTEGRATION): qpos, qvel, ctrl, ...


@functools.cache
def walking_snapshots(sim_seconds: float) -> WalkingSnapshots:
    """Snapshots of ``sim_seconds`` of walking, every ``BARE_RESTART`` s (cached)."""
    env = gym.make(EXOPED_ID)
    u = env.unwrapped
    action = _constant_action(env, CONSTANT_GAIT)
    every = max(1, round(BARE_RESTART / u.dt))
    n_snapshots = max(1, round(sim_seconds / (every * u.dt)))
    size = mujoco.mj_stateSize(u.model, _STATE)
    env.reset(seed=0)
    states = []
    for _ in range(n_snapshots):
        state = np.empty(size)
        mujoco.mj_getState(u.model, u.data, state, _STATE)
        states.append(state)
        for _ in range(every):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
    return WalkingSnapshots(u.model, u.n_substeps, every, states)


def bare_mujoco_rtf(sim_seconds: float, mode: str) -> Contender:
    """Exoped's own model, no planner, IK or PID in Python: constant controls.

    The run restarts every ``BARE_RESTART`` s from the state the walking env had then (its
    controls included, held constant), so that it carries the walker's contact load.
    ``mode``: ``"nstep"`` calls ``mj_step(m, d, n_substeps)`` once per control tick (the
    stepping loop in C), ``"loop"`` calls ``mj_step`` per physics step from Python, and
    ``"split"`` calls ``mj_step1`` and ``mj_step2`` per physics step.
    """
    descriptions = {
        "nstep": "bare MuJoCo, mj_step(m, d, nstep={}) per tick (C loop)",
        "loop": "bare MuJoCo, Python loop of mj_step",
        "split": "bare MuJoCo, Python loop of mj_step1 + mj_step2",
    }
    if mode not in descriptions:
        raise ValueError(f"mode must be one of {sorted(descriptions)}, got {mode!r}")
    snapshots = walking_snapshots(sim_seconds)
    model, substeps, ticks = snapshots.model, snapshots.substeps, snapshots.ticks
    data = mujoco.MjData(model)
    steps = ticks * substeps
    simulated = len(snapshots.states) * steps * float(model.opt.timestep)

    def measure() -> float:
        elapsed = 0.0
        for state in snapshots.states:
            mujoco.mj_setState(model, data, state, _STATE)
            mujoco.mj_forward(model, data)
            start = time.perf_counter()
            if mode == "nstep":
                for _ in range(ticks):
                    mujoco.mj_step(model, data, substeps)
            elif mode == "loop":
                for _ in range(steps):
                    mujoco.mj_step(model, data)
            else:
                for _ in range(steps):
                    mujoco.mj_step1(model, data)
                    mujoco.mj_step2(model, data)
            elapsed += time.perf_counter() - start
        return simulated / elapsed

    description = descriptions[mode].format(substeps)
    return Contender(f"bare_{mode}_rtf", description, "sim s / wall s", measure)


def contact_load(sim_seconds: float) -> dict[str, float]:
    """Mean contacts and solver iterations per tick, walking env vs bare run (untimed).

    A bare run on fewer contacts than the walker would flatter the limit, on more the env.
    """
    env = gym.make(EXOPED_ID)
    u = env.unwrapped
    ticks = max(1, round(sim_seconds / u.dt))
    action = _constant_action(env, CONSTANT_GAIT)
    env.reset(seed=0)
    contacts, iterations = [], []
    for _ in range(ticks):
        env.step(action)
        contacts.append(u.data.ncon)
        iterations.append(u.data.solver_niter[0])
    snapshots = walking_snapshots(sim_seconds)
    data = mujoco.MjData(snapshots.model)
    bare_contacts, bare_iterations = [], []
    for state in snapshots.states:
        mujoco.mj_setState(snapshots.model, data, state, _STATE)
        mujoco.mj_forward(snapshots.model, data)
        for _ in range(snapshots.ticks):
            mujoco.mj_step(snapshots.model, data, snapshots.substeps)
            bare_contacts.append(data.ncon)
            bare_iterations.append(data.solver_niter[0])
    return {
        "exoped_contacts": float(np.mean(contacts)),
        "exoped_solver_iterations": float(np.mean(iterations)),
        "bare_contacts": float(np.mean(bare_contacts)),
        "bare_solver_iterations": float(np.mean(bare_iterations)),
        "substeps_per_tick": float(u.n_substeps),
        "physics_dt": float(u.physics_dt),
        "control_dt": float(u.dt),
    }


# ------------------------------------------------------------------------- group: planner


def gait_cost(ticks: int, changing: bool) -> Contender:
    """µs per physics step of ``GaitGenerator.plan`` as the env calls it, once per tick."""
    env = gym.make(EXOPED_ID)
    u = env.unwrapped
    gait = u.gait
    generator = GaitGenerator(
        gait.thigh, gait.shank, peak_mode=gait.peak_mode, min_remaining=gait.min_remaining
    )
    dt, substeps = u.physics_dt, u.n_substeps
    if changing:
        rng = np.random.default_rng(0)
        actions = rng.uniform(-1.0, 1.0, (ticks, 3))
        schedule = [u.action_map.to_params(a).params for a in actions]
    else:
        schedule = [CONSTANT_GAIT] * ticks

    def measure() -> float:
        generator.reset()
        start = time.perf_counter()
        for params in schedule:
            generator.plan(dt, substeps, params)
        return (time.perf_counter() - start) / (ticks * substeps) * 1e6

    what = "random parameters every tick" if changing else "constant parameters"
    return Contender(
        f"gait_{'random' if changing else 'constant'}_us",
        f"gait generator per physics step (plan({dt}, {substeps}, params) / {substeps}), {what}",
        "µs",
        measure,
    )


def ruckig_cost(cycles: int) -> Contender:
    """µs per control cycle of Ruckig's 6-DoF online update, a new random target each cycle.

    The targets come from a table of ``RUCKIG_TARGETS`` random ones, cycled through.
    """
    import ruckig  # a development dependency only

    otg = ruckig.Ruckig(RUCKIG_DOFS, RUCKIG_CYCLE)
    inp = ruckig.InputParameter(RUCKIG_DOFS)
    out = ruckig.OutputParameter(RUCKIG_DOFS)
    inp.max_velocity = [RUCKIG_MAX_VELOCITY] * RUCKIG_DOFS
    inp.max_acceleration = [RUCKIG_MAX_ACCELERATION] * RUCKIG_DOFS
    inp.max_jerk = [RUCKIG_MAX_JERK] * RUCKIG_DOFS
    rng = np.random.default_rng(0)
    table = rng.uniform(-RUCKIG_TARGET_RANGE, RUCKIG_TARGET_RANGE, (RUCKIG_TARGETS, RUCKIG_DOFS))
    table = table.tolist()
    rounds, rest = divmod(cycles, RUCKIG_TARGETS)
    chunks = [table] * rounds + ([table[:rest]] if rest else [])
    ok = (ruckig.Result.Working, ruckig.Result.Finished)
    zeros = [0.0] * RUCKIG_DOFS

    def measure() -> float:
        inp.current_position, inp.current_velocity, inp.current_acceleration = zeros, zeros, zeros
        start = time.perf_counter()
        for chunk in chunks:
            for target in chunk:
                inp.target_position = target
                result = otg.update(inp, out)
                if result not in ok:
                    raise RuntimeError(f"Ruckig update failed: {result}")
                out.pass_to_input(inp)
        return (time.perf_counter() - start) / cycles * 1e6

    return Contender(
        "ruckig_us",
        f"Ruckig({RUCKIG_DOFS}, {RUCKIG_CYCLE}) update + pass_to_input per cycle, random targets",
        "µs",
        measure,
    )


# ----------------------------------------------------------------------------- group: vec


def make_bench_vec_env(env_id: str) -> Any:
    """SB3 SubprocVecEnv of N_WORKERS copies of ``env_id``: the process-parallel contender."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = SubprocVecEnv([functools.partial(_make_env, env_id)] * N_WORKERS)
    venv.seed(0)
    venv.reset()
    return venv


def vec_env_rate(venv: Any, env_id: str, steps: int) -> Contender:
    """Env steps per second (all workers) through SubprocVecEnv, random actions."""
    space = venv.action_space
    rng = np.random.default_rng(0)
    actions = rng.uniform(space.low, space.high, (steps, venv.num_envs, *space.shape))
    actions = actions.astype(space.dtype)

    def measure() -> float:
        start = time.perf_counter()
        for action in actions:
            venv.step(action)
        return steps * venv.num_envs / (time.perf_counter() - start)

    key = "exoped" if env_id == EXOPED_ID else "walker"
    return Contender(
        f"{key}_vec_steps",
        f"{env_id} env steps/s, SubprocVecEnv with {venv.num_envs} workers, random actions",
        "steps/s",
        measure,
    )


def ppo_rate(venv: Any, env_id: str, steps: int) -> Contender:
    """PPO training steps per second on ``venv`` (rollouts and updates)."""
    from stable_baselines3 import PPO

    def measure() -> float:
        model = PPO(
            "MlpPolicy",
            venv,
            n_steps=PPO_N_STEPS,
            batch_size=PPO_BATCH_SIZE,
            device="cpu",
            seed=0,
            verbose=0,
        )
        start = time.perf_counter()
        model.learn(total_timesteps=steps)
        return model.num_timesteps / (time.perf_counter() - start)

    key = "exoped" if env_id == EXOPED_ID else "walker"
    return Contender(
        f"{key}_ppo_steps",
        f"{env_id} PPO training steps/s (n_steps={PPO_N_STEPS}, batch_size={PPO_BATCH_SIZE}, "
        f"{venv.num_envs} workers, cpu)",
        "steps/s",
        measure,
    )


def worker_memory(venv: Any) -> tuple[float, float]:
    """Summed RSS and USS (memory unique to each process) of a SubprocVecEnv's workers (MB).

    RSS counts the shared libraries (torch, MuJoCo) in every worker; USS does not.
    """
    rss = uss = 0
    for process in venv.processes:
        try:
            info = psutil.Process(process.pid).memory_full_info()
        except psutil.Error:
            continue
        rss, uss = rss + info.rss, uss + info.uss
    return rss / MB, uss / MB


# -------------------------------------------------------------------------- group: memory


def memory_growth(
    steps: int, warmup: int, samples: int = 10, trace: bool = False, seed: int = 0
) -> MemoryResult:
    """RSS of one Exoped-v2 over ``steps`` env steps with random actions and resets.

    The first sample is taken after ``warmup`` steps (caches, allocator pools and lazy
    imports settled), then ``samples`` more at even intervals; ``gc.collect()`` before the
    first and the last. With ``trace`` tracemalloc also counts the Python allocations still
    alive at the end that were made after the warm-up (slower).
    """
    if steps < 1 or samples < 1 or warmup < 0:
        raise ValueError(
            f"need steps >= 1, samples >= 1 and warmup >= 0, got {steps}, {samples}, {warmup}"
        )
    env = gym.make(EXOPED_ID)
    process = psutil.Process()
    rng = np.random.default_rng(seed)
    episodes = 0
    env.reset(seed=seed)

    def run(n: int) -> None:
        nonlocal episodes
        for _ in range(n):
            _, _, terminated, truncated, _ = env.step(rng.uniform(-1.0, 1.0, 3))
            if terminated or truncated:
                env.reset()
                episodes += 1

    run(warmup)
    episodes = 0
    gc.collect()
    if trace:
        tracemalloc.start()
        traced_start = tracemalloc.get_traced_memory()[0]
    rss_start = process.memory_info().rss / MB
    history = [(0, rss_start)]
    done = 0
    for k in range(1, samples + 1):
        chunk = steps * k // samples - done
        run(chunk)
        done += chunk
        if k == samples:
            gc.collect()
        history.append((done, process.memory_info().rss / MB))
    python_growth = None
    if trace:
        python_growth = (tracemalloc.get_traced_memory()[0] - traced_start) / MB
        tracemalloc.stop()
    env.close()
    return MemoryResult(
        steps=done,
        episodes=episodes,
        rss_start=rss_start,
        rss_end=history[-1][1],
        rss_max=max(rss for _, rss in history),
        samples=history,
        python_growth=python_growth,
    )


def peak_rss() -> float:
    """Peak RSS of this process so far (MB); Linux reports ru_maxrss in KiB."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 1024.0 if sys.platform != "darwin" else peak / MB


# ----------------------------------------------------------------------------- the report


def machine_info() -> dict[str, Any]:
    """The machine and software a run measured, for the README."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {}
    for package in ("numpy", "mujoco", "gymnasium", "stable_baselines3", "torch", "ruckig"):
        try:
            versions[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            versions[package] = "not installed"
    try:
        import torch

        torch_threads = torch.get_num_threads()
    except ImportError:
        torch_threads = None
    root = Path(__file__).resolve().parents[1]
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain"], cwd=root, capture_output=True, text=True
        ).stdout.strip()
        commit = f"{commit}{' (uncommitted changes)' if dirty else ''}" if commit else "unknown"
    except OSError:
        commit = "unknown"
    return {
        "cpu": cpu,
        "logical_cores": os.cpu_count(),
        "physical_cores": psutil.cpu_count(logical=False),
        "memory_gb": round(psutil.virtual_memory().total / 1024**3, 1),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "os": platform.platform(),
        "python": platform.python_version(),
        "versions": versions,
        "torch_threads": torch_threads,
        "commit": commit,
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
    }


def goals(results: Mapping[str, Any], memory: MemoryResult | None, full_memory: bool) -> list[Goal]:
    """The issue's goals from the measured series (those whose inputs were measured)."""
    out = []
    series = {name: entry["values"] for name, entry in results.items()}
    if {"exoped_rtf", "walker_rtf"} <= series.keys():
        out.append(
            Goal(
                GOAL_RTF_WALKER,
                f"{EXOPED_ID} RTF / {WALKER_ID} RTF",
                paired_ratio(series["exoped_rtf"], series["walker_rtf"]),
                ">=",
                1.0,
            )
        )
    if {"exoped_rtf", "bare_nstep_rtf"} <= series.keys():
        loops = [
            f"{what}: {paired_ratio(series['exoped_rtf'], series[name]):.2f}"
            for name, what in (
                ("bare_loop_rtf", "of mj_step"),
                ("bare_split_rtf", "of mj_step1 + mj_step2"),
            )
            if name in series
        ]
        note = f"vs Python loops {', '.join(loops)}" if loops else ""
        out.append(
            Goal(
                GOAL_RTF_BARE,
                f"{EXOPED_ID} RTF / bare mj_step (C loop) RTF",
                paired_ratio(series["exoped_rtf"], series["bare_nstep_rtf"]),
                ">=",
                0.70,
                note,
            )
        )
    if {"gait_random_us", "ruckig_us"} <= series.keys():
        note = ""
        if "gait_constant_us" in series:
            ratio = paired_ratio(series["gait_constant_us"], series["ruckig_us"])
            note = f"with constant parameters: {ratio:.2f}"
        out.append(
            Goal(
                GOAL_PLANNER,
                "gait generator µs per physics step / Ruckig µs per cycle (random inputs)",
                paired_ratio(series["gait_random_us"], series["ruckig_us"]),
                "<=",
                1.0,
                note,
            )
        )
    if memory is not None:
        note = "" if full_memory else "goal is for 1,000,000 steps; this run was shorter"
        out.append(
            Goal(
                GOAL_MEMORY,
                f"RSS growth over {memory.steps:,} env steps with resets (MB)",
                memory.growth,
                "<=",
                20.0,
                note,
            )
        )
    return out


def run(sizes: Sizes, groups: Sequence[str] = GROUPS, trace_memory: bool = False) -> dict[str, Any]:
    """Run the benchmark groups and return the report (``format_report`` prints it)."""
    unknown = sorted(set(groups) - set(GROUPS))
    if unknown:
        raise ValueError(f"groups must be among {list(GROUPS)}, got {unknown}")
    report: dict[str, Any] = {
        "machine": machine_info(),
        "sizes": dataclasses.asdict(sizes),
        "results": {},
        "diagnostics": {},
    }
    results = report["results"]

    def measure(contenders: list[Contender]) -> None:
        values = interleave(contenders, sizes.repeats, sizes.warmup)
        for c in contenders:
            results[c.name] = {
                "description": c.description,
                "unit": c.unit,
                "median": statistics.median(values[c.name]),
                "values": values[c.name],
            }

    if "rtf" in groups:
        _progress("real-time factors: Exoped-v2, Walker2d-v5, bare MuJoCo")
        measure(
            [
                exoped_rtf(sizes.sim_seconds),
                walker_rtf(sizes.sim_seconds),
                bare_mujoco_rtf(sizes.sim_seconds, "nstep"),
                bare_mujoco_rtf(sizes.sim_seconds, "loop"),
                bare_mujoco_rtf(sizes.sim_seconds, "split"),
            ]
        )
        report["diagnostics"].update(contact_load(sizes.sim_seconds))
    if "planner" in groups:
        _progress("gait generator and Ruckig")
        measure(
            [
                gait_cost(sizes.planner_ticks, changing=True),
                gait_cost(sizes.planner_ticks, changing=False),
                ruckig_cost(sizes.planner_ticks * RUCKIG_CYCLES_PER_TICK),
            ]
        )
    if "vec" in groups or "ppo" in groups:
        venvs = {env_id: make_bench_vec_env(env_id) for env_id in (EXOPED_ID, WALKER_ID)}
        try:
            if "vec" in groups:
                _progress(f"SubprocVecEnv with {N_WORKERS} workers")
                measure([vec_env_rate(v, i, sizes.vec_steps) for i, v in venvs.items()])
            if "ppo" in groups:
                _progress("PPO training")
                measure([ppo_rate(v, i, sizes.ppo_steps) for i, v in venvs.items()])
            for env_id, venv in venvs.items():
                key = "exoped" if env_id == EXOPED_ID else "walker"
                rss, uss = worker_memory(venv)
                report["diagnostics"][f"{key}_worker_rss_mb"] = rss
                report["diagnostics"][f"{key}_worker_uss_mb"] = uss
        finally:
            for venv in venvs.values():
                venv.close()
    memory = None
    if "memory" in groups:
        _progress(f"memory over {sizes.memory_steps:,} env steps")
        memory = memory_growth(
            sizes.memory_steps, sizes.memory_warmup, sizes.memory_samples, trace=trace_memory
        )
        report["memory"] = memory._asdict() | {"growth": memory.growth}
    report["diagnostics"]["peak_rss_mb"] = peak_rss()
    full_memory = sizes.memory_steps >= FULL.memory_steps
    report["goals"] = [
        g._asdict() | {"passed": g.passed} for g in goals(results, memory, full_memory)
    ]
    return report


def _format_value(value: float) -> str:
    if not math.isfinite(value):
        return str(value)
    if abs(value) >= 100:
        return f"{value:,.0f}"
    if abs(value) >= 10:
        return f"{value:.1f}"
    return f"{value:.3g}"


def tick_budget(results: Mapping[str, Any], diagnostics: Mapping[str, float]) -> str:
    """Where an Exoped-v2 control tick's wall time goes, from the medians (µs).

    The physics share is the bare ``mj_step(m, d, n_substeps)`` on the same model (the env
    runs a tick's substeps in C, as one MuJoCo rollout); the planner share is ``gait.plan``
    with constant parameters, as in the env run.
    """
    needed = {"exoped_rtf", "bare_nstep_rtf", "gait_constant_us"}
    if not needed <= results.keys() or "control_dt" not in diagnostics:
        return ""
    dt, substeps = diagnostics["control_dt"], diagnostics["substeps_per_tick"]
    tick = dt / results["exoped_rtf"]["median"] * 1e6
    physics = dt / results["bare_nstep_rtf"]["median"] * 1e6
    planner = results["gait_constant_us"]["median"] * substeps
    rest = tick - physics - planner
    return (
        f"An {EXOPED_ID} tick takes {tick:,.0f} µs: physics ({substeps:.0f} substeps in C, "
        f"as bare mj_step(m, d, {substeps:.0f})) ~{physics:,.0f} µs ({physics / tick:.0%}), "
        f"gait.plan {planner:,.0f} µs ({planner / tick:.0%}), the rest in Python (action map, "
        f"PID, rollout set-up, observation, reward, info, wrappers) {rest:,.0f} µs "
        f"({rest / tick:.0%})."
    )


def format_report(report: Mapping[str, Any]) -> str:
    """The report as Markdown: machine, measurements, goals."""
    m = report["machine"]
    v = m["versions"]
    sizes = report["sizes"]
    lines = [
        f"Machine: {m['cpu']}, {m['logical_cores']} logical cores ({m['physical_cores']} "
        f"physical), {m['memory_gb']} GB; {m['os']}; load average {m['load_average'][0]} at "
        f"start. Python {m['python']}, numpy {v['numpy']}, mujoco {v['mujoco']}, gymnasium "
        f"{v['gymnasium']}, stable-baselines3 {v['stable_baselines3']}, torch {v['torch']} "
        f"({m['torch_threads']} threads), ruckig {v['ruckig']}; commit {m['commit']}; "
        f"{m['date']}.",
        "",
        f"Medians of {sizes['repeats']} interleaved repeat{'s' if sizes['repeats'] != 1 else ''}"
        f" (after {sizes['warmup']} warm-up round{'s' if sizes['warmup'] != 1 else ''}); "
        f"{sizes['sim_seconds']:g} s simulated "
        f"per real-time factor, {sizes['planner_ticks']:,} ticks per planner timing, "
        f"{sizes['vec_steps']:,} vector steps, {sizes['ppo_steps']:,} PPO steps.",
        "",
        "| measurement | median | unit | repeats |",
        "|---|---:|---|---|",
    ]
    for entry in report["results"].values():
        values = ", ".join(_format_value(x) for x in entry["values"])
        lines.append(
            f"| {entry['description']} | {_format_value(entry['median'])} | {entry['unit']} "
            f"| {values} |"
        )
    d = report["diagnostics"]
    memory = report.get("memory")
    if memory:
        lines.append(
            f"| RSS of one {EXOPED_ID} process after warm-up / at the end / largest sample "
            f"({memory['steps']:,} steps, {memory['episodes']:,} episodes) | "
            f"{memory['rss_start']:.1f} / {memory['rss_end']:.1f} / {memory['rss_max']:.1f} "
            f"| MB | |"
        )
        if memory["python_growth"] is not None:
            lines.append(
                f"| Python allocations alive at the end made after warm-up (tracemalloc) | "
                f"{memory['python_growth']:.3f} | MB | |"
            )
    for key, label in (("exoped", EXOPED_ID), ("walker", WALKER_ID)):
        if f"{key}_worker_rss_mb" in d:
            lines.append(
                f"| RSS / USS of the {N_WORKERS} SubprocVecEnv workers together, {label} | "
                f"{d[f'{key}_worker_rss_mb']:.0f} / {d[f'{key}_worker_uss_mb']:.0f} | MB | |"
            )
    lines.append(f"| peak RSS of the benchmark process | {d['peak_rss_mb']:.0f} | MB | |")
    lines.append("")
    if "exoped_contacts" in d:
        lines.append(
            f"Physics: {d['substeps_per_tick']:.0f} substeps of {d['physics_dt'] * 1e3:g} ms "
            f"per {d['control_dt'] * 1e3:g} ms control tick; mean contacts "
            f"{d['exoped_contacts']:.1f} walking vs {d['bare_contacts']:.1f} in the bare run, "
            f"solver iterations {d['exoped_solver_iterations']:.2f} vs "
            f"{d['bare_solver_iterations']:.2f}."
        )
    budget = tick_budget(report["results"], d)
    if budget:
        lines.append(budget)
    lines += ["", "| goal | measured | target | result | note |", "|---|---:|---|---|---|"]
    for g in report["goals"]:
        lines.append(
            f"| {g['description']} | {_format_value(g['measured'])} | {g['comparison']} "
            f"{_format_value(g['target'])} | {'PASS' if g['passed'] else 'FAIL'} | {g['note']} |"
        )
    return "\n".join(lines)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.benchmark",
        description="Speed and memory of Exoped-v2 against Walker2d-v5, bare MuJoCo and Ruckig.",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="small sizes (a few minutes; 20,000 memory steps instead of 1,000,000)",
    )
    parser.add_argument(
        "--repeats", type=int, help="measured rounds per group (default 5, 3 with --quick)"
    )
    parser.add_argument(
        "--warmup", type=int, help="unmeasured rounds before the repeats (default 1)"
    )
    parser.add_argument(
        "--scale", type=float, default=1.0, help="multiply every work size (0.05: a smoke test)"
    )
    parser.add_argument(
        "--only", nargs="+", choices=GROUPS, default=list(GROUPS), help="run only these groups"
    )
    parser.add_argument("--json", type=Path, help="also write the full report to this file")
    parser.add_argument(
        "--tracemalloc", action="store_true", help="trace Python allocations in the memory run"
    )
    args = parser.parse_args(argv)
    sizes = QUICK if args.quick else FULL
    if args.repeats is not None:
        if args.repeats < 1:
            parser.error(f"--repeats must be >= 1, got {args.repeats}")
        sizes = dataclasses.replace(sizes, repeats=args.repeats)
    if args.warmup is not None:
        if args.warmup < 0:
            parser.error(f"--warmup must be >= 0, got {args.warmup}")
        sizes = dataclasses.replace(sizes, warmup=args.warmup)
    if not (math.isfinite(args.scale) and args.scale > 0):
        parser.error(f"--scale must be a finite number > 0, got {args.scale}")
    if args.scale != 1.0:
        sizes = sizes.scaled(args.scale)
    report = run(sizes, args.only, trace_memory=args.tracemalloc)
    print(format_report(report))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2, default=_json_default) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
