"""Shared test settings."""

from __future__ import annotations

import pytest
from blas_kernels import unsupported_kernel

#: The old fixed task: one 1.75 m, 75 kg pilot (step-length scale 1), no speed command (reward
#: progress), a still start. Tests of exact distances, rewards or standing starts use it.
FIXED_TASK = {"pilot_height": 1.75, "speed_command_range": None, "reset_noise_scale": 0.0}


def pytest_configure(config: pytest.Config) -> None:
    """Stop at once, with a message, under an OpenBLAS kernel this CPU cannot run."""
    reason = unsupported_kernel()
    if reason is not None:
        pytest.exit(reason, returncode=0)
