"""The fixed camera above the tray.

It looks down at the tray from the side opposite the arm, tilted so that the gripper's height shows
in the image and the object stays visible under the gripper. Rendering uses pybullet's
TinyRenderer without the segmentation mask (the mask costs time and nobody reads it).
"""
from __future__ import annotations

import numpy as np

EYE_M = (1.05, 0.075, 0.45)
TARGET_M = (0.60, 0.075, -0.17)
UP = (-1.0, 0.0, 0.0)
FOV_DEG = 58.0
NEAR_M, FAR_M = 0.05, 3.0


class Camera:
    """A fixed pinhole camera rendering square RGB images.

    Args:
        client: the scene's `BulletClient`.
        image_size: width and height of the image, pixels.
    """

    def __init__(self, client, image_size: int):
        self._p = client
        self.image_size = int(image_size)
        self._view = client.computeViewMatrix(EYE_M, TARGET_M, UP)
        self._projection = client.computeProjectionMatrixFOV(FOV_DEG, 1.0, NEAR_M, FAR_M)

    def render(self, size: int | None = None) -> np.ndarray:
        """One image, shape (size, size, 3), dtype uint8, RGB; `size` defaults to `image_size`."""
        size = self.image_size if size is None else int(size)
        _, _, rgba, _, _ = self._p.getCameraImage(
            size, size, self._view, self._projection,
            renderer=self._p.ER_TINY_RENDERER, flags=self._p.ER_NO_SEGMENTATION_MASK)
        return np.asarray(rgba, dtype=np.uint8).reshape(size, size, 4)[:, :, :3].copy()
