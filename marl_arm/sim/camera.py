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


class Camera:
    """A fixed pinhole camera rendering square RGB (or RGB-D) images.

    Args:
        client: the scene's `BulletClient`.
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
