"""`qmix`: monotonic mixing of the joints' values by TorchRL's `QMixer`, whose hypernetworks
read the global `state()`; otherwise as `vdn`."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict.nn import TensorDictModule
from torchrl.envs import EnvBase
from torchrl.modules.models.multiagent import QMixer

from marl_arm.trainers.algorithms.base import check_positive_int, option
from marl_arm.trainers.algorithms.q_learning import JointQLearningConfig
from marl_arm.trainers.algorithms.vdn import VDN


@dataclass(frozen=True)
class QMIXConfig(JointQLearningConfig):
    """QMIX's options."""

    mixing_embed_dim: int = option(32, "width of the mixing network")
    state_bias: bool = option(True, "the mixer's state-dependent bias V(s) (off: the team's "
                                    "value comes through the agents' values only)")

    def __post_init__(self):
        super().__post_init__()
        check_positive_int("mixing_embed_dim", self.mixing_embed_dim)


class QMixerWithoutStateBias(QMixer):
    """TorchRL's `QMixer` less its state-dependent bias `V(s)`.

    With the bias, a failing seed's TD loss falls to about 0.001 while its success stays 0: the
    state alone predicts the shaped return, `V(s)` explains it and the monotonic weights on
    the agents' values shrink (decisions.md). Without it the team's value has to come through
    the agents' values. The output subtracts `V(s)` back out of TorchRL's, so `V` gets no
    gradient and the parameters keep TorchRL's names.
    """

    def mix(self, chosen_action_value: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        bias = self.V(state.reshape(-1, self.state_dim)).reshape(*chosen_action_value.shape[:-2], 1)
        return super().mix(chosen_action_value, state) - bias


class QMIX(VDN):
    """VDN with a state-conditioned monotonic mixer."""

    name = "qmix"
    config_class = QMIXConfig
    needs_state = True

    def make_mixer(self, env: EnvBase) -> TensorDictModule:
        state_shape = tuple(env.observation_spec_unbatched["state"].shape)
        mixer_class = QMixer if self.config.algorithm.state_bias else QMixerWithoutStateBias
        mixer = mixer_class(state_shape=state_shape,
                            mixing_embed_dim=self.config.algorithm.mixing_embed_dim,
                            n_agents=self.config.env.num_joints, device="cpu")
        return TensorDictModule(mixer, in_keys=[self.chosen_value_key, "state"],
                                out_keys=["chosen_action_value"])
