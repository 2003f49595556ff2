"""OpenBLAS kernels: which ones this CPU can run, and the numeric tests under each of them.

numpy's OpenBLAS picks a kernel for the CPU it finds; ``OPENBLAS_CORETYPE`` forces another.
Matrix products round differently per kernel, so a test that passes under one kernel can
fail under another: CI runs the numeric tests once more under the kernels that differ from
the machine's own. A kernel whose instructions the CPU lacks dies with SIGILL at the first
matrix product: it is skipped with a message instead.

    python tests/blas_kernels.py [pytest arguments]   # the numeric tests under each kernel

The conftest uses :func:`unsupported_kernel` to stop a whole test session early, with that
message, when ``OPENBLAS_CORETYPE`` names a kernel the CPU cannot run.
"""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

#: The kernels checked, with the CPU flags (as /proc/cpuinfo names them) each one needs.
KERNELS: dict[str, tuple[str, ...]] = {
    "Prescott": ("pni",),  # SSE3
    "Sandybridge": ("avx",),
    "Haswell": ("avx2", "fma"),
    "Zen": ("avx2", "fma"),
    "SkylakeX": ("avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl"),
}

#: The fast numeric tests: the core, the gait generator, kinematics, the planner, the drives,
#: the tick's parts and tasks, and a batch equal to single envs.
NUMERIC_TESTS = (
    "tests/core/test_checks.py",
    "tests/core/test_core.py",
    "tests/core/test_planner.py",
    "tests/core/test_kinematics.py",
    "tests/core/test_gait.py",
    "tests/core/test_gait_batch.py",
    "tests/core/test_actuators.py",
    "tests/sim/test_sim_physics.py",
    "tests/sim/test_sim_setpoints.py",
    "tests/sim/test_sim_drives.py",
    "tests/tasks/test_tasks_command.py",
    "tests/tasks/test_tasks_obstacles.py",
    "tests/tasks/test_task_interface.py",
    "tests/envs/test_batched.py",
)

_ROOT = Path(__file__).resolve().parent.parent


def cpu_flags() -> frozenset[str] | None:
    """The CPU's feature flags from /proc/cpuinfo, None where there is no such file."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith("flags"):
            return frozenset(line.partition(":")[2].split())
    return None


def missing_flags(kernel: str, flags: frozenset[str] | None = None) -> tuple[str, ...]:
    """The CPU flags ``kernel`` needs that this CPU lacks (none known: nothing missing)."""
    flags = cpu_flags() if flags is None else flags
    needed = {name.lower(): need for name, need in KERNELS.items()}.get(kernel.lower())
    if flags is None or needed is None:
        return ()
    return tuple(flag for flag in needed if flag not in flags)


def unsupported_kernel() -> str | None:
    """Why ``OPENBLAS_CORETYPE`` names a kernel this CPU cannot run, or None."""
    kernel = os.environ.get("OPENBLAS_CORETYPE", "")
    missing = missing_flags(kernel) if kernel else ()
    if not missing:
        return None
    return (
        f"OPENBLAS_CORETYPE={kernel}: this CPU lacks {', '.join(missing)}, which that kernel "
        "needs (it would stop at the first matrix product with SIGILL); skipped"
    )


def active_kernel(env: dict[str, str] | None = None) -> str:
    """The kernel numpy's OpenBLAS runs with ``env`` (threadpoolctl's name), in a subprocess."""
    code = (
        "import numpy, threadpoolctl\n"
        "print(next((i['architecture'] for i in threadpoolctl.threadpool_info() "
        "if i['internal_api'] == 'openblas'), 'none'))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    return result.stdout.strip()


def _run(kernel: str, env: dict[str, str], pytest_args: list[str]) -> tuple[int, str]:
    command = [sys.executable, "-m", "pytest", "-q", "-m", "not slow", *NUMERIC_TESTS]
    result = subprocess.run(
        command + pytest_args, env=env, cwd=_ROOT, capture_output=True, text=True
    )
    return result.returncode, result.stdout + result.stderr


def main(pytest_args: list[str]) -> int:
    """Run :data:`NUMERIC_TESTS` under each kernel of :data:`KERNELS` that differs from the
    machine's own and that the CPU can run, as many at once as there are cores; 1 if any
    run failed."""
    base = {key: value for key, value in os.environ.items() if key != "OPENBLAS_CORETYPE"}
    base.setdefault("MUJOCO_GL", "egl")  # the batch tests render offscreen
    default = active_kernel(base)
    print(f"machine's kernel: {default}")
    runs: dict[str, tuple[str, dict[str, str]]] = {}
    seen = {default}
    for kernel in KERNELS:
        missing = missing_flags(kernel)
        if missing:
            print(f"{kernel}: skipped, this CPU lacks {', '.join(missing)}")
            continue
        env = {**base, "OPENBLAS_CORETYPE": kernel}
        active = active_kernel(env)
        if active in seen:
            print(f"{kernel}: runs the {active} kernel, already tested")
            continue
        seen.add(active)
        runs[kernel] = (active, env)
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        results = {k: pool.submit(_run, k, env, pytest_args) for k, (_, env) in runs.items()}
    failed = []
    for kernel, future in results.items():
        code, output = future.result()
        lines = output.strip().splitlines()
        print(f"{kernel} (the {runs[kernel][0]} kernel): {lines[-1] if lines else 'no output'}")
        if code != 0:
            failed.append(kernel)
            print(output)
    if failed:
        print(f"failed under: {', '.join(failed)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
