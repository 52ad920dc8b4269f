"""The single-agent faces of the arm-grasp task: gymnasium envs over the same ParallelEnv.

| `face` | action space | meaning |
|---|---|---|
| `"single"` | `Discrete(n**m)` | the paper's single action space; digit k (mixed radix, least significant first) is joint_k's choice |
| `"vector"` | `MultiDiscrete([n] * m)` | the paper's vectorized space, one choice per joint |
| `"vector"`, `continuous=True` | `Box(-1, 1, (m,), float32)` | one increment per joint, times `delta` |

The observation is the shared camera image (pixels), the image and proprioception dict
(pixels_proprio) or the global `state()` vector (state); the
reward is the team reward; `info` is the agents' shared info. Nothing is simulated here: every
step is one step of the wrapped `ArmGraspEnv`.
"""  # noqa: E501 (the table's rows)
from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from marl_arm.envs.actions import EpisodeOverError, discrete_choice
from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.envs.joint_map import decode_single

FACES = ("single", "vector")
JOINT_FACE = "joint"  # the PettingZoo ParallelEnv itself, one agent per joint


class ArmGraspSingleAgentEnv(gymnasium.Env):
    """One agent for the whole arm.

    Args:
        face: `"single"` or `"vector"` (see the module table).
        **kwargs: the arm-grasp keywords of `ArmGraspConfig`.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 20}

    def __init__(self, face: str = "single", **kwargs):
        if face == JOINT_FACE:
            raise ValueError(f"face must be one of {FACES}; face={JOINT_FACE!r} is the "
                             "PettingZoo ParallelEnv, arm_grasp_v0.parallel_env()")
        if face not in FACES:
            raise ValueError(f"face must be one of {FACES}, got {face!r}")
        self.parallel_env = ArmGraspEnv(**kwargs)
        config = self.parallel_env.config
        if face == "single" and config.continuous:
            raise ValueError("continuous=True needs face='vector': a single Discrete action "
                             "cannot hold continuous increments")
        self.face = face
        self.render_mode = config.render_mode
        self._agents = self.parallel_env.possible_agents
        n, m = config.actions_per_joint, config.num_joints
        if config.continuous:
            self.action_space = spaces.Box(-1.0, 1.0, (m,), np.float32)
        elif face == "single":
            self.action_space = spaces.Discrete(n ** m)
        else:
            self.action_space = spaces.MultiDiscrete([n] * m)
        if config.sees_image:
            self.observation_space = self.parallel_env.observation_space(self._agents[0])
        else:
            self.observation_space = self.parallel_env.state_space
        self._done = True

    @property
    def config(self):
        """The `ArmGraspConfig` of the wrapped ParallelEnv."""
        return self.parallel_env.config

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        observations, infos = self.parallel_env.reset(seed=seed, options=options)
        self._done = False
        return self._observation(observations), infos[self._agents[0]]

    def step(self, action):
        if self._done:
            raise EpisodeOverError("the episode has ended; call reset() before step()")
        per_joint = self.joint_actions(action)
        observations, rewards, terminations, truncations, infos = self.parallel_env.step(
            dict(zip(self._agents, per_joint)))
        first = self._agents[0]
        self._done = terminations[first] or truncations[first]
        return (self._observation(observations), rewards[first], terminations[first],
                truncations[first], infos[first])

    def joint_actions(self, action) -> list:
        """The per-joint actions, in agent order, that `action` stands for (checked)."""
        config = self.config
        n, m = config.actions_per_joint, config.num_joints
        if config.continuous:
            value = np.asarray(action, dtype=np.float64)
            if value.shape != (m,):
                raise ValueError(f"action must have shape ({m},), got {value.shape}")
            return [value[k:k + 1] for k in range(m)]
        if self.face == "single":
            choice = discrete_choice("the arm", action, n ** m)
            return [int(c) for c in decode_single(choice, n, m)]
        choices = np.asarray(action)
        if choices.shape != (m,):
            raise ValueError(f"action must have shape ({m},), one choice per joint, got "
                             f"{choices.shape}")
        if not np.issubdtype(choices.dtype, np.integer):
            raise TypeError(f"action must have an integer dtype, got {choices.dtype}")
        return [int(c) for c in choices]

    def _observation(self, observations: dict):
        if self.config.sees_image:
            return observations[self._agents[0]]
        return self.parallel_env.state()

    def render(self):
        return self.parallel_env.render()

    def close(self) -> None:
        self.parallel_env.close()
