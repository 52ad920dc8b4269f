"""The statistics the bootstrap resamples are rliable's, bit for bit, on the kind of scores the
tables hold (success rates in steps of 1/200, so ties are common)."""
from __future__ import annotations

import numpy as np
import pytest
from rliable import metrics

from marl_arm.bench.stats import _improvement, _iqm


def _scores(rng: np.random.Generator, runs: int) -> np.ndarray:
    return (rng.integers(0, 201, size=(runs, 1)) / 200).astype(float)


@pytest.mark.parametrize("runs", [1, 2, 3, 4, 5, 7, 10, 16])
def test_the_iqm_is_rliables_to_the_last_bit(runs):
    rng = np.random.default_rng(runs)
    for _ in range(200):
        scores = _scores(rng, runs)
        assert _iqm(scores) == metrics.aggregate_iqm(scores)


@pytest.mark.parametrize("runs_x,runs_y", [(1, 1), (3, 3), (5, 5), (5, 3), (2, 7)])
def test_the_probability_of_improvement_is_rliables_to_the_last_bit(runs_x, runs_y):
    rng = np.random.default_rng(10 * runs_x + runs_y)
    for trial in range(200):
        x = _scores(rng, runs_x)
        # few distinct values on one side in some trials: ties between the sides, and equal sides
        y = x.copy() if trial % 10 == 0 and runs_x == runs_y else np.round(_scores(rng, runs_y), 1)
        assert _improvement(x, y) == metrics.probability_of_improvement(x, y)
