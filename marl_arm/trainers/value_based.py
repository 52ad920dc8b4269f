"""Q-learning agents: `dqn` on the single face, `iql`, `vdn`, `qmix` on the joint-as-agent face.

Built from TorchRL parts: `QValueModule` for the greedy action, `EGreedyModule` for exploration,
`DQNLoss` (double-DQN option) for dqn and iql, `QMixerLoss` (or its double-Q form,
`DoubleQMixerLoss`) with `VDNMixer`/`QMixer` (which sees the global `state()`) for vdn and qmix,
`SoftUpdate` or `HardUpdate` for the target networks.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.envs import EnvBase
from torchrl.modules import EGreedyModule, QValueModule
from torchrl.modules.models.multiagent import QMixer, VDNMixer
from torchrl.objectives import DQNLoss, HardUpdate, SoftUpdate, ValueEstimators
from torchrl.objectives.multiagent import QMixerLoss

from marl_arm.models import JointNetwork, SingleNetwork
from marl_arm.trainers.config import TrainConfig
from marl_arm.trainers.env_factory import GROUP, EnvKeys
from marl_arm.trainers.mixing_loss import DoubleQMixerLoss
from marl_arm.trainers.normalization import observation_statistics


class ValueAgent:
    """A Q-network, its exploration, loss and target updates.

    Attributes:
        policy: greedy `TensorDictModule` (observation -> action); what evaluation runs.
        collector_policy: `policy` followed by epsilon-greedy exploration.
        loss: the TorchRL loss module (it owns the Q-network, targets and mixer).
    """

    def __init__(self, config: TrainConfig, env: EnvBase, state_stats: tuple | None = None):
        self.config, self.keys = config, EnvKeys.of(env)
        input_stats = observation_statistics(state_stats, config)
        self.joint = config.spec.face == "joint"
        action_spec = env.full_action_spec_unbatched[self.keys.action]
        obs_shape = tuple(env.observation_spec_unbatched[self.keys.observation].shape)
        n_actions = action_spec.space.n
        prefix = (GROUP,) if self.joint else ()
        self.action_value_key = prefix + ("action_value",)
        self.chosen_value_key = prefix + ("chosen_action_value",)
        if self.joint:
            network = JointNetwork(config.model, obs_shape[1:], n_actions, config.num_joints,
                                   config.share_params, shared_image=True,
                                   input_stats=input_stats)
        else:
            network = SingleNetwork(config.model, obs_shape, n_actions, input_stats)
        q_module = TensorDictModule(network, in_keys=[self.keys.observation],
                                    out_keys=[self.action_value_key])
        value_module = QValueModule(
            action_value_key=self.action_value_key,
            out_keys=[self.keys.action, self.action_value_key, self.chosen_value_key],
            spec=env.full_action_spec_unbatched, action_space=None)
        self.policy = TensorDictSequential(q_module, value_module)
        self.exploration = EGreedyModule(
            env.full_action_spec_unbatched, eps_init=config.eps_start, eps_end=config.eps_end,
            annealing_num_steps=max(1, int(config.frames * config.eps_fraction)),
            action_key=self.keys.action)
        self.collector_policy = TensorDictSequential(self.policy, self.exploration)
        self.loss = self._make_loss(config, env)
        self.loss.make_value_estimator(ValueEstimators.TD0, gamma=config.gamma)
        if config.target_update_period:
            self.target_updater = HardUpdate(
                self.loss, value_network_update_interval=config.target_update_period)
        else:
            self.target_updater = SoftUpdate(self.loss, tau=config.tau)

    @property
    def _loss_function(self) -> str:
        return "smooth_l1" if self.config.huber else "l2"

    def _make_loss(self, config: TrainConfig, env: EnvBase):
        mixer = config.spec.mixer
        if mixer is None:
            loss = DQNLoss(self.policy, delay_value=True, double_dqn=config.double_dqn,
                           loss_function=self._loss_function,
                           action_space=env.full_action_spec_unbatched[self.keys.action])
            loss.set_keys(action=self.keys.action, value=self.chosen_value_key,
                          action_value=self.action_value_key, reward=self.keys.reward,
                          done=self.keys.done, terminated=self.keys.terminated)
            return loss
        if mixer == "vdn":
            mixer_net = TensorDictModule(VDNMixer(n_agents=config.num_joints, device="cpu"),
                                         in_keys=[self.chosen_value_key],
                                         out_keys=["chosen_action_value"])
        else:
            state_shape = tuple(env.observation_spec_unbatched["state"].shape)
            mixer_net = TensorDictModule(
                QMixer(state_shape=state_shape, mixing_embed_dim=32,
                       n_agents=config.num_joints, device="cpu"),
                in_keys=[self.chosen_value_key, "state"], out_keys=["chosen_action_value"])
        loss_class = DoubleQMixerLoss if config.double_dqn else QMixerLoss
        loss = loss_class(self.policy, mixer_net, delay_value=True,
                          loss_function=self._loss_function,
                          action_space=env.full_action_spec_unbatched[self.keys.action])
        loss.set_keys(action_value=self.action_value_key, local_value=self.chosen_value_key,
                      global_value="chosen_action_value", action=self.keys.action)
        return loss

    def prepare(self, batch: TensorDictBase) -> TensorDictBase:
        """Give mixing learners the team reward at the root, as `QMixerLoss` expects."""
        if self.config.spec.mixer is not None:
            batch.set(("next", "reward"), batch.get(("next",) + self.keys.reward).mean(-2))
        return batch

    def update(self, minibatch: TensorDictBase, optimizer: torch.optim.Optimizer) -> dict:
        """One gradient step on `minibatch`; returns the loss as a float."""
        losses = self.loss(minibatch)
        loss = losses["loss"]
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.loss.parameters(), 10.0)
        optimizer.step()
        self.target_updater.step()
        return {"loss": float(loss.detach())}

    def after_batch(self, frames: int) -> dict:
        """Anneal epsilon by the frames just collected; returns its value."""
        self.exploration.step(frames)
        return {"epsilon": float(self.exploration.eps)}

    def modules(self) -> dict:
        """Everything with state to checkpoint."""
        return {"loss": self.loss, "exploration": self.exploration}
