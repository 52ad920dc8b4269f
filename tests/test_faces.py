"""The single-agent faces are the same simulation as the ParallelEnv."""
from __future__ import annotations

import itertools

import gymnasium
import numpy as np
import pytest

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.envs.joint_map import decode_single, encode_single
from marl_arm.envs.observations import (
    PROPRIO_FIELDS,
    PROPRIO_SIZE,
    field_indices,
    state_fields,
)
from marl_arm.envs.single_agent import ArmGraspSingleAgentEnv


@pytest.mark.parametrize("n,m", [(3, 2), (3, 3), (5, 2), (3, 4), (7, 2)])
def test_encode_decode_round_trip_exhaustively(n, m):
    seen = set()
    for action in range(n ** m):
        choices = decode_single(action, n, m)
        assert choices.shape == (m,) and all(0 <= c < n for c in choices)
        assert encode_single(choices, n) == action
        seen.add(tuple(choices))
    assert seen == set(itertools.product(range(n), repeat=m))


def test_joint_0_is_the_least_significant_digit():
    assert list(decode_single(1, 3, 3)) == [1, 0, 0]
    assert list(decode_single(3, 3, 3)) == [0, 1, 0]
    assert list(decode_single(26, 3, 3)) == [2, 2, 2]


@pytest.mark.parametrize("obs_type,robot", [("state", "kuka"), ("pixels", "kuka"),
                                            ("state", "panda")])
def test_single_action_and_its_decoded_joint_actions_agree(obs_type, robot):
    kwargs = dict(obs_type=obs_type, object_set="cube", image_size=32, robot=robot)
    single = ArmGraspSingleAgentEnv("single", **kwargs)
    vector = ArmGraspSingleAgentEnv("vector", **kwargs)
    parallel = ArmGraspSingleAgentEnv("single", **kwargs).parallel_env
    rng = np.random.default_rng(0)
    obs_s, _ = single.reset(seed=11)
    obs_v, _ = vector.reset(seed=11)
    parallel.reset(seed=11)
    np.testing.assert_array_equal(obs_s, obs_v)
    for _ in range(12):
        action = int(rng.integers(27))
        choices = decode_single(action, 3, 3)
        obs_s, rew_s, term_s, trunc_s, info_s = single.step(action)
        obs_v, rew_v, term_v, trunc_v, info_v = vector.step(choices)
        obs_p, rew_p, term_p, trunc_p, info_p = parallel.step(
            {f"joint_{k}": int(c) for k, c in enumerate(choices)})
        expected = obs_p["joint_0"] if obs_type == "pixels" else parallel.state()
        np.testing.assert_array_equal(obs_s, expected)
        np.testing.assert_array_equal(obs_v, expected)
        assert rew_s == rew_v == rew_p["joint_0"]
        assert info_s == info_v == info_p["joint_2"]
        assert term_s == term_v == term_p["joint_1"] and trunc_s == trunc_v == trunc_p["joint_1"]
        if term_s or trunc_s:
            break


def test_pixels_proprio_is_the_image_beside_the_state_without_the_object():
    """Under the same seed and actions, `pixels_proprio` gives every agent the `pixels` image and
    the `PROPRIO_FIELDS` of `state()`: nothing of where the object lies."""
    kwargs = dict(object_set="cube", image_size=32)
    both = ArmGraspEnv(obs_type="pixels_proprio", **kwargs)
    image_only = ArmGraspEnv(obs_type="pixels", **kwargs)
    indices = field_indices(1, PROPRIO_FIELDS)
    names = [name for name, size in state_fields(1) for _ in range(size)]
    assert [names[i] for i in indices] == [name for name in names if name in PROPRIO_FIELDS]
    assert len(indices) == PROPRIO_SIZE and "object_offsets" not in {names[i] for i in indices}
    observations, _ = both.reset(seed=4)
    expected, _ = image_only.reset(seed=4)
    single = ArmGraspSingleAgentEnv("vector", obs_type="pixels_proprio", **kwargs)
    single_observation, _ = single.reset(seed=4)
    assert single.observation_space == both.observation_space("joint_0")
    for step in range(6):
        for agent in both.possible_agents:
            assert both.observation_space(agent).contains(observations[agent])
            np.testing.assert_array_equal(observations[agent]["pixels"], expected[agent])
            np.testing.assert_array_equal(observations[agent]["proprio"],
                                          both.state()[indices])
        np.testing.assert_array_equal(single_observation["pixels"], expected["joint_0"])
        np.testing.assert_array_equal(single_observation["proprio"],
                                      observations["joint_0"]["proprio"])
        actions = {a: (step + k) % 3 for k, a in enumerate(both.possible_agents)}
        observations = both.step(actions)[0]
        expected = image_only.step(actions)[0]
        single_observation = single.step(np.array(list(actions.values())))[0]


def test_every_agent_gets_the_same_image_and_team_reward():
    env = ArmGraspSingleAgentEnv("vector", obs_type="pixels", object_set="cube").parallel_env
    observations, _ = env.reset(seed=3)
    observations, rewards, *_ = env.step({a: 2 for a in env.agents})
    images = list(observations.values())
    assert all(np.array_equal(images[0], image) for image in images[1:])
    assert images[0] is not images[1]
    assert len(set(rewards.values())) == 1


def test_state_observation_carries_the_agent_one_hot():
    env = ArmGraspSingleAgentEnv("vector", obs_type="state", object_set="cube").parallel_env
    observations, _ = env.reset(seed=0)
    state = env.state()
    for k, agent in enumerate(env.agents):
        np.testing.assert_array_equal(observations[agent][:state.size], state)
        np.testing.assert_array_equal(observations[agent][state.size:], np.eye(3)[k])


def test_continuous_vector_face_has_a_box_per_joint():
    env = gymnasium.make("marl_arm/ArmGraspVector-v0", continuous=True, obs_type="state")
    assert env.action_space == gymnasium.spaces.Box(-1, 1, (3,), np.float32)
    env.reset(seed=0)
    env.step(np.array([1.0, -1.0, 0.5], dtype=np.float32))
