"""`benchmarks/train_profile.py` prices a Q-learner at other update ratios beside its default."""
from __future__ import annotations

import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))
from train_profile import PARTS, has_update_ratio, markdown, parse_ratio, profile  # noqa: E402


def test_a_ratio_is_updates_by_batch_and_bad_ones_are_refused():
    assert parse_ratio("12x256") == (12, 256)
    for bad in ("12", "12x", "0x128", "ax128"):
        with pytest.raises(ValueError, match="--ratios"):
            parse_ratio(bad)
    assert has_update_ratio("dqn") and has_update_ratio("vdn")
    assert not has_update_ratio("ppo") and not has_update_ratio("mappo")


def test_the_ratio_trains_as_asked_and_its_row_is_compared_with_the_first_ratio(tmp_path):
    row = profile("dqn", 200, 1, 1, str(tmp_path / "run"), ratio="2x16")
    assert row["ratio"] == "2x16" and row["frames"] == 200
    assert row["updates"] == 2  # one collected batch of 200 frames: 2 updates
    seconds = dict.fromkeys(PARTS, 0.1)
    rows = [{"code": "this", "algo": "dqn", "num_envs": 4, "precision": "float32",
             "ratio": ratio, "frames": 1000, "total_s": total, "seconds": seconds}
            for ratio, total in (("25x128", 4.0), ("12x256", 2.0))]
    record = {"command": "python benchmarks/train_profile.py", "rows": rows, "note": "",
              "torch_threads": 1, "machine": {"cpu": "a CPU", "usable_cores": 2},
              "git_commit": "abc", "utc": "now"}
    table = [line for line in markdown(record).splitlines() if line.startswith("| this")]
    assert "| 25x128 | 250.0 |" in table[0] and table[0].endswith("|  |")
    assert "| 12x256 | 500.0 |" in table[1] and table[1].endswith("| 2.00x |")
