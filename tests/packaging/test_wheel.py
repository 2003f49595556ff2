"""The wheel works outside the checkout.

Builds the wheel from a copy of the files git knows (what a clean clone holds, this working
tree's edits included; never the checkout's stale ``build/``), installs it into a fresh venv in
a temporary folder with the env's runtime dependencies alone (numpy, Gymnasium, MuJoCo, at the
versions of ``constraints.txt``) and, from a folder outside the checkout:

- imports every module of ``exoped_env`` and ``policies`` (none may need torch, PyYAML,
  pydantic or matplotlib) and steps each registered env once;
- installs the ``train`` extra (the CPU build of ``torch==2.13.0`` first, as
  ``scripts/setup.sh`` does: an unpinned torch pulls CUDA), runs the command lines' ``--help``,
  loads every shipped training config by name, trains ``smoke.yaml`` briefly and evaluates a
  shipped pretrained policy;
- installs the ``plots`` and ``study`` extras and imports every module of ``exoped_rl``.

pip resolves from its usual indexes and cache. Each step's time is printed.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest
from packaging.requirements import Requirement

# one worker builds the wheel and the venv once for all of this module (--dist loadgroup)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("wheel")]

ROOT = Path(__file__).resolve().parents[2]
CONSTRAINTS = ROOT / "constraints.txt"
PACKAGES = ("exoped_env", "exoped_rl", "policies")
RUNTIME = {"numpy", "gymnasium", "mujoco"}
ENV_IDS = ("Exoped-v2", "ExopedObstacles-v2", "ExopedWalkTest-v1")
COMMANDS = (
    "exoped-train",
    "exoped-evaluate",
    "exoped-job",
    "exoped-paper",
    "exoped-study",
    "exoped-gaits",
)
TORCH = "torch==2.13.0"  # scripts/setup.sh's pin: the CPU build
#: the extras' packages: not installed with the runtime deps, so the envs import without them
NOT_RUNTIME = (
    "torch",
    "stable_baselines3",
    "sb3_contrib",
    "yaml",
    "pydantic",
    "matplotlib",
    "imageio",
    "rliable",
    "pandas",
    "tensorboard",
)


def _tail(text: str, lines: int = 40) -> str:
    return "\n".join(text.strip().splitlines()[-lines:])


class _Box:
    """The wheel, the venv outside the checkout and the time each step took."""

    def __init__(self, tmp: Path):
        self.tmp = tmp
        self.outside = tmp / "outside"  # the working folder of every command: not the checkout
        self.outside.mkdir()
        self.venv = tmp / "venv"
        self.python = self.venv / "bin" / "python"
        self.times: list[tuple[str, float]] = []
        self.extras: set[str] = set()
        self.env = {
            k: v
            for k, v in os.environ.items()
            if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "VIRTUAL_ENV")
        }
        self.env["PYTHONNOUSERSITE"] = "1"
        self.env["PIP_NO_INPUT"] = "1"
        self.wheel: Path | None = None
        self.src = tmp / "src"  # the copy of the sources the wheel is built from

    def run(self, what: str, cmd: list, timeout: float = 600, shown: str | None = None) -> str:
        """Run ``cmd`` outside the checkout; its stdout, or a failure naming the step (``shown``:
        the command as the message prints it)."""
        __tracebackhide__ = True
        shown = shown or " ".join(map(str, cmd))
        start = time.perf_counter()
        try:
            done = subprocess.run(
                [str(c) for c in cmd],
                cwd=self.outside,
                env=self.env,
                capture_output=True,
                text=True,
                timeout=timeout,
            )
        except subprocess.TimeoutExpired as e:
            pytest.fail(
                f"{what}: no result after {timeout:.0f} s\n$ {shown}\n"
                f"{_tail(e.stdout or '')}\n{_tail(e.stderr or '')}"
            )
        elapsed = time.perf_counter() - start
        self.times.append((what, elapsed))
        if done.returncode != 0:
            pytest.fail(
                f"{what} failed (exit {done.returncode}, {elapsed:.1f} s)\n"
                f"$ {shown}\n--- stdout ---\n{_tail(done.stdout)}\n"
                f"--- stderr ---\n{_tail(done.stderr)}"
            )
        return done.stdout

    def pip(self, what: str, *args: str, timeout: float = 900) -> str:
        """pip (this interpreter's) acting on the venv, at the tested versions. ``--no-compile``:
        byte-compiling every module of torch and the plotting stack takes pip longer than the
        install itself; Python compiles the modules the tests import as it imports them."""
        __tracebackhide__ = True
        cmd = [sys.executable, "-m", "pip", "--python", self.python, "install", "--quiet"]
        cmd.append("--no-compile")
        return self.run(what, [*cmd, *args, "-c", CONSTRAINTS], timeout=timeout)

    def python_code(self, what: str, code: str, *args: str, timeout: float = 300) -> str:
        """The venv's python running ``code`` with ``args``."""
        __tracebackhide__ = True
        shown = f"{self.python} -c <script: {what}> {' '.join(args)}"
        return self.run(what, [self.python, "-c", code, *args], timeout=timeout, shown=shown)

    def command(self, name: str) -> Path:
        return self.venv / "bin" / name

    def install_extras(self, *extras: str) -> None:
        """Install ``extras`` of the wheel into the venv (the CPU torch first), once each."""
        wanted = sorted(set(extras) - self.extras)
        if not wanted:
            return
        if "train" in wanted and "train" not in self.extras:
            self.pip(f"install {TORCH} (CPU build)", TORCH)
        self.pip(f"install the wheel's [{','.join(wanted)}]", f"{self.wheel}[{','.join(wanted)}]")
        self.extras.update(wanted)

    def report(self, capsys: pytest.CaptureFixture, title: str) -> None:
        with capsys.disabled():
            print(f"\n[{title}]")
            for what, elapsed in self.times:
                print(f"  {elapsed:6.1f} s  {what}")
        self.times.clear()


def _copy_sources(dest: Path) -> None:
    """The files a clean clone has (tracked, and new ones not ignored) as in the working tree."""
    try:
        listed = subprocess.run(
            ["git", "-C", ROOT, "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            capture_output=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        pytest.fail(f"cannot list the sources with git in {ROOT} (a git checkout is needed): {e}")
    for name in filter(None, listed.decode().split("\0")):
        source = ROOT / name
        if source.is_file():  # a tracked file deleted in the working tree is not copied
            target = dest / name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)


@pytest.fixture(scope="module")
def box(tmp_path_factory) -> _Box:
    """The wheel built from a clean copy of the sources, installed with its runtime deps."""
    box = _Box(tmp_path_factory.mktemp("wheel"))
    start = time.perf_counter()
    _copy_sources(box.src)
    box.times.append(("copy the sources", time.perf_counter() - start))
    dist = box.tmp / "dist"
    box.run(
        "build the wheel (pip wheel --no-deps)",
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", dist, box.src],
    )
    wheels = sorted(dist.glob("exoped-*.whl"))
    assert len(wheels) == 1, f"expected one exoped wheel in {dist}, found {wheels}"
    box.wheel = wheels[0]
    box.run("create the venv", [sys.executable, "-m", "venv", "--without-pip", box.venv])
    box.pip("install the wheel with its runtime deps", box.wheel)
    return box


def _wheel_names(wheel: Path) -> list[str]:
    with zipfile.ZipFile(wheel) as z:
        return z.namelist()


def _metadata(wheel: Path, name: str) -> str:
    with zipfile.ZipFile(wheel) as z:
        info = next(n for n in z.namelist() if n.endswith(f".dist-info/{name}"))
        return z.read(info).decode()


def test_wheel_holds_the_packages_their_data_and_the_configs(box, capsys):
    names = _wheel_names(box.wheel)
    src = box.src
    top = {n.split("/")[0] for n in names}
    dist_info = {t for t in top if t.endswith(".dist-info")}
    data = {t for t in top if t.endswith(".data")}
    assert top - dist_info - data == set(PACKAGES), (
        f"the wheel's top-level entries are {sorted(top)}; expected {PACKAGES} "
        "(benchmarks, tests, scripts, docs, build stay in the checkout)"
    )
    # every module of the source tree and no other (no stale file of an old build)
    source_py = {
        p.relative_to(src).as_posix() for pkg in PACKAGES for p in (src / pkg).rglob("*.py")
    }
    wheel_py = {n for n in names if n.endswith(".py") and n.split("/")[0] in PACKAGES}
    assert wheel_py == source_py, (
        f"modules in the source but not the wheel: {sorted(source_py - wheel_py)}; "
        f"in the wheel but not the source: {sorted(wheel_py - source_py)}"
    )
    packages = {p.parent.relative_to(src).as_posix() for p in src.rglob("__init__.py")}
    for package in sorted(p for p in packages if p.split("/")[0] in PACKAGES):
        assert f"{package}/__init__.py" in names, f"package {package} is not in the wheel"
    # the policies' data: the gait library and the pretrained models
    policy_data = [
        *(src / "policies" / "data").glob("*.json"),
        *(src / "policies" / "pretrained").glob("*/*"),
    ]
    assert policy_data, "no policies data in the source tree"
    for path in policy_data:
        assert path.relative_to(src).as_posix() in names, f"{path.relative_to(src)} not in wheel"
    # the configs, installed as <prefix>/share/exoped/configs
    prefix = f"{next(iter(data))}/data/share/exoped/configs/" if data else None
    shipped = {n[len(prefix) :] for n in names if prefix and n.startswith(prefix)}
    configs = {
        p.relative_to(src / "configs").as_posix()
        for p in (src / "configs").rglob("*")
        if p.suffix in (".yaml", ".yml")
    }
    assert shipped == configs, (
        f"configs not shipped: {sorted(configs - shipped)}; unexpected: {sorted(shipped - configs)}"
    )
    # the command lines, and the runtime dependencies of the envs alone
    entry_points = _metadata(box.wheel, "entry_points.txt")
    scripts = {
        line.split("=")[0].strip()
        for line in entry_points.split("[console_scripts]")[1].split("[")[0].splitlines()
        if "=" in line
    }
    assert scripts == set(COMMANDS), f"console scripts {sorted(scripts)}, expected {COMMANDS}"
    requires = [
        Requirement(line.split(":", 1)[1])
        for line in _metadata(box.wheel, "METADATA").splitlines()
        if line.startswith("Requires-Dist:")
    ]
    runtime = {r.name.lower() for r in requires if r.marker is None}
    assert runtime == RUNTIME, f"runtime dependencies {sorted(runtime)}, expected {RUNTIME}"
    box.report(capsys, "build and install")


_ENVS_ALONE = """
import importlib, json, sys
from pathlib import Path

site = Path(sys.argv[1])
not_runtime = json.loads(sys.argv[2])
env_ids = json.loads(sys.argv[3])
for name in not_runtime:
    try:
        importlib.import_module(name)
    except ImportError:
        continue
    sys.exit(f"{name} is installed: the runtime-only venv must not have it")

modules = []
for package in ("exoped_env", "policies"):
    for path in sorted((site / package).rglob("*.py")):
        parts = path.relative_to(site).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        try:
            module = importlib.import_module(name)
        except ImportError as e:
            sys.exit(f"import {name} failed with numpy, Gymnasium and MuJoCo alone: {e!r}")
        if not Path(module.__file__).resolve().is_relative_to(site.resolve()):
            sys.exit(f"{name} imported from {module.__file__}, not from the venv's {site}")
        modules.append(name)
loaded = sorted({m.split(".")[0] for m in sys.modules} & {*not_runtime, "exoped_rl"})
if loaded:
    sys.exit(f"importing exoped_env and policies loaded {loaded}")

import gymnasium as gym
import numpy as np
from policies import make_baseline

steps = {}
for env_id in env_ids:
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs), (env_id, obs)
    assert np.isfinite(reward), (env_id, reward)
    steps[env_id] = float(reward)
envs = gym.make_vec("Exoped-v2", num_envs=2)
envs.reset(seed=0)
envs.step(envs.action_space.sample())
env = gym.make("Exoped-v2")
obs, info = env.reset(seed=0)
policy = make_baseline("gait_library", env)  # policies/data/gait_library.json
action, _ = policy.predict(obs)
env.step(action)
print(json.dumps({"modules": modules, "steps": steps}))
"""


def _site_packages(box: _Box) -> Path:
    out = box.python_code(
        "find the venv's site-packages", "import sysconfig; print(sysconfig.get_path('purelib'))"
    )
    return Path(out.strip())


def test_envs_import_and_step_with_numpy_gymnasium_mujoco_alone(box, capsys):
    site = _site_packages(box)
    out = box.python_code(
        "import exoped_env's and policies' modules, step each env",
        _ENVS_ALONE,
        str(site),
        json.dumps(NOT_RUNTIME),
        json.dumps(ENV_IDS),
    )
    result = json.loads(out.strip().splitlines()[-1])
    wheel_modules = {
        n[:-3].removesuffix("/__init__").replace("/", ".")
        for n in _wheel_names(box.wheel)
        if n.endswith(".py") and n.split("/")[0] in ("exoped_env", "policies")
    }
    assert set(result["modules"]) == wheel_modules, "the installed modules differ from the wheel's"
    assert set(result["steps"]) == set(ENV_IDS)
    box.report(capsys, "the envs alone")


_CONFIGS_BY_NAME = """
import json, sys
from pathlib import Path
from exoped_rl.config import load_config
from exoped_rl.config.sources import shipped_configs
from exoped_rl.studies.job import load_job

venv = Path(sys.argv[1]).resolve()
root = shipped_configs()
if root is None or not root.resolve().is_relative_to(venv):
    sys.exit(f"the shipped configs are at {root}, not in the venv {venv}")
names = []
for path in sorted(root.rglob("*.yaml")):
    name = path.relative_to(root)
    if name.parts[0] in ("env", "studies") or name.name == "main.yaml":  # not training configs
        continue
    config = load_config(name)  # a relative name: from the shipped folder
    kwargs_file = config.env.kwargs_file
    if kwargs_file is not None and not Path(kwargs_file).resolve().is_relative_to(venv):
        sys.exit(f"{name}: env.kwargs_file {kwargs_file} is not the shipped one")
    names.append(str(name))
load_job("main.yaml")
load_config("configs/smoke.yaml")  # the checkout's spelling works too
print(json.dumps(names))
"""


def test_train_extra_commands_configs_training_and_pretrained_policies(box, capsys):
    box.install_extras("train")
    box.python_code(
        "torch is the CPU build",
        "import torch, sys; v = torch.__version__; sys.exit(None if torch.version.cuda is None "
        "else f'torch {v} is a CUDA build')",
    )
    for name in COMMANDS:
        if name == "exoped-paper":  # imports matplotlib: the plots extra (next test)
            continue
        out = box.run(f"{name} --help", [box.command(name), "--help"], timeout=120)
        assert out.startswith(f"usage: {name}"), f"{name} --help printed:\n{_tail(out)}"
    names = json.loads(
        box.python_code("load every shipped config by name", _CONFIGS_BY_NAME, str(box.venv))
        .strip()
        .splitlines()[-1]
    )
    assert "smoke.yaml" in names and "study3/ppo_stride.yaml" in names, names
    out = box.run(
        "exoped-train --config smoke.yaml (256 steps)",
        [box.command("exoped-train"), "--config", "smoke.yaml", "--out", "runs"],
        timeout=600,
    )
    run_dir = box.outside / out.strip().splitlines()[-1]
    for name in ("config.yaml", "final_model.zip", "best_model.zip"):
        assert (run_dir / name).is_file(), f"the run folder {run_dir} has no {name}:\n{out}"
    box.run(
        "exoped-evaluate pretrained:Exoped-v2 and the run (1 episode of 50 ticks)",
        [
            box.command("exoped-evaluate"),
            "pretrained:Exoped-v2",  # policies/pretrained/Exoped-v2 in the wheel
            run_dir,
            "--env",
            "Exoped-v2",
            "--episodes",
            "1",
            "--max-episode-steps",
            "50",
            "--no-plots",  # figures need the plots extra
            "--out",
            "eval",
        ],
        timeout=600,
    )
    assert (box.outside / "eval" / "results.json").is_file(), "exoped-evaluate wrote no results"
    box.report(capsys, "the train extra")


_IMPORT_ALL = """
import importlib, sys
from pathlib import Path

site = Path(sys.argv[1])
for path in sorted((site / "exoped_rl").rglob("*.py")):
    parts = path.relative_to(site).with_suffix("").parts
    name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
    importlib.import_module(name)
"""


def test_plots_and_study_extras_import_every_module_of_exoped_rl(box, capsys):
    box.install_extras("train", "plots", "study")
    box.python_code("import every module of exoped_rl", _IMPORT_ALL, str(_site_packages(box)))
    out = box.run("exoped-paper --help", [box.command("exoped-paper"), "--help"], timeout=120)
    assert out.startswith("usage: exoped-paper"), f"exoped-paper --help printed:\n{_tail(out)}"
    box.report(capsys, "the plots and study extras")
