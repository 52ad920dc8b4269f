"""`benchmarks/episode_endings.py` sorts a trained run's held-out episodes by how they ended."""
from __future__ import annotations

import math
import os
import sys

import pytest

from marl_arm.trainers import Trainer
from marl_arm.trainers.trainer import evaluate_run
from reference.cases import TINY, tiny_config

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))
from episode_endings import episode_endings, summary_lines  # noqa: E402


def test_every_episode_gets_one_ending_that_agrees_with_the_evaluation(tmp_path):
    config = tiny_config({**TINY, "algo": "dqn"}, str(tmp_path / "run"))
    Trainer(config).run()
    endings = episode_endings(config.out, 6, against_scripted=True)
    evaluation = evaluate_run(config.out, 6)
    assert [e["success"] for e in endings] == [bool(s) for s in evaluation["episode_successes"]]
    assert [e["steps"] for e in endings] == evaluation["episode_steps"]
    for ending in endings:
        assert ending["start_cm"] >= 0 and ending["last_cm"] >= 0
        assert ending["last_cm"] == pytest.approx(math.hypot(*ending["last_offset_cm"]))
        # a success needs a grasp; a run that did not grasp ran to max_cycles
        assert ending["grasp_attempted"] or (not ending["success"]
                                             and ending["steps"] == config.env.max_cycles)
        assert ending["height_cm"] > 0 and ending["object"]
        assert isinstance(ending["scripted_success"], bool)
    lines = summary_lines(endings)
    blank = lines.index("")
    counts = [int(line.split("|")[2]) for line in lines[2:blank]]
    assert sum(counts) == 6 and len(counts) == 3
    heights = [int(line.split("|")[2]) for line in lines[blank + 3:blank + 6]]
    assert sum(heights) == 6
    failures = sum(not e["success"] for e in endings)
    assert lines[-1].endswith(f"of the learner's {failures} failures on the same episodes.")


def test_an_unreadable_height_is_said_not_dropped():
    ending = {"success": True, "grasp_attempted": True, "steps": 5, "start_cm": 9.0,
              "last_cm": 1.0, "last_offset_cm": (1.0, 0.0), "object": "blob000"}
    lines = summary_lines([{**ending, "height_cm": 3.0}, {**ending, "height_cm": float("nan")}])
    assert "1 episodes' object heights were not finite: in no class above." in lines
    assert "| lifted | 2 | 5.0 | 1.0 (1.0-1.0) | +1.0, +0.0 | 9.0 |" in lines
    assert "| 0-5 cm | 1 | 1.00 |" in lines and "| object height | episodes | success |" in lines
