"""PPO agents: `ppo` on the vector face, `ippo` and `mappo` on the joint-as-agent face.

`ClipPPOLoss` with GAE. The vector face's `MultiDiscrete` action is one categorical per joint
(their log-probabilities summed); continuous actions use a `TanhNormal`. IPPO's critic sees each
agent's observation; MAPPO's sees the global `state()` and gives every agent that value.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.envs import EnvBase
from torchrl.modules import ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import ClipPPOLoss, ValueEstimators

from marl_arm.models import JointNetwork, SingleNetwork
from marl_arm.trainers.config import TrainConfig
from marl_arm.trainers.env_factory import GROUP, EnvKeys
from marl_arm.trainers.normalization import observation_statistics


class FactoredCategorical(torch.distributions.Independent):
    """Independent categoricals over the last-but-one dimension: logits (..., m, n) -> (..., m)."""

    def __init__(self, logits: torch.Tensor):
        super().__init__(torch.distributions.Categorical(logits=logits), 1)

    @property
    def mode(self) -> torch.Tensor:
        return self.base_dist.logits.argmax(-1)

    @property
    def deterministic_sample(self) -> torch.Tensor:
        return self.mode


class _Reshape(nn.Module):
    def __init__(self, net: nn.Module, shape: tuple[int, ...]):
        super().__init__()
        self.net, self.shape = net, shape

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.net(x)
        return out.reshape(*out.shape[:-1], *self.shape)


class _BroadcastToAgents(nn.Module):
    """A value of the global state, (..., 1), given to each of `n_agents`: (..., m, 1)."""

    def __init__(self, net: nn.Module, n_agents: int):
        super().__init__()
        self.net, self.n_agents = net, n_agents

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        value = self.net(state).unsqueeze(-2)
        return value.expand(*value.shape[:-2], self.n_agents, 1)


class PolicyAgent:
    """An actor, a critic and their PPO loss.

    Attributes:
        policy: the `ProbabilisticActor`; evaluation runs it in deterministic mode.
        collector_policy: the same actor, sampling.
        loss: `ClipPPOLoss` (it owns actor and critic parameters).
    """

    def __init__(self, config: TrainConfig, env: EnvBase, state_stats: tuple | None = None):
        self.config, self.keys = config, EnvKeys.of(env)
        self.state_stats = state_stats
        input_stats = observation_statistics(state_stats, config)
        self.joint = config.spec.face == "joint"
        prefix = (GROUP,) if self.joint else ()
        action_spec = env.full_action_spec_unbatched[self.keys.action]
        obs_shape = tuple(env.observation_spec_unbatched[self.keys.observation].shape)
        agent_obs = obs_shape[1:] if self.joint else obs_shape
        m = config.num_joints
        per_agent = 1 if self.joint else m
        if config.continuous:
            outputs, out_keys = 2 * per_agent, [prefix + ("loc",), prefix + ("scale",)]
        else:
            outputs, out_keys = per_agent * action_spec.space.n, [prefix + ("logits",)]
        if self.joint:
            body = JointNetwork(config.model, agent_obs, outputs, m, config.share_params, True,
                                input_stats)
        else:
            body = SingleNetwork(config.model, agent_obs, outputs, input_stats)
        if config.continuous:
            body = nn.Sequential(body, NormalParamExtractor())
            distribution, kwargs = TanhNormal, {"low": -1.0, "high": 1.0}
        else:
            body = body if self.joint else _Reshape(body, (m, action_spec.space.n))
            distribution = torch.distributions.Categorical if self.joint else FactoredCategorical
            kwargs = {}
        self.policy = ProbabilisticActor(
            TensorDictModule(body, in_keys=[self.keys.observation], out_keys=out_keys),
            in_keys=out_keys if config.continuous else {"logits": out_keys[0]},
            out_keys=[self.keys.action], spec=env.full_action_spec_unbatched,
            distribution_class=distribution, distribution_kwargs=kwargs, return_log_prob=True)
        self.collector_policy = self.policy
        self.value_key = prefix + ("state_value",)
        critic = self._make_critic(config, env, agent_obs, input_stats)
        self.loss = ClipPPOLoss(self.policy, critic, clip_epsilon=config.clip_epsilon,
                                entropy_coeff=config.entropy_coef, normalize_advantage=True,
                                normalize_advantage_exclude_dims=(-2,) if self.joint else ())
        self.loss.set_keys(action=self.keys.action, reward=self.keys.reward,
                           done=self.keys.done, terminated=self.keys.terminated,
                           value=self.value_key, advantage=prefix + ("advantage",),
                           value_target=prefix + ("value_target",),
                           sample_log_prob=self.keys.action[:-1] + ("action_log_prob",)
                           if self.joint else "action_log_prob")
        self.loss.make_value_estimator(ValueEstimators.GAE, gamma=config.gamma,
                                       lmbda=config.gae_lambda)

    def _make_critic(self, config: TrainConfig, env: EnvBase, agent_obs,
                     input_stats) -> ValueOperator:
        if not self.joint:
            return ValueOperator(SingleNetwork(config.model, agent_obs, 1, input_stats),
                                 in_keys=[self.keys.observation], out_keys=[self.value_key])
        if config.spec.centralised_critic:
            state_shape = tuple(env.observation_spec_unbatched["state"].shape)
            critic = SingleNetwork("mlp", state_shape, 1, self.state_stats)
            return ValueOperator(_BroadcastToAgents(critic, config.num_joints),
                                 in_keys=["state"], out_keys=[self.value_key])
        return ValueOperator(JointNetwork(config.model, agent_obs, 1, config.num_joints,
                                          config.share_params, True, input_stats),
                             in_keys=[self.keys.observation], out_keys=[self.value_key])

    def prepare(self, batch: TensorDictBase) -> TensorDictBase:
        """Advantages and value targets of the whole batch (GAE), before it is split."""
        with torch.no_grad():
            self.loss.value_estimator(batch, params=self.loss.critic_network_params,
                                      target_params=self.loss.target_critic_network_params)
        return batch

    def update(self, minibatch: TensorDictBase, optimizer: torch.optim.Optimizer) -> dict:
        """One gradient step of the clipped objective, the critic and the entropy bonus."""
        losses = self.loss(minibatch)
        loss = losses["loss_objective"] + losses["loss_critic"] + losses["loss_entropy"]
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.loss.parameters(), 1.0)
        optimizer.step()
        return {"loss": float(loss.detach())}

    def after_batch(self, frames: int) -> dict:
        return {}

    def modules(self) -> dict:
        return {"loss": self.loss}
