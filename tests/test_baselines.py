"""The reference controllers: the task is solvable through the per-joint action interface."""
from __future__ import annotations

import pytest

from baselines import POLICIES, PresetProgramPolicy, RandomPolicy, ScriptedIKPolicy, evaluate_policy
from conftest import make_env
from marl_arm.robots import ROBOTS


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_scripted_controller_succeeds_on_cubes(robot):
    stats = evaluate_policy(ScriptedIKPolicy(), make_env(robot=robot), range(1000, 1050))
    assert stats.success_rate >= 0.8, stats
    assert stats.mean_success_steps < 32


@pytest.mark.parametrize("robot", sorted(ROBOTS))
@pytest.mark.parametrize("num_joints,continuous", [(4, False), (6, False), (3, True)])
def test_scripted_controller_works_on_other_faces(num_joints, continuous, robot):
    env = make_env(num_joints=num_joints, continuous=continuous, robot=robot)
    stats = evaluate_policy(ScriptedIKPolicy(), env, range(2000, 2010))
    assert stats.success_rate >= 0.5, stats


def test_preset_program_is_blind_to_the_object():
    env = make_env()
    policy = PresetProgramPolicy()
    env.reset(seed=1)
    first = [policy.act(env) for _ in range(3)]
    env.reset(seed=2)
    assert [policy.act(env) for _ in range(3)] == first


def test_random_policy_is_seeded():
    def rollout() -> list:
        env, policy = make_env(), RandomPolicy(seed=3)
        env.reset(seed=0)
        return [policy.act(env) for _ in range(5)]

    assert rollout() == rollout()


def test_episode_stats_give_the_wilson_interval_of_their_counts():
    """Four 5-step random episodes lift nothing: the interval is Wilson's for 0 of 4."""
    stats = evaluate_policy(RandomPolicy(), make_env(max_cycles=5), range(4))
    assert stats.successes.sum() == 0 and len(stats.successes) == 4
    assert stats.wilson_interval() == pytest.approx((0.0, 0.4899), abs=1e-4)
    assert set(POLICIES) == {"random", "preset", "scripted"}
