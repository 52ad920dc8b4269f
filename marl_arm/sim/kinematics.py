"""Kinematics of the arm measured from the simulator, never derived by hand.

`ArmKinematics` keeps a private, physics-free pybullet client holding only the arm. Forward
kinematics teleports that copy and reads `getLinkState`; inverse kinematics of the reduced chain
(the controlled joints, the wrist pitch held by the robot's `wrist_down`) is Gauss-Newton on
finite differences.
"""
from __future__ import annotations

import numpy as np
import pybullet
import pybullet_data

from marl_arm.sim.arm import ArmBody
from marl_arm.sim.client import Client


class ArmKinematics:
    """Forward and inverse kinematics of the grasp point on a private copy of `robot`'s arm."""

    def __init__(self, robot):
        self._p = Client(connection_mode=pybullet.DIRECT)
        self._p.setAdditionalSearchPath(pybullet_data.getDataPath())
        self._arm = ArmBody(self._p, robot)
        self._robot = robot
        self._joints, self._links = list(self._arm.arm_joints), list(self._arm.grasp_links)

    def grasp_point(self, arm_rad: np.ndarray) -> np.ndarray:
        """Grasp point (shape (3,), metres) of the arm at joint angles `arm_rad` (shape (7,))."""
        # One call for the seven joints, straight to pybullet rather than through the client
        # wrapper: a solve calls this about ten times, and the scripted controller solves every
        # step (32 us a call instead of 84; the same point, bit for bit).
        client, body = self._p._client, self._arm.body
        pybullet.resetJointStatesMultiDof(body, self._joints, [[float(a)] for a in arm_rad],
                                          physicsClientId=client)
        states = pybullet.getLinkStates(body, self._links, physicsClientId=client)
        return np.array([s[4] for s in states]).mean(axis=0)

    def solve(self, target_m: np.ndarray, start_rad: np.ndarray, joints: tuple[int, ...],
              couple_wrist: bool = True, iters: int = 30, tol_m: float = 1e-4) -> np.ndarray:
        """Angles (shape (7,)) that put the grasp point at `target_m`, moving only `joints`.

        Starts from `start_rad`; when `couple_wrist`, the wrist pitch follows `wrist_down` at
        every iterate. The result is clipped to the joint limits; check the residual with
        `grasp_point`.
        """
        wrist = self._robot.wrist_down if couple_wrist else np.asarray
        q = np.array(start_rad, dtype=np.float64)
        lower, upper = self._arm.limits.lower_rad, self._arm.limits.upper_rad
        joints = list(joints)
        eps = 1e-4
        for _ in range(iters):
            q = wrist(q)
            here = self.grasp_point(q)
            error = np.asarray(target_m) - here
            if np.linalg.norm(error) < tol_m:
                break
            jac = np.empty((3, len(joints)))
            for col, j in enumerate(joints):
                dq = q.copy()
                dq[j] += eps
                jac[:, col] = (self.grasp_point(wrist(dq)) - here) / eps
            step = np.linalg.lstsq(jac, error, rcond=None)[0]
            q[joints] = np.clip(q[joints] + np.clip(step, -0.3, 0.3), lower[joints], upper[joints])
        return wrist(q)

    def close(self) -> None:
        """Disconnect the private client."""
        self._p.disconnect()
