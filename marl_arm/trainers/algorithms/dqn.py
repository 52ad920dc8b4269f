"""`dqn`: one agent for the whole arm on `Discrete(n**m)`, TorchRL's `DQNLoss` (double-Q
targets by default), the paper's learner."""
from __future__ import annotations

from torchrl.envs import EnvBase
from torchrl.objectives import DQNLoss

from marl_arm.trainers.algorithms.q_learning import QLearning, QLearningConfig


class DQN(QLearning):
    """Deep Q-learning on the single face."""

    name = "dqn"
    config_class = QLearningConfig
    face = "single"

    def make_loss(self, env: EnvBase) -> DQNLoss:
        loss = DQNLoss(self.policy, delay_value=True, double_dqn=self.config.algorithm.double_dqn,
                       loss_function=self.loss_function,
                       action_space=env.full_action_spec_unbatched[self.keys.action])
        loss.set_keys(action=self.keys.action, value=self.chosen_value_key,
                      action_value=self.action_value_key, reward=self.keys.reward,
                      done=self.keys.done, terminated=self.keys.terminated)
        return loss
