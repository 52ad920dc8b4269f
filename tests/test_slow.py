"""Longer checks of the reference figures, run with `make test-slow` (`pytest -m slow`)."""
from __future__ import annotations

import pytest

from baselines import ScriptedIKPolicy, evaluate_policy
from benchmarks_path import grasp_success_rate
from marl_arm.envs.arm_grasp import ArmGraspEnv

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("object_set,required", [("train", 0.85), ("test", 0.75)])
def test_scripted_controller_on_random_objects(object_set, required):
    env = ArmGraspEnv(obs_type="state", object_set=object_set)
    assert evaluate_policy(ScriptedIKPolicy(), env, range(1000, 1050)).success_rate >= required


def test_grasp_reliability_over_a_hundred_cubes():
    result = grasp_success_rate("cube", trials=100, offset_m=0.02, success_m=0.1, seed=0)
    assert result["success_rate"] >= 0.95, result
