"""The one configuration of the arm-grasp task, shared by every face of the environment.

Defaults and validation live here and only here; a bad value raises `ValueError` (or `TypeError`
for a wrong type) naming the argument and what was expected.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from marl_arm.robots import ROBOTS
from marl_arm.sim.assets import OBJECT_SETS
from marl_arm.sim.camera import CAMERA_VIEWS

OBS_TYPES = ("pixels", "state", "pixels_proprio")
REWARD_MODES = ("sparse", "shaped")
RENDER_MODES = (None, "rgb_array", "human")
MAX_JOINTS = 7


@dataclass(frozen=True)
class ArmGraspConfig:
    """Every constructor keyword of the arm-grasp environments.

    Attributes:
        robot: the arm, a key of `marl_arm.robots.ROBOTS`: `"kuka"` (Kuka iiwa with gripper) or
            `"panda"` (Franka Panda).
        num_joints: agents, one per controlled joint (2..7), taken in the robot's agent order
            (both arms: J0, J1, J3, J6, J2, J4, J5).
        actions_per_joint: odd number of discrete joint-position increments per agent.
        delta: largest increment of a joint's position target per step, radians.
        continuous: give each agent `Box(-1, 1, (1,))` (scaled by `delta`) instead of discrete.
        obs_type: `"pixels"` (HxWx3 uint8 camera image), `"state"` (float32 vector) or
            `"pixels_proprio"` (a dict of the image and the arm's proprioception, see
            `marl_arm.envs.observations`).
        image_size: camera image width and height, pixels (16..512).
        rgbd: give the image a fourth channel, the camera's depth (an RGB-D camera's, see
            `marl_arm.sim.camera`); like `image_size` and `camera`, unused by `"state"`.
        wrist_camera: append the view of a camera on the gripper looking down
            (`marl_arm.sim.camera.WristCamera`) as three more channels, after the fixed
            camera's (and its depth); unused by `"state"`.
        camera: the camera's view: `"wide"` (the whole tray and its walls) or `"tray"` (narrowed
            onto where objects lie, an object about twice as many pixels across).
        object_set: `"train"`, `"test"` (held-out random objects) or `"cube"`.
        num_objects: objects in the tray per episode (1..5); lifting any one succeeds.
        max_cycles: steps before the episode is truncated.
        reward_mode: `"sparse"` (lift reward and time cost) or `"shaped"` (plus potential-based
            shaping toward the nearest object).
        render_mode: `None`, `"rgb_array"` or `"human"` (a pybullet GUI window; needs a display).
        substeps_per_action: physics substeps of 1/240 s per step.
        success_height_m: lift above the rest height that counts as a success, metres.
        time_penalty: reward subtracted every step.
        shaping_scale: reward per metre of approach to the object in `"shaped"` mode.
        shaping_gamma: discount of the shaping term `shaping_gamma * phi(s') - phi(s)` (the
            learner's own discount is the training config's `gamma`). The default 1.0 makes it
            a pure progress reward; below 1, `phi < 0` adds `(1 - gamma) * |phi|` every step, a
            bonus for staying far from the object that bootstrapping at truncation turns into a
            reason never to grasp (measured: DQN learned to hover away).
    """

    robot: str = "kuka"
    num_joints: int = 3
    actions_per_joint: int = 3
    delta: float = 0.03
    continuous: bool = False
    obs_type: str = "pixels"
    image_size: int = 64
    rgbd: bool = False
    wrist_camera: bool = False
    camera: str = "wide"
    object_set: str = "train"
    num_objects: int = 1
    max_cycles: int = 100
    reward_mode: str = "sparse"
    render_mode: str | None = None
    substeps_per_action: int = 12
    success_height_m: float = 0.1
    time_penalty: float = 0.01
    shaping_scale: float = 1.0
    shaping_gamma: float = 1.0

    def __post_init__(self):
        _check_choice("robot", self.robot, tuple(ROBOTS))
        _check_int("num_joints", self.num_joints, 2, MAX_JOINTS)
        _check_int("actions_per_joint", self.actions_per_joint, 3, 21)
        if self.actions_per_joint % 2 == 0:
            raise ValueError(f"actions_per_joint must be odd (so that 0 is a choice), "
                             f"got {self.actions_per_joint}")
        _check_float("delta", self.delta, 1e-4, 0.5)
        if not isinstance(self.continuous, bool):
            raise TypeError(f"continuous must be a bool, got {self.continuous!r}")
        _check_choice("obs_type", self.obs_type, OBS_TYPES)
        _check_int("image_size", self.image_size, 16, 512)
        for name in ("rgbd", "wrist_camera"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"{name} must be a bool, got {getattr(self, name)!r}")
        _check_choice("object_set", self.object_set, OBJECT_SETS)
        _check_choice("camera", self.camera, tuple(CAMERA_VIEWS))
        _check_int("num_objects", self.num_objects, 1, 5)
        _check_int("max_cycles", self.max_cycles, 1, 100_000)
        _check_choice("reward_mode", self.reward_mode, REWARD_MODES)
        _check_choice("render_mode", self.render_mode, RENDER_MODES)
        _check_int("substeps_per_action", self.substeps_per_action, 1, 240)
        _check_float("success_height_m", self.success_height_m, 0.01, 0.25)
        _check_float("time_penalty", self.time_penalty, 0.0, 1.0)
        _check_float("shaping_scale", self.shaping_scale, 0.0, 100.0)
        _check_float("shaping_gamma", self.shaping_gamma, 0.0, 1.0)

    @property
    def sees_image(self) -> bool:
        """Whether the observation holds the camera image (`"pixels"` or `"pixels_proprio"`)."""
        return self.obs_type != "state"

    @property
    def image_channels(self) -> int:
        """Channels of the observed image: 3 (RGB), one more with `rgbd`, three more with
        `wrist_camera`."""
        return 3 + int(self.rgbd) + 3 * int(self.wrist_camera)

    def replace(self, **changes) -> "ArmGraspConfig":
        """A copy with `changes` applied (validated again)."""
        return dataclasses.replace(self, **changes)


def _check_int(name: str, value, low: int, high: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"{name} must be an int in [{low}, {high}], got {value!r}")
    if not low <= value <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {value}")


def _check_float(name: str, value, low: float, high: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name} must be a number in [{low}, {high}], got {value!r}")
    if not low <= value <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {value}")


def _check_choice(name: str, value, choices: tuple) -> None:
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
