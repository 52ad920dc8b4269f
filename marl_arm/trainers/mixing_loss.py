"""`QMixerLoss` with double Q-learning targets, for `vdn` and `qmix`.

TorchRL's `QMixerLoss` bootstraps from the target networks' own greedy actions: every agent's
`max` over its target Q-values, summed (VDN) or mixed (QMIX). The maxima's positive noise adds up
over the agents, and on this task it fed on itself: a QMIX policy stuck at a joint limit, truly
worth about -0.2, valued its state at 14. Double Q-learning (van Hasselt et al., 2016; pymarl's
QMIX default) picks each agent's next action with the online network and evaluates it with the
target network, which reduces that bias.

Shapes: `action_value` is `[*B, n_agents, n_actions]`, the chosen local values
`[*B, n_agents, 1]`, the mixed value and the TD target `[*B]`. A minibatch of prioritized replay
carries its importance weights (`priority_weight`, `[*B]`); the loss is then their weighted
mean, as TorchRL's `DQNLoss` takes it (TorchRL's `QMixerLoss` ignores them).
"""
from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.objectives.multiagent import QMixerLoss
from torchrl.objectives.utils import distance_loss


class DoubleQMixerLoss(QMixerLoss):
    """`QMixerLoss` whose TD target is `r + gamma**k * (1 - terminated) * Q_tot'(s', a*)`, with
    `a*` each agent's greedy action under the online network, `Q_tot'` the target networks
    (local values and mixer) evaluated at `a*`, and `k` the transition's `steps_to_next_obs`
    (1 where it has none)."""

    def _local_values(self, tensordict: TensorDictBase, params) -> TensorDictBase:
        """`tensordict` (a shallow copy) with every agent's Q-values under `params`."""
        out = tensordict.clone(False)
        with params.to_module(self.local_value_network, preserve_module_state=False):
            self.local_value_network(out)
        return out

    def _mixed(self, tensordict: TensorDictBase, actions: torch.Tensor, params) -> torch.Tensor:
        """The mixer's `[*B]` value of the agents' Q-values at `actions` (`[*B, n_agents]`)."""
        values = tensordict.get(self.tensor_keys.action_value)
        tensordict.set(self.tensor_keys.local_value, values.gather(-1, actions.unsqueeze(-1)))
        with params.to_module(self.mixer_network, preserve_module_state=False):
            self.mixer_network(tensordict)
        return tensordict.get(self.tensor_keys.global_value).squeeze(-1)

    def td_target(self, tensordict: TensorDictBase) -> torch.Tensor:
        """The double-Q TD target of each transition, `[*B]`."""
        keys = self.tensor_keys
        with torch.no_grad():
            following = tensordict.get("next")
            online = self._local_values(following, self.local_value_network_params)
            greedy = online.get(keys.action_value).argmax(-1)
            target = self._local_values(following, self.target_local_value_network_params)
            next_value = self._mixed(target, greedy, self.target_mixer_network_params)
            reward = following.get(keys.reward).reshape(next_value.shape)
            terminated = following.get(keys.terminated).reshape(next_value.shape)
            gamma = self.value_estimator.gamma
            # An n-step transition (`trainers/n_step.py`) bootstraps k steps ahead: gamma**k.
            steps = tensordict.get(self.value_estimator.tensor_keys.steps_to_next_obs, None)
            if steps is not None:
                gamma = gamma ** steps.reshape(next_value.shape)
            return reward + gamma * (~terminated).to(reward) * next_value

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        predicted = self._local_values(tensordict, self.local_value_network_params)
        actions = tensordict.get(self.tensor_keys.action).long()  # [*B, n_agents] (or [..., 1])
        if actions.dim() == predicted.get(self.tensor_keys.action_value).dim():
            actions = actions.squeeze(-1)
        value = self._mixed(predicted, actions, self.mixer_network_params)
        target = self.td_target(tensordict)
        tensordict.set(self.tensor_keys.priority, (value - target).detach().pow(2).unsqueeze(-1))
        loss = distance_loss(value, target, self.loss_function)
        weights = tensordict.get("priority_weight", None)
        if weights is not None:
            weights = weights.reshape(loss.shape)
            return TensorDict({"loss": (loss * weights).sum() / weights.sum()}, [])
        return TensorDict({"loss": loss.mean()}, [])
