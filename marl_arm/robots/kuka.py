"""The Kuka iiwa with its two-finger gripper (`kuka_iiwa/kuka_with_gripper2.sdf`), the default arm.

Each finger is a revolute joint with a revolute fingertip joint below it; the gripper hangs from
the flange on a passive revolute joint (`gripper_to_arm`) that a motor holds at 0. The grasp
values came from a sweep over finger force, fingertip friction and grasp height (see
`docs/decisions.md`): squeezing hard makes the angled fingertips pop the object upwards, so the
fingers close softly with high fingertip friction, pads resting on the floor.
"""
from __future__ import annotations

import numpy as np

from marl_arm.robots.base import Robot

FINGER_OPEN_RAD = 0.3
TIP_FORCE_N = 10.0


class Kuka(Robot):
    """Kuka iiwa, seven revolute joints J0..J6; J1, J3, J5 pitch in one plane when J2 = J4 = 0."""

    name = "kuka"
    model = "kuka_iiwa/kuka_with_gripper2.sdf"
    base_position_m = (-0.1, 0.0, 0.07)
    arm_joint_names = ("J0", "J1", "J2", "J3", "J4", "J5", "J6")
    finger_joint_names = ("base_left_finger_joint", "base_right_finger_joint",
                          "left_base_tip_joint", "right_base_tip_joint")
    held_joint_names = ("gripper_to_arm",)
    grasp_link_names = ("left_finger_tip", "right_finger_tip")
    fingertip_link_names = ("left_finger_tip", "right_finger_tip")
    agent_joint_order = (0, 1, 3, 6, 2, 4, 5)
    wrist_pitch_joint = 5
    position_joints = (0, 1, 3)
    arm_force_n = 300.0
    finger_force_n = 40.0
    fingertip_friction = 2.0
    finger_grasp_force_n = 5.0
    grasp_point_above_floor_m = 0.05
    grasp_point_above_tips_m = 0.03

    def wrist_down(self, arm_rad: np.ndarray) -> np.ndarray:
        """J5 = pi - J1 + J3: with J2 = J4 = 0 the arm is planar and the gripper vertical."""
        out = np.array(arm_rad, dtype=np.float64)
        out[5] = np.pi - out[1] + out[3]
        return out

    def home_guess_rad(self) -> np.ndarray:
        """A bent elbow over the tray."""
        return self.wrist_down(np.array([0.0, 0.55, 0.0, -1.25, 0.0, 0.0, 0.0]))

    def finger_positions(self, opening: float) -> list[float]:
        """Finger angles +-0.3 rad times `opening`; the fingertip joints straight (0)."""
        angle = FINGER_OPEN_RAD * float(opening)
        return [-angle, angle, 0.0, 0.0]

    def finger_forces(self, force_n: float) -> list[float]:
        """`force_n` on the fingers, a fixed 10 N on the fingertip joints."""
        return [force_n, force_n, TIP_FORCE_N, TIP_FORCE_N]
