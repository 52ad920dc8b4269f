"""One arm with its gripper inside a pybullet client: joint table, motor commands, measured poses.

The arm is built from a robot description (`marl_arm.robots.Robot`, passed in, never imported
here): the model file, the joint and link names. The joint table is read from the model with
`getJointInfo` by those names, never typed by hand. Arm angles are arrays of shape (7,), radians.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class JointLimits:
    """Lower and upper position limits of the seven arm joints, as arrays of shape (7,), radians."""

    lower_rad: np.ndarray
    upper_rad: np.ndarray


class ArmBody:
    """The pybullet body of `robot` in `client`, standing at the robot's base position.

    Args:
        client: a `marl_arm.sim.client.Client` (one per scene).
        robot: a `marl_arm.robots.Robot`.
    """

    def __init__(self, client, robot):
        self._p = client
        self.robot = robot
        self.body = _load(client, robot.model, robot.base_position_m)
        infos = [client.getJointInfo(self.body, j) for j in range(client.getNumJoints(self.body))]
        joint = {info[1].decode(): info[0] for info in infos}
        link = {info[12].decode(): info[0] for info in infos}  # a link's index is its joint's
        self.arm_joints = tuple(joint[name] for name in robot.arm_joint_names)
        self.finger_joints = tuple(joint[name] for name in robot.finger_joint_names)
        self.held_joints = tuple(joint[name] for name in robot.held_joint_names)
        self.grasp_links = tuple(link[name] for name in robot.grasp_link_names)
        self.tip_links = tuple(link[name] for name in robot.fingertip_link_names)
        arm_infos = [infos[j] for j in self.arm_joints]
        self.limits = JointLimits(np.array([i[8] for i in arm_infos]),
                                  np.array([i[9] for i in arm_infos]))
        self._arm_forces = [robot.arm_force_n] * len(self.arm_joints)
        for tip in self.tip_links:
            client.changeDynamics(self.body, tip, lateralFriction=robot.fingertip_friction)

    def reset(self, arm_rad: np.ndarray, finger_open: float = 1.0) -> None:
        """Teleport the arm to `arm_rad` (shape (7,)) with zero velocity and hold it there."""
        for joint, angle in zip(self.arm_joints, arm_rad):
            self._p.resetJointState(self.body, joint, float(angle), 0.0)
        for joint, position in zip(self.finger_joints, self.robot.finger_positions(finger_open)):
            self._p.resetJointState(self.body, joint, position, 0.0)
        for joint in self.held_joints:
            self._p.resetJointState(self.body, joint, 0.0, 0.0)
            self._p.setJointMotorControl2(self.body, joint, self._p.POSITION_CONTROL,
                                          targetPosition=0.0, force=self.robot.arm_force_n)
        self.command_arm(arm_rad)
        self.command_fingers(finger_open)

    def command_arm(self, arm_rad: np.ndarray) -> None:
        """Set position targets of the seven arm joints (shape (7,), radians)."""
        self._p.setJointMotorControlArray(
            self.body, self.arm_joints, self._p.POSITION_CONTROL,
            targetPositions=[float(a) for a in arm_rad], forces=self._arm_forces)

    def command_fingers(self, opening: float, force_n: float | None = None) -> None:
        """Set finger targets: `opening` 1.0 is fully open, 0.0 closed; `force_n` defaults to
        the robot's opening force."""
        force_n = self.robot.finger_force_n if force_n is None else force_n
        self._p.setJointMotorControlArray(
            self.body, list(self.finger_joints), self._p.POSITION_CONTROL,
            targetPositions=self.robot.finger_positions(opening),
            forces=self.robot.finger_forces(force_n))

    def joint_angles(self) -> np.ndarray:
        """Measured angles of the seven arm joints, shape (7,), float64, radians."""
        return np.array([s[0] for s in self._p.getJointStates(self.body, self.arm_joints)])

    def fingertip_positions(self) -> np.ndarray:
        """World positions of the grasp links' origins, shape (2, 3), metres."""
        states = self._p.getLinkStates(self.body, self.grasp_links)
        return np.array([s[4] for s in states])

    def grasp_point(self) -> np.ndarray:
        """The point midway between the grasp links, shape (3,), metres: where an object is held."""
        return self.fingertip_positions().mean(axis=0)

    def fingertip_bottom_z(self) -> float:
        """Lowest z of the fingertip links' bounding boxes, metres."""
        return min(self._p.getAABB(self.body, tip)[0][2] for tip in self.tip_links)


def _load(client, model: str, base_position_m) -> int:
    """Load `model` (an SDF's first body, or a fixed-base URDF) standing at `base_position_m`."""
    if model.endswith(".sdf"):
        body = client.loadSDF(model)[0]
        client.resetBasePositionAndOrientation(body, base_position_m, (0, 0, 0, 1))
        return body
    return client.loadURDF(model, base_position_m, (0, 0, 0, 1), useFixedBase=True)
