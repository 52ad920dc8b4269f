"""`ippo`: independent PPO, one agent per joint; each agent's critic reads its own
observation."""
from __future__ import annotations

from marl_arm.trainers.algorithms.clipped_ppo import ClippedPPO, JointPPOConfig


class IPPO(ClippedPPO):
    """PPO on the joint-as-agent face with decentralised critics."""

    name = "ippo"
    config_class = JointPPOConfig
    face = "joint"
