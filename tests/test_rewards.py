"""The team reward: time cost, graded lift reward, and the shaping that favours alignment."""
from __future__ import annotations

import numpy as np
import pytest

from baselines import ScriptedIKPolicy
from conftest import make_env


def test_sparse_steps_cost_the_time_penalty_only():
    env = make_env(reward_mode="sparse", time_penalty=0.02)
    env.reset(seed=0)
    _, rewards, *_ = env.step({a: 1 for a in env.agents})
    assert rewards["joint_0"] == pytest.approx(-0.02)


def test_a_successful_grasp_earns_the_full_lift_reward():
    env = make_env(reward_mode="sparse")
    env.reset(seed=1000)
    policy, reward, info = ScriptedIKPolicy(), 0.0, {}
    while env.agents:
        _, rewards, _, _, infos = env.step(policy.act(env))
        reward, info = rewards["joint_0"], infos["joint_0"]
    assert info["is_success"] and info["lift_height"] >= 0.1
    assert reward == pytest.approx(1.0 - 0.01)


def _shaped_step(env, actions) -> float:
    _, rewards, *_ = env.step(actions)
    return rewards["joint_0"] + env.config.time_penalty


def test_shaping_pays_more_for_aligning_than_for_diving():
    env = make_env(reward_mode="shaped", shaping_scale=5.0, shaping_gamma=1.0)
    env.reset(seed=3)
    start = env.scene.arm.grasp_point()
    offset = env.scene.object_positions()[0] - start
    toward = 2 if offset[1] > 0 else 0
    align = _shaped_step(env, {"joint_0": toward, "joint_1": 1, "joint_2": 1})
    moved = env.scene.arm.grasp_point() - start
    assert align > 0
    env.reset(seed=3)
    dive = _shaped_step(env, {"joint_0": 1, "joint_1": 2, "joint_2": 1})
    dive_moved = env.scene.arm.grasp_point() - start
    assert abs(dive_moved[2]) > 0.9 * abs(moved[1])   # the dive moved the gripper as far ...
    assert align > dive                         # ... yet aligning paid more
    env.reset(seed=3)
    away = _shaped_step(env, {"joint_0": 2 - toward, "joint_1": 1, "joint_2": 1})
    assert away < 0 and np.isfinite(away)


def test_a_failed_grasp_is_not_charged_for_the_lift_away_from_the_object():
    """Shaping measures the approach before the grasp: the grasp's lift of an empty gripper
    (up to 25 cm) would otherwise cost up to scale * 0.25 * 0.25 m = 0.31 on the final step."""
    env = make_env(reward_mode="shaped", shaping_scale=5.0, shaping_gamma=1.0)
    env.reset(seed=3)
    rewards, info = [], {}
    while env.agents:
        _, step_rewards, _, _, infos = env.step({"joint_0": 1, "joint_1": 2, "joint_2": 1})
        rewards.append(step_rewards["joint_0"])
        info = infos["joint_0"]
    assert info["grasp_attempted"] and not info["is_success"]
    assert abs(rewards[-1] - rewards[-2]) < 0.1
