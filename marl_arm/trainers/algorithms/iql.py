"""`iql`: independent Q-learning, one agent per joint, each with its own TD target from the
team reward (TorchRL's `DQNLoss` over the agents' group)."""
from __future__ import annotations

from marl_arm.trainers.algorithms.dqn import DQN
from marl_arm.trainers.algorithms.q_learning import JointQLearningConfig


class IQL(DQN):
    """`DQN`'s loss on the joint-as-agent face: every agent learns alone."""

    name = "iql"
    config_class = JointQLearningConfig
    face = "joint"
