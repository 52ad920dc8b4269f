"""The Kuka iiwa with its two-finger gripper: joint table, motor commands and measured poses.

The joint table is read from the model with `getJointInfo` (by joint name), never typed by hand.
Arm joints are `J0 ... J6` (radians); the gripper has two finger joints and two fingertip joints.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marl_arm.sim.assets import ARM_SDF

ARM_JOINT_NAMES = ("J0", "J1", "J2", "J3", "J4", "J5", "J6")
LEFT_FINGER, RIGHT_FINGER = "base_left_finger_joint", "base_right_finger_joint"
LEFT_TIP, RIGHT_TIP = "left_base_tip_joint", "right_base_tip_joint"
GRIPPER_MOUNT = "gripper_to_arm"  # a revolute joint between flange and gripper, held at 0
BASE_POSITION_M = (-0.1, 0.0, 0.07)
FINGER_OPEN_RAD = 0.3
ARM_FORCE_N = 300.0
FINGER_FORCE_N = 40.0  # opening; the grasp closes with less
TIP_FORCE_N = 10.0
FINGERTIP_FRICTION = 2.0


@dataclass(frozen=True)
class JointLimits:
    """Lower and upper position limits of the seven arm joints, as arrays of shape (7,), radians."""

    lower_rad: np.ndarray
    upper_rad: np.ndarray


class KukaArm:
    """One Kuka iiwa with gripper inside a pybullet client.

    Args:
        client: a `pybullet_utils.bullet_client.BulletClient` (one per scene).
    """

    def __init__(self, client):
        self._p = client
        self.body = client.loadSDF(ARM_SDF)[0]
        client.resetBasePositionAndOrientation(self.body, BASE_POSITION_M, (0, 0, 0, 1))
        index = {client.getJointInfo(self.body, j)[1].decode(): j
                 for j in range(client.getNumJoints(self.body))}
        self.arm_joints = tuple(index[name] for name in ARM_JOINT_NAMES)
        self.finger_joints = (index[LEFT_FINGER], index[RIGHT_FINGER])
        self.tip_joints = (index[LEFT_TIP], index[RIGHT_TIP])
        self.mount_joint = index[GRIPPER_MOUNT]
        # The fingertip links are the children of the tip joints (link index == joint index).
        self.tip_links = self.tip_joints
        infos = [client.getJointInfo(self.body, j) for j in self.arm_joints]
        self.limits = JointLimits(np.array([i[8] for i in infos]), np.array([i[9] for i in infos]))
        self._arm_forces = [ARM_FORCE_N] * len(self.arm_joints)
        for link in self.tip_links:
            client.changeDynamics(self.body, link, lateralFriction=FINGERTIP_FRICTION)

    def reset(self, arm_rad: np.ndarray, finger_open: float = 1.0) -> None:
        """Teleport the arm to `arm_rad` (shape (7,)) with zero velocity and hold it there."""
        for joint, angle in zip(self.arm_joints, arm_rad):
            self._p.resetJointState(self.body, joint, float(angle), 0.0)
        left, right = self._finger_angles(finger_open)
        self._p.resetJointState(self.body, self.finger_joints[0], left, 0.0)
        self._p.resetJointState(self.body, self.finger_joints[1], right, 0.0)
        for joint in (*self.tip_joints, self.mount_joint):
            self._p.resetJointState(self.body, joint, 0.0, 0.0)
        self._p.setJointMotorControl2(self.body, self.mount_joint, self._p.POSITION_CONTROL,
                                      targetPosition=0.0, force=ARM_FORCE_N)
        self.command_arm(arm_rad)
        self.command_fingers(finger_open)

    def command_arm(self, arm_rad: np.ndarray) -> None:
        """Set position targets of the seven arm joints (shape (7,), radians)."""
        self._p.setJointMotorControlArray(
            self.body, self.arm_joints, self._p.POSITION_CONTROL,
            targetPositions=[float(a) for a in arm_rad], forces=self._arm_forces)

    def command_fingers(self, opening: float, force_n: float = FINGER_FORCE_N) -> None:
        """Set finger targets: `opening` 1.0 is fully open, 0.0 closed."""
        left, right = self._finger_angles(opening)
        self._p.setJointMotorControlArray(
            self.body, list(self.finger_joints) + list(self.tip_joints), self._p.POSITION_CONTROL,
            targetPositions=[left, right, 0.0, 0.0],
            forces=[force_n, force_n, TIP_FORCE_N, TIP_FORCE_N])

    @staticmethod
    def _finger_angles(opening: float) -> tuple[float, float]:
        angle = FINGER_OPEN_RAD * float(opening)
        return -angle, angle

    def joint_angles(self) -> np.ndarray:
        """Measured angles of the seven arm joints, shape (7,), float64, radians."""
        return np.array([s[0] for s in self._p.getJointStates(self.body, self.arm_joints)])

    def fingertip_positions(self) -> np.ndarray:
        """World positions of the two fingertip links, shape (2, 3), metres."""
        states = self._p.getLinkStates(self.body, self.tip_links)
        return np.array([s[4] for s in states])

    def grasp_point(self) -> np.ndarray:
        """The point midway between the fingertips, shape (3,), metres: where an object is held."""
        return self.fingertip_positions().mean(axis=0)

    def fingertip_bottom_z(self) -> float:
        """Lowest z of the two fingertip links' bounding boxes, metres."""
        return min(self._p.getAABB(self.body, link)[0][2] for link in self.tip_links)
