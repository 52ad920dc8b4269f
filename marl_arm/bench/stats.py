"""Aggregates over seeds, the way rliable and marl-eval report them.

The interquartile mean (IQM: the mean of the middle 50% of the scores) and its stratified
bootstrap 95% interval: runs are resampled with replacement within each stratum (a task), and
the statistic is recomputed on every resample. A table row is one task, so its stratum is its
seeds; `stratified_bootstrap_ci` also takes several strata for aggregates across tasks.
"""
from __future__ import annotations

import numpy as np

BOOTSTRAP_REPS = 2000
BOOTSTRAP_SEED = 0


def iqm(scores) -> float:
    """Interquartile mean of `scores` (1-D; NaNs dropped); NaN when nothing is left.

    Like `scipy.stats.trim_mean(scores, 0.25)`: the lowest and highest `floor(n / 4)` are cut.
    """
    values = np.sort(np.asarray(scores, dtype=float))
    values = values[~np.isnan(values)]
    if values.size == 0:
        return float("nan")
    cut = values.size // 4
    return float(values[cut:values.size - cut].mean())


def stratified_bootstrap_ci(strata: list, statistic=iqm, confidence: float = 0.95,
                            reps: int = BOOTSTRAP_REPS, seed: int = BOOTSTRAP_SEED
                            ) -> tuple[float, float]:
    """Percentile interval of `statistic` over the pooled scores of `strata`.

    Args:
        strata: one 1-D array of run scores per task; each is resampled within itself.
        statistic: maps the pooled 1-D scores to a number.
    Returns:
        (low, high); a stratum of one run contributes no spread, so one run gives (x, x).
    """
    strata = [np.asarray(s, dtype=float) for s in strata]
    strata = [s[~np.isnan(s)] for s in strata]
    strata = [s for s in strata if s.size]
    if not strata:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    samples = np.empty(reps)
    for k in range(reps):
        pooled = np.concatenate([s[rng.integers(0, s.size, s.size)] for s in strata])
        samples[k] = statistic(pooled)
    tail = 100 * (1 - confidence) / 2
    return float(np.percentile(samples, tail)), float(np.percentile(samples, 100 - tail))


def mean_band(curves: np.ndarray, confidence: float = 0.95, reps: int = BOOTSTRAP_REPS,
              seed: int = BOOTSTRAP_SEED) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds of learning curves and its bootstrap band.

    Args:
        curves: shape (seeds, points).
    Returns:
        (mean, low, high), each shape (points,).
    """
    curves = np.asarray(curves, dtype=float)
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, curves.shape[0], (reps, curves.shape[0]))
    means = curves[picks].mean(axis=1)
    tail = 100 * (1 - confidence) / 2
    return (curves.mean(axis=0), np.percentile(means, tail, axis=0),
            np.percentile(means, 100 - tail, axis=0))

