"""`qmix`: monotonic mixing of the joints' values by TorchRL's `QMixer`, whose hypernetworks
read the global `state()`, standardised as every other network's state input is; otherwise as
`vdn`."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict.nn import TensorDictModule
from torchrl.envs import EnvBase
from torchrl.modules.models.multiagent import QMixer

from marl_arm.models.encoders import Standardize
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


class StandardizedQMixer(QMixer):
    """TorchRL's `QMixer` whose hypernetworks read `(state - mean) / std`.

    The raw state mixes centimetre offsets with radians (`trainers.normalization`); the agents'
    networks and MAPPO's critic read it standardised, and so does this mixer.
    """

    def __init__(self, state_stats: tuple[torch.Tensor, torch.Tensor] | None, **qmixer_kwargs):
        if state_stats is None:
            raise ValueError("qmix's mixer reads state() standardised: it needs state_stats "
                             "(mean, std), got None")
        super().__init__(**qmixer_kwargs)
        self.standardize = Standardize(*state_stats)

    def mix(self, chosen_action_value: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        return super().mix(chosen_action_value, self.standardize(state))


class QMIX(VDN):
    """VDN with a state-conditioned monotonic mixer."""

    name = "qmix"
    config_class = QMIXConfig
    needs_state = True

    def make_mixer(self, env: EnvBase) -> TensorDictModule:
        state_shape = tuple(env.observation_spec_unbatched["state"].shape)
        mixer = StandardizedQMixer(self.state_stats, state_shape=state_shape,
                                   mixing_embed_dim=self.config.algorithm.mixing_embed_dim,
                                   n_agents=self.config.env.num_joints, device="cpu")
        return TensorDictModule(mixer, in_keys=[self.chosen_value_key, "state"],
                                out_keys=["chosen_action_value"])
