"""A training run another study already trained the same way is taken from it, not retrained
(`marl_arm.bench.reuse`)."""
from __future__ import annotations

import copy
import os

import pytest

from marl_arm.bench import plan_jobs
from marl_arm.bench.jobs import read_result, run_job
from marl_arm.bench.reuse import DERIVED_FROM, derive_result
from marl_arm.provenance import code_hash


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """One finished smoke run of the replay study (3 final episodes), and its job."""
    out = tmp_path_factory.mktemp("results")
    job = next(j for j in plan_jobs("replay", "smoke", 1, str(out)) if j["kind"] == "train")
    job["evaluations"] = {"no shaping": {"reward_mode": "sparse"}}
    run_job(job)
    return out, job


def _elsewhere(out, job, **changes) -> dict:
    """`job` as another study would declare it."""
    return {**copy.deepcopy(job),
            "run_dir": os.path.join(out, "other-study", "runs", "smoke", "row-seed0"),
            **changes}


def test_the_same_run_in_another_study_is_taken_with_its_first_episodes(trained):
    out, job = trained
    source = read_result(job)
    other = _elsewhere(out, job, final_episodes=2, evaluations={})
    result = run_job(other)
    assert result[DERIVED_FROM] == os.path.relpath(os.path.join(job["run_dir"], "result.json"),
                                                   out)
    assert not os.path.exists(os.path.join(other["run_dir"], "config.json"))  # nothing trained
    assert result["final"]["episodes"] == 2
    assert result["final"]["episode_successes"] == source["final"]["episode_successes"][:2]
    assert result["final"]["first_seed"] == source["final"]["first_seed"]
    assert result["curve"] == source["curve"] and result["code_hash"] == source["code_hash"]
    assert result["config"]["out"] == other["run_dir"]
    assert read_result(other)[DERIVED_FROM] == result[DERIVED_FROM]  # written, as finished


def test_a_run_that_differs_in_config_episodes_evaluations_or_code_is_not_taken(trained):
    out, job = trained
    current = code_hash(job["train"]["algo"])
    assert derive_result(_elsewhere(out, job), current) is not None  # the control
    assert derive_result(_elsewhere(out, job, train={**job["train"], "lr": 0.5}),
                         current) is None
    assert derive_result(_elsewhere(out, job, final_episodes=job["final_episodes"] + 1),
                         current) is None
    assert derive_result(_elsewhere(out, job, train={**job["train"], "eval_seed": 2_000_000}),
                         current) is None
    assert derive_result(_elsewhere(out, job, evaluations={"test objects": {
        "object_set": "test"}}), current) is None
    assert derive_result(_elsewhere(out, job, evaluations={"no shaping": {
        "reward_mode": "shaped"}}), current) is None  # a name alone is not the evaluation
    assert derive_result(_elsewhere(out, job), "0" * 64) is None  # trained by other code


def test_the_plan_counts_a_run_another_study_holds_as_taken_not_trained(trained):
    from marl_arm.bench.estimate import plan_summary

    out, job = trained
    planned = os.path.join(out, "planned-study", "runs", "smoke")
    other = _elsewhere(out, job, final_episodes=2, evaluations={},
                       run_dir=os.path.join(planned, "same-seed0"))
    changed = _elsewhere(out, job, train={**job["train"], "lr": 0.5},
                         run_dir=os.path.join(planned, "changed-seed0"))
    first_line = plan_summary("planned-study", [other, changed], "smoke", str(out)).splitlines()[0]
    assert first_line.startswith(f"planned-study (smoke): 1 of 2 training runs to train "
                                 f"({job['train']['frames']:,} frames;")
    assert "1 more taken from other studies' finished runs" in first_line
    assert not os.path.exists(planned)  # planning writes nothing
