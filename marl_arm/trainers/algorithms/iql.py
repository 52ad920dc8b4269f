"""`iql`: independent Q-learning, one agent per joint, each with its own TD target from the
team reward (TorchRL's `DQNLoss` over the agents' group)."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from marl_arm.trainers.algorithms.dqn import DQN
from marl_arm.trainers.algorithms.q_learning import PRIORITY_WEIGHT, JointQLearningConfig


class IQL(DQN):
    """`DQN`'s loss on the joint-as-agent face: every agent learns alone."""

    name = "iql"
    config_class = JointQLearningConfig
    face = "joint"

    def update(self, minibatch: TensorDictBase, optimizer: torch.optim.Optimizer) -> float:
        """`DQN`'s step. With prioritized replay, each transition's importance weight `[B]`
        is given to each of its agents (`[B, m]`): `DQNLoss` over the agents' group weighs a
        `[B, m]` loss (the transition's priority is its agents' largest error, the sampler's
        reduction)."""
        weights = minibatch.get(PRIORITY_WEIGHT, None)
        if weights is not None:
            minibatch.set(PRIORITY_WEIGHT,
                          weights.unsqueeze(-1).expand(-1, self.config.env.num_joints))
        return super().update(minibatch, optimizer)
