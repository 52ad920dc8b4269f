"""The code passes `ruff check` with the rules of `[tool.ruff]` in pyproject.toml."""
from __future__ import annotations

import os
import subprocess

from ruff.__main__ import find_ruff_bin

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINTED = ("marl_arm", "baselines", "benchmarks", "tests")


def test_ruff_finds_nothing():
    command = [find_ruff_bin(), "check", "--no-cache", "--output-format", "concise", *LINTED]
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=120)
    found = result.stdout + result.stderr
    assert result.returncode == 0, (f"ruff check {' '.join(LINTED)} found:\n{found}"
                                    "(`ruff check --fix` sorts the imports)")
