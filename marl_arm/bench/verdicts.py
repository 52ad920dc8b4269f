"""Verdicts computed from a study's runs: does a claimed difference between two rows hold?

A `Finding` names two rows of a study and a per-run score, and claims that row `x` does better
than row `y` on it (the paper's claims, declared before the runs). Its verdict is read off the
probability of improvement `P(X > Y)` (rliable's: the chance that a run of X beats a run of Y)
and its stratified-bootstrap 95% interval:

| interval of P(X > Y) | verdict |
|---|---|
| above 0.5 | `holds at N vs M seeds` |
| below 0.5 | `reversed at N vs M seeds` |
| contains 0.5 | `not separable at N vs M seeds` |

Below `MIN_SEEDS` runs a side there is no verdict: with one or two runs a side that do not
overlap the bootstrap interval collapses to [1, 1] whatever the truth. The line also gives the
difference of IQMs (x minus y) with its interval. A score where lower is better (steps, times) is
compared negated, so "X better than Y" reads the same way for every score. A run that never
reached the point a time is measured at (80% success) counts as slower than every run that did.
A finding whose rows are missing, or whose runs lack the score (a seed that never succeeded has
no steps per success), says so instead of a verdict.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marl_arm.bench.stats import iqm_difference, probability_of_improvement

MIN_SEEDS = 3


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
    if min(x.size, y.size) < MIN_SEEDS:
        return (f"{head}: no verdict at {x.size} vs {y.size} seeds (a verdict needs "
                f"{MIN_SEEDS} a side)")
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
    verdict = verdict_word(p_low, p_high)
    line = (f"{head}: **{verdict} at {x.size} vs {y.size} seeds**. P(better) = {p:.2f} "
            f"[{p_low:.2f}, {p_high:.2f}]")
    if np.isfinite(x).all() and np.isfinite(y).all():
        diff, d_low, d_high = iqm_difference(x, y)
        direction = "" if score.higher_is_better else ", lower is better"
        line += (f"; IQM of {finding.x} minus {finding.y} {diff:+.2f} [{d_low:+.2f}, "
                 f"{d_high:+.2f}]{direction}")
    return line + "."


def verdict_word(p_low: float, p_high: float) -> str:
    """The verdict of the 95% interval [p_low, p_high] of P(X > Y): "holds" above 0.5,
    "reversed" below it, "not separable" when it contains 0.5."""
    return "holds" if p_low > 0.5 else "reversed" if p_high < 0.5 else "not separable"


def verdict_note(*findings: Finding):
    """A study note (`Study.notes`) listing the verdict of each of `findings` that has a row in
    the table (a profile may train a subset of the rows)."""
    def note(groups: list) -> str:
        labels = {g.label for g in groups if g.kind == "learned"}
        lines = [judge(finding, groups) for finding in findings
                 if {finding.x, finding.y} & labels]
        return ("\nVerdicts (computed from the runs, `marl_arm/bench/verdicts.py`):\n\n"
                + "\n".join(lines or ["- none: no compared row was run"]))
    return note
