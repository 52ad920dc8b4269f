"""Whether a study's committed results were trained with the code that is here now.

A study's `meta.json` records `code_hash` (`marl_arm.provenance.code_hash`: every `.py` file of
`marl_arm/` and `baselines/`) when the invocation that trained its runs started. A table whose
hash differs from the current code's, or that has none, is stale: its numbers describe other
code, and `marl-arm bench` and `marl-arm plot` say so.
"""
from __future__ import annotations

import json
import os

from marl_arm.provenance import code_hash


def stale_reason(meta: dict, current: str | None = None) -> str | None:
    """Why the results of `meta` are stale, or None when they match the current code."""
    current = current or code_hash()
    trained = meta.get("code_hash")
    if trained is None:
        return (f"trained at commit {meta.get('git_commit')}, before code hashes were recorded; "
                f"rerun it to make it current")
    if trained != current:
        return (f"trained with code {trained[:12]} (commit {meta.get('git_commit')}), the "
                f"current code is {current[:12]}; rerun it to make it current")
    return None


def study_staleness(study_dir: str) -> str | None:
    """`stale_reason` of the study in `study_dir` (None if it has no meta.json yet)."""
    path = os.path.join(study_dir, "meta.json")
    if not os.path.exists(path):
        return None
    with open(path) as stream:
        return stale_reason(json.load(stream))
