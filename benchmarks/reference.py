"""The batched env of another commit, measured beside this checkout's in the same run.

Two versions of ``exoped_env`` cannot share one process, so the other commit's env lives in a
child process started from a git worktree of that commit (made here, removed at ``close``).
The child builds its ``ExopedVectorEnv`` once and measures one round each time it is asked
(a line on its stdin), so its rounds interleave with this process's contenders and a paired
ratio compares the two commits under the same load. Between rounds it waits on its stdin and
takes no CPU.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.harness import Contender

ROOT = Path(__file__).resolve().parents[1]

# The child's side, in the other commit's worktree: the same loop as benchmarks.batch.env_rate
# (random actions of seed 0, env steps per second), written out so that it needs nothing of
# that commit but ExopedVectorEnv.
_CHILD = """
import sys, time
import numpy as np
import exoped_env
from exoped_env.envs.vector import ExopedVectorEnv

n, steps, nthread = (int(a) for a in sys.argv[1:4])
venv = ExopedVectorEnv(n, nthread=nthread)
venv.reset(seed=0)
actions = np.random.default_rng(0).uniform(-1.0, 1.0, (steps, n, 3))
print(exoped_env.__file__, flush=True)
for line in sys.stdin:
    start = time.perf_counter()
    for action in actions:
        venv.step(action)
    print(steps * n / (time.perf_counter() - start), flush=True)
"""


class ReferenceEnv:
    """``ExopedVectorEnv(n)`` of commit ``rev`` in a child process; ``contender()`` measures it.

    Raises RuntimeError naming ``rev`` if git cannot make its worktree or the child does not
    import that worktree's ``exoped_env``.
    """

    def __init__(self, rev: str, n: int, steps: int, nthread: int):
        self.rev, self.n = rev, n
        self.folder = Path(tempfile.mkdtemp(prefix="exoped-reference-"))
        made = subprocess.run(
            ["git", "worktree", "add", "--detach", str(self.folder / "tree"), rev],
            cwd=ROOT,
            capture_output=True,
            text=True,
        )
        if made.returncode != 0:
            shutil.rmtree(self.folder, ignore_errors=True)
            raise RuntimeError(f"--reference {rev}: git worktree add failed: {made.stderr.strip()}")
        self.tree = self.folder / "tree"
        self.child = subprocess.Popen(
            [sys.executable, "-c", _CHILD, str(n), str(steps), str(nthread)],
            cwd=self.tree,
            env={**_clean_env(), "PYTHONPATH": str(self.tree)},
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        imported = Path(self.child.stdout.readline().strip() or ".").resolve()
        if self.tree.resolve() not in imported.parents:
            self.close()
            raise RuntimeError(
                f"--reference {rev}: the child imported exoped_env from {imported}, "
                f"not from the worktree {self.tree}"
            )

    def measure(self) -> float:
        """One round in the child: env steps per second."""
        self.child.stdin.write("go\n")
        self.child.stdin.flush()
        answer = self.child.stdout.readline()
        if not answer:
            raise RuntimeError(f"the reference env of {self.rev} exited (code {self.child.poll()})")
        return float(answer)

    def contender(self) -> Contender:
        return Contender(
            f"reference_{self.n}",
            f"ExopedVectorEnv N={self.n} of commit {self.rev}, env steps/s, random actions",
            "steps/s",
            self.measure,
        )

    def close(self) -> None:
        if self.child.poll() is None:
            self.child.stdin.close()
            self.child.wait(timeout=60)
        subprocess.run(
            ["git", "worktree", "remove", "--force", str(self.tree)], cwd=ROOT, capture_output=True
        )
        subprocess.run(["git", "worktree", "prune"], cwd=ROOT, capture_output=True)
        shutil.rmtree(self.folder, ignore_errors=True)


def _clean_env() -> dict[str, str]:
    """This process's environment without a PYTHONPATH of its own (the child's is the tree)."""
    return {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
