"""`marl-arm bench STUDY --status`: where each of a study's runs stands, running nothing.

Read from the run directories alone, so it answers for runs that another invocation on this
machine is training: a `result.json` is a finished run (stale where its code hash is not its
algorithm's current one); a directory whose `owner.lock` a process holds (the kernel's lock
table says, Linux only) is in training, or, with no frames yet, claimed and starting; the last
rows of `metrics.jsonl` give the frames trained and the last evaluation, an `error` row a run
that diverged; frames with nobody holding the directory are an interrupted run, which resumes
from its last checkpoint (written at each evaluation). Finished and stale runs are listed per
row, runs not started only counted; every other run gets a line.
"""
from __future__ import annotations

import json
import os
from collections import Counter, defaultdict

from marl_arm.bench.jobs import (
    finished_result,
    started_ahead,
    trained_ahead,
    trained_with_other_code,
)
from marl_arm.locks import LOCK_NAME, holder_of, is_held
from marl_arm.trainers.metrics import METRICS_NAME

# The order a study's summary counts its runs in.
STATES = ("finished", "stale", "training", "starting", "diverged", "interrupted", "not started")


def run_status(job: dict) -> tuple[str, str]:
    """(state, detail) of one job: a state of `STATES` and what else its directory says."""
    run_dir = job["run_dir"]
    result = finished_result(job)
    if result is not None:
        if trained_with_other_code(job, result):
            trained = (result.get("code_hash") or "unrecorded")[:12]
            commit = result.get("commit")
            if trained_ahead(commit):
                return "stale", (f"trained with code {trained} at commit {commit[:12]}, which "
                                 f"this checkout does not descend from; --rerun-stale keeps it")
            return "stale", f"trained with code {trained}; --rerun-stale retrains it"
        final = result.get("final", {})
        return "finished", (f"success {final['success_rate']:.2f}"
                            if "success_rate" in final else "")
    lock = os.path.join(run_dir, LOCK_NAME)
    held = os.path.exists(lock) and is_held(lock)
    rows = _metrics_rows(run_dir)
    trained = max((row["frames"] for row in rows), default=0)
    diverged = bool(rows) and rows[-1]["kind"] == "error"
    if held:  # a diverged run held again is being retried from its checkpoint
        if not trained or diverged:
            return "starting", f"claimed by {holder_of(lock)}"
        return "training", f"{_progress(job, trained, rows)}; {holder_of(lock)}"
    if diverged:
        return "diverged", (f"{rows[-1]['error']}; the same command retries it from its last "
                            f"checkpoint (a seeded divergence comes back)")
    if trained and (commit := started_ahead(job)):
        return "interrupted", (f"{_progress(job, trained, rows)}; started at commit "
                               f"{commit[:12]} with other code, which this checkout does not "
                               f"descend from: left to that checkout")
    if trained:
        checkpoint = max((row["frames"] for row in rows if row["kind"] == "eval"), default=0)
        return "interrupted", (f"{_progress(job, trained, rows)}; resumes from "
                               + (f"its checkpoint at frame {checkpoint:,}" if checkpoint
                                  else "the start"))
    return "not started", ""


def _metrics_rows(run_dir: str) -> list[dict]:
    """The rows of the run's metrics.jsonl, a torn last line (a killed writer) left out."""
    path = os.path.join(run_dir, METRICS_NAME)
    if not os.path.exists(path):
        return []
    rows = []
    with open(path) as stream:
        for line in stream:
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                break
    return rows


def _progress(job: dict, trained: int, rows: list[dict]) -> str:
    """"19,000 of 100,000 frames (19%), last evaluation 0.85 at frame 10,000"."""
    frames = job["train"]["frames"]
    text = f"{trained:,} of {frames:,} frames ({trained / frames:.0%})"
    evals = [row for row in rows if row["kind"] == "eval" and "success_rate" in row]
    if evals:
        text += (f", last evaluation {evals[-1]['success_rate']:.2f} at frame "
                 f"{evals[-1]['frames']:,}")
    fps = next((row["fps"] for row in reversed(rows) if row.get("fps")), None)
    if fps and trained < frames:
        minutes = (frames - trained) / fps / 60
        left = f"about {minutes:.0f} min" if minutes >= 1 else "under a minute"
        text += f", {left} left at {fps:.1f} frames/s"
    return text


def status_summary(study: str, jobs: list[dict], profile: str) -> str:
    """A line counting `jobs` by state; for each row, its finished and its stale seeds on a
    line each; then a line for every other run that has started (the rest are counted)."""
    states = [(job, *run_status(job)) for job in jobs]
    trained = [entry for entry in states if entry[0]["kind"] == "train"]
    baselines = [entry for entry in states if entry[0]["kind"] == "baseline"]
    lines = [f"{study} ({profile}): {_counts(trained)} of {len(trained)} training runs"
             + (f"; {_counts(baselines)} of {len(baselines)} baseline evaluations"
                if baselines else "")]
    grouped: dict = defaultdict(list)  # (state, row) -> [seed, with its detail where it varies]
    for job, state, detail in trained:
        if state == "finished":
            grouped[state, job["label"]].append(f"{job['seed']} ({detail})" if detail
                                                else str(job["seed"]))
        elif state == "stale":
            grouped[state, job["label"], detail].append(str(job["seed"]))
    for (state, label, *detail), seeds in grouped.items():
        lines.append(f"  {state}: {label}, seed {', '.join(seeds)}"
                     + (f": {detail[0]}" if detail else ""))
    for job, state, detail in states:
        if state == "not started" or (job["kind"] == "train"
                                      and state in ("finished", "stale")):
            continue
        lines.append(f"  {state}: {_name(job)}" + (f": {detail}" if detail else ""))
    return "\n".join(lines)


def _name(job: dict) -> str:
    """"dqn, image, cube, seed 1" for a training run, "scripted [trained_on=train]" for a
    baseline (its columns tell one env's from another's)."""
    if job["kind"] == "train":
        return f"{job['label']}, seed {job['seed']}"
    columns = ", ".join(f"{key}={value}" for key, value in job.get("columns", {}).items())
    return job["label"] + (f" [{columns}]" if columns else "")


def _counts(entries: list[tuple]) -> str:
    """"13 finished, 2 training, 5 not started" (the states present, in `STATES` order)."""
    counts = Counter(state for _, state, _ in entries)
    return ", ".join(f"{counts[state]} {state}" for state in STATES if counts[state]) or "none"
