"""`marl-arm misses`: which held-out episodes a row's seeds miss, and which of them a baseline
misses too, on hand-made runs.jsonl rows whose answer is known."""
from __future__ import annotations

import json

import numpy as np
import pytest

from marl_arm.bench.misses import format_report, miss_report
from marl_arm.cli import main as cli_main

FIRST = 1_000_000


def _final(seed: int, successes: list[int], trained_on: str = "train", **extra) -> dict:
    return {"kind": "final", "label": "dqn", "seed": seed, "columns": {"trained_on": trained_on},
            "first_seed": FIRST, "episodes": len(successes), "episode_successes": successes,
            "evaluations": {"cube": {"first_seed": FIRST, "episodes": len(successes),
                                     "episode_successes": [1] * len(successes)}}, **extra}


def _baseline(trained_on: str, successes: list[int]) -> dict:
    return {"kind": "baseline", "label": "scripted", "seed": 0,
            "columns": {"trained_on": trained_on}, "first_seed": FIRST,
            "episodes": len(successes), "episode_successes": successes}


# Episode 0 every seed misses (and the reference too), episode 1 two of three, episode 3 one.
ROWS = [_final(0, [0, 0, 1, 1]), _final(1, [0, 1, 1, 0]), _final(2, [0, 0, 1, 1]),
        _baseline("train", [0, 1, 1, 1]), _baseline("cube", [1, 1, 1, 1]),
        {"kind": "eval", "label": "dqn", "seed": 0, "columns": {}, "first_seed": FIRST,
         "episodes": 4, "episode_successes": [1, 1, 1, 1]}]
COLUMNS = {"object_set": "trained_on"}


def test_the_report_counts_each_episodes_misses_over_the_seeds_and_the_reference():
    report = miss_report(ROWS, "dqn", reference="scripted [trained_on=train]",
                         baseline_columns=COLUMNS)
    assert report.seeds == (0, 1, 2)
    assert report.counts.tolist() == [3, 2, 0, 1]
    assert report.missed_by() == [1, 1, 1, 1]  # k = 0, 1, 2, 3 seeds
    assert report.most_missed(2) == [(FIRST, 3), (FIRST + 1, 2)]
    assert report.reference_missed.tolist() == [True, False, False, False]
    text = format_report(report)
    assert "| 1 | 2 | 0.500 | 1 |" in text  # seed 1 misses episodes 0 and 3; the reference 0
    assert "of the 1 every seed misses, it misses 1" in text
    assert f"{FIRST} (3/3, reference too), {FIRST + 1} (2/3), {FIRST + 3} (1/3)" in text


def test_an_extra_evaluation_is_read_from_the_final_rows():
    report = miss_report(ROWS, "dqn", "cube")
    assert not report.missed.any() and report.most_missed(5) == []
    assert "most missed" not in format_report(report)


@pytest.mark.parametrize("kwargs, message", [
    (dict(row="vdn"), "row must be a trained row of the study, one of ['dqn']"),
    (dict(row="dqn", evaluation="test objects"), "evaluation must be 'final' or one of"),
    (dict(row="dqn", reference="scripted"), "reference is ambiguous"),
    (dict(row="dqn", reference="preset"), "reference names no baseline"),
    (dict(row="dqn", reference="scripted [trained_on=cube]", baseline_columns=COLUMNS),
     "object_set 'cube' where the evaluation has 'train'"),
    (dict(row="dqn", evaluation="cube", reference="scripted [trained_on=train]",
          baseline_columns=COLUMNS, evaluation_env={"object_set": "cube"}),
     "object_set 'train' where the evaluation has 'cube'"),
])
def test_a_bad_choice_is_refused_by_name(kwargs, message):
    with pytest.raises(ValueError) as error:
        miss_report(ROWS, **kwargs)
    assert message in str(error.value)


def test_seeds_evaluated_on_other_episodes_or_without_outcomes_are_refused():
    rows = [_final(0, [1, 0]), {**_final(1, [1, 0]), "first_seed": 7}]
    with pytest.raises(ValueError, match="evaluated on different episodes"):
        miss_report(rows, "dqn")
    with pytest.raises(ValueError, match="recorded no per-episode outcomes"):
        miss_report([{**_final(0, [1, 0]), "episode_successes": None}], "dqn")


def test_the_command_reads_the_studys_runs(tmp_path, capsys):
    study = tmp_path / "headline"
    study.mkdir()
    rows = [{**row, "label": "vdn, state, training objects"} if row["kind"] != "baseline"
            else row for row in ROWS]
    (study / "runs.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    cli_main(["misses", "headline", "--row", "vdn, state, training objects", "--reference",
              "scripted [trained_on=train]", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "episodes missed by k of the seeds: k=0: 1, k=1: 1, k=2: 1, k=3: 1" in out
    with pytest.raises(SystemExit):
        cli_main(["misses", "headline", "--row", "vdn, state, training objects",
                  "--evaluation", "cube", "--reference", "scripted [trained_on=train]",
                  "--out", str(tmp_path)])
    assert "object_set 'train' where the evaluation has 'cube'" in capsys.readouterr().err
    assert np.array_equal(miss_report(rows, "vdn, state, training objects").counts,
                          [3, 2, 0, 1])
