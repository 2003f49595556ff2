"""Both envs in vector envs: Gymnasium's SyncVectorEnv and AsyncVectorEnv, SB3's SubprocVecEnv.

The same seeds must give the same observations and rewards in each of them as in plain envs,
and a worker whose env raises must surface the env's error in the parent, not hang.
"""

import functools
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import NamedTuple

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import SubprocVecEnv

import exoped_env  # noqa: F401  (registers the ids)

IDS = ("Exoped-v2", "ExopedObstacles-v2")
N_ENVS = 2
SEED = 42
STEPS = 50
NOISE = 0.02  # rad, rad/s: reset noise, so that each worker's seed shows in its start
ROOT = Path(__file__).resolve().parents[2]


def _factories(env_id: str) -> list:
    # "module:id" makes gym.make import exoped_env in a fresh (spawned) worker as well
    return [functools.partial(gym.make, f"exoped_env:{env_id}", reset_noise_scale=NOISE)] * N_ENVS


def _actions(env_id: str) -> np.ndarray:
    rng = np.random.default_rng(7)
    return rng.uniform(-0.6, 0.6, (STEPS, N_ENVS, 3)).astype(np.float32)


def _plain(env_id: str):
    """The reference: N_ENVS plain envs, env i reset with SEED + i (as vector envs seed)."""
    envs = [gym.make(env_id, reset_noise_scale=NOISE) for _ in range(N_ENVS)]
    obs = [np.stack([env.reset(seed=SEED + i)[0] for i, env in enumerate(envs)])]
    rewards = []
    for actions in _actions(env_id):
        steps = [env.step(a) for env, a in zip(envs, actions, strict=True)]
        assert not any(s[2] or s[3] for s in steps), "an episode ended: pick gentler actions"
        obs.append(np.stack([s[0] for s in steps]))
        rewards.append([s[1] for s in steps])
    return np.array(obs), np.array(rewards)


def _gymnasium_vector(vec: gym.vector.VectorEnv, env_id: str):
    try:
        obs = [vec.reset(seed=SEED)[0]]
        rewards = []
        for actions in _actions(env_id):
            o, r, terminated, truncated, _ = vec.step(actions)
            assert not (terminated.any() or truncated.any())
            obs.append(o)
            rewards.append(r)
    finally:
        vec.close()
    return np.array(obs), np.array(rewards)


def _sb3_vector(env_id: str):
    vec = SubprocVecEnv(_factories(env_id))
    try:
        vec.seed(SEED)  # env i gets SEED + i at the next reset
        obs = [vec.reset()]
        rewards = []
        for actions in _actions(env_id):
            o, r, done, _ = vec.step(actions)
            assert not done.any()
            obs.append(o)
            rewards.append(r)
    finally:
        vec.close()
    return np.array(obs), np.array(rewards)


@pytest.mark.timeout(120)
@pytest.mark.parametrize("env_id", IDS)
def test_same_seeds_same_results_in_every_vector_env(env_id):
    expected_obs, expected_rewards = _plain(env_id)
    # the seeds matter: the two workers start differently
    assert not np.array_equal(expected_obs[0, 0], expected_obs[0, 1])
    runs = {
        "SyncVectorEnv": _gymnasium_vector(gym.vector.SyncVectorEnv(_factories(env_id)), env_id),
        "AsyncVectorEnv (spawn)": _gymnasium_vector(
            gym.vector.AsyncVectorEnv(_factories(env_id), context="spawn"), env_id
        ),
        "SubprocVecEnv": _sb3_vector(env_id),
    }
    for name, (obs, rewards) in runs.items():
        np.testing.assert_array_equal(obs, expected_obs, err_msg=f"{name}: observations")
        np.testing.assert_array_equal(rewards, expected_rewards, err_msg=f"{name}: rewards")


class _FailsAtStep(gym.Wrapper):
    """Raises RuntimeError on the ``at``-th step: an env that breaks inside a worker."""

    def __init__(self, env: gym.Env, at: int) -> None:
        super().__init__(env)
        self.at = at
        self.steps = 0

    def step(self, action):
        self.steps += 1
        if self.steps == self.at:
            raise RuntimeError(f"injected failure at step {self.at}")
        return self.env.step(action)


def _failing_env(index: int) -> gym.Env:
    env = gym.make("exoped_env:Exoped-v2")
    return _FailsAtStep(env, at=3) if index == 1 else env


@pytest.mark.timeout(120)
@pytest.mark.filterwarnings("ignore::UserWarning")  # gymnasium logs the worker's traceback
def test_async_vector_env_reports_the_workers_error():
    factories = [functools.partial(_failing_env, i) for i in range(N_ENVS)]
    vec = gym.vector.AsyncVectorEnv(factories, context="spawn")
    try:
        vec.reset(seed=SEED)
        with pytest.raises(RuntimeError, match="injected failure at step 3"):
            for _ in range(5):
                vec.step(np.zeros((N_ENVS, 3), np.float32))
    finally:
        vec.close()


@pytest.mark.timeout(120)
@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("env_id", IDS)
def test_async_vector_env_reports_a_nan_action_as_the_envs_value_error(env_id):
    vec = gym.vector.AsyncVectorEnv(_factories(env_id), context="spawn")
    try:
        vec.reset(seed=SEED)
        actions = np.zeros((N_ENVS, 3), np.float32)
        actions[1, 2] = np.nan
        with pytest.raises(ValueError, match="action must be finite"):
            vec.step(actions)
    finally:
        vec.close()


# SB3's SubprocVecEnv worker does not catch exceptions: the worker dies, printing the env's
# traceback on its stderr, and the parent's next recv() raises EOFError. The script runs in
# a fresh interpreter so that the worker's stderr (SB3 starts workers through a forkserver)
# can be read and a hang cannot block the test run: it reports what the parent raised, then
# whether close() returned within CLOSE_TIMEOUT s, and exits without waiting for anything.
CLOSE_TIMEOUT = 5.0  # s; close() of two healthy workers takes well under a second
_SB3_SCRIPT = textwrap.dedent(
    f"""
    import functools
    import os
    import threading

    import numpy as np
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from test_vector_envs import N_ENVS, _failing_env

    vec = SubprocVecEnv([functools.partial(_failing_env, i) for i in range(N_ENVS)])
    vec.reset()
    try:
        for _ in range(5):
            vec.step(np.zeros((N_ENVS, 3), np.float32))
    except Exception as error:
        print(f"PARENT RAISED {{type(error).__name__}}: {{error}}", flush=True)
    else:
        print("PARENT RAISED NOTHING", flush=True)
    closing = threading.Thread(target=vec.close, daemon=True)
    closing.start()
    closing.join({CLOSE_TIMEOUT})
    print("CLOSE HUNG" if closing.is_alive() else "CLOSED", flush=True)
    os._exit(0)
    """
)


class Sb3Run(NamedTuple):
    stdout: str
    stderr: str


@pytest.fixture(scope="module")
def sb3_failing_worker() -> Sb3Run:
    """Run ``_SB3_SCRIPT`` once for the tests below."""
    here = str(Path(__file__).parent)  # the script imports this module
    path = os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH")) if p)
    done = subprocess.run(
        [sys.executable, "-c", _SB3_SCRIPT],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=90,
        env={**os.environ, "PYTHONPATH": path},
    )
    return Sb3Run(done.stdout, done.stderr)


@pytest.mark.xdist_group("sb3_failing_worker")  # one run of the fixture
@pytest.mark.timeout(120)
def test_subproc_vec_env_worker_error_is_not_a_hang_and_shows_the_envs_traceback(
    sb3_failing_worker,
):
    assert "PARENT RAISED EOFError" in sb3_failing_worker.stdout, sb3_failing_worker
    assert "RuntimeError: injected failure at step 3" in sb3_failing_worker.stderr


@pytest.mark.xdist_group("sb3_failing_worker")  # one run of the fixture
@pytest.mark.timeout(120)
@pytest.mark.xfail(
    strict=True,
    reason="SB3 2.9 SubprocVecEnv has no error forwarding: its _worker does not catch "
    "exceptions, so the parent sees EOFError, not the env's RuntimeError",
)
def test_subproc_vec_env_raises_the_envs_error_in_the_parent(sb3_failing_worker):
    expected = "PARENT RAISED RuntimeError: injected failure at step 3"
    assert expected in sb3_failing_worker.stdout, sb3_failing_worker.stdout


@pytest.mark.xdist_group("sb3_failing_worker")  # one run of the fixture
@pytest.mark.timeout(120)
@pytest.mark.xfail(
    strict=True,
    reason="SB3 2.9 SubprocVecEnv.close() after a worker died mid-step hangs: step_wait "
    "raised with waiting=True, so close() recv()s from the live workers, which never send",
)
def test_subproc_vec_env_closes_after_a_worker_error(sb3_failing_worker):
    assert "CLOSED" in sb3_failing_worker.stdout, sb3_failing_worker.stdout
