"""Whether a study's committed results were trained with the training code that is here now.

`marl_arm.provenance.code_hash(algo)` digests the training code a run of `algo` executes
(`TRAINING_CODE`: the simulator, tasks, envs, networks, the learners' shared code and `algo`'s
own modules, evaluation and baselines; not the harness that draws tables, nor the other
algorithms). Every finished run records the hash it was trained with (its `"final"` or
`"baseline"` row of `runs.jsonl`); a study whose runs all carry the current hash of their
algorithm is current, one with any other is stale, and the reason names the rows trained with
other code (or with none recorded). A study none of whose runs recorded a hash falls back on
`meta.json`'s `code_hash` (that of the first invocation that trained), which before this rule
covered all of `marl_arm/` and so never matches now. `marl-arm bench` and `marl-arm plot` say
when a study is stale.
"""
from __future__ import annotations

import json
import os

from marl_arm.bench.records import RUNS_NAME, read_runs
from marl_arm.provenance import code_hash

_RESULT_KINDS = ("final", "baseline")


def stale_reason(meta: dict, rows: list[dict] | None = None,
                 current: str | None = None) -> str | None:
    """Why the results of `meta` (and its `runs.jsonl` `rows`) are stale, or None when every
    run was trained with the current code of its algorithm (`current`, if given, stands for
    the current code of every algorithm and of the metadata)."""
    results = [row for row in rows or () if row["kind"] in _RESULT_KINDS]
    if any(row.get("code_hash") for row in results):
        hashes: dict = {}  # algo (None for baselines) -> its current code's hash
        other = [row for row in results
                 if row.get("code_hash") != (current or _current_hash(row, hashes))]
        if not other:
            return None
        labels = list(dict.fromkeys(row["label"] for row in other))
        was = sorted({(row.get("code_hash") or "unrecorded")[:12] for row in other})
        return (f"rows {', '.join(labels)} were trained with code {', '.join(was)}, not the "
                f"current code of their algorithms; rerun them to make the table current")
    trained, current = meta.get("code_hash"), current or code_hash()
    if trained is None:
        return (f"trained at commit {meta.get('git_commit')}, before code hashes were recorded; "
                f"rerun it to make it current")
    if trained != current:
        return (f"trained with code {trained[:12]} (commit {meta.get('git_commit')}), the "
                f"current code is {current[:12]}; rerun it to make it current")
    if results:  # a later invocation's meta hash says nothing of runs that recorded none
        return "its runs recorded no code hash; rerun it to make it current"
    return None


def _current_hash(row: dict, hashes: dict) -> str:
    """The current code hash of the algorithm of `row` ("unregistered" for an algorithm no
    longer registered, which no run recorded)."""
    algo = row.get("algo") if row["kind"] == "final" else None
    if algo not in hashes:
        try:
            hashes[algo] = code_hash(algo)
        except ValueError:
            hashes[algo] = "unregistered"
    return hashes[algo]


def study_staleness(study_dir: str) -> str | None:
    """`stale_reason` of the study in `study_dir` (None if it has no meta.json yet)."""
    path = os.path.join(study_dir, "meta.json")
    if not os.path.exists(path):
        return None
    with open(path) as stream:
        meta = json.load(stream)
    rows = read_runs(study_dir) if os.path.exists(os.path.join(study_dir, RUNS_NAME)) else None
    return stale_reason(meta, rows)
