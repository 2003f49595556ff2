"""The tick computes the same bits under every OpenBLAS kernel this CPU can run.

The numeric core multiplies by its tables elementwise in a fixed order (no matrix products),
and MuJoCo does not use numpy's BLAS, so the planned gait, the joint setpoints and a whole
episode of the batched env must come out bit for bit the same whichever kernel
``OPENBLAS_CORETYPE`` forces. Each kernel runs in its own interpreter (the kernel is chosen
when numpy loads OpenBLAS).
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from blas_kernels import KERNELS, missing_flags

# A digest of the core's tables, the closed-form planners, a batch of gait generators under
# a random schedule, and 40 ticks of 3 batched envs (rewards, observations, joint positions).
_DIGEST = """
import hashlib
import numpy as np
import threadpoolctl
from exoped_env.core import peak, planner
from exoped_env.core.gait import BatchGaitGenerator
import gymnasium as gym
import exoped_env  # noqa: F401  (registers the ids)

digest = hashlib.sha256()
for table in (peak._PEAK_HERMITE, peak._PEAK_TAYLOR, peak._PEAK_BUMP):
    digest.update(table.tobytes())
rng = np.random.default_rng(0)
state = rng.normal(size=(16, 3))
digest.update(planner.trajectory(state, rng.normal(size=(16, 3)), -rng.random(16),
                                 rng.random(16) + 0.1, rng.random((5, 1))).tobytes())
gen = BatchGaitGenerator(0.42875, 0.4305, n_envs=4)
for _ in range(60):
    sample = gen.plan_checked(0.001, 20, rng.uniform(0.0, 0.8, 4), rng.uniform(0.02, 0.2, 4),
                              rng.uniform(0.7, 3.0, 4))
    digest.update(sample.position.tobytes())
    digest.update(sample.joints.tobytes())
envs = gym.make_vec("Exoped-v2", num_envs=3)
observation, _ = envs.reset(seed=7)
digest.update(observation.tobytes())
for _ in range(40):
    observation, reward, _, _, info = envs.step(rng.uniform(-1.0, 1.0, (3, 3)))
    digest.update(observation.tobytes())
    digest.update(reward.tobytes())
    digest.update(info["joint_torque_sq"].tobytes())
    digest.update(info["winding_temperature"].tobytes())
kernel = next(i["architecture"] for i in threadpoolctl.threadpool_info()
              if i["internal_api"] == "openblas")
print(kernel, digest.hexdigest())
"""


def _digest(kernel: str) -> tuple[str, str]:
    env = {**os.environ, "OPENBLAS_CORETYPE": kernel}
    result = subprocess.run(
        [sys.executable, "-c", _DIGEST], env=env, capture_output=True, text=True
    )
    assert result.returncode == 0, f"OPENBLAS_CORETYPE={kernel}:\n{result.stderr}"
    active, digest = result.stdout.split()
    return active, digest


def test_the_tick_is_the_same_bits_under_every_kernel():
    runnable = [kernel for kernel in KERNELS if not missing_flags(kernel)]
    skipped = sorted(set(KERNELS) - set(runnable))
    digests = {kernel: _digest(kernel) for kernel in runnable}
    kernels_run = {active for active, _ in digests.values()}
    if len(kernels_run) < 2:
        pytest.skip(f"this CPU runs fewer than two distinct kernels ({kernels_run})")
    assert len({digest for _, digest in digests.values()}) == 1, (digests, skipped)


def test_a_kernel_the_cpu_lacks_is_named_with_its_flags():
    flags = frozenset({"pni", "avx"})
    assert missing_flags("SkylakeX", flags) == KERNELS["SkylakeX"]
    assert missing_flags("haswell", flags) == ("avx2", "fma")
    assert missing_flags("Sandybridge", flags) == ()
    assert missing_flags("SomeFutureKernel", flags) == ()  # unknown: left to OpenBLAS
