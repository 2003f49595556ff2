"""Shared test settings."""

from __future__ import annotations

import signal
import subprocess

import pytest
from blas_kernels import unsupported_kernel

#: The old fixed task: one 1.75 m, 75 kg pilot (step-length scale 1), no speed command (reward
#: progress), a still start. Tests of exact distances, rewards or standing starts use it.
FIXED_TASK = {"pilot_height": 1.75, "speed_command_range": None, "reset_noise_scale": 0.0}


#: The modules that take minutes each (Ray clusters, a wheel in a fresh venv), longest first.
LONGEST = (
    "tests/cluster/test_cluster_study.py",
    "tests/packaging/test_wheel.py",
    "tests/cluster/test_cluster_sweep.py",
)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """On several workers (pytest-xdist), hand out the longest modules first, so that the
    short tests fill the other workers meanwhile instead of the long ones ending the run on
    one worker; otherwise the collection order (testpaths: fastest first)."""
    if not hasattr(config, "workerinput"):  # not an xdist worker (they collect the tests)
        return
    rank = {path: i for i, path in enumerate(LONGEST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(rank)))


def pytest_configure(config: pytest.Config) -> None:
    """Stop at once, with a message, under an OpenBLAS kernel this CPU cannot run."""
    reason = unsupported_kernel()
    if reason is not None:
        pytest.exit(reason, returncode=0)


@pytest.fixture
def run_main(capsys):
    """A function running a command line's ``main(args)`` in this process (no interpreter
    and torch start per call): a CompletedProcess with its exit code (argparse's usage
    SystemExit included) and output. The SIGTERM handler train.py installs is put back."""

    def run(main, *args) -> subprocess.CompletedProcess:
        args = [str(a) for a in args]
        capsys.readouterr()
        sigterm = signal.getsignal(signal.SIGTERM)
        try:
            code = main(args)
        except SystemExit as e:
            code = e.code
        finally:
            signal.signal(signal.SIGTERM, sigterm)
        out = capsys.readouterr()
        return subprocess.CompletedProcess(args, code, out.out, out.err)

    return run


@pytest.fixture
def tiny_stride_run(tmp_path):
    """A function training a 64-stride PPO run per stride (smoke config, 150-tick episodes)
    with extra ``KEY=VALUE`` overrides; returns its run folder."""
    from pathlib import Path

    from exoped_rl.config import load_config
    from exoped_rl.train.training import train

    def make(*overrides: str) -> Path:
        root = Path(__file__).resolve().parent.parent
        settings = [
            "total_timesteps=64",
            "hyperparams.n_steps=32",
            "hyperparams.batch_size=32",
            "train.eval_freq=64",
            "train.checkpoint_freq=64",
            "env.kwargs={decision: stride, max_episode_ticks: 150}",
            *overrides,
        ]
        config = load_config(root / "configs" / "smoke.yaml", settings)
        return train(config, tmp_path / "runs", command=["test"]).run_dir

    return make
