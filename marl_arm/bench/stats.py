"""Aggregates over seeds from rliable, the library RL results are reported with.

The interquartile mean (IQM: the mean of the middle 50% of the scores, `floor(n / 4)` cut from
each end), its stratified-bootstrap 95% interval (runs resampled with replacement within each
task; a table row is one task, so its stratum is its seeds), the probability that one row's
runs beat another's, and performance profiles (the share of runs above each threshold).

rliable 1.2.0 draws its bootstrap indices from NumPy's global legacy generator and ignores its
`random_state` argument for them, so every call here seeds that generator and restores it after:
the same scores give the same interval in any process, and nobody else's draws are disturbed.

The bootstrap calls its statistic once per resample (2,000 times an interval), and rliable's
IQM and probability of improvement spend most of each call in SciPy's argument handling. So the
statistics are computed here with the same arithmetic, bit for bit (`tests/test_stats.py`):
rliable still draws every resample, at a tenth of the cost.
"""
from __future__ import annotations

import contextlib
import itertools
import math

import numpy as np
from rliable import library

BOOTSTRAP_REPS = 2000
BOOTSTRAP_SEED = 0
CONFIDENCE = 0.95


@contextlib.contextmanager
def _seeded(seed: int):
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def _finite(scores) -> np.ndarray:
    """`scores` as a (runs, 1) float matrix, NaNs dropped: one task, as rliable expects."""
    values = np.asarray(scores, dtype=float).ravel()
    return values[~np.isnan(values)].reshape(-1, 1)


def iqm_cut(count: int) -> int:
    """How many of `count` scores the IQM drops at each end: scipy's `trim_mean(..., 0.25)`
    cuts int(0.25 * count), so at 3 seeds none and at 5 one."""
    return int(0.25 * count)


def _iqm(scores: np.ndarray) -> float:
    """`rliable.metrics.aggregate_iqm` of finite `scores` (any shape, at least one value): the
    same partition and mean as its `scipy.stats.trim_mean(scores, 0.25, axis=None)`."""
    values = scores.ravel()
    cut = iqm_cut(values.size)
    kept = np.partition(values, (cut, values.size - cut - 1))[cut:values.size - cut]
    return np.mean(kept)


def _improvement(x: np.ndarray, y: np.ndarray) -> float:
    """`rliable.metrics.probability_of_improvement` of two (runs, 1) finite score matrices: the
    Mann-Whitney U of X over Y (pairs won, ties counting half) over the number of pairs."""
    x, y = x[:, 0], y[:, 0]
    if np.array_equal(x, y):
        return 0.5
    wins = (x[:, None] > y[None, :]).sum() + 0.5 * (x[:, None] == y[None, :]).sum()
    return wins / (x.size * y.size)


def iqm(scores) -> float:
    """Interquartile mean of the 1-D `scores` (NaNs dropped); NaN when nothing is left."""
    values = _finite(scores)
    return float(_iqm(values)) if values.size else float("nan")


def iqm_interval(scores, reps: int = BOOTSTRAP_REPS, seed: int = BOOTSTRAP_SEED
                 ) -> tuple[float, float, float]:
    """(IQM, low, high) of the 1-D run `scores` with a stratified-bootstrap 95% interval.

    One run gives (x, x, x); no finite score gives NaNs.
    """
    values = _finite(scores)
    if not values.size:
        return float("nan"), float("nan"), float("nan")
    with _seeded(seed):
        points, intervals = library.get_interval_estimates(
            {"row": values}, lambda s: np.array([_iqm(s)]), reps=reps,
            confidence_interval_size=CONFIDENCE)
    low, high = intervals["row"][:, 0]
    return float(points["row"][0]), float(low), float(high)


def _two_sample_interval(name: str, statistic, scores_x, scores_y, reps: int, seed: int
                         ) -> tuple[float, float, float]:
    """(statistic(X, Y), low, high) with a bootstrap 95% interval resampling X's and Y's runs
    independently.

    Args:
        name: the public function's name, for the error raised when a side has no finite score.
        statistic: `statistic(x, y) -> float` of two (runs, 1) score matrices.
        scores_x, scores_y: 1-D run scores; their lengths may differ; NaNs are dropped.
    """
    x, y = _finite(scores_x), _finite(scores_y)
    if not x.size or not y.size:
        raise ValueError(f"{name} needs finite scores on both sides, got {x.size} and {y.size}")
    with _seeded(seed):
        points, intervals = library.get_interval_estimates(
            {"pair": [x, y]}, lambda a, b: np.array([statistic(a, b)]), reps=reps,
            confidence_interval_size=CONFIDENCE)
    low, high = intervals["pair"][:, 0]
    return float(points["pair"][0]), float(low), float(high)


def probability_of_improvement(scores_x, scores_y, reps: int = BOOTSTRAP_REPS,
                               seed: int = BOOTSTRAP_SEED) -> tuple[float, float, float]:
    """(P(X > Y), low, high): the chance that a run of X scores above a run of Y (ties count
    half; Mann-Whitney U over all pairs), with a bootstrap 95% interval resampling X's and Y's
    runs independently. `scores_x` and `scores_y` are 1-D; their lengths may differ."""
    return _two_sample_interval("probability_of_improvement", _improvement, scores_x, scores_y,
                                reps, seed)


def iqm_difference(scores_x, scores_y, reps: int = BOOTSTRAP_REPS, seed: int = BOOTSTRAP_SEED
                   ) -> tuple[float, float, float]:
    """(IQM(X) - IQM(Y), low, high) with a bootstrap 95% interval resampling X's and Y's runs
    independently; the same inputs as `probability_of_improvement`."""
    return _two_sample_interval(
        "iqm_difference", lambda a, b: _iqm(a) - _iqm(b),
        scores_x, scores_y, reps, seed)


EXACT_PERMUTATIONS = 200_000  # splits enumerated exactly up to this many (10 vs 10: 184,756)
PERMUTATION_SEED = 0


def improvement_p_value(scores_x, scores_y, samples: int = 100_000,
                        seed: int = PERMUTATION_SEED) -> float:
    """Two-sided p-value of the permutation test of P(X > Y) = 0.5: the share of the ways to
    split the pooled runs into groups of X's and Y's sizes whose probability of improvement is
    at least as far from 0.5 as the observed one. Exact (every split) up to
    `EXACT_PERMUTATIONS` splits, else over `samples` seeded random splits ((hits + 1) /
    (samples + 1)). Unlike the bootstrap interval, it holds its 5% at a few seeds a side:
    at 5 vs 5 the smallest p-value is 2/252, at 3 vs 3 it is 2/20 (no split is significant).
    `scores_x` and `scores_y` are 1-D and finite."""
    x, y = (np.asarray(v, dtype=float).ravel() for v in (scores_x, scores_y))
    pooled = np.concatenate([x, y])
    # beats[i, j]: what run i scores against run j in the U statistic (1, a half, or 0)
    beats = (pooled[:, None] > pooled[None, :]) + 0.5 * (pooled[:, None] == pooled[None, :])
    total = math.comb(pooled.size, x.size)
    if total <= EXACT_PERMUTATIONS:
        members = np.zeros((total, pooled.size))
        for row, chosen in enumerate(itertools.combinations(range(pooled.size), x.size)):
            members[row, list(chosen)] = 1.0
    else:
        order = np.random.default_rng(seed).random((samples, pooled.size)).argsort(axis=1)
        members = (order < x.size).astype(float)
    # U of each split: pairs (i in X, j in Y) of beats, over all pairs
    u = np.einsum("si,ij,sj->s", members, beats, 1.0 - members) / (x.size * y.size)
    observed = abs(_improvement(x.reshape(-1, 1), y.reshape(-1, 1)) - 0.5)
    hits = int((np.abs(u - 0.5) >= observed - 1e-12).sum())
    return hits / total if total <= EXACT_PERMUTATIONS else (hits + 1) / (samples + 1)


def improvement_matrix(scores: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """P(row i > row j) with its bootstrap 95% interval for every ordered pair of rows.

    Args:
        scores: k 1-D run scores, one per row (each with a finite score).
    Returns:
        (points, low, high), each shape (k, k); the diagonal is NaN. Only i < j is bootstrapped:
        P(Y > X) = 1 - P(X > Y) in every bootstrap sample too (ties count half), so the lower
        triangle is the upper one mirrored, at half the cost.
    """
    k = len(scores)
    points, low, high = (np.full((k, k), np.nan) for _ in range(3))
    for i in range(k):
        for j in range(i + 1, k):
            points[i, j], low[i, j], high[i, j] = probability_of_improvement(scores[i], scores[j])
            points[j, i], low[j, i], high[j, i] = 1 - points[i, j], 1 - high[i, j], 1 - low[i, j]
    return points, low, high


def performance_profile(score_dict: dict, thresholds, reps: int = BOOTSTRAP_REPS,
                        seed: int = BOOTSTRAP_SEED) -> dict:
    """Per row, the share of its runs scoring above each threshold, with a bootstrap band.

    Args:
        score_dict: row label -> 1-D run scores.
        thresholds: shape (k,), the success rates at which the profile is read.
    Returns:
        row label -> (profile, low, high), each shape (k,).
    """
    scores = {label: _finite(values) for label, values in score_dict.items()}
    with _seeded(seed):
        profiles, bands = library.create_performance_profile(
            scores, np.asarray(thresholds, dtype=float), reps=reps,
            confidence_interval_size=CONFIDENCE)
    return {label: (profiles[label], bands[label][0], bands[label][1]) for label in scores}


def mean_band(curves, reps: int = BOOTSTRAP_REPS, seed: int = BOOTSTRAP_SEED
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds of learning curves and its bootstrap 95% band.

    Args:
        curves: shape (seeds, points); each point is resampled over seeds on its own.
    Returns:
        (mean, low, high), each shape (points,).
    """
    curves = np.asarray(curves, dtype=float)
    with _seeded(seed):
        points, bands = library.get_interval_estimates(
            {"curve": curves}, lambda s: s.mean(axis=0), reps=reps,
            confidence_interval_size=CONFIDENCE)
    return points["curve"], bands["curve"][0], bands["curve"][1]
