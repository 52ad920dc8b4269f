"""Several arm-grasp envs stepped together as one TorchRL env, for training.

`ArmGraspBatchEnv(face, env_config, seeds)` holds `len(seeds)` envs of one face (the gymnasium
env for `"single"`/`"vector"`, the PettingZoo ParallelEnv for `"joint"`) and is a TorchRL
`EnvBase` of batch size `[len(seeds)]` whose keys, shapes and dtypes are those of the face's
TorchRL wrapper (`faces.make_env`: `GymWrapper` or `PettingZooWrapper`), so that every
algorithm reads it unchanged.

Why not the wrappers in a `SerialEnv`: a collector then runs the policy once per env step at
batch 1, and each wrapper step builds and checks a tensordict of its own; here the policy runs
once for the whole batch and one tensordict is built per batch step (measured in
`benchmarks/train_profile.py`). With `with_state` the single and vector faces also carry
`state()` under `"state"` (the joint face always does), for learners that read it in training.
Env `i` behaves as a wrapper seeded `seeds[i]` would: seeding
resets it with that seed, and every later reset continues its own generator, so a seeded
collection gives the same episodes in any process. The PettingZoo wrapper's per-agent `info`
entries are left out: no learner reads them.
"""
from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces
from tensordict import TensorDict, TensorDictBase
from torchrl.data import (
    Bounded,
    Categorical,
    Composite,
    Unbounded,
    UnboundedDiscrete,
)
from torchrl.envs import EnvBase

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.envs.config import ArmGraspConfig
from marl_arm.envs.single_agent import ArmGraspSingleAgentEnv
from marl_arm.trainers.faces import GROUP, stack_observations


def _observation_spec(space, batch: tuple) -> Unbounded | UnboundedDiscrete | Composite:
    """The spec of observations of `space` (a `Dict` gives a `Composite` of its entries)."""
    if isinstance(space, spaces.Dict):
        return Composite({key: _observation_spec(entry, batch) for key, entry in space.items()},
                         shape=torch.Size(batch))
    shape = torch.Size((*batch, *space.shape))
    if space.dtype == np.uint8:
        return UnboundedDiscrete(shape=shape, dtype=torch.uint8)
    return Unbounded(shape=shape, dtype=torch.float32)


def _as_tensors(stacked) -> torch.Tensor | dict:
    if isinstance(stacked, dict):
        return {key: torch.from_numpy(value) for key, value in stacked.items()}
    return torch.from_numpy(stacked)


def _done_spec(shape: tuple) -> Composite:
    flag = Categorical(2, shape=torch.Size((*shape, 1)), dtype=torch.bool)
    return Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(),
                     shape=torch.Size(shape))


class ArmGraspBatchEnv(EnvBase):
    """`len(seeds)` envs of `face` over `env_config`, as one TorchRL env of that batch size.

    Args:
        face: `"single"`, `"vector"` or `"joint"`.
        env_config: the task of every env.
        seeds: env `i` is seeded `seeds[i]` (at construction; `set_seed` reseeds all of them).
        with_state: the single and vector faces add `state()` under `"state"`, (k, S).
    """

    def __init__(self, face: str, env_config: ArmGraspConfig, seeds: list[int],
                 with_state: bool = False):
        if not seeds:
            raise ValueError("seeds must hold at least one seed (one per env)")
        super().__init__(batch_size=torch.Size([len(seeds)]))
        self.face, self.with_state = face, with_state
        kwargs = vars(env_config)
        if face == GROUP:
            self.envs = [ArmGraspEnv(**kwargs) for _ in seeds]
        else:
            self.envs = [ArmGraspSingleAgentEnv(face, **kwargs) for _ in seeds]
        self._last: list = [None] * len(seeds)  # each env's latest observation
        self._make_specs(self.envs[0], len(seeds))
        self.reseed(seeds)

    # -- specs ----------------------------------------------------------------------------
    def _make_specs(self, env, k: int) -> None:
        if self.face == GROUP:
            agents = env.possible_agents
            m = len(agents)
            self.agents = agents
            observation = _observation_spec(env.observation_space(agents[0]), (k, m))
            self.observation_spec = Composite(
                {GROUP: Composite(observation=observation, shape=(k, m)),
                 "state": _observation_spec(env.state_space, (k,))}, shape=(k,))
            self.action_spec = Composite(
                {GROUP: Composite(action=self._action_leaf(env.action_space(agents[0]), (k, m)),
                                  shape=(k, m))}, shape=(k,))
            self.reward_spec = Composite(
                {GROUP: Composite(reward=Unbounded(shape=(k, m, 1)), shape=(k, m))},
                shape=(k,))
            done = _done_spec((k,))
            done[GROUP] = _done_spec((k, m))
            self.done_spec = done
        else:
            # GymWrapper's keys: a Dict space's own entries at the root, "pixels" for an image,
            # "observation" for a vector
            observation = _observation_spec(env.observation_space, (k,))
            if not isinstance(observation, Composite):
                key = "pixels" if env.config.sees_image else "observation"
                observation = Composite({key: observation}, shape=(k,))
            self._observation_keys = list(observation.keys())
            if self.with_state:
                observation["state"] = _observation_spec(env.parallel_env.state_space, (k,))
            self.observation_spec = observation
            self.action_spec = Composite(action=self._action_leaf(env.action_space, (k,)),
                                         shape=(k,))
            self.reward_spec = Composite(reward=Unbounded(shape=(k, 1)), shape=(k,))
            self.done_spec = _done_spec((k,))

    @staticmethod
    def _action_leaf(space, batch: tuple):
        if hasattr(space, "nvec"):  # MultiDiscrete: one choice per joint
            return Categorical(int(space.nvec[0]), shape=(*batch, len(space.nvec)))
        if hasattr(space, "n"):
            return Categorical(int(space.n), shape=batch)
        return Bounded(-1.0, 1.0, shape=(*batch, *space.shape), dtype=torch.float32)

    # -- seeding --------------------------------------------------------------------------
    def reseed(self, seeds: list[int]) -> None:
        """Seed env `i` with `seeds[i]`: its next episodes are those of a fresh env so seeded."""
        if len(seeds) != len(self.envs):
            raise ValueError(f"seeds must hold one seed per env ({len(self.envs)}), got "
                             f"{len(seeds)}")
        for env, seed in zip(self.envs, seeds):
            env.reset(seed=int(seed))  # as a wrapper's set_seed does; episodes start at reset

    def _set_seed(self, seed: int | None) -> None:
        """Env `i` seeded `seed + i`."""
        if seed is not None:
            self.reseed([seed + i for i in range(len(self.envs))])

    # -- reset and step -------------------------------------------------------------------
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        k = len(self.envs)
        mask = (tensordict.get("_reset").reshape(k).tolist()
                if tensordict is not None and "_reset" in tensordict.keys() else [True] * k)
        for i, env in enumerate(self.envs):
            if mask[i]:
                self._last[i] = self._reset_one(env)
        return self._output(self._last, None, np.zeros(k, bool), np.zeros(k, bool))

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = tensordict.get(GROUP) if self.face == GROUP else tensordict
        action = actions.get("action").numpy()  # (k,), (k, m) or (k, m, 1)
        k = len(self.envs)
        rewards = np.empty(k, np.float32)
        terminated, truncated = np.empty(k, bool), np.empty(k, bool)
        for i, env in enumerate(self.envs):
            self._last[i], rewards[i], terminated[i], truncated[i] = self._step_one(env,
                                                                                    action[i])
        return self._output(self._last, rewards, terminated, truncated)

    def _reset_one(self, env):
        if self.face == GROUP:
            observations, _ = env.reset()
            return stack_observations([observations[a] for a in self.agents]), env.state()
        observation, _ = env.reset()
        return (observation, env.parallel_env.state()) if self.with_state else observation

    def _step_one(self, env, action: np.ndarray):
        if self.face == GROUP:
            per_agent = {a: action[j] for j, a in enumerate(self.agents)}
            observations, rewards, terminations, truncations, _ = env.step(per_agent)
            first = self.agents[0]
            return ((stack_observations([observations[a] for a in self.agents]), env.state()),
                    rewards[first], terminations[first], truncations[first])
        observation, reward, terminated, truncated, _ = env.step(
            action if action.ndim else int(action))
        if self.with_state:
            observation = (observation, env.parallel_env.state())
        return observation, reward, terminated, truncated

    def _output(self, observations: list, rewards, terminated, truncated) -> TensorDict:
        k = len(self.envs)
        done = torch.from_numpy(terminated | truncated).reshape(k, 1)
        flags = {"done": done, "terminated": torch.from_numpy(terminated).reshape(k, 1),
                 "truncated": torch.from_numpy(truncated).reshape(k, 1)}
        if self.face == GROUP:
            m = len(self.agents)
            group = {"observation": _as_tensors(stack_observations([o for o, _ in observations])),
                     **{name: flag.unsqueeze(1).expand(k, m, 1).clone()
                        for name, flag in flags.items()}}
            if rewards is not None:
                group["reward"] = (torch.from_numpy(rewards).reshape(k, 1, 1)
                                   .expand(k, m, 1).clone())
            out = {GROUP: TensorDict(group, batch_size=(k, m)),
                   "state": torch.from_numpy(np.stack([s for _, s in observations])), **flags}
        else:
            states = None
            if self.with_state:
                observations, states = zip(*observations)
            stacked = _as_tensors(stack_observations(list(observations)))
            if not isinstance(stacked, dict):
                stacked = {self._observation_keys[0]: stacked}
            out = {**stacked, **flags}
            if states is not None:
                out["state"] = torch.from_numpy(np.stack(states))
            if rewards is not None:
                out["reward"] = torch.from_numpy(rewards).reshape(k, 1)
        return TensorDict(out, batch_size=(k,))

    def close(self, *, raise_if_closed: bool = True) -> None:
        for env in self.envs:
            env.close()
        super().close(raise_if_closed=raise_if_closed)
