"""The starting statistics of the state observations, from a short seeded random rollout.

They start the running standardisation of the MLP's inputs (`marl_arm.models.standardize`):
without one the centimetre-scale object offsets that decide a grasp are tiny next to joint
angles in radians. Each standard deviation is floored at `STD_FLOOR` (`standardize` says why).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.envs.observations import PROPRIO_FIELDS, field_indices
from marl_arm.models.standardize import PRIOR_COUNT, STD_FLOOR

if TYPE_CHECKING:
    from marl_arm.trainers.config import TrainConfig

ROLLOUT_STEPS = PRIOR_COUNT  # the statistics then weigh as these observations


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
    indices = field_indices(config.env.num_objects, PROPRIO_FIELDS)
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
