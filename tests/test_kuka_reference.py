"""The Kuka's episodes are bit-identical to those recorded in `reference/kuka_episodes.json`
on this kind of CPU (`numerics_kind()`; on a kind with no record the comparison is skipped and
`tests/test_determinism.py` still requires the same episodes in every process)."""
from __future__ import annotations

import json

import pytest

from marl_arm.provenance import numerics_kind
from reference.kuka_episodes import CASES, FIXTURE, case_records

with open(FIXTURE) as _stream:
    BY_KIND = json.load(_stream)


@pytest.mark.parametrize("kind", sorted(BY_KIND))
def test_the_fixture_covers_every_case_and_ends_in_grasps(kind):
    assert set(BY_KIND[kind]) == set(CASES)
    episodes = [r for records in BY_KIND[kind].values() for r in records]
    assert sum(r["is_success"] for r in episodes) >= 10
    assert any(r["grasp_attempted"] and not r["is_success"] for r in episodes)


@pytest.mark.parametrize("name", sorted(CASES))
def test_kuka_episodes_match_the_recorded_digests(name):
    kind = numerics_kind()
    if kind not in BY_KIND:
        pytest.skip(f"no episodes recorded on a {kind} CPU: python tests/reference/"
                    f"kuka_episodes.py records them")
    assert case_records(name) == BY_KIND[kind][name]
