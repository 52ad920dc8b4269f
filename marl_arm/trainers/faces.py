"""The TorchRL view of the arm-grasp env for each face, and a trained policy acting through it.

| face | TorchRL env | observation the policy reads | action |
|---|---|---|---|
| `"single"` | `GymWrapper` | the image (and proprioception), or `state()` | one integer in `0 .. n**m - 1` |
| `"vector"` | `GymWrapper` | the image (and proprioception), or `state()` | `m` integers (or `m` floats, continuous) |
| `"joint"` | `PettingZooWrapper(env=...)`, group `"joint"` | `[m, ...]` each, and `state()` | one each |

With `obs_type="pixels_proprio"` the image is `"pixels"` and the proprioception `"proprio"`
(under `("joint", "observation")` on the joint face).

Keys are read from the specs by `EnvKeys`, never typed twice. `LearnedPolicy` runs a trained
TorchRL policy on the `ArmGraspEnv` its face wraps, for seeded evaluation. The trainer collects
through `batched_env.ArmGraspBatchEnv`, several envs as one, with these wrappers' keys and specs
(tested equal to them).
"""  # noqa: E501 (the table's rows)
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs import EnvBase, GymWrapper, PettingZooWrapper
from torchrl.envs.utils import ExplorationType, set_exploration_type

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.envs.config import ArmGraspConfig
from marl_arm.envs.joint_map import decode_single
from marl_arm.envs.single_agent import ArmGraspSingleAgentEnv

GROUP = "joint"


def make_env(face: str, env_config: ArmGraspConfig, seed: int) -> EnvBase:
    """The TorchRL env of `face` over an `ArmGraspEnv` of `env_config`, seeded `seed`."""
    kwargs = vars(env_config)
    if face == "joint":
        raw = ArmGraspEnv(**kwargs)
        env = PettingZooWrapper(env=raw, group_map={GROUP: list(raw.possible_agents)},
                                use_mask=False, categorical_actions=True, return_state=True)
    else:
        env = GymWrapper(ArmGraspSingleAgentEnv(face, **kwargs),
                         categorical_action_encoding=True)
    env.set_seed(seed)
    return env


@dataclass(frozen=True)
class EnvKeys:
    """The tensordict keys of one env view.

    `observation` is the image or the state vector a network encodes; `proprio` the arm's
    proprioception beside the image (`obs_type="pixels_proprio"`), else None; `state` the
    global state of the joint face, else None.
    """

    observation: str | tuple
    action: str | tuple
    reward: str | tuple
    done: str | tuple
    terminated: str | tuple
    state: str | None
    proprio: str | tuple | None = None

    @classmethod
    def of(cls, env: EnvBase) -> "EnvKeys":
        leaves = list(env.observation_spec.keys(True, True))

        def named(*names):
            return next((k for k in leaves if (k[-1] if isinstance(k, tuple) else k) in names),
                        None)

        observation = named("observation", "pixels")
        group = observation[:1] if isinstance(observation, tuple) else ()
        state = "state" if "state" in env.observation_spec.keys() else None
        return cls(observation, env.action_key, env.reward_key,
                   group + ("done",) if group else "done",
                   group + ("terminated",) if group else "terminated", state, named("proprio"))

    @property
    def inputs(self) -> list:
        """The keys a policy or critic network reads, in the order of its arguments."""
        return [self.observation] + ([self.proprio] if self.proprio is not None else [])

    def entries(self, observation) -> dict:
        """`observation` as the env gives it (an array, or a pixels/proprio dict) by key."""
        if isinstance(observation, dict):
            return {self.observation: observation["pixels"], self.proprio: observation["proprio"]}
        return {self.observation: observation}


def stack_observations(observations: list):
    """`observations` stacked on a new first axis; dicts of arrays stacked entry by entry."""
    if isinstance(observations[0], dict):
        return {key: np.stack([o[key] for o in observations]) for key in observations[0]}
    return np.stack(observations)


class LearnedPolicy:
    """`act(env, observations)` on an `ArmGraspEnv` for a policy module trained on `face`.

    It builds the tensordict the policy was trained on (the keys of the face's TorchRL view),
    runs the policy deterministically, maps its action back to per-joint actions, and times
    every forward pass (batch 1).
    """

    def __init__(self, module, keys: EnvKeys, face: str):
        self.module, self.keys, self.face = module, keys, face
        self.forward_seconds: list[float] = []

    def _inputs(self, env: ArmGraspEnv, observations: dict) -> TensorDict:
        if self.face == "joint":
            observation = stack_observations([observations[a] for a in env.possible_agents])
            extra = {"state": torch.as_tensor(env.state())}
        else:
            observation = (observations[env.possible_agents[0]] if env.config.sees_image
                           else env.state())
            extra = {}
        entries = {key: torch.as_tensor(value)
                   for key, value in self.keys.entries(observation).items()}
        return TensorDict({**entries, **extra}, batch_size=[])

    def act(self, env: ArmGraspEnv, observations: dict) -> dict:
        inputs = self._inputs(env, observations)
        start = time.perf_counter()
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            action = self.module(inputs)[self.keys.action].cpu().numpy()
        self.forward_seconds.append(time.perf_counter() - start)
        agents, config = env.possible_agents, env.config
        if config.continuous:
            per_joint = action.reshape(len(agents), 1).astype(np.float32)
            return {a: per_joint[k] for k, a in enumerate(agents)}
        if self.face == "single":
            action = decode_single(int(action), config.actions_per_joint, len(agents))
        return {a: int(action[k]) for k, a in enumerate(agents)}

    def median_forward_ms(self) -> float:
        """Median policy forward time per step, milliseconds (NaN before any step)."""
        if not self.forward_seconds:
            return float("nan")
        return 1000 * float(np.median(self.forward_seconds))
