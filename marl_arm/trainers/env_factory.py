"""The TorchRL view of the arm-grasp env for each algorithm's face.

`"single"` and `"vector"` faces go through `GymWrapper` (integer actions), the joint-as-agent face
through `PettingZooWrapper(env=...)` with every joint in one group, `"joint"`. Keys are read from
the specs by `EnvKeys`, never typed twice.
"""
from __future__ import annotations

from dataclasses import dataclass

from torchrl.envs import EnvBase, GymWrapper, PettingZooWrapper

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.envs.single_agent import ArmGraspSingleAgentEnv
from marl_arm.trainers.config import TrainConfig

GROUP = "joint"


def make_env(config: TrainConfig, worker: int = 0) -> EnvBase:
    """A TorchRL env for `config`, seeded with `config.seed * 1000 + worker`.

    `TrainConfig` keeps training seeds below 1,000,000 and evaluation seeds above, so training
    and evaluation episodes never share a seed.
    """
    kwargs = config.env_kwargs()
    if config.spec.face == "joint":
        raw = ArmGraspEnv(**kwargs)
        env = PettingZooWrapper(env=raw, group_map={GROUP: list(raw.possible_agents)},
                                use_mask=False, categorical_actions=True, return_state=True)
    else:
        env = GymWrapper(ArmGraspSingleAgentEnv(config.spec.face, **kwargs),
                         categorical_action_encoding=True)
    env.set_seed(config.seed * 1000 + worker)
    return env


@dataclass(frozen=True)
class EnvKeys:
    """The tensordict keys of one env view."""

    observation: str | tuple
    action: str | tuple
    reward: str | tuple
    done: str | tuple
    terminated: str | tuple
    state: str | None

    @classmethod
    def of(cls, env: EnvBase) -> "EnvKeys":
        observation = next(k for k in env.observation_spec.keys(True, True)
                           if (k[-1] if isinstance(k, tuple) else k) in ("observation", "pixels"))
        group = observation[:-1] if isinstance(observation, tuple) else ()
        state = "state" if "state" in env.observation_spec.keys() else None
        return cls(observation, env.action_key, env.reward_key,
                   group + ("done",) if group else "done",
                   group + ("terminated",) if group else "terminated", state)
