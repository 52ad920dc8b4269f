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

The line also gives the difference of IQMs with its interval. A score where lower is better
(steps per success) is compared negated, so "X better than Y" reads the same way for every
score. A finding whose rows are missing or have no finite score says so instead of a verdict.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marl_arm.bench.stats import iqm_difference, probability_of_improvement

# score -> (what the verdict calls it, higher is better)
SCORES = {"success_rate": ("success", True), "mean_success_steps": ("steps per success", False),
          "seconds_per_task": ("seconds per task", False)}


@dataclass(frozen=True)
class Finding:
    """The claim that row `x` does better than row `y` on `score` (a key of `SCORES`).

    Attributes:
        name: what the claim is called in the table, e.g. "Table 3: replay".
        x, y: the two rows' labels.
        score: the per-run field compared (`SCORES`: success rate, steps per success, seconds
            per task).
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
    what, higher_is_better = SCORES[finding.score]
    claim = f"{finding.x} better than {finding.y} on {what}"
    missing = [label for label in (finding.x, finding.y) if label not in by_label]
    if missing:
        return f"- **{finding.name}** ({claim}): no verdict, rows {missing} not run"
    x, y = (by_label[label].values(finding.score) for label in (finding.x, finding.y))
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if not x.size or not y.size:
        return f"- **{finding.name}** ({claim}): no verdict, a row has no finite {what}"
    sign = 1.0 if higher_is_better else -1.0
    p, p_low, p_high = probability_of_improvement(sign * x, sign * y)
    diff, d_low, d_high = iqm_difference(x, y)
    verdict = "holds" if p_low > 0.5 else "reversed" if p_high < 0.5 else "not separable"
    return (f"- **{finding.name}** ({claim}): **{verdict} at {x.size} vs {y.size} seeds**. "
            f"P(better) = {p:.2f} [{p_low:.2f}, {p_high:.2f}]; IQM {what} difference "
            f"{diff:+.2f} [{d_low:+.2f}, {d_high:+.2f}].")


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
