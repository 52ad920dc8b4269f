"""The Franka Panda with its parallel gripper (`franka_panda/panda.urdf`).

The two fingers are prismatic joints, 0 (closed) to 0.04 m (open) each; the hand hangs from the
flange pointing along it, so the arm's own pitch joints J1, J3, J5 keep it vertical. The base
stands closer to the tray than the Kuka's (the Panda's reach is shorter) and lower, so that the
whole tray is reachable with the hand down, from the floor to the grasp's 25 cm lift.

The grasp point is the midpoint of the finger links' origins, at the fingers' roots, 5.8 cm above
the pads' lowest point (measured with the hand down). The grasp values came from a sweep of
grasp height (5 to 7 cm), closing force (5, 10, 20 N) and pad friction (1, 2) with
`benchmarks/grasp_reliability.py` (`docs/decisions.md`): closing with the pads 4 mm above the
floor, 10 N, friction 2 lifted 40 of 40 cubes placed within 2 cm and 32 of 40 random training
objects placed exactly (the Kuka: 39 of 40); the fingers open 8 cm, and why the other random
objects slip was not measured.
"""
from __future__ import annotations

import numpy as np

from marl_arm.robots.base import Robot

FINGER_OPEN_M = 0.04


class Panda(Robot):
    """Franka Panda, revolute joints J0..J6; J1, J3, J5 pitch in one plane when J2 = J4 = 0."""

    name = "panda"
    model = "franka_panda/panda.urdf"
    base_position_m = (0.1, 0.0, -0.1)
    arm_joint_names = tuple(f"panda_joint{k}" for k in range(1, 8))
    finger_joint_names = ("panda_finger_joint1", "panda_finger_joint2")
    grasp_link_names = ("panda_leftfinger", "panda_rightfinger")
    fingertip_link_names = ("panda_leftfinger", "panda_rightfinger")
    agent_joint_order = (0, 1, 3, 6, 2, 4, 5)
    wrist_pitch_joint = 5
    position_joints = (0, 1, 3)
    arm_force_n = 200.0
    finger_force_n = 40.0
    fingertip_friction = 2.0
    finger_grasp_force_n = 10.0
    grasp_point_above_floor_m = 0.062
    grasp_point_above_tips_m = 0.058

    def wrist_down(self, arm_rad: np.ndarray) -> np.ndarray:
        """J5 = J1 - J3: with J2 = J4 = 0 the arm is planar and the hand vertical."""
        out = np.array(arm_rad, dtype=np.float64)
        out[5] = out[1] - out[3]
        return out

    def home_guess_rad(self) -> np.ndarray:
        """The Panda's 'ready' pose, elbow up."""
        return self.wrist_down(np.array([0.0, 0.3, 0.0, -2.0, 0.0, 0.0, np.pi / 4]))

    def finger_positions(self, opening: float) -> list[float]:
        """Each finger `opening` times 4 cm out."""
        return [FINGER_OPEN_M * float(opening)] * 2
