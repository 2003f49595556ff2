"""The stride interface against the tick interface: env ticks per second in a batch of N.

Both interfaces run the same vector env (``gym.make_vec``, N envs, SAME_STEP autoreset),
driven by the same policy: the speed-matched gait table, or that plus Gaussian noise held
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
from exoped_rl.agents.stride_policy import PerStride
from policies import make_baseline


class _Proposals:
    """The benchmark's policy (SB3's ``predict``): the library's action, plus Gaussian noise,
    or a uniform random action; clipped to the action space."""

    def __init__(self, venv: gym.vector.VectorEnv, policy: str, noise: float, seed: int):
        self.library = make_baseline("speed_matched_library", venv)
        self.policy, self.noise = policy, noise
        self.rng = np.random.default_rng(seed)

    def predict(self, obs: np.ndarray, **_: object) -> tuple[np.ndarray, None]:
        n = len(obs)
        if self.policy == "random":
            return self.rng.uniform(-1.0, 1.0, (n, 3)), None
        action = self.library.predict(obs)[0]
        if self.noise > 0:
            action = action + self.rng.normal(0.0, self.noise, (n, 3))
        return np.clip(action, -1.0, 1.0), None


def rate(decision: str, n: int, seconds: float, policy: str, noise: float, seed: int):
    """(env ticks per second inside step, utilisation) of one run."""
    venv = gym.make_vec(
        "Exoped-v2",
        num_envs=n,
        vectorization_mode="vector_entry_point",
        decision=decision,
        autoreset_mode="SameStep",
    )
    proposals = _Proposals(venv, policy, noise, seed)
    # the tick interface asks at each stride's first tick and holds, as a stride step does
    agent = proposals if decision == "stride" else PerStride(proposals, venv)
    obs, _ = venv.reset(seed=seed)
    ticks, longest, inside = 0, 0, 0.0
    while inside < seconds:
        action = agent.predict(obs)[0]
        t = time.perf_counter()
        obs, _, _, _, info = venv.step(action)
        inside += time.perf_counter() - t
        if decision == "stride":
            ticks += int(info["ticks"].sum())
            longest += int(info["ticks"].max())
        else:
            ticks += n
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
        tick, _ = rate("tick", args.envs, args.seconds, args.policy, args.noise, k)
        stride, used = rate("stride", args.envs, args.seconds, args.policy, args.noise, k)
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
