"""An auxiliary training signal for image learners: predict the object's offset from the
gripper out of the image features.

Simulation knows where the object is; a policy that sees the camera image must find it itself,
and a Q-learner's only teacher is the TD error. `ObjectProbe` is a linear read-out of the image
encoder's features that predicts `state()`'s `object_offsets` (object minus grasp point, in
units of `OFFSET_SCALE_M`), trained beside the TD loss, so the encoder must make where the
object lies relative to the fingertips linearly readable. The offset, not the object's place
in the tray, is the target because both ends of it are in the image: it survives DrQ's random
shift of the whole image. The probe reads the features the online network computed for the
loss (`FeatureTap`), so it costs one linear layer, not another pass of the encoder; it is used
in training only: the evaluated policy never reads `state()`.
"""
from __future__ import annotations

import torch
from torch import nn

from marl_arm.envs.observations import object_offset_indices

OFFSET_SCALE_M = 0.1  # offsets span about +-0.3 m; in decimetres the probe's targets are O(1)


class FeatureTap:
    """Keeps the last output of `module` that takes part in a gradient (the online network's
    pass inside a loss), ignoring no-grad passes (collection, targets, evaluation)."""

    def __init__(self, module: nn.Module):
        self.features: torch.Tensor | None = None
        module.register_forward_hook(self._keep)

    def _keep(self, module, inputs, output) -> None:
        if output.requires_grad:
            self.features = output

    def take(self) -> torch.Tensor:
        """The kept features, (..., F), forgotten once taken; raises if none were kept."""
        features, self.features = self.features, None
        if features is None:
            raise RuntimeError("no image features were computed with gradients since the "
                               "last take(): call the loss on a minibatch first")
        return features


class ObjectProbe(nn.Module):
    """(features (B, F), state (B, S)) -> the mean squared error of the predicted offsets,
    in `OFFSET_SCALE_M` units, and their root-mean-square error in cm.

    Args:
        features: the image encoder's feature size F.
        num_objects: objects in the scene (3 offsets each).
    """

    def __init__(self, features: int, num_objects: int):
        super().__init__()
        self.head = nn.Linear(features, 3 * num_objects)
        self.register_buffer("indices", torch.tensor(object_offset_indices(num_objects)),
                             persistent=False)

    def forward(self, features: torch.Tensor, state: torch.Tensor):
        target = state.index_select(-1, self.indices) / OFFSET_SCALE_M
        squared = (self.head(features) - target).square().mean()
        rms_cm = squared.detach().sqrt() * OFFSET_SCALE_M * 100
        return squared, rms_cm
