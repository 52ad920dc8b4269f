"""Whether a study's committed results were trained with the training code that is here now.

`marl_arm.provenance.code_hash(algo)` digests the training code a run of `algo` executes
(`TRAINING_CODE`: the simulator, tasks, envs, networks, the learners' shared code and `algo`'s
own modules, evaluation and baselines; not the harness that draws tables, nor the other
algorithms). Every finished run records the hash it was trained with (its `"final"` or
`"baseline"` row of `runs.jsonl`); a study whose runs all carry the current hash of their
algorithm is current, one with any other is stale, and the reason names the rows trained with
other code (or with none recorded). A study none of whose runs recorded a hash falls back on
`meta.json`'s `code_hash` (that of the first invocation that trained), which before this rule
covered all of `marl_arm/` and so never matches now. A study is stale too when one of its
invocations ran at a commit whose training code differs from this checkout's in a file its runs
execute (the commit is what a reader can check out and rerun): the shared training code, or an
algorithm module of an algorithm whose runs that commit trained (a finished run records that
commit's hash of its algorithm), the files `code_hash` reads for them; a change to another
algorithm's module leaves it current, and so does one to the module of an algorithm whose runs
were all retrained at a later commit (a study retrained piecemeal after a change to one family).
`marl-arm bench` and `marl-arm plot` say when a study is stale.
"""
from __future__ import annotations

import json
import os
import subprocess

from marl_arm.bench.records import RUNS_NAME, read_runs
from marl_arm.provenance import (
    ALGORITHMS_DIR,
    REPO_ROOT,
    SHARED_ALGORITHM_FILES,
    TRAINING_CODE,
    algorithm_modules,
    code_hash,
    code_hash_at,
)

_RESULT_KINDS = ("final", "baseline")


def stale_reason(meta: dict, rows: list[dict] | None = None,
                 current: str | None = None, root: str | None = None) -> str | None:
    """Why the results of `meta` (and its `runs.jsonl` `rows`) are stale, or None when every
    run was trained with the current code of its algorithm (`current`, if given, stands for
    the current code of every algorithm and of the metadata) at a commit whose training code
    is that of the checkout at `root` (default: this one)."""
    return _hash_reason(meta, rows, current) or _commit_reason(meta, root, rows)


def _hash_reason(meta: dict, rows: list[dict] | None, current: str | None) -> str | None:
    """`stale_reason` by the code hashes the runs (or `meta`) recorded."""
    results = [row for row in rows or () if row["kind"] in _RESULT_KINDS]
    if any(row.get("code_hash") for row in results):
        hashes: dict = {}  # algo (None for baselines) -> its current code's hash
        other = [row for row in results
                 if row.get("code_hash") != (current or _current_hash(row, hashes))]
        if not other:
            return None
        labels = list(dict.fromkeys(row["label"] for row in other))
        every = len(labels) == len(dict.fromkeys(row["label"] for row in results))
        was = sorted({(row.get("code_hash") or "unrecorded")[:12] for row in other})
        if len(labels) == 1:
            which = f"row {_listed(labels)} was"
        elif every and len(labels) > LISTED_LABELS:
            which = f"all {len(labels)} rows ({_listed(labels)}) were"
        else:
            which = f"rows {_listed(labels)} were"
        return (f"{which} trained with code {', '.join(was)}, not the current code of their "
                f"algorithms; rerun them (`--rerun-stale`) to make the table current")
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


LISTED_LABELS = 8  # row labels a stale reason names before it counts the rest


def _listed(labels: list[str]) -> str:
    """`labels` for a sentence: the first `LISTED_LABELS` and a count of the rest, each in
    backticks where a label holds a comma (`vdn, state, cube`), which would blur the list."""
    quote = (lambda label: f"`{label}`") if any("," in label for label in labels) else str
    named = ", ".join(quote(label) for label in labels[:LISTED_LABELS])
    rest = len(labels) - LISTED_LABELS
    return named + (f" and {rest} more" if rest > 0 else "")


def _study_modules(rows: list[dict] | None) -> set[str] | None:
    """The algorithm modules the learned runs among `rows` execute (`algorithm_modules` of
    each one's algorithm), or None, standing for every module, where that is unknown: no rows,
    or an algorithm that is no longer registered."""
    if rows is None:
        return None
    modules: set[str] = set()
    for algo in {row.get("algo") for row in rows if row["kind"] == "final"}:
        try:
            modules |= algorithm_modules(algo)
        except ValueError:
            return None
    return modules


def _commit_modules(commit: str, rows: list[dict] | None, root: str | None) -> set[str] | None:
    """The algorithm modules of the runs among `rows` that `commit` trained: those of each
    algorithm with a finished run whose recorded hash is `commit`'s code of that algorithm
    (`code_hash_at`). A run another commit trained does not make `commit`'s copy of its
    algorithm's module matter. None (every module) where that is unknown: no rows, an algorithm
    no longer registered; the study's modules where git cannot read `commit`."""
    if rows is None:
        return None
    runs = {(row.get("algo"), row.get("code_hash")) for row in rows if row["kind"] == "final"}
    modules: set[str] = set()
    for algo in {algo for algo, _ in runs}:
        try:
            own, at_commit = algorithm_modules(algo), code_hash_at(commit, algo, root)
        except ValueError:
            return None
        if at_commit is None:
            return _study_modules(rows)
        if (algo, at_commit) in runs:
            modules |= own
    return modules


def _bears_on(path: str, modules: set[str] | None) -> bool:
    """Whether a change to the training file `path` (repository-relative, "/") changes what
    runs that execute the algorithm `modules` (None: all of them) compute."""
    folder, name = path.rpartition("/")[::2]
    if modules is None or folder != ALGORITHMS_DIR.replace(os.sep, "/"):
        return True
    return name in SHARED_ALGORITHM_FILES or path in modules


def _commit_reason(meta: dict, root: str | None, rows: list[dict] | None) -> str | None:
    """`stale_reason` by the commits of the study's invocations, those its header names (a run
    records its code's hash, not its commit), counting only the changed files that bear on
    the runs of `rows` each commit trained (`_commit_modules`, `_bears_on`). Passed over, where
    the hashes alone decide: a commit the clone lacks, and a `-dirty` one, whose uncommitted
    training code only the runs' hashes record (its commit's files are not what trained them)."""
    for commit, changed in _commit_changes(meta, root):
        modules = _commit_modules(commit, rows, root) if changed else set()
        bearing = [path for path in changed if _bears_on(path, modules)]
        if bearing:
            return (f"trained at commit {commit[:12]}, whose training code differs from this "
                    f"checkout's in {', '.join(bearing)}; rerun it to make it current")
    return None


def passed_over_changes(meta: dict, rows: list[dict] | None,
                        root: str | None = None) -> list[tuple[str, list[str]]]:
    """(commit, changed files) of each invocation whose commit's training code differs from
    the checkout's at `root` only in files the study's runs do not execute: what the commit
    rule passed over, for the table to name."""
    return [(commit, changed) for commit, changed in _commit_changes(meta, root)
            if changed and not any(_bears_on(path, _commit_modules(commit, rows, root))
                                   for path in changed)]


def _commit_changes(meta: dict, root: str | None):
    """Yields (commit, the `TRAINING_CODE` files it differs in from the checkout at `root`)
    for each commit of `meta`'s invocations git can judge, each asked of git once."""
    for commit in dict.fromkeys(invocation.get("git_commit")
                                for invocation in meta.get("invocations", ())):
        if commit and not commit.endswith("-dirty"):
            yield commit, training_code_changes(commit, root) or []


def training_code_changes(commit: str, root: str | None = None) -> list[str] | None:
    """The files of `TRAINING_CODE` that differ between `commit` and the working tree at `root`
    (default: this checkout), or None where git cannot tell (no git, an unknown commit)."""
    root = root or REPO_ROOT
    try:
        diff = subprocess.run(["git", "diff", "--name-only", commit, "--", *TRAINING_CODE],
                              cwd=root, capture_output=True, text=True)
    except OSError:
        return None
    return diff.stdout.split() if diff.returncode == 0 else None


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


def split_superseded(invocations: list[dict], runs: list[tuple[str | None, str | None]],
                     root: str | None = None) -> tuple[list[dict], list[dict]]:
    """(standing, superseded): `invocations` split by whether their commit's training code
    trained any of the study's finished `runs`, each (algo, or None for a baseline; the code
    hash it recorded). An invocation whose commit git cannot judge (none recorded, `-dirty`,
    one the clone lacks) stands. A study retrained piecemeal across sessions (`--rerun-stale`)
    so drops, from its header and from the commit rule, the invocations whose every run has
    been retrained since: their commits no longer describe any number of the table."""
    hashes = {(algo, trained) for algo, trained in runs}
    algos = {algo for algo, _ in hashes}
    standing, superseded = [], []
    for invocation in invocations:
        commit = invocation.get("git_commit")
        if not commit or commit.endswith("-dirty"):
            standing.append(invocation)
            continue
        at_commit = {algo: code_hash_at(commit, algo, root) for algo in algos}
        judged = all(value is not None for value in at_commit.values())
        trained_some = any((algo, at_commit[algo]) in hashes for algo in algos)
        (standing if trained_some or not judged else superseded).append(invocation)
    return standing, superseded
