"""exoped_env.core imports and runs with numpy alone: no Gymnasium, MuJoCo, torch or SB3.

Each test runs a fresh interpreter whose ``sys.meta_path`` starts with a finder that refuses the
simulation and learning stack, so a core module that imports any of it (directly or through
another module) fails here even though the packages are installed.
"""

from __future__ import annotations

import ast
import pkgutil
import subprocess
import sys
import textwrap
from pathlib import Path

import exoped_env.core

ROOT = Path(__file__).resolve().parents[2]
CORE_DIR = Path(exoped_env.core.__file__).parent
CORE_MODULES = sorted(m.name for m in pkgutil.iter_modules([str(CORE_DIR)]))
BLOCKED = ("gymnasium", "mujoco", "torch", "stable_baselines3")

# Installed first in the child interpreter: any import of a blocked package (or a submodule of
# one) raises ImportError, as on a controller where they are not installed.
BLOCKER = textwrap.dedent(
    f"""
    import sys

    BLOCKED = {BLOCKED!r}


    class Blocker:
        def find_spec(self, name, path=None, target=None):
            if name.partition(".")[0] in BLOCKED:
                raise ImportError(f"{{name}} is not available (blocked by tests/core/test_core.py)")
            return None


    sys.meta_path.insert(0, Blocker())
    assert not [m for m in sys.modules if m.partition(".")[0] in BLOCKED], "already imported"
    """
)

USE_THE_CORE = textwrap.dedent(
    """
    import importlib
    import math

    import numpy as np

    MODULES = {modules!r}
    for name in MODULES:
        importlib.import_module(f"exoped_env.core.{{name}}")

    from exoped_env.core.actions import ActionMap
    from exoped_env.core.actuators import DriveParams, torque_limits
    from exoped_env.core.body import PilotParams, leg_lengths
    from exoped_env.core.experiments import EXPERIMENT_1, params_at
    from exoped_env.core.gait import GaitGenerator
    from exoped_env.core.kinematics import forward
    from exoped_env.core.rewards import RewardWeights, reward_terms

    # Plan a few 20 ms ticks of the first stride for the default pilot.
    lengths = leg_lengths(PilotParams())
    gait = GaitGenerator(lengths.thigh, lengths.shank)
    mapped = ActionMap().to_params(np.array([0.2, -0.5, 0.0]))
    assert not mapped.clipped
    samples = [gait.step(0.02, mapped.params) for _ in range(10)]
    assert math.isclose(gait.time, 0.2)  # ten 0.02 s ticks: round-off ~1e-16
    assert all(np.isfinite(s.joints).all() and np.isfinite(s.position).all() for s in samples)
    assert samples[-1].stride == 0 and 0.0 < samples[-1].phase < 1.0
    ankle = forward(samples[-1].joints[0], samples[-1].joints[1], lengths.thigh, lengths.shank)
    assert np.isfinite(ankle.x) and np.isfinite(ankle.y)
    assert params_at(EXPERIMENT_1, 0.0).step_length > 0.0

    # The drive's numbers and the reward terms of the ticks planned above (one env, N = 1).
    drive = DriveParams()
    limits = torque_limits(np.zeros(4), drive)
    assert np.all(limits.upper > 0.0) and np.all(limits.lower < 0.0)
    terms = reward_terms(
        RewardWeights(),
        pelvis_speed=samples[-1].position[None, 0] / 0.2,  # hip_x over the 0.2 s
        jerk=np.stack([s.jerk for s in samples])[None],  # (N, n_substeps, 6)
        power=np.full(1, 50.0),
        winding_rise=np.full((1, 4), 0.1),
        max_rise=100.0,
        torque_sq=np.ones((1, 4)),
        continuous_torque=drive.continuous_torque,
        slip_speed=np.zeros(1),
        fallen=np.zeros(1, dtype=bool),
    )
    assert all(np.shape(v) == (1,) and np.isfinite(v).all() for v in terms.values())
    assert terms["progress"][0] > 0.0 and terms["smoothness"][0] < 0.0
    assert terms["progress"][0] > 0.0

    import exoped_env

    leaked = sorted(m for m in sys.modules if m.partition(".")[0] in BLOCKED)
    assert not leaked, f"the core imported {{leaked}}"
    print("ok", exoped_env.__version__)
    """
)


def _run(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120
    )


def _in_core(module: str) -> bool:
    return module == "exoped_env.core" or module.startswith("exoped_env.core.")


def test_the_core_lists_its_modules():
    assert CORE_MODULES == [
        "actions",
        "actuators",
        "body",
        "checks",
        "drive_data",
        "experiments",
        "gait",
        "gait_batch",
        "gait_params",
        "gait_sample",
        "gait_state",
        "kinematics",
        "minimum_jerk",
        "peak",
        "planner",
        "planner_batch",
        "rewards",
        "stride",
    ]


def test_every_core_module_imports_only_numpy_the_standard_library_and_the_core():
    """Static check, which also sees imports inside functions that the run below may not reach."""
    allowed = set(sys.stdlib_module_names) | {"numpy"}
    bad = []
    for path in sorted(CORE_DIR.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""] if node.level == 0 else ["exoped_env.core"]
            else:
                continue
            for name in names:
                top = name.partition(".")[0]
                if (
                    top in allowed
                    or name == "exoped_env.core"
                    or name.startswith("exoped_env.core.")
                ):
                    continue
                bad.append(f"{path.name}:{node.lineno}: {name}")
    assert not bad, "core modules import outside numpy / stdlib / exoped_env.core:\n" + "\n".join(
        bad
    )


def test_the_core_imports_and_plans_without_gymnasium_mujoco_torch_or_sb3():
    result = _run(BLOCKER + USE_THE_CORE.format(modules=CORE_MODULES))
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("ok"), result.stdout


def test_the_package_imports_without_gymnasium_and_the_blocker_blocks():
    code = BLOCKER + textwrap.dedent(
        """
        import exoped_env

        assert exoped_env.gymnasium is None
        try:
            import exoped_env.envs.exoped  # needs gymnasium and mujoco
        except ImportError as error:
            assert "blocked by tests/core/test_core.py" in str(error), error
        else:
            raise AssertionError("exoped_env.envs.exoped imported with gymnasium blocked")
        print("ok")
        """
    )
    result = _run(code)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"
