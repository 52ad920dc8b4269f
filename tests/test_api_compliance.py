"""The ecosystems' own checkers on every face: PettingZoo, gymnasium, TorchRL, SuperSuit."""
from __future__ import annotations

import functools
import os

import gymnasium
import numpy as np
import pettingzoo
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
)
from pettingzoo.test.render_test import collect_render_results
from pettingzoo.utils.conversions import parallel_to_aec

from conftest import ENV_VARIANTS, make_env, variant_id
from marl_arm.envs import arm_grasp_v0
from marl_arm.envs.registration import GYMNASIUM_IDS, PETTINGZOO_ID
from marl_arm.robots import ROBOTS

# Every face on the default Kuka; the Panda on the faces that differ most (its joint table,
# wrist rule and gripper are the only things that change).
ROBOT_VARIANTS = [("kuka", v) for v in ENV_VARIANTS] + [
    ("panda", v) for v in (ENV_VARIANTS[0], ENV_VARIANTS[3], ENV_VARIANTS[4])]
variants = pytest.mark.parametrize(
    "robot,variant", ROBOT_VARIANTS, ids=[f"{r}-{variant_id(v)}" for r, v in ROBOT_VARIANTS])


@variants
def test_parallel_api(robot, variant):
    parallel_api_test(make_env(*variant, robot=robot), num_cycles=150)


@variants
def test_parallel_seed(robot, variant):
    parallel_seed_test(functools.partial(make_env, *variant, robot=robot), num_cycles=60)


@variants
def test_aec_api(robot, variant):
    obs_type, continuous, joints = variant
    api_test(arm_grasp_v0.env(robot=robot, obs_type=obs_type, continuous=continuous,
                              num_joints=joints, object_set="cube", image_size=32), num_cycles=60)


def test_max_cycles():
    max_cycles_test(arm_grasp_v0)


def test_rgb_array_render_with_pettingzoo_collector():
    env = parallel_to_aec(make_env(render_mode="rgb_array"))
    for frame in collect_render_results(env):
        assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
        assert frame.ndim == 3 and frame.shape[2] == 3


@pytest.mark.skipif(not os.environ.get("DISPLAY"), reason="human mode opens a window")
def test_render_all_modes():
    render_test(lambda render_mode=None: arm_grasp_v0.env(render_mode=render_mode))


def test_human_mode_without_display_is_a_clear_error(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="needs a display"):
        make_env(render_mode="human")


@pytest.mark.parametrize("robot", sorted(ROBOTS))
@pytest.mark.parametrize("env_id", sorted(GYMNASIUM_IDS))
@pytest.mark.parametrize("obs_type", ["state", "pixels", "pixels_proprio"])
def test_gymnasium_check_env(env_id, obs_type, robot):
    env = gymnasium.make(env_id, robot=robot, obs_type=obs_type, object_set="cube",
                         image_size=32)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_registries_build_every_id(robot):
    parallel = pettingzoo.make("parallel", PETTINGZOO_ID, robot=robot, obs_type="state")
    assert isinstance(parallel, arm_grasp_v0.ArmGraspEnv)
    assert parallel.robot == ROBOTS[robot]()
    assert isinstance(pettingzoo.make("aec", PETTINGZOO_ID, robot=robot, obs_type="state"),
                      pettingzoo.AECEnv)
    envs = {env_id: gymnasium.make(env_id, robot=robot, obs_type="state")
            for env_id in GYMNASIUM_IDS}
    assert all(env.unwrapped.config.robot == robot for env in envs.values())
    assert envs["marl_arm/ArmGraspSingle-v0"].action_space == gymnasium.spaces.Discrete(27)
    assert (envs["marl_arm/ArmGraspVector-v0"].action_space
            == gymnasium.spaces.MultiDiscrete([3, 3, 3]))


@pytest.mark.parametrize("robot,variant", [("kuka", ENV_VARIANTS[0]), ("kuka", ENV_VARIANTS[3]),
                                           ("panda", ENV_VARIANTS[0])],
                         ids=["kuka-state", "kuka-pixels", "panda-state"])
def test_torchrl_pettingzoo_wrapper_specs(robot, variant):
    from torchrl.envs import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    env = make_env(*variant, robot=robot)
    wrapped = PettingZooWrapper(env=env, group_map={"joint": env.possible_agents},
                                use_mask=False)
    check_env_specs(wrapped)
    rollout = wrapped.rollout(4)
    assert rollout["joint", "observation"].shape[:2] == (4, variant[2])


@pytest.mark.parametrize("env_id", sorted(GYMNASIUM_IDS))
def test_torchrl_gym_wrapper_specs(env_id):
    from torchrl.envs import GymWrapper
    from torchrl.envs.utils import check_env_specs

    check_env_specs(GymWrapper(gymnasium.make(env_id, obs_type="state", object_set="cube")))


def test_supersuit_wrappers_run():
    import supersuit as ss

    env = make_env("pixels")
    env = ss.color_reduction_v0(env, mode="full")
    env = ss.resize_v1(env, 24, 24)
    env = ss.frame_stack_v1(env, 3)
    observations, _ = env.reset(seed=0)
    assert observations["joint_0"].shape == (24, 24, 3)
    for _ in range(3):
        observations, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
    assert observations["joint_1"].shape == (24, 24, 3)


def test_supersuit_vector_env_concat():
    import supersuit as ss

    vec = ss.pettingzoo_env_to_vec_env_v1(make_env("state"))
    vec = ss.concat_vec_envs_v1(vec, 2, num_cpus=0, base_class="gymnasium")
    observations, _ = vec.reset(seed=0)
    assert observations.shape[0] == 6
    observations, rewards, *_ = vec.step(np.ones(6, dtype=np.int64))
    assert rewards.shape == (6,)
