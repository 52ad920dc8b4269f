"""`vdn`: value decomposition, `Q_tot = sum_k Q_k`, learned from the team reward with
`DoubleQMixerLoss` (or TorchRL's `QMixerLoss` without double-Q) and TorchRL's `VDNMixer`."""
from __future__ import annotations

from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl.envs import EnvBase
from torchrl.modules.models.multiagent import VDNMixer
from torchrl.objectives.multiagent import QMixerLoss

from marl_arm.trainers.algorithms.q_learning import JointQLearningConfig, QLearning
from marl_arm.trainers.mixing_loss import DoubleQMixerLoss


class VDN(QLearning):
    """Q-learning of the joints' summed values."""

    name = "vdn"
    config_class = JointQLearningConfig
    face = "joint"

    def make_mixer(self, env: EnvBase) -> TensorDictModule:
        """The chosen local values `[*B, m, 1]` -> the team's `chosen_action_value`."""
        return TensorDictModule(VDNMixer(n_agents=self.config.env.num_joints, device="cpu"),
                                in_keys=[self.chosen_value_key],
                                out_keys=["chosen_action_value"])

    def make_loss(self, env: EnvBase) -> QMixerLoss:
        options = self.config.algorithm
        if options.prioritized and not options.double_dqn:
            raise ValueError(f"prioritized replay with {self.name} needs double_dqn (TorchRL's "
                             f"QMixerLoss, its loss without double-Q, ignores the importance "
                             f"weights)")
        loss_class = DoubleQMixerLoss if options.double_dqn else QMixerLoss
        loss = loss_class(self.policy, self.make_mixer(env), delay_value=True,
                          loss_function=self.loss_function,
                          action_space=env.full_action_spec_unbatched[self.keys.action])
        loss.set_keys(action_value=self.action_value_key, local_value=self.chosen_value_key,
                      global_value="chosen_action_value", action=self.keys.action)
        return loss

    def process_batch(self, batch: TensorDictBase) -> TensorDictBase:
        """n-step transitions (`QLearning`'s), then the team reward at the root, as
        `QMixerLoss` expects."""
        batch = super().process_batch(batch)
        batch.set(("next", "reward"), batch.get(("next",) + self.keys.reward).mean(-2))
        return batch
