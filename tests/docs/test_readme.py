"""The README's Python quick start runs as written, and the README stays a short guide."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_the_quick_start_runs(capsys):
    blocks = _python_blocks(README.read_text())
    assert blocks, "README.md has no Python quick start"
    for block in blocks:
        exec(compile(block, str(README), "exec"), {"__name__": "readme"})
    assert capsys.readouterr().out.strip()  # it prints the patient, command and a reward term


def test_the_readme_is_under_7_kb_and_names_only_paths_that_exist():
    text = README.read_text()
    assert len(text.encode()) < 7000
    root = README.parent
    named = r"`((?:exoped_env|exoped_rl|policies|configs|docs|scripts)/[^`\s]*)`"
    for path in re.findall(named, text):
        assert (root / path.rstrip("/")).exists(), path
