"""The automatic grasp: straight down to the floor, close the fingers gently, lift straight up.

Like KukaDiverseObjectEnv's height hack, the grasp is started by the task (`marl_arm.tasks`) when
the fingertips come near the tray floor. The arm's own values (its position joints, finger force
and grasp height, `marl_arm.robots`) came from an exploratory sweep (see `docs/decisions.md`; the
resulting reliability is measured by `benchmarks/grasp_reliability.py`); the timing here is the
same for every arm: descend, close softly, hold, then lift along a vertical line.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DESCEND_SUBSTEPS = 36
CLOSE_SUBSTEPS = 144
HOLD_SUBSTEPS = 72
LIFT_M = 0.25
LIFT_SUBSTEPS = 200
LIFT_WAYPOINTS = 5


@dataclass(frozen=True)
class GraspOutcome:
    """What a grasp attempt achieved.

    Attributes:
        lift_heights_m: height of each object above its rest height after the lift, metres.
        substeps: physics substeps the attempt took.
    """

    lift_heights_m: np.ndarray
    substeps: int


def attempt_grasp(scene, couple_wrist: bool) -> GraspOutcome:
    """Run the whole grasp on `scene` (an `ArmScene`) and report how high the objects rose.

    `couple_wrist` keeps the wrist pitch pointing the gripper down during the vertical moves (true
    whenever it is not an agent's joint). Contacts are solved with the scene's precise setting.
    """
    with scene.precise_contacts():
        return _grasp(scene, couple_wrist)


def _grasp(scene, couple_wrist: bool) -> GraspOutcome:
    arm, kin, robot = scene.arm, scene.kinematics, scene.robot
    start = arm.joint_angles()
    above = arm.grasp_point()
    floor_target = np.array([above[0], above[1],
                             scene.floor_z_m + robot.grasp_point_above_floor_m])
    down = kin.solve(floor_target, start, robot.position_joints, couple_wrist)
    _move(scene, [start, down], DESCEND_SUBSTEPS)
    for k in range(CLOSE_SUBSTEPS + HOLD_SUBSTEPS):
        arm.command_fingers(max(0.0, 1.0 - k / CLOSE_SUBSTEPS), robot.finger_grasp_force_n)
        scene.step(1)
    path = [down]
    for k in range(1, LIFT_WAYPOINTS + 1):
        target = floor_target + np.array([0.0, 0.0, LIFT_M * k / LIFT_WAYPOINTS])
        path.append(kin.solve(target, path[-1], robot.position_joints, couple_wrist))
    _move(scene, path, LIFT_SUBSTEPS)
    substeps = DESCEND_SUBSTEPS + CLOSE_SUBSTEPS + HOLD_SUBSTEPS + LIFT_SUBSTEPS
    return GraspOutcome(scene.lift_heights_m(), substeps)


def _move(scene, path: list[np.ndarray], substeps: int) -> None:
    """Drive the arm's targets along the joint-space polyline `path` in `substeps` substeps."""
    segments = len(path) - 1
    for k in range(1, substeps + 1):
        s = k / substeps * segments
        i = min(int(s), segments - 1)
        frac = s - i
        scene.arm.command_arm(path[i] * (1.0 - frac) + path[i + 1] * frac)
        scene.step(1)
