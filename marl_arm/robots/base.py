"""The robot interface: what an arm is built from, and the rules that depend on its joints.

A robot is a description, not a simulation: the sim layer builds a pybullet body from it
(`marl_arm.sim.arm.ArmBody`, which reads the joint table from the model with `getJointInfo` by
the names given here), and the env layer turns its joints into agents in `agent_joint_order`.
Every robot has seven arm joints, indexed 0..6 from the base, and a gripper pointing down
through its flange. Units: metres, radians, newtons.
"""
from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class Robot(ABC):
    """One arm of `pybullet_data` with its gripper. Subclasses set the attributes and the rules.

    Attributes:
        name: the key of `marl_arm.robots.ROBOTS`, the value of the `robot` keyword.
        model: the model file inside `pybullet_data` (`.sdf` or `.urdf`).
        base_position_m: where the base stands, (x, y, z); the tray is centred at x 0.62, y 0.075.
        arm_joint_names: the seven arm joints, base to flange.
        finger_joint_names: the gripper joints `finger_positions` and `finger_forces` drive.
        held_joint_names: passive revolute joints held at 0 by a motor (none on most arms).
        grasp_link_names: links whose origins' midpoint is the grasp point, where an object is
            held.
        fingertip_link_names: links whose lowest bounding-box corner is the fingertip height.
        agent_joint_order: arm joint indices in the order they become agents (`num_joints` takes
            the first m).
        wrist_pitch_joint: the joint that `wrist_down` sets while it is not an agent.
        position_joints: the joints that place the grasp point: the reduced chain of the
            inverse kinematics and of the grasp's vertical moves.
        arm_force_n: motor force limit of every arm joint.
        finger_force_n: finger motor force while opening or holding open.
        fingertip_friction: lateral friction given to the fingertip links.
        finger_grasp_force_n: finger motor force while the automatic grasp closes.
        grasp_point_above_floor_m: height of the grasp point above the tray floor where the
            fingers close.
        grasp_point_above_tips_m: how far the grasp point sits above the fingertips' lowest point
            with the gripper down (controllers aim the grasp point with it).
    """

    name: str
    model: str
    base_position_m: tuple[float, float, float]
    arm_joint_names: tuple[str, ...]
    finger_joint_names: tuple[str, ...]
    held_joint_names: tuple[str, ...] = ()
    grasp_link_names: tuple[str, ...]
    fingertip_link_names: tuple[str, ...]
    agent_joint_order: tuple[int, ...]
    wrist_pitch_joint: int
    position_joints: tuple[int, ...]
    arm_force_n: float
    finger_force_n: float
    fingertip_friction: float
    finger_grasp_force_n: float
    grasp_point_above_floor_m: float
    grasp_point_above_tips_m: float

    @abstractmethod
    def wrist_down(self, arm_rad: np.ndarray) -> np.ndarray:
        """A copy of `arm_rad` (shape (7,)) with `wrist_pitch_joint` set so that the gripper
        points straight down (the other joints as given)."""

    @abstractmethod
    def home_guess_rad(self) -> np.ndarray:
        """Start of the home pose's inverse kinematics, shape (7,), gripper down."""

    @abstractmethod
    def finger_positions(self, opening: float) -> list[float]:
        """Targets of `finger_joint_names` (radians or metres) at `opening` (1 open, 0 closed)."""

    def finger_forces(self, force_n: float) -> list[float]:
        """Force limit of each finger joint when the fingers are driven with `force_n`."""
        return [force_n] * len(self.finger_joint_names)

    def __eq__(self, other) -> bool:
        return type(self) is type(other)

    def __hash__(self) -> int:
        return hash(type(self))

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
