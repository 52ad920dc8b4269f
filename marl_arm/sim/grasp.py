"""The automatic grasp: straight down to the floor, close the fingers gently, lift straight up.

Like KukaDiverseObjectEnv's height hack, the grasp starts by itself when the fingertips come within
`TRIGGER_HEIGHT_M` of the tray floor. Its parameters came from an exploratory sweep over finger
force, fingertip friction and grasp height (see `docs/decisions.md`; the resulting reliability is
measured by `benchmarks/grasp_reliability.py`): squeezing hard makes the angled fingertips pop the
object upwards, so the fingers close softly with high fingertip friction, pads resting on the
floor, and the arm then lifts along a vertical line.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TRIGGER_HEIGHT_M = 0.05
GRASP_POINT_ABOVE_FLOOR_M = 0.024
DESCEND_SUBSTEPS = 36
CLOSE_SUBSTEPS = 144
HOLD_SUBSTEPS = 72
LIFT_M = 0.25
LIFT_SUBSTEPS = 200
LIFT_WAYPOINTS = 5
FINGER_GRASP_FORCE_N = 5.0
LIFT_JOINTS = (0, 1, 3)


@dataclass(frozen=True)
class GraspOutcome:
    """What a grasp attempt achieved.

    Attributes:
        lift_heights_m: height of each object above its rest height after the lift, metres.
        substeps: physics substeps the attempt took.
    """

    lift_heights_m: np.ndarray
    substeps: int


def should_trigger(scene) -> bool:
    """True when the fingertips are within `TRIGGER_HEIGHT_M` of the tray floor."""
    return scene.arm.fingertip_bottom_z() - scene.floor_z_m <= TRIGGER_HEIGHT_M


def attempt_grasp(scene, couple_wrist: bool) -> GraspOutcome:
    """Run the whole grasp on `scene` (an `ArmScene`) and report how high the objects rose.

    `couple_wrist` keeps J5 pointing the gripper down during the vertical moves (true whenever
    J5 is not an agent's joint). Contacts are solved with the scene's precise setting.
    """
    with scene.precise_contacts():
        return _grasp(scene, couple_wrist)


def _grasp(scene, couple_wrist: bool) -> GraspOutcome:
    arm, kin = scene.arm, scene.kinematics
    start = arm.joint_angles()
    above = arm.grasp_point()
    floor_target = np.array([above[0], above[1], scene.floor_z_m + GRASP_POINT_ABOVE_FLOOR_M])
    down = kin.solve(floor_target, start, LIFT_JOINTS, couple_wrist)
    _move(scene, [start, down], DESCEND_SUBSTEPS)
    for k in range(CLOSE_SUBSTEPS + HOLD_SUBSTEPS):
        arm.command_fingers(max(0.0, 1.0 - k / CLOSE_SUBSTEPS), FINGER_GRASP_FORCE_N)
        scene.step(1)
    path = [down]
    for k in range(1, LIFT_WAYPOINTS + 1):
        target = floor_target + np.array([0.0, 0.0, LIFT_M * k / LIFT_WAYPOINTS])
        path.append(kin.solve(target, path[-1], LIFT_JOINTS, couple_wrist))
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
