"""The task layer: placement, grasp trigger, reward and success over the arm scene.

It knows the scene (`marl_arm.sim`) and nothing of agents or robots' joints.
"""
from marl_arm.tasks.base import Task
from marl_arm.tasks.grasp import GraspTask

__all__ = ["GraspTask", "Task"]
