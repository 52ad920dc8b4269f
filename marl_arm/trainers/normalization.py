"""Fixed statistics of the state observations, from a short seeded random rollout.

They standardise the MLP's inputs (see `marl_arm.models.encoders.Standardize`): without them the
centimetre-scale object offsets that decide a grasp are tiny next to joint angles in radians.

Each standard deviation is floored at `STD_FLOOR` (5 cm, or 0.05 rad): a random rollout barely
moves the joints that are not agents (std 1e-4 rad) and stays near home, so the raw statistics
turned a 0.04 rad sag of a held joint into an input of 190 standard deviations, and a trained
policy's reach into 6-15 (measured on a DQN run that collapsed from 90% to 0% success).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.envs.observations import proprio_indices

if TYPE_CHECKING:
    from marl_arm.trainers.config import TrainConfig

ROLLOUT_STEPS = 600
STD_FLOOR = 0.05


def state_statistics(config: TrainConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """(mean, std) of `state()` over `ROLLOUT_STEPS` random steps, seeded by `config.seed`;
    std floored at `STD_FLOOR`. Shapes (state_size,), float32."""
    env = ArmGraspEnv(**vars(config.env.replace(obs_type="state")))
    rng = np.random.default_rng(config.seed)
    env.reset(seed=config.seed)
    states = []
    for _ in range(ROLLOUT_STEPS):
        if not env.agents:
            env.reset()
        states.append(env.state())
        env.step({a: _random_action(env, rng) for a in env.agents})
    env.close()
    states = torch.as_tensor(np.array(states))
    return states.mean(0), states.std(0).clamp_min(STD_FLOOR)


def _random_action(env: ArmGraspEnv, rng: np.random.Generator):
    if env.config.continuous:
        return rng.uniform(-1.0, 1.0, size=1).astype(np.float32)
    return int(rng.integers(env.config.actions_per_joint))


def proprio_statistics(state_stats: tuple | None, config: TrainConfig) -> tuple | None:
    """(mean, std) of the proprioception, shape (PROPRIO_SIZE,), the entries of `state()`'s
    statistics it is made of; None unless `obs_type="pixels_proprio"`."""
    if config.env.obs_type != "pixels_proprio":
        return None
    if state_stats is None:
        raise ValueError("obs_type 'pixels_proprio' needs the state statistics (its "
                         "proprioception is standardised with them); got state_stats=None")
    indices = proprio_indices(config.env.num_objects)
    return state_stats[0][indices], state_stats[1][indices]


def observation_statistics(state_stats: tuple | None, config: TrainConfig) -> tuple | None:
    """Statistics of the observation a network of `config` reads (None for pixels).

    The single-agent faces observe `state()`; a joint-as-agent observes `state()` and its one-hot
    id, given 0 +- 1.
    """
    if state_stats is None or config.env.obs_type != "state":
        return None
    if config.face != "joint":
        return state_stats
    mean, std, num_joints = *state_stats, config.env.num_joints
    return torch.cat([mean, torch.zeros(num_joints)]), torch.cat([std, torch.ones(num_joints)])
