"""Heads over the encoders: one network for the whole arm, or one per joint (shared or not).

`SingleNetwork` maps an observation (..., *obs_shape) to (..., outputs): Q-values, logits or a
value. `JointNetwork` maps per-agent observations (..., m, *obs_shape) to (..., m, outputs);
with `share_params` one encoder and head serve every agent, told apart by its one-hot id
(already the tail of a state observation; appended to the image features otherwise).

The head over the encoder's features is linear, or with `hidden_head` one hidden layer of
`PROPRIO_HIDDEN` ReLU units (`HEADS`). Given `proprio_stats`, a network also reads the arm's
proprioception (..., [m,] P) beside the image: standardised, it joins the image features in a
`ProprioHead`, which has that hidden layer.
"""
from __future__ import annotations

import torch
from torch import nn

from marl_arm.models.encoders import make_encoder
from marl_arm.models.standardize import Standardize

PROPRIO_HIDDEN = 256
HEADS = ("linear", "mlp")  # the `head` option: `hidden_head=False` or True


class ProprioHead(nn.Module):
    """(features (..., F), proprioception (..., P)) -> (..., outputs).

    The standardised proprioception and the image features go through one hidden layer of
    `PROPRIO_HIDDEN` ReLU units: a linear read-out of the two could not weigh where the image
    puts the object against how high the joints put the gripper.
    """

    def __init__(self, features: int, outputs: int, proprio_stats: tuple):
        super().__init__()
        self.standardize = Standardize(*proprio_stats)
        size = self.standardize.mean.shape[-1]
        self.net = nn.Sequential(nn.Linear(features + size, PROPRIO_HIDDEN), nn.ReLU(),
                                 nn.Linear(PROPRIO_HIDDEN, outputs))

    def forward(self, features: torch.Tensor, proprio: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([features, self.standardize(proprio)], dim=-1))


def _head(features: int, outputs: int, proprio_stats: tuple | None,
          hidden: bool) -> nn.Module:
    if proprio_stats is not None:
        return ProprioHead(features, outputs, proprio_stats)
    if hidden:
        return nn.Sequential(nn.Linear(features, PROPRIO_HIDDEN), nn.ReLU(),
                             nn.Linear(PROPRIO_HIDDEN, outputs))
    return nn.Linear(features, outputs)


def _apply(head: nn.Module, features: torch.Tensor, proprio: torch.Tensor | None):
    return head(features) if proprio is None else head(features, proprio)


class SingleNetwork(nn.Module):
    """Encoder then a head with `outputs` units (linear, or see the module docstring)."""

    def __init__(self, model: str, obs_shape: tuple[int, ...], outputs: int,
                 input_stats: tuple | None = None, proprio_stats: tuple | None = None,
                 hidden_head: bool = False, precision: str = "float32"):
        super().__init__()
        self.encoder = make_encoder(model, obs_shape, input_stats=input_stats,
                                    precision=precision)
        self.head = _head(self.encoder.features, outputs, proprio_stats, hidden_head)

    def forward(self, observation: torch.Tensor,
                proprio: torch.Tensor | None = None) -> torch.Tensor:
        return _apply(self.head, self.encoder(observation), proprio)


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
        proprio_stats: (mean, std) of the proprioception, for a network that reads it.
        hidden_head: a hidden layer in each head (always, with `proprio_stats`).
        precision: the image encoder's arithmetic (`encoders.PRECISIONS`).
    """

    def __init__(self, model: str, obs_shape: tuple[int, ...], outputs: int, n_agents: int,
                 share_params: bool = True, shared_image: bool = False,
                 input_stats: tuple | None = None, proprio_stats: tuple | None = None,
                 hidden_head: bool = False, precision: str = "float32"):
        super().__init__()
        self.n_agents, self.share_params = n_agents, share_params
        self.is_image = len(obs_shape) == 3
        self.shared_image = shared_image and self.is_image
        copies = 1 if share_params else n_agents
        self.encoders = nn.ModuleList(make_encoder(model, obs_shape, input_stats=input_stats,
                                                   precision=precision)
                                      for _ in range(copies))
        extra = n_agents if (share_params and self.is_image) else 0
        self.heads = nn.ModuleList(_head(self.encoders[0].features + extra, outputs,
                                         proprio_stats, hidden_head) for _ in range(copies))

    def forward(self, observation: torch.Tensor,
                proprio: torch.Tensor | None = None) -> torch.Tensor:
        agent_dim = observation.dim() - (3 if self.is_image else 1) - 1
        if not self.share_params:
            parts = [_apply(head, encoder(observation.select(agent_dim, k)),
                            None if proprio is None else proprio.select(agent_dim, k))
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
        return _apply(self.heads[0], features, proprio)
