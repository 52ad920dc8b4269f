"""The three reference policies over an `ArmGraspEnv` (discrete or continuous actions)."""
from __future__ import annotations

import numpy as np

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.tasks.grasp import TRIGGER_HEIGHT_M

HOVER_ABOVE_TRIGGER_M = 0.06
DESCEND_BELOW_TRIGGER_M = 0.03
ALIGN_TOLERANCE_M = 0.016
STALL_TOLERANCE_M = 0.025
STALL_STEPS = 2


def _actions_toward(env: ArmGraspEnv, desired_rad: np.ndarray) -> dict:
    """Per-agent actions that move each joint's target closest to `desired_rad` (shape (7,))."""
    config = env.config
    error = desired_rad[env.controlled_joints] - env.joint_targets_rad[env.controlled_joints]
    if config.continuous:
        values = np.clip(error / config.delta, -1.0, 1.0).astype(np.float32)
        return {a: values[k:k + 1] for k, a in enumerate(env.agents)}
    increments = np.linspace(-config.delta, config.delta, config.actions_per_joint)
    choices = np.abs(error[:, None] - increments[None, :]).argmin(axis=1)
    return {a: int(choices[k]) for k, a in enumerate(env.agents)}


def _solve_gripper_over(env: ArmGraspEnv, target_xy_m, above_trigger_m: float,
                        start_rad: np.ndarray, iters: int = 30) -> np.ndarray:
    """Joint angles (shape (7,)) with the grasp point over `target_xy_m`, `above_trigger_m` above
    the trigger height, gripper down; solved with the controlled joints (the wrist pitch follows
    the robot's wrist rule).
    """
    scene, robot = env.scene, env.robot
    height = TRIGGER_HEIGHT_M + robot.grasp_point_above_tips_m + above_trigger_m
    goal = np.array([target_xy_m[0], target_xy_m[1], scene.floor_z_m + height])
    ik_joints = tuple(j for j in env.controlled_joints if j != robot.wrist_pitch_joint)
    return robot.wrist_down(scene.kinematics.solve(goal, start_rad, ik_joints, True, iters=iters))


class RandomPolicy:
    """Uniformly random actions from each agent's action space (seeded)."""

    def __init__(self, seed: int = 0):
        self.seed = seed
        self._seeded: set[int] = set()

    def act(self, env: ArmGraspEnv, observations: dict | None = None) -> dict:
        if id(env) not in self._seeded:
            for k, agent in enumerate(env.possible_agents):
                env.action_space(agent).seed(self.seed + k)
            self._seeded.add(id(env))
        return {a: env.action_space(a).sample() for a in env.agents}


class ScriptedIKPolicy:
    """Closed-loop controller with privileged state: hover over the object, then descend.

    Each step it solves the reduced-chain IK for a grasp-point goal above the nearest object
    (hovering until the grasp point is within `ALIGN_TOLERANCE_M` of it in x-y, or no choice
    has for `STALL_STEPS` steps near it, then going down through the trigger height) and picks,
    per joint, the choice whose increment brings the joint's target closest to the IK solution.
    """

    def __init__(self):
        self._near_steps = 0

    def act(self, env: ArmGraspEnv, observations: dict | None = None) -> dict:
        scene = env.scene
        grasp_point = scene.arm.grasp_point()
        objects = scene.object_positions()
        target = objects[np.linalg.norm(objects[:, :2] - grasp_point[:2], axis=1).argmin()]
        xy_error = np.linalg.norm(target[:2] - grasp_point[:2])
        self._near_steps = 0 if env.cycle == 0 else self._near_steps
        self._near_steps += int(xy_error < STALL_TOLERANCE_M)
        # Descend once aligned, or once hovering near the object has stopped paying (the
        # action lattice has no nearer point there).
        if xy_error < ALIGN_TOLERANCE_M or self._near_steps > STALL_STEPS:
            return self._actions_to(env, target, -DESCEND_BELOW_TRIGGER_M)
        return self._actions_to(env, target, HOVER_ABOVE_TRIGGER_M)

    @staticmethod
    def _actions_to(env: ArmGraspEnv, target_m: np.ndarray, above_trigger_m: float) -> dict:
        desired = _solve_gripper_over(env, target_m, above_trigger_m, env.joint_targets_rad, 8)
        return _actions_toward(env, desired)


class PresetProgramPolicy:
    """The pre-programmed factory arm: one fixed joint trajectory down to the tray centre.

    The program is the IK solution for a grasp at the tray centre, replayed open-loop whatever
    the object's position; it succeeds only when the object happens to lie under the centre.
    """

    def __init__(self):
        self._program_rad: np.ndarray | None = None

    def act(self, env: ArmGraspEnv, observations: dict | None = None) -> dict:
        if self._program_rad is None:
            self._program_rad = _solve_gripper_over(env, env.tray_centre_xy_m,
                                                    -DESCEND_BELOW_TRIGGER_M, env.scene.home_rad)
        return _actions_toward(env, self._program_rad)


POLICIES = {"random": RandomPolicy, "preset": PresetProgramPolicy, "scripted": ScriptedIKPolicy}
