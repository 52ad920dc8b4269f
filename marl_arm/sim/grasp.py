"""The automatic grasp: straight down to the floor, close the fingers gently, lift straight up.

Like KukaDiverseObjectEnv's height hack, the grasp is started by the task (`marl_arm.tasks`) when
the fingertips come near the tray floor. The arm's own values (its position joints, finger force
and grasp height, `marl_arm.robots`) came from an exploratory sweep (see `docs/decisions.md`; the
resulting reliability is measured by `benchmarks/grasp_reliability.py`); the timing here is the
same for every arm: descend, close softly, hold, then lift along a vertical line.

The grasp ends as soon as its outcome is known: after the hold when every object is at rest and
out of the fingers' reach (they closed on nothing), and during the lift once an object the arm
touches is `lift_goal_m` up, or once every object is at rest out of reach again (the gripper
rose past it or dropped it). The fingers do not close while their pads rest on the floor: they
close on the object as the lift frees them, so "touching" is no test before the lift.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Each phase as short as the grasp's reliability and its tolerance of an off-centre gripper
# allow (`benchmarks/grasp_reliability.py`): from 24, 48, 12 and 120 substeps for the descent,
# the close, the hold and the lift to 16, 32, 8 and 80, a grasp takes 100 substeps instead of
# 148 at the same rates (Kuka: a cube within 2 cm 99 of 100, a centred training object 99; a
# cube 3 and 4 cm off 90 and 69, against 90 and 72). Shorter still (68 substeps) kept the 2 cm
# rate but lifted a cube 3 cm off in 80 of 100: see docs/decisions.md.
DESCEND_SUBSTEPS = 16
CLOSE_SUBSTEPS = 32
HOLD_SUBSTEPS = 8
LIFT_M = 0.25
LIFT_SUBSTEPS = 80  # about 3 mm a substep
LIFT_WAYPOINTS = 5
# How often the lift looks at the objects: a contact query per object costs about a substep's
# tenth; at the lift's speed 4 substeps overshoot the goal by less than 2 cm.
CHECK_EVERY_SUBSTEPS = 4
# Below this speed, and this far from every part of the arm, an object lies where it will stay:
# the open fingers' pads sweep about 3 cm closing, but they close before rising that far.
AT_REST_SPEED_M_S = 0.02
OUT_OF_REACH_M = 0.02


@dataclass(frozen=True)
class GraspOutcome:
    """What a grasp attempt achieved.

    Attributes:
        lift_heights_m: height of each object above its rest height when the grasp ended, metres.
        substeps: physics substeps the attempt took.
    """

    lift_heights_m: np.ndarray
    substeps: int


def attempt_grasp(scene, couple_wrist: bool, lift_goal_m: float = np.inf) -> GraspOutcome:
    """Run the grasp on `scene` (an `ArmScene`) and report how high the objects rose.

    `couple_wrist` keeps the wrist pitch pointing the gripper down during the vertical moves (true
    whenever it is not an agent's joint). The lift stops once an object the arm touches is
    `lift_goal_m` above its rest height (metres; a task passes the height past which its reward
    no longer grows). Contacts are solved with the scene's precise setting.
    """
    with scene.precise_contacts():
        floor_target, down = _descend(scene, couple_wrist)
        _close(scene)
        substeps = DESCEND_SUBSTEPS + CLOSE_SUBSTEPS + HOLD_SUBSTEPS
        if not _settled_out_of_reach(scene):
            substeps += _lift(scene, floor_target, down, couple_wrist, lift_goal_m)
    return GraspOutcome(scene.lift_heights_m(), substeps)


def _descend(scene, couple_wrist: bool) -> tuple[np.ndarray, np.ndarray]:
    """Move the grasp point straight down to the robot's grasp height; returns that point
    (shape (3,), metres) and the arm's angles there (shape (7,), radians)."""
    arm, robot = scene.arm, scene.robot
    start = arm.joint_angles()
    above = arm.grasp_point()
    floor_target = np.array([above[0], above[1],
                             scene.floor_z_m + robot.grasp_point_above_floor_m])
    down = scene.kinematics.solve(floor_target, start, robot.position_joints, couple_wrist)
    _move(scene, start, down, DESCEND_SUBSTEPS)
    return floor_target, down


def _close(scene) -> None:
    """Close the fingers linearly over `CLOSE_SUBSTEPS` at the grasp force, then hold."""
    arm, robot = scene.arm, scene.robot
    for k in range(CLOSE_SUBSTEPS + HOLD_SUBSTEPS):
        arm.command_fingers(max(0.0, 1.0 - k / CLOSE_SUBSTEPS), robot.finger_grasp_force_n)
        scene.step(1)


def _lift(scene, floor_target: np.ndarray, down: np.ndarray, couple_wrist: bool,
          lift_goal_m: float) -> int:
    """Lift along the vertical line above `floor_target` until the outcome is known; returns the
    substeps taken. Each waypoint's IK is solved only when the lift gets there."""
    robot = scene.robot
    per_segment = LIFT_SUBSTEPS // LIFT_WAYPOINTS
    previous, substeps = down, 0
    for k in range(1, LIFT_WAYPOINTS + 1):
        target = floor_target + np.array([0.0, 0.0, LIFT_M * k / LIFT_WAYPOINTS])
        waypoint = scene.kinematics.solve(target, previous, robot.position_joints, couple_wrist)
        for done in range(0, per_segment, CHECK_EVERY_SUBSTEPS):
            chunk = min(CHECK_EVERY_SUBSTEPS, per_segment - done)
            _move(scene, previous, waypoint, chunk, done, per_segment)
            substeps += chunk
            if _held_at_goal(scene, lift_goal_m) or _settled_out_of_reach(scene):
                return substeps
        previous = waypoint
    return substeps


def _held_at_goal(scene, lift_goal_m: float) -> bool:
    touching = scene.arm_contacts()
    return bool(np.any(touching & (scene.lift_heights_m() >= lift_goal_m)))


def _settled_out_of_reach(scene) -> bool:
    """True when every object is at rest and out of the arm's reach: nothing more will move."""
    return not scene.near_arm(OUT_OF_REACH_M).any() and bool(
        np.all(scene.object_speeds_m_s() < AT_REST_SPEED_M_S))


def _move(scene, start: np.ndarray, end: np.ndarray, substeps: int, done: int = 0,
          total: int | None = None) -> None:
    """Drive the arm's targets along the straight joint-space line from `start` to `end`,
    `total` substeps in all (default `substeps`), for the `substeps` after the first `done`."""
    total = substeps if total is None else total
    for k in range(done + 1, done + substeps + 1):
        frac = k / total
        scene.arm.command_arm(start * (1.0 - frac) + end * frac)
        scene.step(1)
