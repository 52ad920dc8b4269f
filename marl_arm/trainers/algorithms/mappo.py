"""`mappo`: PPO with one agent per joint and a centralised critic that reads the global
`state()` (standardised) and gives every agent that value."""
from __future__ import annotations

import torch
from torch import nn
from torchrl.envs import EnvBase
from torchrl.modules import ValueOperator

from marl_arm.models import SingleNetwork
from marl_arm.trainers.algorithms.clipped_ppo import ClippedPPO, JointPPOConfig


class _BroadcastToAgents(nn.Module):
    """A value of the global state, (..., 1), given to each of `n_agents`: (..., m, 1)."""

    def __init__(self, net: nn.Module, n_agents: int):
        super().__init__()
        self.net, self.n_agents = net, n_agents

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        value = self.net(state).unsqueeze(-2)
        return value.expand(*value.shape[:-2], self.n_agents, 1)


class MAPPO(ClippedPPO):
    """PPO on the joint-as-agent face with a critic on `state()`."""

    name = "mappo"
    config_class = JointPPOConfig
    face = "joint"
    needs_state = True

    def make_critic(self, env: EnvBase, input_stats) -> ValueOperator:
        state_shape = tuple(env.observation_spec_unbatched["state"].shape)
        critic = SingleNetwork("mlp", state_shape, 1, self.state_stats)
        return ValueOperator(_BroadcastToAgents(critic, self.config.env.num_joints),
                             in_keys=["state"], out_keys=[self.value_key])
