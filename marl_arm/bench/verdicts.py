"""Verdicts computed from a study's runs: does a claimed difference between two rows hold?

A `Finding` names two rows of a study and a per-run score, and claims that row `x` does better
than row `y` on it (the paper's claims, declared before the runs). Its line gives the
probability of improvement `P(X > Y)` (rliable's: the chance that a run of X beats a run of Y)
with its stratified-bootstrap 95% interval, the permutation test's p-value of `P(X > Y) = 0.5`
(`bench.stats.improvement_p_value`) and the difference of IQMs (x minus y) with its interval.
The verdict asks all three to agree:

| the runs show | verdict |
|---|---|
| p < 0.05, both intervals on X's side (P above 0.5, difference for X) | `holds at N vs M seeds` |
| p < 0.05, both intervals on Y's side | `reversed at N vs M seeds` |
| anything else | `not separable at N vs M seeds` |

The bootstrap intervals alone are too sure of themselves at a few seeds a side: with both rows
drawn from one distribution their P interval excluded 0.5 in 21% of trials at 3 vs 3 seeds and
8% at 5 vs 5, and with the difference's interval too in 19% and 3% (300 trials each,
`benchmarks/verdict_calibration.py`); the permutation test holds its 5% at any count. Where
its smallest p-value is above 5% (3 vs 3 or 3 vs 4 seeds) there is no verdict. A score where lower
is better (steps, times) is compared negated, so "X better than Y" reads the same way for every
score. A run that never reached the point a time is measured at (80% success) counts as slower
than every run that did. A finding whose rows are missing, or whose runs lack the score (a seed
that never succeeded has no steps per success), says so instead of a verdict.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marl_arm.bench.stats import improvement_p_value, iqm_difference, probability_of_improvement

ALPHA = 0.05  # the permutation test's two-sided level


@dataclass(frozen=True)
class Score:
    """A per-run score: its name in the verdict, its direction, and how to read it per seed
    from a `bench.tables.RowGroup` (NaN: the run has none)."""

    label: str
    higher_is_better: bool
    per_seed: object  # RowGroup -> array of one value per seed
    never_is_worst: bool = False  # NaN means "never reached": worse than any value


SCORES = {
    "success_rate": Score("success", True, lambda g: g.values("success_rate")),
    "mean_success_steps": Score("steps per success", False,
                                lambda g: g.values("mean_success_steps")),
    "seconds_per_task": Score("seconds per task", False, lambda g: g.values("seconds_per_task")),
    "frames_per_s": Score("training frames/s", True,
                          lambda g: g.values("frames") / g.values("wall_s")),
    "minutes_to_80": Score("minutes to 80% success", False,
                           lambda g: np.array(g.converged("wall_s"), dtype=float) / 60,
                           never_is_worst=True),
}


@dataclass(frozen=True)
class Finding:
    """The claim that row `x` does better than row `y` on `score` (a key of `SCORES`).

    Attributes:
        name: what the claim is called in the table, e.g. "Table 3, replay".
        x, y: the two rows' labels.
        score: the per-run score compared (a key of `SCORES`).
    """

    name: str
    x: str
    y: str
    score: str = "success_rate"

    def __post_init__(self):
        if self.score not in SCORES:
            raise ValueError(f"score must be one of {tuple(SCORES)}, got {self.score!r}")


def judge(finding: Finding, groups: list) -> str:
    """The verdict line of `finding` over the learned `groups` (`bench.tables.RowGroup`)."""
    by_label = {g.label: g for g in groups if g.kind == "learned"}
    score = SCORES[finding.score]
    head = f"- **{finding.name}** ({finding.x} better than {finding.y} on {score.label})"
    missing = [label for label in (finding.x, finding.y) if label not in by_label]
    if missing:
        return f"{head}: no verdict, rows {missing} not run"
    x, y = (np.asarray(score.per_seed(by_label[label]), dtype=float)
            for label in (finding.x, finding.y))
    if not can_separate(x.size, y.size):
        return (f"{head}: no verdict at {x.size} vs {y.size} seeds (the permutation test's "
                f"smallest p-value there is {smallest_p_value(x.size, y.size):.3f}, not below "
                f"{ALPHA:g})")
    if score.never_is_worst:
        x, y = (np.where(np.isnan(v), np.inf, v) for v in (x, y))
    elif np.isnan(x).any() or np.isnan(y).any():
        return f"{head}: no verdict, some runs have no {score.label}"
    sign = 1.0 if score.higher_is_better else -1.0
    # the bootstrap needs finite values: "never" is ranked last by a value above every other
    finite = np.concatenate([x, y])[np.isfinite(np.concatenate([x, y]))]
    last = (finite.max() + 1.0) if finite.size else 1.0
    ranked_x, ranked_y = (np.where(np.isinf(v), last, v) for v in (x, y))
    p, p_low, p_high = probability_of_improvement(sign * ranked_x, sign * ranked_y)
    p_value = improvement_p_value(sign * ranked_x, sign * ranked_y)
    difference, text = None, ""
    if np.isfinite(x).all() and np.isfinite(y).all():
        diff, d_low, d_high = iqm_difference(x, y)
        # oriented: positive for X better, as the verdict reads it
        difference = (d_low, d_high) if score.higher_is_better else (-d_high, -d_low)
        direction = "" if score.higher_is_better else ", lower is better"
        text = (f"; IQM of {finding.x} minus {finding.y} {diff:+.2f} [{d_low:+.2f}, "
                f"{d_high:+.2f}]{direction}")
    verdict = verdict_word(p_value, p_low, p_high, difference)
    return (f"{head}: **{verdict} at {x.size} vs {y.size} seeds**. P(better) = {p:.2f} "
            f"[{p_low:.2f}, {p_high:.2f}], permutation p = {p_value:.3f}{text}.")


def smallest_p_value(n_x: int, n_y: int) -> float:
    """The smallest p-value of the two-sided permutation test at `n_x` vs `n_y` runs: 2 over
    the number of ways to split the pooled runs (every run of one side above the other's)."""
    return 2 / math.comb(n_x + n_y, n_x)


def can_separate(n_x: int, n_y: int) -> bool:
    """Whether some outcome of the permutation test at `n_x` vs `n_y` runs reaches `ALPHA`
    (from 4 vs 4 seeds, or 3 vs 5)."""
    return smallest_p_value(n_x, n_y) < ALPHA


def verdict_word(p_value: float, p_low: float, p_high: float,
                 difference: tuple[float, float] | None = None) -> str:
    """"holds" when the permutation test rejects P(X > Y) = 0.5 (`p_value` below `ALPHA`), its
    95% interval [p_low, p_high] is above 0.5 and the interval of the IQM difference (`difference`,
    oriented positive for X better; None when there is none) is above 0; "reversed" when all
    three point to Y; otherwise "not separable"."""
    if p_value < ALPHA and p_low > 0.5 and (difference is None or difference[0] > 0):
        return "holds"
    if p_value < ALPHA and p_high < 0.5 and (difference is None or difference[1] < 0):
        return "reversed"
    return "not separable"


def verdict_note(*findings: Finding):
    """A study note (`Study.notes`) listing the verdict of each of `findings` that has a row in
    the table (a profile may train a subset of the rows)."""
    def note(groups: list) -> str:
        labels = {g.label for g in groups if g.kind == "learned"}
        lines = [judge(finding, groups) for finding in findings
                 if {finding.x, finding.y} & labels]
        several = (f"; each of the {len(lines)} findings tested on its own at p < {ALPHA}, with no "
                   f"correction for their number" if len(lines) > 1 else "")
        return (f"\nVerdicts (computed from the runs, `marl_arm/bench/verdicts.py`{several}):"
                f"\n\n" + "\n".join(lines or ["- none: no compared row was run"]))
    return note
