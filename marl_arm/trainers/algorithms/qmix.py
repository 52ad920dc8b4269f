"""`qmix`: monotonic mixing of the joints' values by TorchRL's `QMixer`, whose hypernetworks
read the global `state()`; otherwise as `vdn`.

The mixer's state-dependent biases (the hidden layer's `hyper_b_1` and the output's `V(s)`)
start at zero, so that at first the team's value is the agents' values mixed, as in VDN, not a
random function of the state of about +-1 that the first updates must undo (the seeds whose
initial bias was positive never learned: `docs/decisions.md`).
"""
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

    def __post_init__(self):
        super().__post_init__()
        check_positive_int("mixing_embed_dim", self.mixing_embed_dim)


class QMIX(VDN):
    """VDN with a state-conditioned monotonic mixer."""

    name = "qmix"
    config_class = QMIXConfig
    needs_state = True

    def make_mixer(self, env: EnvBase) -> TensorDictModule:
        state_shape = tuple(env.observation_spec_unbatched["state"].shape)
        mixer = QMixer(state_shape=state_shape,
                       mixing_embed_dim=self.config.algorithm.mixing_embed_dim,
                       n_agents=self.config.env.num_joints, device="cpu")
        for layer in (mixer.hyper_b_1, mixer.V[-1]):  # no state-dependent bias at the start
            torch.nn.init.zeros_(layer.weight)
            torch.nn.init.zeros_(layer.bias)
        return TensorDictModule(mixer, in_keys=[self.chosen_value_key, "state"],
                                out_keys=["chosen_action_value"])
