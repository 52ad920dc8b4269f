"""The code passes `ruff check` with the rules of `[tool.ruff]` in pyproject.toml, and the repo
stands alone: no source, document or build file refers to files outside it."""
from __future__ import annotations

import os
import subprocess

from ruff.__main__ import find_ruff_bin

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINTED = ("marl_arm", "baselines", "benchmarks", "tests")
OUTSIDE = "../" + "shared"  # spelled in two parts so that this file does not match itself


def test_ruff_finds_nothing():
    command = [find_ruff_bin(), "check", "--no-cache", "--output-format", "concise", *LINTED]
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=120)
    found = result.stdout + result.stderr
    assert result.returncode == 0, (f"ruff check {' '.join(LINTED)} found:\n{found}"
                                    "(`ruff check --fix` sorts the imports)")


def _project_files():
    for name in ("Makefile", "README.md", "pyproject.toml"):
        yield os.path.join(ROOT, name)
    for folder in (*LINTED, "docs", ".ci"):
        for directory, _, names in os.walk(os.path.join(ROOT, folder)):
            yield from (os.path.join(directory, name) for name in names
                        if name.endswith((".py", ".md", ".toml", ".txt")) or folder == ".ci")


def test_nothing_refers_to_files_outside_the_repo():
    citing = []
    for path in _project_files():
        with open(path, encoding="utf-8", errors="replace") as stream:
            if OUTSIDE in stream.read():
                citing.append(os.path.relpath(path, ROOT))
    assert not citing, f"{OUTSIDE} is outside the repo, yet these files refer to it: {citing}"
