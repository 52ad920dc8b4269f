"""`benchmarks/update_cost.py` counts an update's operations and compares its rate with a
matrix product's."""
from __future__ import annotations

import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))
from update_cost import MATMUL_SIZE, make_update, markdown, measure, operations  # noqa: E402


def test_an_update_counts_its_forwards_and_backward_and_scales_with_the_batch():
    one, two = (operations(make_update("cnn", "float32", batch, 32, "cpu")) for batch in (2, 4))
    assert one > 0 and two == pytest.approx(2 * one, rel=0.01)  # every operation is per image


def test_the_table_gives_each_rate_against_the_matrix_product():
    rows, matmul = measure(["cnn"], ["float32"], batch=2, size=32, reps=1)
    assert matmul["size"] == MATMUL_SIZE and matmul["gflop_per_s"] > 0
    assert rows[0]["operations"] > 0 and rows[0]["median_s"] > 0
    record = {"command": "test", "batch": 2, "image_size": 32, "reps": 1, "note": "",
              "rows": rows, "matmul": matmul, "git_commit": "0" * 40, "utc": "now",
              "versions": {"torch": "x"}, "machine": {"cpu": "cpu", "usable_cores": 2}}
    line = markdown(record).splitlines()[-1]
    rate = rows[0]["operations"] / rows[0]["median_s"] / 1e9
    assert line.startswith("| cnn | float32 |") and f"{rate / matmul['gflop_per_s']:.0%}" in line
