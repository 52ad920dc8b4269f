"""`benchmarks/batch_hashes.py` fingerprints every batch of a seeded run, so that two runs of one
config agree line for line and `--compare` names the first place two logs part."""
from __future__ import annotations

import json
import os
import sys

from reference.cases import TINY, tiny_config

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))
from batch_hashes import first_difference, log_batches  # noqa: E402


def test_two_runs_of_one_config_log_the_same_batches_and_a_change_is_found(tmp_path):
    logs = []
    for name in ("a", "b"):
        config = tiny_config({**TINY, "algo": "dqn", "batch_size": 16},
                             str(tmp_path / f"run-{name}"))
        assert log_batches(config, 200, str(tmp_path / f"{name}.jsonl")) == 200
        logs.append(str(tmp_path / f"{name}.jsonl"))
    rows = [json.loads(line) for line in open(logs[0])]
    assert [row["frames"] for row in rows] == [100, 200]
    assert all(row["nonfinite"] == [] and row["max_abs"] > 0 for row in rows)
    assert len(rows[-1]["losses"]) == config.algorithm.updates_per_batch
    assert first_difference(*logs) == "no difference over the batches both logged"
    rows[1]["params"] = "0" * 16
    with open(logs[1], "w") as stream:
        stream.writelines(json.dumps(row) + "\n" for row in rows)
    assert first_difference(*logs) == ("they part at the batch ending at frame 200: "
                                       "['params']")
