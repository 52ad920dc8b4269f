"""The Q-learning family (`dqn`, `iql`, `vdn`, `qmix`): what its members share.

A Q-network (one for the whole arm, or per joint), TorchRL's `QValueModule` for the greedy
action and `EGreedyModule` for exploration, a replay buffer (or the freshest batch only), and
`SoftUpdate` or `HardUpdate` target networks. Each member supplies its loss (`make_loss`).
On images an `ObjectProbe` can train the encoder beside the TD loss (`object_probe`).
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.data import (
    LazyMemmapStorage,
    LazyTensorStorage,
    PrioritizedSampler,
    RandomSampler,
    TensorDictReplayBuffer,
)
from torchrl.envs import EnvBase
from torchrl.modules import EGreedyModule, QValueModule
from torchrl.objectives import HardUpdate, SoftUpdate, ValueEstimators

from marl_arm.envs.observations import PROPRIO_SIZE, state_size
from marl_arm.trainers.algorithms.base import (
    Algorithm,
    AlgorithmConfig,
    check_non_negative,
    check_non_negative_int,
    check_positive_int,
    check_unit_interval,
    face_network,
    option,
)
from marl_arm.trainers.augmentation import AUGMENT_PAD_HELP, shift_observations
from marl_arm.trainers.faces import GROUP, EnvKeys
from marl_arm.trainers.n_step import n_step_transitions, steps_key_beside
from marl_arm.trainers.normalization import observation_statistics, proprio_statistics
from marl_arm.trainers.object_probe import OBJECT_PROBE_HELP, object_probe_term

GRADIENT_CLIP_NORM = 10.0
PRIORITY_WEIGHT = "priority_weight"  # a prioritized sample's importance weights, [B]
REPLAY_DIR = "replay"  # a memmap buffer's files, inside the run directory


@dataclass(frozen=True)
class QLearningConfig(AlgorithmConfig):
    """The options of every Q-learner."""

    replay: bool = option(True, "learn from a replay buffer (off: the freshest batch only)")
    prioritized: bool = option(False, "prioritized replay")
    buffer_size: int = option(100_000, "replay capacity, transitions")
    memmap: bool = option(False, "keep the replay buffer in memory-mapped files")
    prefetch: int = option(0, "replay sampling threads (0: sample in the learner)")
    updates_per_batch: int = option(25, "gradient steps per collected batch")
    double_dqn: bool = option(True, "double Q-learning targets")
    tau: float = option(0.005, "soft target-network update rate")
    target_update_period: int = option(250, "hard target-network copy every N updates "
                                            "(0: soft)")
    huber: bool = option(True, "Huber (smooth L1) TD loss instead of squared error")
    eps_start: float = option(1.0, "initial epsilon of epsilon-greedy")
    eps_end: float = option(0.05, "final epsilon")
    eps_fraction: float = option(0.3, "share of frames over which epsilon anneals")
    n_steps: int = option(1, "rewards summed into each TD target (n-step returns, "
                             "bootstrapped with gamma**n)")
    augment_pad: int = option(0, AUGMENT_PAD_HELP)
    object_probe: float = option(0.0, OBJECT_PROBE_HELP)

    def __post_init__(self):
        for name in ("buffer_size", "updates_per_batch", "n_steps"):
            check_positive_int(name, getattr(self, name))
        check_non_negative_int("augment_pad", self.augment_pad)
        if isinstance(self.target_update_period, bool) or self.target_update_period < 0:
            raise ValueError(f"target_update_period must be >= 0, got "
                             f"{self.target_update_period}")
        if self.prefetch < 0:
            raise ValueError(f"prefetch must be >= 0, got {self.prefetch}")
        check_unit_interval("tau", self.tau)
        check_unit_interval("eps_start", self.eps_start, allow_zero=True)
        check_unit_interval("eps_end", self.eps_end, allow_zero=True)
        check_unit_interval("eps_fraction", self.eps_fraction)
        check_non_negative("object_probe", self.object_probe)


@dataclass(frozen=True)
class JointQLearningConfig(QLearningConfig):
    """A Q-learner with one agent per joint."""

    share_params: bool = option(True, "one network for all joints (told apart by their ids)")


class QLearning(Algorithm):
    """The shared parts of a Q-learner; members define `name`, `face`, `config_class` and
    `make_loss`.

    Attributes (besides `Algorithm`'s):
        exploration: the `EGreedyModule`, annealed by `after_batch`.
        target_updater: `HardUpdate` or `SoftUpdate` of the loss's target networks.
        action_value_key, chosen_value_key: where the Q-values and the chosen one are written.
        probe: the `ObjectProbeTerm` of `object_probe`, or None.
    """

    on_policy = False

    def __init__(self, config, env: EnvBase, state_stats: tuple | None):
        super().__init__(config, env, state_stats)
        options, self.keys = config.algorithm, EnvKeys.of(env)
        prefix = (GROUP,) if self.face == "joint" else ()
        self.action_value_key = prefix + ("action_value",)
        self.chosen_value_key = prefix + ("chosen_action_value",)
        q_network = self._q_network(env, state_stats)
        q_module = TensorDictModule(q_network, in_keys=self.keys.inputs,
                                    out_keys=[self.action_value_key])
        value_module = QValueModule(
            action_value_key=self.action_value_key,
            out_keys=[self.keys.action, self.action_value_key, self.chosen_value_key],
            spec=env.full_action_spec_unbatched, action_space=None)
        self.policy = TensorDictSequential(q_module, value_module)
        self.exploration = EGreedyModule(
            env.full_action_spec_unbatched, eps_init=options.eps_start, eps_end=options.eps_end,
            annealing_num_steps=max(1, int(config.frames * options.eps_fraction)),
            action_key=self.keys.action)
        self.collector_policy = TensorDictSequential(self.policy, self.exploration)
        self.loss = self.make_loss(env)
        self.probe = object_probe_term(self.loss, q_network, config)
        self.loss.make_value_estimator(ValueEstimators.TD0, gamma=config.gamma)
        # n-step transitions carry their length beside the reward; TD(0) then discounts the
        # bootstrap by gamma**length (a loss without the key, as with n_steps=1, uses gamma).
        self.loss.value_estimator.set_keys(
            steps_to_next_obs=steps_key_beside(self.loss.tensor_keys.reward))
        if options.target_update_period:
            # TorchRL's HardUpdate copies when its counter, counting from 0, reaches the
            # interval: an interval of N - 1 copies after every N updates.
            self.target_updater = HardUpdate(
                self.loss, value_network_update_interval=options.target_update_period - 1)
        else:
            self.target_updater = SoftUpdate(self.loss, tau=options.tau)
        self.buffer = self.make_buffer()

    def _q_network(self, env: EnvBase, state_stats: tuple | None) -> torch.nn.Module:
        """Observation -> Q-values: (..., n) for the whole arm, (..., m, n) per joint."""
        config = self.config
        input_stats = observation_statistics(state_stats, config)
        proprio_stats = proprio_statistics(state_stats, config)
        n_actions = env.full_action_spec_unbatched[self.keys.action].space.n
        obs_shape = tuple(env.observation_spec_unbatched[self.keys.observation].shape)
        if self.face == "joint":
            obs_shape = obs_shape[1:]  # one agent's
        return face_network(config, self.face, obs_shape, n_actions, input_stats, proprio_stats)

    @property
    def loss_function(self) -> str:
        """The TD loss's distance: "smooth_l1" (Huber) or "l2"."""
        return "smooth_l1" if self.config.algorithm.huber else "l2"

    def make_loss(self, env: EnvBase):
        """The TorchRL loss module over `self.policy` (it owns every trained parameter)."""
        raise NotImplementedError

    # -- the buffer policy ------------------------------------------------------------------
    def make_buffer(self) -> TensorDictReplayBuffer | None:
        """The replay buffer of `config.algorithm` (None without replay)."""
        options = self.config.algorithm
        if not options.replay:
            return None
        self._check_buffer_fits()
        if options.memmap:  # files in the run directory, not in memory
            storage = LazyMemmapStorage(options.buffer_size,
                                        scratch_dir=os.path.join(self.config.out, REPLAY_DIR))
        else:
            storage = LazyTensorStorage(options.buffer_size)
        sampler = (PrioritizedSampler(options.buffer_size, alpha=0.6, beta=0.4)
                   if options.prioritized else RandomSampler())
        return TensorDictReplayBuffer(storage=storage,
                                      sampler=sampler, batch_size=self.config.batch_size,
                                      prefetch=options.prefetch or None,
                                      priority_key="td_error")

    def _check_buffer_fits(self) -> None:
        """Refuse a replay buffer that would not fit in memory (or on disk, with memmap)."""
        import psutil

        config, options = self.config, self.config.algorithm
        agents = config.env.num_joints if self.face == "joint" else 1
        if config.env.sees_image:
            observation_bytes = config.env.image_size ** 2 * config.env.image_channels
            if config.env.obs_type == "pixels_proprio":
                observation_bytes += 4 * PROPRIO_SIZE
        else:
            observation_bytes = 4 * (state_size(1) + config.env.num_joints)
        per_frame = 2 * agents * observation_bytes  # observation and next observation
        needed = per_frame * options.buffer_size
        room = (psutil.disk_usage(config.out if os.path.exists(config.out) else ".").free
                if options.memmap else psutil.virtual_memory().available)
        if needed > 0.8 * room:
            raise ValueError(f"buffer_size {options.buffer_size} needs about "
                             f"{needed / 2**30:.1f} GiB for observations, more than the "
                             f"{room / 2**30:.1f} GiB free; lower --buffer-size"
                             + ("" if options.memmap else " or use --memmap"))

    # -- learning ---------------------------------------------------------------------------
    def process_batch(self, batch: TensorDictBase) -> TensorDictBase:
        """n-step transitions of the batch (`n_steps`; see `trainers/n_step.py`), before it is
        flattened, stored and sampled: a window must not run from one worker's frames into
        another's."""
        return n_step_transitions(batch, self.config.algorithm.n_steps, self.config.gamma,
                                  self.keys.reward)

    def learn(self, data: TensorDictBase, optimizer: torch.optim.Optimizer) -> list[float]:
        """`updates_per_batch` steps on minibatches from the buffer (once it holds one) or,
        without replay, drawn from `data` itself."""
        config, options, losses = self.config, self.config.algorithm, []
        if self.buffer is None:
            for _ in range(options.updates_per_batch):
                index = torch.randint(len(data), (config.batch_size,))
                losses.append(self.update(data[index].to(config.device), optimizer))
            return losses
        self.buffer.extend(data)
        if len(self.buffer) < config.batch_size:
            return losses
        for _ in range(options.updates_per_batch):
            minibatch = self.buffer.sample().to(config.device)
            losses.append(self.update(minibatch, optimizer))
            if options.prioritized:
                self.buffer.update_tensordict_priority(minibatch)
        return losses

    def update(self, minibatch: TensorDictBase, optimizer: torch.optim.Optimizer) -> float:
        """One gradient step on `minibatch` and a target-network step; returns the loss."""
        minibatch = shift_observations(minibatch, self.keys.observation,
                                       self.config.algorithm.augment_pad,
                                       shared_image=self.face == "joint")
        loss = self.loss(minibatch)["loss"]
        if self.probe is not None:
            loss = loss + self.probe(minibatch)
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.loss.parameters(), GRADIENT_CLIP_NORM)
        optimizer.step()
        self.target_updater.step()
        return float(loss.detach())

    def after_batch(self, frames: int) -> dict:
        """Anneal epsilon by the frames just collected; returns its value (and, with the
        probe, its RMS error over the batch's updates, cm)."""
        self.exploration.step(frames)
        return {"epsilon": float(self.exploration.eps),
                **(self.probe.logged() if self.probe is not None else {})}

    def modules(self) -> dict:
        # the target updater's counter too: a resume must copy the target at the updates the
        # uninterrupted run copies it at
        return {"loss": self.loss, "exploration": self.exploration,
                "target_updater": self.target_updater}
