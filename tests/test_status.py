"""`marl-arm bench --status`: where each run of a study stands, read from its directories."""
from __future__ import annotations

import json
import os
import sys

import pytest

from marl_arm.bench import plan_jobs
from marl_arm.bench.jobs import process_code_hash
from marl_arm.bench.status import run_status, status_summary
from marl_arm.cli import main as cli_main
from marl_arm.locks import LOCK_NAME, claim, is_held

linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="reads the kernel's lock table, /proc/locks")


def _write(path, rows) -> None:
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as stream:
        stream.writelines(json.dumps(row) + "\n" for row in rows)


def _train(frames: int, **values) -> dict:
    return {"kind": "train", "frames": frames, "wall_s": frames / 10, "fps": 10.0, **values}


@linux_only
def test_a_held_lock_is_seen_without_taking_it(tmp_path):
    holder = claim(tmp_path)
    lock = os.path.join(tmp_path, LOCK_NAME)
    assert is_held(lock) is True
    holder.release()
    assert is_held(lock) is False


@linux_only
def test_each_run_is_finished_stale_training_diverged_interrupted_or_not_started(tmp_path):
    """The replay study's four smoke runs and its baselines, each directory left as a run in
    that state leaves it: the summary counts them and names each unfinished one."""
    jobs = plan_jobs("replay", "smoke", 1, str(tmp_path))
    finished, stale, training, diverged = [job for job in jobs if job["kind"] == "train"]
    dqn = process_code_hash("dqn")
    _write(os.path.join(finished["run_dir"], "result.json"),
           [{"code_hash": dqn, "final": {"success_rate": 0.9}}])
    _write(os.path.join(stale["run_dir"], "result.json"),
           [{"code_hash": "0" * 64, "final": {"success_rate": 0.5}}])
    _write(os.path.join(training["run_dir"], "metrics.jsonl"),
           [_train(100), {"kind": "eval", "frames": 100, "wall_s": 11, "success_rate": 0.25},
            _train(150)])
    _write(os.path.join(diverged["run_dir"], "metrics.jsonl"),
           [_train(100), {"kind": "error", "frames": 100, "wall_s": 10,
                          "error": "the loss became nan at frame 100 (update 4)"}])
    holder = claim(training["run_dir"])
    try:
        assert run_status(training)[0] == "training"
        summary = status_summary("replay", jobs, "smoke")
    finally:
        holder.release()
    assert run_status(finished) == ("finished", "success 0.90")
    assert run_status(stale) == ("stale", "trained with code 000000000000; --rerun-stale "
                                          "retrains it")
    assert run_status(training) == ("interrupted", "150 of 200 frames (75%), last evaluation "
                                                   "0.25 at frame 100, under a minute left "
                                                   "at 10.0 frames/s; resumes from its checkpoint "
                                                   "at frame 100")
    assert run_status(diverged)[0] == "diverged"
    lines = summary.splitlines()
    assert lines[0] == ("replay (smoke): 1 finished, 1 stale, 1 training, 1 diverged of 4 "
                        "training runs; 3 not started of 3 baseline evaluations")
    assert f"  finished: {finished['label']}, seed {finished['seed']} (success 0.90)" in lines
    training_line = next(line for line in lines if line.startswith("  training: "))
    assert training_line.startswith(f"  training: {training['label']}, seed {training['seed']}: "
                                    "150 of 200 frames (75%), last evaluation 0.25 at frame 100")
    assert f"pid {os.getpid()}" in training_line  # the holder's line
    assert any(line.startswith(f"  diverged: {diverged['label']}, seed {diverged['seed']}: the "
                               "loss became nan")
               for line in lines)
    assert not any("not started" in line for line in lines[1:])  # only counted


def test_bench_status_trains_nothing(tmp_path, capsys):
    cli_main(["bench", "replay", "--profile", "smoke", "--out", str(tmp_path), "--status"])
    assert capsys.readouterr().out.startswith("replay (smoke): 4 not started of 4 training "
                                              "runs; 3 not started of 3 baseline evaluations")
    assert not (tmp_path / "replay").exists()
