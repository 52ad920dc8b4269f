"""The split of the arm into agents, kept as data, and the maps between local and global actions.

Agent `joint_k` controls arm joint `robot.agent_joint_order[k]` (a `marl_arm.robots.Robot`). A
discrete choice `c` in `0 .. n-1` is the increment `-delta + c * 2 * delta / (n - 1)` of that
joint's position target. The single-agent `Discrete(n**m)` action is the mixed-radix number
whose digit `k` (least significant first) is the choice of `joint_k`.
"""
from __future__ import annotations

import numpy as np


def agent_names(num_joints: int) -> list[str]:
    """`["joint_0", ..., "joint_{m-1}"]`."""
    return [f"joint_{k}" for k in range(num_joints)]


def controlled_joints(robot, num_joints: int) -> tuple[int, ...]:
    """Arm joint index of each agent, in agent order."""
    return tuple(robot.agent_joint_order[:num_joints])


def wrist_is_coupled(robot, num_joints: int) -> bool:
    """True when the wrist pitch is not an agent's joint, so it keeps the gripper pointing down."""
    return robot.wrist_pitch_joint not in controlled_joints(robot, num_joints)


def choice_increments(actions_per_joint: int, delta: float) -> np.ndarray:
    """The increment of each discrete choice, shape (n,), radians, evenly spaced in [-d, d]."""
    return np.linspace(-delta, delta, actions_per_joint)


def decode_single(action: int, actions_per_joint: int, num_joints: int) -> np.ndarray:
    """Per-joint choices (shape (m,), int64) of a single-agent action in `0 .. n**m - 1`."""
    digits = np.empty(num_joints, dtype=np.int64)
    rest = int(action)
    for k in range(num_joints):
        rest, digits[k] = divmod(rest, actions_per_joint)
    return digits


def encode_single(choices, actions_per_joint: int) -> int:
    """The single-agent action of per-joint `choices` (the inverse of `decode_single`)."""
    value = 0
    for choice in reversed(list(choices)):
        value = value * actions_per_joint + int(choice)
    return value
