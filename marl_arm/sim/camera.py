"""The fixed camera above the tray.

It looks down at the tray from the side opposite the arm, tilted so that the gripper's height shows
in the image and the object stays visible under the gripper. Two views (`CAMERA_VIEWS`):
`"wide"` shows the whole tray with its walls, the object about 3 pixels across in a 64x64 image;
`"tray"` narrows the field of view onto the area where objects are placed and the gripper's
approach, the object about 5 pixels across. Rendering uses pybullet's TinyRenderer without the
segmentation mask (the mask costs time and nobody reads it).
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


class Camera:
    """A fixed pinhole camera rendering square RGB images.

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

    def render(self, size: int | None = None) -> np.ndarray:
        """One image, shape (size, size, 3), dtype uint8, RGB; `size` defaults to `image_size`."""
        size = self.image_size if size is None else int(size)
        _, _, rgba, _, _ = self._p.getCameraImage(
            size, size, self._view, self._projection,
            renderer=self._p.ER_TINY_RENDERER, flags=self._p.ER_NO_SEGMENTATION_MASK)
        return np.asarray(rgba, dtype=np.uint8).reshape(size, size, 4)[:, :, :3].copy()
