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


def test_the_permutation_p_value_is_exact_where_it_can_be_counted():
    """At 5 vs 5 runs, 252 splits: the observed split alone and its mirror are as extreme as
    runs of X all above Y's (p = 2/252); equal rows are 1; the sampled test (above the exact
    limit) agrees with the exact count on a split both can do."""
    from marl_arm.bench import stats

    assert stats.improvement_p_value([9, 8, 7, 6, 5], [4, 3, 2, 1, 0]) == pytest.approx(2 / 252)
    assert stats.improvement_p_value([0.5] * 5, [0.5] * 5) == 1.0
    x, y = [0.79, 0.71, 0.76, 0.93, 0.88], [0.66, 0.51, 0.65, 0.61, 0.90]
    exact = stats.improvement_p_value(x, y)
    assert exact == pytest.approx(24 / 252)  # U = 21 of 25: 12 splits each side
    limit = stats.EXACT_PERMUTATIONS
    try:
        stats.EXACT_PERMUTATIONS = 10
        sampled = stats.improvement_p_value(x, y, samples=20_000)
    finally:
        stats.EXACT_PERMUTATIONS = limit
    assert sampled == pytest.approx(exact, abs=0.01)
