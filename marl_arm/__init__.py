"""marl-arm: one agent for the whole arm, or one agent per joint? A pybullet grasping benchmark.

Importing the package registers `marl_arm/ArmGrasp-v0` (PettingZoo, parallel and AEC) and
`marl_arm/ArmGraspSingle-v0`, `marl_arm/ArmGraspVector-v0` (gymnasium).
"""
from marl_arm.envs.registration import ENV_IDS, register_envs

__version__ = "0.1.0"
__all__ = ["ENV_IDS", "__version__"]

register_envs()
