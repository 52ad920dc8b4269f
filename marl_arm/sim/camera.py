"""The fixed camera above the tray.

It looks down at the tray from the side opposite the arm, tilted so that the gripper's height shows
in the image and the object stays visible under the gripper. Two views (`CAMERA_VIEWS`):
`"wide"` shows the whole tray with its walls, the object about 3 pixels across in a 64x64 image;
`"tray"` narrows the field of view onto the area where objects are placed and the gripper's
approach, the object about 5 pixels across. Rendering uses pybullet's TinyRenderer without the
segmentation mask (the mask costs time and nobody reads it).

With `depth=True` the image gets a fourth channel, as an RGB-D camera on a real arm gives it: each
pixel's distance from the camera along its axis, `DEPTH_RANGE_M` mapped linearly onto 0..255
(3.9 mm a level; nearer clips to 0, further, the sky beyond the tray, to 255). pybullet renders
the depth buffer with every image, so the channel costs only its conversion.

`WristCamera` is a second camera, on the gripper: it looks straight down from just above the
grasp point, so the object's offset from the fingertips is its offset from the image's centre,
whatever the object's height (the fixed camera shows a tall object's top displaced toward the
arm). Its image's top points at the arm, as the fixed camera's does; it does not turn with the
gripper's yaw, a simplification of a camera bolted to a wrist.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CameraView:
    """Where the camera stands and what it sees: points in metres, field of view in degrees."""

    eye_m: tuple[float, float, float]
    target_m: tuple[float, float, float]
    fov_deg: float
    up: tuple[float, float, float] = (-1.0, 0.0, 0.0)  # the image's top points at the arm


CAMERA_VIEWS = {
    "wide": CameraView(eye_m=(1.05, 0.075, 0.45), target_m=(0.60, 0.075, -0.17), fov_deg=58.0),
    "tray": CameraView(eye_m=(1.00, 0.075, 0.50), target_m=(0.60, 0.075, -0.12), fov_deg=40.0),
}
NEAR_M, FAR_M = 0.05, 3.0
# The depth channel's span: in both views the arm's upper links at the home pose are 0.37-0.39 m
# from the camera and the tray's floor and walls at most 0.88 m; beyond lies the sky.
DEPTH_RANGE_M = (0.3, 1.3)


# The wrist camera: this far above the grasp point the fingertips just show at the image's
# edges; 70 degrees sees about 14 cm of floor when the gripper is at the grasp height.
WRIST_HEIGHT_M = 0.05
WRIST_FOV_DEG = 70.0
WRIST_NEAR_M = 0.01
WRIST_UP = (-1.0, 0.0, 0.0)  # the image's top points at the arm, as the fixed camera's


class Camera:
    """A fixed pinhole camera rendering square RGB (or RGB-D) images.

    Args:
        client: the scene's `marl_arm.sim.client.Client`.
        image_size: width and height of the image, pixels.
        view: a key of `CAMERA_VIEWS`.
    """

    def __init__(self, client, image_size: int, view: str = "wide"):
        self._p = client
        self.image_size = int(image_size)
        pose = CAMERA_VIEWS[view]
        self._view = client.computeViewMatrix(pose.eye_m, pose.target_m, pose.up)
        self._projection = client.computeProjectionMatrixFOV(pose.fov_deg, 1.0, NEAR_M, FAR_M)

    def render(self, size: int | None = None, depth: bool = False) -> np.ndarray:
        """One image, shape (size, size, 3), dtype uint8, RGB, or with `depth` (size, size, 4),
        the depth channel last (the module's docstring); `size` defaults to `image_size`."""
        size = self.image_size if size is None else int(size)
        _, _, rgba, z_buffer, _ = self._p.getCameraImage(
            size, size, self._view, self._projection,
            renderer=self._p.ER_TINY_RENDERER, flags=self._p.ER_NO_SEGMENTATION_MASK)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(size, size, 4)[:, :, :3]
        if not depth:
            return rgb.copy()
        levels = depth_levels(np.asarray(z_buffer, dtype=np.float64).reshape(size, size))
        return np.concatenate([rgb, levels[:, :, None]], axis=2)


def depth_levels(z_buffer: np.ndarray) -> np.ndarray:
    """The depth channel (uint8, `DEPTH_RANGE_M` onto 0..255) of OpenGL depth-buffer values in
    [0, 1], which are not linear in distance: distance = far * near / (far - (far - near) * z)."""
    distance_m = FAR_M * NEAR_M / (FAR_M - (FAR_M - NEAR_M) * z_buffer)
    low, high = DEPTH_RANGE_M
    return np.clip((distance_m - low) / (high - low) * 255.0, 0.0, 255.0).round().astype(np.uint8)


class WristCamera:
    """The camera on the gripper (the module's docstring), rendering square RGB images.

    Args:
        client: the scene's `marl_arm.sim.client.Client`.
        image_size: width and height of the image, pixels.
    """

    def __init__(self, client, image_size: int):
        self._p = client
        self.image_size = int(image_size)
        self._projection = client.computeProjectionMatrixFOV(WRIST_FOV_DEG, 1.0, WRIST_NEAR_M,
                                                             FAR_M)

    def view_matrix(self, grasp_point_m: np.ndarray) -> tuple:
        """pybullet's view matrix from `WRIST_HEIGHT_M` above `grasp_point_m`, looking down."""
        eye = np.asarray(grasp_point_m, dtype=np.float64) + (0.0, 0.0, WRIST_HEIGHT_M)
        return self._p.computeViewMatrix(eye.tolist(), (eye - (0.0, 0.0, 1.0)).tolist(),
                                         WRIST_UP)

    def render(self, grasp_point_m: np.ndarray) -> np.ndarray:
        """The view above `grasp_point_m` (m, world), shape (image_size, image_size, 3), uint8."""
        size = self.image_size
        _, _, rgba, _, _ = self._p.getCameraImage(
            size, size, self.view_matrix(grasp_point_m), self._projection,
            renderer=self._p.ER_TINY_RENDERER, flags=self._p.ER_NO_SEGMENTATION_MASK)
        return np.asarray(rgba, dtype=np.uint8).reshape(size, size, 4)[:, :, :3].copy()
