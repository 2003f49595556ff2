"""Benchmark of the batched environments: N exoskeletons per call, against the alternatives.

    python -m benchmarks.batch [--quick] [--memory] [--reference REV] [--json OUT]

All contenders of a measurement run interleaved in one process and the goals are paired
ratios measured in the same run (``benchmarks.harness``):

- ``ExopedVectorEnv`` env steps/s and real-time factor for N in 1, 8, 32, 64 (random
  actions), and the bare batched physics of the same model (the same ``Batch`` calls with
  constant controls: no planner, no rewards, no Python tick);
- ``SubprocVecEnv`` with 2 workers of the single env and of ``Walker2d-v5``;
- SB3 PPO training steps/s through ``ExopedVecEnv`` (N 16, 32) and through
  ``SubprocVecEnv(2)``, at the same rollout size (n_steps x n_envs), epochs and batch size;
- the single env's real-time factor against ``Walker2d-v5``'s, both through ``gym.make``;
- the stride interface against the tick interface in a batch of 32, driven by the gait
  library (``benchmarks.strides``);
- optionally (``--reference REV``) ``ExopedVectorEnv`` at N = 64 of commit ``REV``, in a child
  process from a worktree of it, interleaved with this checkout's (``benchmarks.reference``);
- optionally (``--memory``) the RSS growth over 1M env steps at N = 64.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import importlib
import json
import time
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from benchmarks.harness import (
    Contender,
    Goal,
    format_report,
    loop_rate,
    machine_info,
    paired_ratio,
    progress,
    record,
)
from benchmarks.reference import ReferenceEnv
from exoped_env.sim.physics import BatchPhysics, default_threads

EXOPED_ID = "Exoped-v2"
WALKER_ID = "Walker2d-v5"
N_WORKERS = 2  # SubprocVecEnv workers
CONSTANT_GAIT = (0.6, 0.1, 1.2)  # Ls m, Hs m, ts s: the single env's real-time factor
SIZES_N = (1, 8, 32, 64)
PPO_N_ENVS = (16, 32)
REFERENCE_N = 64  # the batch size at which --reference compares two commits
ROLLOUT = 4096  # n_steps x n_envs of every PPO contender
PPO_BATCH = 256
PPO_EPOCHS = 10


@dataclasses.dataclass(frozen=True)
class BatchSizes:
    """How much work each measurement does."""

    vector_steps: int = 300  # vector steps per env-rate measurement
    subproc_steps: int = 1000
    ppo_steps: int = 2 * ROLLOUT
    repeats: int = 5
    warmup: int = 1
    memory_steps: int = 1_000_000
    sim_seconds: float = 20.0
    stride_seconds: float = 5.0  # inside step, per stride- or tick-interface round


FULL = BatchSizes()
QUICK = BatchSizes(
    vector_steps=100,
    subproc_steps=300,
    ppo_steps=ROLLOUT,
    repeats=3,
    memory_steps=100_000,
    sim_seconds=10.0,
    stride_seconds=2.0,
)


def _progress(message: str) -> None:
    progress("batch benchmark", message)


def _make_env(env_id: str) -> gym.Env:
    """Module-level env factory: picklable for the vector envs' worker processes."""
    importlib.import_module("exoped_env")  # registers the ids in a fresh worker
    return gym.make(env_id)


def single_rtf(env_id: str, sim_seconds: float) -> Contender:
    """Real-time factor of one env through ``gym.make``, resets included: Exoped with the
    constant gait, Walker2d-v5 with random actions."""
    env = gym.make(env_id)
    dt = env.unwrapped.dt
    steps = max(1, round(sim_seconds / dt))
    if env_id == EXOPED_ID:
        from exoped_env.core.gait_params import GaitParams

        u = env.unwrapped
        gait = u.action_map.to_action(GaitParams(*CONSTANT_GAIT), u.step_length_scale)
        actions = np.tile(np.clip(gait, -1.0, 1.0).astype(np.float32), (steps, 1))
        key, what = "exoped_rtf", "constant gait (Ls 0.6 m, Hs 0.1 m, ts 1.2 s)"
    else:
        space = env.action_space
        rng = np.random.default_rng(0)
        actions = rng.uniform(space.low, space.high, (steps, *space.shape)).astype(space.dtype)
        key, what = "walker_rtf", f"random actions (dt {dt} s)"

    def step(action: np.ndarray) -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    def measure() -> float:
        env.reset(seed=0)
        return loop_rate(step, actions, dt)

    return Contender(key, f"{env_id} real-time factor, {what}", "sim s / wall s", measure)


def vector_env(n: int, nthread: int | None = None, **env_kwargs: Any) -> Any:
    """An ``ExopedVectorEnv`` of ``n`` envs (``env_kwargs``), reset with seed 0."""
    from exoped_env.envs.vector import ExopedVectorEnv

    venv = ExopedVectorEnv(n, nthread=nthread, **env_kwargs)
    venv.reset(seed=0)
    return venv


def env_rate(venv: Any, steps: int) -> Contender:
    """``venv`` (an ``ExopedVectorEnv``) with random actions: env steps/s."""
    n = venv.num_envs
    actions = np.random.default_rng(0).uniform(-1.0, 1.0, (steps, n, 3))
    return Contender(
        f"vector_{n}",
        f"ExopedVectorEnv N={n}, env steps/s, random actions",
        "steps/s",
        lambda: loop_rate(venv.step, actions, n),
    )


def bare_rate(core: Any, steps: int, nthread: int | None = None) -> Contender:
    """The bare batched physics of ``core`` (an ``ExopedBatch``: its model, N and substeps)
    with constant standing controls: env steps/s."""
    n = core.n_envs
    physics = BatchPhysics(core.model, n, core.n_substeps, nthread)
    physics.reset(np.arange(n), np.tile(core.model.qpos0, (n, 1)), np.zeros((n, core.model.nv)))
    ctrl = physics.control_buffer()
    ctrl[:] = 0.0  # standing setpoints, held
    return Contender(
        f"bare_{n}",
        f"bare batched physics N={n} (same Batch calls, constant ctrl)",
        "steps/s",
        lambda: loop_rate(lambda _: physics.tick(ctrl), range(steps), n),
    )


def vector_rate(n: int, steps: int, nthread: int) -> tuple[Contender, Contender]:
    """ExopedVectorEnv with random actions: env steps/s; and its bare batched physics."""
    venv = vector_env(n, nthread)
    return env_rate(venv, steps), bare_rate(venv.core, steps, nthread)


def subproc_rate(env_id: str, steps: int) -> tuple[Contender, Any]:
    """Env steps/s (all workers, random actions) through SB3's ``SubprocVecEnv`` of
    ``N_WORKERS`` single envs, and that vector env (the process-parallel contender)."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = SubprocVecEnv([functools.partial(_make_env, env_id)] * N_WORKERS)
    venv.seed(0)
    venv.reset()
    space = venv.action_space
    rng = np.random.default_rng(0)
    actions = rng.uniform(space.low, space.high, (steps, venv.num_envs, *space.shape))
    actions = actions.astype(space.dtype)

    def measure() -> float:
        return loop_rate(venv.step, actions, venv.num_envs)

    key = "exoped" if env_id == EXOPED_ID else "walker"
    contender = Contender(
        f"subproc_{key}",
        f"{env_id} SubprocVecEnv({N_WORKERS}), env steps/s, random actions",
        "steps/s",
        measure,
    )
    return contender, venv


def ppo_rate(venv: Any, name: str, steps: int) -> Contender:
    from stable_baselines3 import PPO

    n_steps = ROLLOUT // venv.num_envs

    def measure() -> float:
        model = PPO(
            "MlpPolicy",
            venv,
            n_steps=n_steps,
            batch_size=PPO_BATCH,
            n_epochs=PPO_EPOCHS,
            device="cpu",
            seed=0,
            verbose=0,
        )
        start = time.perf_counter()
        model.learn(total_timesteps=steps)
        return model.num_timesteps / (time.perf_counter() - start)

    return Contender(
        f"ppo_{name}",
        f"PPO training steps/s, {name} (n_steps {n_steps} x {venv.num_envs} envs, batch "
        f"{PPO_BATCH}, {PPO_EPOCHS} epochs)",
        "steps/s",
        measure,
    )


class MemoryGrowth(NamedTuple):
    steps: int
    rss_start: float
    rss_end: float

    @property
    def growth(self) -> float:
        return self.rss_end - self.rss_start


def memory_growth(steps: int, n: int = 64) -> MemoryGrowth:
    """RSS (MB) of one process stepping ExopedVectorEnv(N) with random actions and autoresets."""
    import psutil

    from exoped_env.envs.vector import ExopedVectorEnv

    venv = ExopedVectorEnv(n)
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    process = psutil.Process()
    vector_steps = steps // n
    warmup = max(1, vector_steps // 20)
    for _ in range(warmup):
        venv.step(rng.uniform(-1.0, 1.0, (n, 3)))
    start = process.memory_info().rss / 2**20
    for _ in range(vector_steps):
        venv.step(rng.uniform(-1.0, 1.0, (n, 3)))
    return MemoryGrowth(vector_steps * n, start, process.memory_info().rss / 2**20)


def interface_rate(decision: str, n: int, seconds: float) -> Contender:
    """Env ticks per second inside ``step`` of the ``decision`` interface ("tick" or
    "stride") in a batch of ``n``, driven by the speed-matched table (``benchmarks.strides``)."""
    from benchmarks.strides import rate

    return Contender(
        f"{decision}_interface_{n}",
        f"{decision} interface N={n}, env ticks/s inside step, the speed-matched table",
        "ticks/s",
        lambda: rate(decision, n, seconds, "library", 0.0, 0)[0],
    )


def run(sizes: BatchSizes, memory: bool = False, reference: str | None = None) -> dict[str, Any]:
    nthread = default_threads()
    report: dict[str, Any] = {
        "machine": machine_info() | {"threads": nthread},
        "sizes": dataclasses.asdict(sizes),
        "results": {},
    }
    results = report["results"]

    def measure(contenders: list[Contender]) -> dict[str, list[float]]:
        return record(results, contenders, sizes.repeats, sizes.warmup)

    _progress(f"vector env vs bare batched physics, N in {SIZES_N}, {nthread} threads")
    pairs = [vector_rate(n, sizes.vector_steps, nthread) for n in SIZES_N]
    contenders = [c for pair in pairs for c in pair]
    other = None
    if reference is not None:
        _progress(f"the reference: ExopedVectorEnv N = {REFERENCE_N} of {reference}")
        other = ReferenceEnv(reference, REFERENCE_N, sizes.vector_steps, nthread)
        contenders.append(other.contender())
    try:
        values = measure(contenders)
    finally:
        if other is not None:
            other.close()
    _progress("stride interface vs tick interface, N = 32")
    values |= measure([interface_rate(d, 32, sizes.stride_seconds) for d in ("tick", "stride")])
    _progress("SubprocVecEnv(2): Exoped-v2 and Walker2d-v5")
    sub_exoped, venv_exoped = subproc_rate(EXOPED_ID, sizes.subproc_steps)
    sub_walker, venv_walker = subproc_rate(WALKER_ID, sizes.subproc_steps)
    try:
        values |= measure([sub_exoped, sub_walker])
        _progress("PPO training")
        from exoped_rl.train.vec_env import ExopedVecEnv

        batched = {n: ExopedVecEnv(EXOPED_ID, n, nthread=nthread) for n in PPO_N_ENVS}
        values |= measure(
            [ppo_rate(v, f"batched_{n}", sizes.ppo_steps) for n, v in batched.items()]
            + [ppo_rate(venv_exoped, "subproc_2", sizes.ppo_steps)]
        )
    finally:
        venv_exoped.close()
        venv_walker.close()
    _progress("single-env real-time factor vs Walker2d-v5")
    values |= measure([single_rtf(i, sizes.sim_seconds) for i in (EXOPED_ID, WALKER_ID)])
    dt = 0.02
    for n in SIZES_N:
        results[f"rtf_vector_{n}"] = {
            "description": f"ExopedVectorEnv N={n}, real-time factor of the machine",
            "unit": "sim s / wall s",
            "median": results[f"vector_{n}"]["median"] * dt,
            "values": [v * dt for v in values[f"vector_{n}"]],
        }
    best_ppo = max(PPO_N_ENVS, key=lambda n: results[f"ppo_batched_{n}"]["median"])
    goals = [
        Goal(
            "vector_vs_bare",
            "ExopedVectorEnv / bare batched physics, N = 32",
            paired_ratio(values["vector_32"], values["bare_32"]),
            ">=",
            0.7,
        ),
        Goal(
            "vector_vs_bare_64",
            "ExopedVectorEnv / bare batched physics, N = 64",
            paired_ratio(values["vector_64"], values["bare_64"]),
            ">=",
            0.95,
        ),
        Goal(
            "stride_vs_tick",
            "stride interface / tick interface, N = 32, env ticks/s",
            paired_ratio(values["stride_interface_32"], values["tick_interface_32"]),
            ">=",
            0.8,
        ),
        Goal(
            "vector_vs_subproc",
            "ExopedVectorEnv N = 32 / single env via SubprocVecEnv(2)",
            paired_ratio(values["vector_32"], values["subproc_exoped"]),
            ">=",
            5.0,
        ),
        Goal(
            "vector_vs_walker",
            "ExopedVectorEnv N = 32 / Walker2d-v5 via SubprocVecEnv(2)",
            paired_ratio(values["vector_32"], values["subproc_walker"]),
            ">=",
            2.0,
        ),
        Goal(
            "ppo_vs_subproc",
            f"PPO via ExopedVecEnv (N = {best_ppo}) / via SubprocVecEnv(2)",
            paired_ratio(values[f"ppo_batched_{best_ppo}"], values["ppo_subproc_2"]),
            ">=",
            3.0,
        ),
        Goal(
            "single_rtf",
            "single env RTF / Walker2d-v5 RTF",
            paired_ratio(values["exoped_rtf"], values["walker_rtf"]),
            ">=",
            0.7,
        ),
    ]
    if reference is not None:
        goals.append(
            Goal(
                "vector_vs_reference",
                f"ExopedVectorEnv N = {REFERENCE_N} / the same of {reference}",
                paired_ratio(values[f"vector_{REFERENCE_N}"], values[f"reference_{REFERENCE_N}"]),
                ">=",
                1.5,
            )
        )
    if memory:
        _progress(f"memory over {sizes.memory_steps:,} env steps at N = 64")
        m = memory_growth(sizes.memory_steps)
        report["memory"] = m._asdict() | {"growth": m.growth}
        goals.append(
            Goal(
                "memory",
                f"RSS growth over {m.steps:,} env steps at N = 64 (MB)",
                m.growth,
                "<=",
                20.0,
            )
        )
    report["goals"] = [g._asdict() | {"passed": g.passed} for g in goals]
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes (a few minutes)")
    parser.add_argument("--memory", action="store_true", help="also the 1M-step memory run")
    parser.add_argument(
        "--reference",
        metavar="REV",
        help="also measure the batched env of this commit (a git worktree of it), N = 64",
    )
    parser.add_argument("--json", type=Path, help="write the report as JSON here")
    args = parser.parse_args(argv)
    report = run(QUICK if args.quick else FULL, memory=args.memory, reference=args.reference)
    print(format_report(report))
    if "memory" in report:
        m = report["memory"]
        print(f"\nRSS {m['rss_start']:.1f} -> {m['rss_end']:.1f} MB over {m['steps']:,} env steps")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
