"""Fixed statistics of the state observations, from a short seeded random rollout.

They standardise the MLP's inputs (see `marl_arm.models.encoders.Standardize`): without them the
centimetre-scale object offsets that decide a grasp are tiny next to joint angles in radians.
"""
from __future__ import annotations

import numpy as np
import torch

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.trainers.config import TrainConfig

ROLLOUT_STEPS = 600


def state_statistics(config: TrainConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """(mean, std) of `state()` over `ROLLOUT_STEPS` random steps, seeded by `config.seed`."""
    env = ArmGraspEnv(**{**config.env_kwargs(), "obs_type": "state"})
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
    return states.mean(0), states.std(0)


def _random_action(env: ArmGraspEnv, rng: np.random.Generator):
    if env.config.continuous:
        return rng.uniform(-1.0, 1.0, size=1).astype(np.float32)
    return int(rng.integers(env.config.actions_per_joint))


def observation_statistics(state_stats: tuple | None, config: TrainConfig) -> tuple | None:
    """Statistics of the observation a network of `config` reads (None for pixels).

    The single-agent faces observe `state()`; a joint-as-agent observes `state()` and its one-hot
    id, given 0 +- 1.
    """
    if state_stats is None or config.obs_type != "state":
        return None
    if config.spec.face != "joint":
        return state_stats
    mean, std, num_joints = *state_stats, config.num_joints
    return torch.cat([mean, torch.zeros(num_joints)]), torch.cat([std, torch.ones(num_joints)])
