"""Heads over the encoders: one network for the whole arm, or one per joint (shared or not).

`SingleNetwork` maps an observation (..., *obs_shape) to (..., outputs): Q-values, logits or a
value. `JointNetwork` maps per-agent observations (..., m, *obs_shape) to (..., m, outputs);
with `share_params` one encoder and head serve every agent, told apart by its one-hot id
(already the tail of a state observation; appended to the image features otherwise).
"""
from __future__ import annotations

import torch
from torch import nn

from marl_arm.models.encoders import make_encoder


class SingleNetwork(nn.Module):
    """Encoder then a linear head with `outputs` units."""

    def __init__(self, model: str, obs_shape: tuple[int, ...], outputs: int,
                 input_stats: tuple | None = None):
        super().__init__()
        self.encoder = make_encoder(model, obs_shape, input_stats=input_stats)
        self.head = nn.Linear(self.encoder.features, outputs)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(observation))


class JointNetwork(nn.Module):
    """Per-agent outputs for `n_agents` agents.

    Args:
        model: encoder name (see `marl_arm.models.encoders.ENCODERS`).
        obs_shape: one agent's observation shape.
        outputs: outputs per agent.
        n_agents: number of agents m.
        share_params: one network for all agents (with their one-hot ids) or one each.
        shared_image: the agents' images are identical (this env's pixels), so encode one.
        input_stats: (mean, std) of one agent's state observation, to standardise it.
    """

    def __init__(self, model: str, obs_shape: tuple[int, ...], outputs: int, n_agents: int,
                 share_params: bool = True, shared_image: bool = False,
                 input_stats: tuple | None = None):
        super().__init__()
        self.n_agents, self.share_params = n_agents, share_params
        self.is_image = len(obs_shape) == 3
        self.shared_image = shared_image and self.is_image
        copies = 1 if share_params else n_agents
        self.encoders = nn.ModuleList(make_encoder(model, obs_shape, input_stats=input_stats)
                                      for _ in range(copies))
        extra = n_agents if (share_params and self.is_image) else 0
        self.heads = nn.ModuleList(nn.Linear(self.encoders[0].features + extra, outputs)
                                   for _ in range(copies))

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        agent_dim = observation.dim() - (3 if self.is_image else 1) - 1
        if not self.share_params:
            parts = [head(encoder(observation.select(agent_dim, k)))
                     for k, (encoder, head) in enumerate(zip(self.encoders, self.heads))]
            return torch.stack(parts, dim=agent_dim)
        if self.shared_image:
            features = self.encoders[0](observation.select(agent_dim, 0)).unsqueeze(agent_dim)
            features = features.expand(*observation.shape[:agent_dim], self.n_agents, -1)
        else:
            features = self.encoders[0](observation)
        if self.is_image:
            ids = torch.eye(self.n_agents, device=features.device, dtype=features.dtype)
            features = torch.cat([features, ids.expand(*features.shape[:-1], -1)], dim=-1)
        return self.heads[0](features)
