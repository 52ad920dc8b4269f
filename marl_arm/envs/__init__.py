"""The agents-and-spaces layer: the native ParallelEnv and its single-agent faces.

It knows agents and spaces and nothing of learning.
"""
from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.envs.config import ArmGraspConfig
from marl_arm.envs.single_agent import ArmGraspSingleAgentEnv

__all__ = ["ArmGraspConfig", "ArmGraspEnv", "ArmGraspSingleAgentEnv"]
