"""Version 0 of the arm-grasp task, in PettingZoo's module layout.

    from marl_arm.envs import arm_grasp_v0
    env = arm_grasp_v0.parallel_env(num_joints=3, obs_type="state")   # ParallelEnv (native)
    aec = arm_grasp_v0.env(num_joints=3)                              # AEC, order-enforced

See `marl_arm.envs.arm_grasp` for the table of agents, spaces and arguments.
"""
from __future__ import annotations

from pettingzoo.utils.conversions import parallel_to_aec, parallel_to_aec_wrapper

from marl_arm.envs.arm_grasp import ArmGraspEnv


def parallel_env(**kwargs) -> ArmGraspEnv:
    """The native ParallelEnv, one agent per joint; keywords as in `ArmGraspConfig`."""
    return ArmGraspEnv(**kwargs)


def raw_env(**kwargs):
    """The AEC view of the ParallelEnv, without PettingZoo's order-enforcing wrapper."""
    return parallel_to_aec_wrapper(ArmGraspEnv(**kwargs))


def env(**kwargs):
    """The AEC view of the ParallelEnv, order-enforced (PettingZoo's `env()` convention)."""
    return parallel_to_aec(ArmGraspEnv(**kwargs))
