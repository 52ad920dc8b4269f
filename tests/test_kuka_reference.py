"""The Kuka's episodes are bit-identical to those recorded in `reference/kuka_episodes.json`."""
from __future__ import annotations

import json

import pytest

from reference.kuka_episodes import CASES, FIXTURE, case_records

with open(FIXTURE) as _stream:
    RECORDED = json.load(_stream)


def test_the_fixture_covers_every_case_and_ends_in_grasps():
    assert set(RECORDED) == set(CASES)
    episodes = [r for records in RECORDED.values() for r in records]
    assert sum(r["is_success"] for r in episodes) >= 10
    assert any(r["grasp_attempted"] and not r["is_success"] for r in episodes)


@pytest.mark.parametrize("name", sorted(CASES))
def test_kuka_episodes_match_the_recorded_digests(name):
    assert case_records(name) == RECORDED[name]
