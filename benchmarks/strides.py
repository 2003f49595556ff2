"""The stride interface against the tick interface: env ticks per second in a batch of N.

Both interfaces run the same vector env (``gym.make_vec``, N envs, SAME_STEP autoreset),
driven by the same policy: the gait library, or the gait library plus Gaussian noise held
per stride (``--noise``, in action units: a stand-in for an exploring residual), or uniform
random actions held per stride. Only the time inside ``step`` counts (not the policy's).
The tick interface's rate is the reference; runs alternate (tick, stride, tick, ...) so that
both see the same machine, and the report gives the median ratio of each pair.

What the waiting costs: in a stride step every env runs until its own stride ends, and those
done first wait; ``utilisation`` is the share of env ticks run out of N x the step's longest
stride, summed over the steps.

    python -m benchmarks.strides [--envs 32] [--seconds 15] [--repeats 3] [--noise 0.0]
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import exoped_env  # noqa: F401
from policies import make_baseline


def _rate(decision: str, n: int, seconds: float, policy: str, noise: float, seed: int):
    """(env ticks per second inside step, utilisation) of one run."""
    venv = gym.make_vec(
        "Exoped-v2",
        num_envs=n,
        vectorization_mode="vector_entry_point",
        decision=decision,
        autoreset_mode="SameStep",
    )
    rng = np.random.default_rng(seed)
    library = make_baseline("gait_library", venv)
    obs, _ = venv.reset(seed=seed)
    core = venv.unwrapped.core if hasattr(venv, "unwrapped") else venv.core
    held = np.zeros((n, 3))
    start = core.gait.stride.copy()
    ticks, longest, inside = 0, 0, 0.0
    new = np.ones(n, dtype=bool)
    while inside < seconds:
        if policy == "random":
            proposal = rng.uniform(-1.0, 1.0, (n, 3))
        else:
            proposal = library.predict(obs)[0] + rng.normal(0.0, noise, (n, 3)) * (noise > 0)
        if decision == "stride":
            held = np.clip(proposal, -1.0, 1.0)
        else:  # a new choice only where a stride starts (or an episode did)
            new = new | (core.gait.stride != start)
            held = np.where(new[:, None], np.clip(proposal, -1.0, 1.0), held)
            start = core.gait.stride.copy()
            new[:] = False
        t = time.perf_counter()
        obs, _, terminated, truncated, info = venv.step(held)
        inside += time.perf_counter() - t
        if decision == "stride":
            ticks += int(info["ticks"].sum())
            longest += int(info["ticks"].max())
        else:
            ticks += n
            new = terminated | truncated
    venv.close()
    utilisation = ticks / (n * longest) if decision == "stride" else 1.0
    return ticks / inside, utilisation


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=32)
    parser.add_argument("--seconds", type=float, default=15.0, help="inside step, per run")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--noise", type=float, default=0.0, help="std on the library's actions")
    parser.add_argument("--policy", choices=("library", "random"), default="library")
    args = parser.parse_args(argv)
    ratios, utilisations = [], []
    for k in range(args.repeats):
        tick, _ = _rate("tick", args.envs, args.seconds, args.policy, args.noise, k)
        stride, used = _rate("stride", args.envs, args.seconds, args.policy, args.noise, k)
        ratios.append(stride / tick)
        utilisations.append(used)
        print(
            f"run {k}: tick {tick:7.0f} env ticks/s, stride {stride:7.0f} env ticks/s, "
            f"ratio {stride / tick:.2f}, utilisation {used:.2f}"
        )
    print(
        f"N={args.envs} policy={args.policy} noise={args.noise}: median ratio stride/tick "
        f"{statistics.median(ratios):.2f} (runs {min(ratios):.2f}-{max(ratios):.2f}), "
        f"median utilisation {statistics.median(utilisations):.2f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
