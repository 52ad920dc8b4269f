"""A trained TorchRL policy acting on the ParallelEnv, for seeded evaluation.

It turns the env's observations into the tensordict the policy was trained on (the same keys
as the TorchRL view of its face), runs it deterministically, and maps the action back to
per-joint actions. It times every forward pass (batch 1), for the policy time per step.
"""
from __future__ import annotations

import time

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.envs.joint_map import decode_single
from marl_arm.trainers.config import TrainConfig
from marl_arm.trainers.env_factory import EnvKeys


class LearnedPolicy:
    """`act(env, observations)` for a policy module trained on `config`'s face."""

    def __init__(self, module, keys: EnvKeys, config: TrainConfig):
        self.module, self.keys, self.config = module, keys, config
        self.forward_seconds: list[float] = []

    def _inputs(self, env: ArmGraspEnv, observations: dict) -> TensorDict:
        if self.config.spec.face == "joint":
            stacked = np.stack([observations[a] for a in env.possible_agents])
            return TensorDict({self.keys.observation: torch.as_tensor(stacked),
                               "state": torch.as_tensor(env.state())}, batch_size=[])
        if self.config.obs_type == "pixels":
            observation = observations[env.possible_agents[0]]
        else:
            observation = env.state()
        return TensorDict({self.keys.observation: torch.as_tensor(observation)}, batch_size=[])

    def act(self, env: ArmGraspEnv, observations: dict) -> dict:
        inputs = self._inputs(env, observations)
        start = time.perf_counter()
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            action = self.module(inputs)[self.keys.action].cpu().numpy()
        self.forward_seconds.append(time.perf_counter() - start)
        agents = env.possible_agents
        if self.config.continuous:
            per_joint = action.reshape(len(agents), 1).astype(np.float32)
            return {a: per_joint[k] for k, a in enumerate(agents)}
        if self.config.spec.face == "single":
            action = decode_single(int(action), self.config.actions_per_joint, len(agents))
        return {a: int(action[k]) for k, a in enumerate(agents)}

    def median_forward_ms(self) -> float:
        """Median policy forward time per step, milliseconds (NaN before any step)."""
        return 1000 * float(np.median(self.forward_seconds)) if self.forward_seconds else float("nan")
