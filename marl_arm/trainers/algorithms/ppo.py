"""`ppo`: one agent for the whole arm on `MultiDiscrete([n]*m)` (or `Box`, continuous), the
paper's vectorized learner, with TorchRL's `ClipPPOLoss`."""
from __future__ import annotations

from marl_arm.trainers.algorithms.clipped_ppo import ClippedPPO, PPOConfig


class PPO(ClippedPPO):
    """PPO on the vector face; the critic reads the same observation as the actor."""

    name = "ppo"
    config_class = PPOConfig
    face = "vector"
