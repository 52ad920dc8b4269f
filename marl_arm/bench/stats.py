"""Aggregates over seeds from rliable, the library RL results are reported with.

The interquartile mean (IQM: the mean of the middle 50% of the scores, `floor(n / 4)` cut from
each end), its stratified-bootstrap 95% interval (runs resampled with replacement within each
task; a table row is one task, so its stratum is its seeds), the probability that one row's
runs beat another's, and performance profiles (the share of runs above each threshold).

rliable 1.2.0 draws its bootstrap indices from NumPy's global legacy generator and ignores its
`random_state` argument for them, so every call here seeds that generator and restores it after:
the same scores give the same interval in any process, and nobody else's draws are disturbed.
"""
from __future__ import annotations

import contextlib

import numpy as np
from rliable import library, metrics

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


def iqm(scores) -> float:
    """Interquartile mean of the 1-D `scores` (NaNs dropped); NaN when nothing is left."""
    values = _finite(scores)
    return float(metrics.aggregate_iqm(values)) if values.size else float("nan")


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
            {"row": values}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=reps,
            confidence_interval_size=CONFIDENCE)
    low, high = intervals["row"][:, 0]
    return float(points["row"][0]), float(low), float(high)


def probability_of_improvement(scores_x, scores_y, reps: int = BOOTSTRAP_REPS,
                               seed: int = BOOTSTRAP_SEED) -> tuple[float, float, float]:
    """(P(X > Y), low, high): the chance that a run of X scores above a run of Y (ties count
    half; Mann-Whitney U over all pairs), with a bootstrap 95% interval resampling X's and Y's
    runs independently. `scores_x` and `scores_y` are 1-D; their lengths may differ."""
    x, y = _finite(scores_x), _finite(scores_y)
    if not x.size or not y.size:
        raise ValueError(f"probability_of_improvement needs finite scores on both sides, got "
                         f"{x.size} and {y.size}")
    with _seeded(seed):
        points, intervals = library.get_interval_estimates(
            {"x>y": [x, y]}, lambda a, b: np.array([metrics.probability_of_improvement(a, b)]),
            reps=reps, confidence_interval_size=CONFIDENCE)
    low, high = intervals["x>y"][:, 0]
    return float(points["x>y"][0]), float(low), float(high)


def iqm_difference(scores_x, scores_y, reps: int = BOOTSTRAP_REPS, seed: int = BOOTSTRAP_SEED
                   ) -> tuple[float, float, float]:
    """(IQM(X) - IQM(Y), low, high) with a bootstrap 95% interval resampling X's and Y's runs
    independently; the same inputs as `probability_of_improvement`."""
    x, y = _finite(scores_x), _finite(scores_y)
    if not x.size or not y.size:
        raise ValueError(f"iqm_difference needs finite scores on both sides, got {x.size} and "
                         f"{y.size}")
    with _seeded(seed):
        points, intervals = library.get_interval_estimates(
            {"x-y": [x, y]},
            lambda a, b: np.array([metrics.aggregate_iqm(a) - metrics.aggregate_iqm(b)]),
            reps=reps, confidence_interval_size=CONFIDENCE)
    low, high = intervals["x-y"][:, 0]
    return float(points["x-y"][0]), float(low), float(high)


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
