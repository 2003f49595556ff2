"""Mean over episodes of each reward term's episode sum, for policies on seeded episodes.

    python scripts/reward_terms.py --env Exoped-v1 --seed 5000000 --episodes 32 \
        gait_library pretrained:Exoped-v1 runs/<run>/checkpoints/step_000000300000/model.zip

Shows where returns differ (tracking against overload, heat, effort...). Each episode i is
one env of a batch reset with seed + i, as in ``exoped_rl.episodes.run_episodes``.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import exoped_env  # noqa: F401  (registers the ids)
from exoped_env.rollout import Step, rollout
from exoped_rl.evaluation import policy_on
from exoped_rl.loading import resolve_policy


def reward_terms(env_id: str, spec: str, seeds: list[int]) -> dict[str, float]:
    """Mean episode sum of every ``reward_<name>``, of the return and of falls."""
    single = gym.make(env_id)
    loaded = resolve_policy(spec, single, env_id)
    single.close()
    kwargs = loaded.env_kwargs or {}
    venv = gym.make_vec(
        env_id, num_envs=len(seeds), vectorization_mode="vector_entry_point", **kwargs
    )
    policy = policy_on(loaded, loaded.policy, venv)
    sums: dict[str, np.ndarray] = {}

    def add(step: Step) -> None:
        m = step.live
        items = {k: v for k, v in step.info.items() if k.startswith("reward_")}
        items |= {"return": step.reward, "falls": step.info["fallen"]}
        for k, v in items.items():
            sums.setdefault(k, np.zeros(len(seeds)))[m] += np.asarray(v, dtype=np.float64)[m]

    def act(obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
        return policy.predict(obs, episode_start=starts, deterministic=True)[0]

    try:
        rollout(venv, act, seeds, add)
    finally:
        venv.close()
    return {k: float(v.mean()) for k, v in sums.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("policies", nargs="+")
    parser.add_argument("--env", default="Exoped-v1")
    parser.add_argument("--seed", type=int, default=5_000_000)
    parser.add_argument("--episodes", type=int, default=32)
    args = parser.parse_args()
    seeds = list(range(args.seed, args.seed + args.episodes))
    for spec in args.policies:
        terms = reward_terms(args.env, spec, seeds)
        print(spec, " ".join(f"{k.removeprefix('reward_')} {v:.1f}" for k, v in terms.items()))


if __name__ == "__main__":
    main()
