"""Verdicts are computed from the runs: holds, reversed or not separable, by the permutation test
of the probability of improvement and the intervals of it and of the IQM difference."""
from __future__ import annotations

import pytest

from marl_arm.bench.tables import RowGroup
from marl_arm.bench.verdicts import Finding, judge, verdict_note


def _group(label: str, success: list[float], steps: list[float] | None = None) -> RowGroup:
    steps = steps or [20.0] * len(success)
    finals = [{"success_rate": s, "mean_success_steps": n} for s, n in zip(success, steps)]
    return RowGroup(label, "learned", {}, {}, finals, {})


CLEARLY_BETTER = [0.90, 0.92, 0.95, 0.91, 0.93]
CLEARLY_WORSE = [0.30, 0.35, 0.28, 0.40, 0.33]
OVERLAPPING = [0.60, 0.80, 0.70, 0.90, 0.50]


@pytest.mark.parametrize("x,y,verdict", [
    (CLEARLY_BETTER, CLEARLY_WORSE, "**holds at 5 vs 5 seeds**"),
    (CLEARLY_WORSE, CLEARLY_BETTER, "**reversed at 5 vs 5 seeds**"),
    (OVERLAPPING, [0.70, 0.60, 0.80], "**not separable at 5 vs 3 seeds**"),
    # P(better) 0.84 [0.52, 1.00] and the IQM difference +0.17 [-0.02, +0.30]: the bootstrap
    # alone would say "holds", the permutation test (p = 0.095) does not
    ([0.79, 0.71, 0.76, 0.93, 0.88], [0.66, 0.51, 0.65, 0.61, 0.90],
     "**not separable at 5 vs 5 seeds**. P(better) = 0.84 [0.52, 1.00], permutation p = 0.095"),
    (CLEARLY_BETTER[:3], CLEARLY_WORSE[:3], "no verdict at 3 vs 3 seeds (the permutation test's "
                                            "smallest p-value there is 0.100, not below 0.05)"),
])
def test_the_verdict_asks_the_permutation_test_and_both_intervals(x, y, verdict):
    line = judge(Finding("claim", "a", "b"), [_group("a", x), _group("b", y)])
    assert verdict in line


def test_a_lower_is_better_score_is_judged_the_right_way_round():
    fewer = _group("deep", [0.5] * 4, steps=[10, 11, 12, 10])
    more = _group("shallow", [0.5] * 4, steps=[30, 31, 29, 33])
    steps = "mean_success_steps"
    assert "**holds at 4 vs 4 seeds**" in judge(Finding("steps", "deep", "shallow", steps),
                                                [fewer, more])
    assert "**reversed at 4 vs 4 seeds**" in judge(Finding("steps", "shallow", "deep", steps),
                                                   [fewer, more])


def test_the_line_gives_the_iqm_difference_and_a_missing_row_gives_no_verdict():
    line = judge(Finding("claim", "a", "b"),
                 [_group("a", CLEARLY_BETTER), _group("b", CLEARLY_WORSE)])
    assert "IQM of a minus b +0.59" in line  # IQM 0.92 - 0.33 (the middle three of five)
    assert "no verdict" in judge(Finding("claim", "a", "c"), [_group("a", CLEARLY_BETTER)])
    note = verdict_note(Finding("kept", "a", "c"), Finding("dropped", "x", "y"))(
        [_group("a", CLEARLY_BETTER)])
    assert "kept" in note and "dropped" not in note and "correction" not in note
    both = verdict_note(Finding("one", "a", "b"), Finding("two", "b", "a"))(
        [_group("a", CLEARLY_BETTER), _group("b", CLEARLY_WORSE)])
    assert "each of the 2 findings tested on its own at p < 0.05, with no correction" in both


def test_too_few_seeds_or_a_seed_without_the_score_give_no_verdict():
    two = judge(Finding("claim", "a", "b"), [_group("a", [0.9, 0.9]), _group("b", [0.1, 0.1])])
    assert "no verdict at 2 vs 2 seeds" in two and "holds" not in two
    never_lifted = _group("a", [0.5, 0.5, 0.5, 0.0], steps=[10, 10, 10, float("nan")])
    line = judge(Finding("steps", "a", "b", "mean_success_steps"),
                 [never_lifted, _group("b", [0.5] * 4, steps=[30, 30, 30, 30])])
    assert "no verdict, some runs have no steps per success" in line


def _converging(label: str, minutes: list) -> RowGroup:
    """A row whose seed s first evaluates above 80% after minutes[s] (None: never)."""
    curves = {seed: [{"frames": 1000, "wall_s": 60.0 * (m or 99), "success_rate": 0.2},
                     {"frames": 2000, "wall_s": 60.0 * (m or 99) + 1,
                      "success_rate": 0.9 if m else 0.3}]
              for seed, m in enumerate(minutes)}
    finals = [{"success_rate": 0.9, "frames": 2000, "wall_s": 100.0} for _ in minutes]
    return RowGroup(label, "learned", {}, {}, finals, curves)


def test_a_run_that_never_converges_counts_as_slower_than_any_that_did():
    fast = _converging("replay", [3, 4, 3, 5, 4])
    never = _converging("no replay", [None, None, 20, None, None])
    line = judge(Finding("sooner", "replay", "no replay", "minutes_to_80"), [fast, never])
    assert "**holds at 5 vs 5 seeds**" in line and "IQM of" not in line
    line = judge(Finding("sooner", "replay", "no replay", "minutes_to_80"),
                 [fast, _converging("no replay", [9, 8, 9, 10, 12])])
    assert "**holds" in line and "lower is better" in line
    assert "IQM of replay minus no replay -5" in line


def test_an_unknown_score_is_refused():
    with pytest.raises(ValueError, match="score must be one of"):
        Finding("claim", "a", "b", score="reward")


def test_the_readme_joints_table_quotes_the_committed_joints_table():
    """The README's condensed joints table (success per m of dqn, vdn and the scripted
    controller) equals results/joints/table.csv, cell for cell."""
    import csv
    import os

    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with open(os.path.join(repo, "results", "joints", "table.csv"), newline="") as stream:
        rows = list(csv.DictReader(stream))
    success = "success (IQM, 95% CI)"
    expected = {}
    for row in rows:
        m = int(row["joints"])
        learner = row["row"].split(" m=")[0]
        cell = row[success] if learner != "scripted" else row[success].split(" [")[0]
        expected.setdefault(m, {})[learner] = cell
    readme = open(os.path.join(repo, "README.md")).read()
    section = readme[readme.index("### Joints"):]
    section = section[:section.index("\n### ")]
    quoted = {}
    for line in section.splitlines():
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        if line.startswith("| ") and cells[0].isdigit():
            quoted[int(cells[0])] = dict(zip(("dqn", "vdn", "scripted"), cells[1:4]))
    assert quoted and quoted == {m: {k: expected[m][k] for k in ("dqn", "vdn", "scripted")}
                                 for m in quoted}
    assert set(quoted) == set(expected)


def test_the_calibration_benchmark_asks_each_rule_what_the_harness_asks():
    """`benchmarks/verdict_calibration.py` scores the rules on one pair of rows as the harness
    would: the example the bootstrap alone calls, and the verdict does not."""
    import os
    import sys

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))
    import numpy as np
    from verdict_calibration import calls

    clear = calls(np.array(CLEARLY_BETTER), np.array(CLEARLY_WORSE))
    assert clear == {"bootstrap P interval": 1, "both bootstrap intervals": 1, "the verdict": 1}
    close = calls(np.array([0.79, 0.71, 0.76, 0.93, 0.88]),
                  np.array([0.66, 0.51, 0.65, 0.61, 0.90]))
    assert close == {"bootstrap P interval": 1, "both bootstrap intervals": 0, "the verdict": 0}
