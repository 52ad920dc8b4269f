"""An auxiliary training signal for image learners: predict the object's offset from the
gripper out of the image features (`object_probe`, a weight; 0 turns it off).

Simulation knows where the object is; a policy that sees the camera image must find it itself,
and its only teacher is the TD error or the advantage. `ObjectProbe` is a linear read-out of the
image encoder's features that predicts `state()`'s `object_offsets` (object minus grasp point,
in units of `OFFSET_SCALE_M`), trained beside the learner's loss, so the encoder must make where
the object lies relative to the fingertips linearly readable. The offset, not the object's
place in the tray, is the target because both of its ends are in the image: it survives DrQ's
random shift of the whole image. The probe reads the features the online network computed for
the loss (`FeatureTap`), so it costs one linear layer, not another pass of the encoder. It is
used in training only: the collected batches carry `state()` for it
(`Algorithm.collects_state`), and the evaluated policy never reads it.
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDictBase
from torch import nn

from marl_arm.envs.observations import field_indices
from marl_arm.models.encoders import image_encoders

OFFSET_SCALE_M = 0.1  # offsets span about +-0.3 m; in decimetres the probe's targets are O(1)
OBJECT_PROBE_HELP = ("weight of an auxiliary loss on images: predict the object's offset from "
                     "the gripper from the image features (training only; the policy never "
                     "reads it)")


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
        offsets = field_indices(num_objects, ("object_offsets",))
        self.register_buffer("indices", torch.tensor(offsets), persistent=False)

    def forward(self, features: torch.Tensor, state: torch.Tensor):
        target = state.index_select(-1, self.indices) / OFFSET_SCALE_M
        squared = (self.head(features) - target).square().mean()
        rms_cm = squared.detach().sqrt() * OFFSET_SCALE_M * 100
        return squared, rms_cm


class ObjectProbeTerm:
    """The probe's term of a learner's loss: `weight` times its squared error on a minibatch.

    Args:
        loss: the learner's TorchRL loss module; the probe becomes its submodule
            `object_probe`, so it is optimised and checkpointed with it.
        network: the network whose image encoder the probe reads (exactly one).
        num_objects: objects in the scene.
        weight: the term's weight (> 0).
    """

    def __init__(self, loss: nn.Module, network: nn.Module, num_objects: int, weight: float):
        encoders = image_encoders(network)
        if len(encoders) != 1:
            raise ValueError(f"object_probe reads one image encoder, the network has "
                             f"{len(encoders)}: it needs share_params")
        self.probe = ObjectProbe(encoders[0].features, num_objects)
        loss.add_module("object_probe", self.probe)
        self.tap, self.weight = FeatureTap(encoders[0]), weight
        self._errors_cm: list[float] = []

    def __call__(self, minibatch: TensorDictBase) -> torch.Tensor:
        """The weighted term for the minibatch the loss has just been computed on (its
        `"state"`, (B, S)); its error joins the next `logged()`."""
        squared, rms_cm = self.probe(self.tap.take(), minibatch.get("state"))
        self._errors_cm.append(float(rms_cm))
        return self.weight * squared

    def logged(self) -> dict:
        """{"object_probe_cm": the mean RMS error since the last call} (empty if none)."""
        if not self._errors_cm:
            return {}
        values = {"object_probe_cm": float(np.mean(self._errors_cm))}
        self._errors_cm.clear()
        return values


def object_probe_term(loss: nn.Module, network: nn.Module, config) -> ObjectProbeTerm | None:
    """The probe term of `config` (its algorithm's `object_probe`), or None when it is 0."""
    weight = config.algorithm.object_probe
    return ObjectProbeTerm(loss, network, config.env.num_objects, weight) if weight else None
