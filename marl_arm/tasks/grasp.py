"""The grasp task: fetch any one of the objects placed at random in the tray.

Placement: `num_objects` URDFs of the scene's object set, chosen uniformly with replacement, at
uniform positions in a 24 x 28 cm rectangle around the tray centre (8 cm apart) and uniform yaw.
Trigger: the fingertips within `TRIGGER_HEIGHT_M` of the tray floor start the automatic grasp,
like KukaDiverseObjectEnv's height hack. Reward: `-time_penalty` every step, plus, when
`reward_mode="shaped"`, `shaping_gamma * phi(s') - phi(s)` with the potential of `potential`,
plus `min(lift / success_height_m, 1)` on the grasp. Success: a lift of `success_height_m`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marl_arm.sim.scene import TRAY_CENTRE_XY_M
from marl_arm.tasks.base import Task

TRIGGER_HEIGHT_M = 0.05
PLACEMENT_HALF_EXTENT_M = np.array([0.12, 0.14])
OBJECT_GAP_M = 0.08
VERTICAL_WEIGHT = 0.25


@dataclass(frozen=True)
class GraspTask(Task):
    """The grasp task's parameters (their meaning and ranges: `marl_arm.envs.ArmGraspConfig`).

    Attributes:
        num_objects: objects placed per episode.
        reward_mode: `"sparse"` or `"shaped"`.
        success_height_m: lift that counts as a success, metres.
        time_penalty: reward subtracted every step.
        shaping_scale: reward per metre of approach in `"shaped"` mode.
        shaping_gamma: discount of the shaping term.
    """

    num_objects: int = 1
    reward_mode: str = "sparse"
    success_height_m: float = 0.1
    time_penalty: float = 0.01
    shaping_scale: float = 1.0
    shaping_gamma: float = 1.0

    def reset(self, scene, rng: np.random.Generator) -> None:
        scene.reset(rng.choice(scene.num_object_urdfs, size=self.num_objects))
        xy = sample_tray_positions(rng, self.num_objects, PLACEMENT_HALF_EXTENT_M,
                                   TRAY_CENTRE_XY_M, OBJECT_GAP_M)
        scene.place_objects(xy, rng.uniform(0.0, 2.0 * np.pi, size=self.num_objects))

    def potential(self, scene) -> float:
        """-scale * (horizontal distance + VERTICAL_WEIGHT * vertical distance) to the nearest
        object, metres times reward per metre.

        Horizontal alignment is weighted four times vertical approach: with plain 3D distance,
        diving is the quickest way to raise the potential, and a learner dives onto the floor
        (ending the episode) before it has aligned over the object.
        """
        if self.reward_mode != "shaped":
            return 0.0
        offsets = scene.object_positions() - scene.arm.grasp_point()
        distance = np.linalg.norm(offsets[:, :2], axis=1) + VERTICAL_WEIGHT * np.abs(offsets[:, 2])
        return -self.shaping_scale * float(distance.min())

    def step_reward(self, previous_potential: float, potential: float) -> float:
        return -self.time_penalty + (self.shaping_gamma * potential - previous_potential)

    def should_trigger(self, scene) -> bool:
        return scene.arm.fingertip_bottom_z() - scene.floor_z_m <= TRIGGER_HEIGHT_M

    @property
    def lift_goal_m(self) -> float:
        """`success_height_m`: the lift reward is capped there and success reached."""
        return self.success_height_m

    def lift_reward(self, lift_m: float) -> float:
        return min(max(lift_m, 0.0) / self.success_height_m, 1.0)

    def is_success(self, lift_m: float) -> bool:
        return lift_m >= self.success_height_m


def sample_tray_positions(rng: np.random.Generator, count: int, half_extent_m: np.ndarray,
                          centre_m: np.ndarray, min_gap_m: float) -> np.ndarray:
    """`count` xy positions (shape (count, 2), metres) uniform in a rectangle, `min_gap_m` apart.

    Rejection sampling; falls back to accepting overlap after 100 tries per object.
    """
    positions: list[np.ndarray] = []
    for _ in range(count):
        for _ in range(100):
            xy = centre_m + rng.uniform(-half_extent_m, half_extent_m)
            if all(np.linalg.norm(xy - other) >= min_gap_m for other in positions):
                break
        positions.append(xy)
    return np.array(positions).reshape(count, 2)
