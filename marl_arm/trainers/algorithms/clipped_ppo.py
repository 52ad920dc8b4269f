"""The PPO family (`ppo`, `ippo`, `mappo`): what its members share.

TorchRL's `ClipPPOLoss` with GAE, computed over each whole collected batch before it is split
into minibatches for `epochs` passes. The vector face's `MultiDiscrete` action is one
categorical per joint (their log-probabilities summed); continuous actions use a `TanhNormal`.
Members supply the critic (`make_critic`). On images an `ObjectProbe` can train the actor's
encoder beside the loss (`object_probe`).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.envs import EnvBase
from torchrl.modules import ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import ClipPPOLoss, ValueEstimators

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
from marl_arm.trainers.normalization import observation_statistics, proprio_statistics
from marl_arm.trainers.object_probe import OBJECT_PROBE_HELP, object_probe_term

GRADIENT_CLIP_NORM = 1.0


@dataclass(frozen=True)
class PPOConfig(AlgorithmConfig):
    """The options of every PPO learner."""

    ppo_epochs: int = option(4, "passes over each collected batch")
    clip_epsilon: float = option(0.2, "clipping of the probability ratio")
    entropy_coef: float = option(0.01, "entropy bonus")
    gae_lambda: float = option(0.95, "GAE lambda")
    augment_pad: int = option(0, AUGMENT_PAD_HELP)
    object_probe: float = option(0.0, OBJECT_PROBE_HELP)

    def __post_init__(self):
        check_positive_int("ppo_epochs", self.ppo_epochs)
        check_non_negative("object_probe", self.object_probe)
        check_non_negative_int("augment_pad", self.augment_pad)
        check_unit_interval("clip_epsilon", self.clip_epsilon)
        check_unit_interval("entropy_coef", self.entropy_coef, allow_zero=True)
        check_unit_interval("gae_lambda", self.gae_lambda)


@dataclass(frozen=True)
class JointPPOConfig(PPOConfig):
    """A PPO learner with one agent per joint."""

    share_params: bool = option(True, "one network for all joints (told apart by their ids)")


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


class _LocScale(nn.Sequential):
    """A network's outputs split into a Normal's loc and positive scale. A `Sequential` of the
    two, so that its parameters keep the names of checkpoints written before the network could
    take the proprioception as a second input."""

    def __init__(self, net: nn.Module):
        super().__init__(net, NormalParamExtractor())

    def forward(self, *inputs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self[1](self[0](*inputs))


class _Reshape(nn.Module):
    def __init__(self, net: nn.Module, shape: tuple[int, ...]):
        super().__init__()
        self.net, self.shape = net, shape

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        out = self.net(*inputs)
        return out.reshape(*out.shape[:-1], *self.shape)


class ClippedPPO(Algorithm):
    """The shared parts of a PPO learner; members define `name`, `face`, `config_class` and
    `make_critic`.

    Attributes (besides `Algorithm`'s):
        critic: the value `TensorDictModule` (`make_critic`).
        value_key: where the critic writes its value, `[*B, 1]` (or `[*B, m, 1]` per joint).
        state_stats: (mean, std) of `state()`, or None.
        probe: the `ObjectProbeTerm` on the actor's encoder (`object_probe`), or None.
    """

    on_policy = True
    supports_continuous = True

    def __init__(self, config, env: EnvBase, state_stats: tuple | None):
        super().__init__(config, env, state_stats)
        self.keys = EnvKeys.of(env)
        self.proprio_stats = proprio_statistics(state_stats, config)
        joint = self.face == "joint"
        prefix = (GROUP,) if joint else ()
        self.policy = self._make_actor(env, observation_statistics(state_stats, config))
        self.collector_policy = self.policy
        self.value_key = prefix + ("state_value",)
        self.critic = self.make_critic(env, observation_statistics(state_stats, config))
        options = config.algorithm
        self.loss = ClipPPOLoss(self.policy, self.critic, clip_epsilon=options.clip_epsilon,
                                entropy_coeff=options.entropy_coef, normalize_advantage=True,
                                normalize_advantage_exclude_dims=(-2,) if joint else ())
        self.loss.set_keys(action=self.keys.action, reward=self.keys.reward,
                           done=self.keys.done, terminated=self.keys.terminated,
                           value=self.value_key, advantage=prefix + ("advantage",),
                           value_target=prefix + ("value_target",),
                           sample_log_prob=self.keys.action[:-1] + ("action_log_prob",)
                           if joint else "action_log_prob")
        self.loss.make_value_estimator(ValueEstimators.GAE, gamma=config.gamma,
                                       lmbda=options.gae_lambda)
        self.probe = object_probe_term(self.loss, self.policy, config)

    def standardized_networks(self) -> list[nn.Module]:
        return [self.policy, self.critic]

    def agent_observation_shape(self, env: EnvBase) -> tuple[int, ...]:
        """One agent's observation shape (the whole observation on the single-agent faces)."""
        shape = tuple(env.observation_spec_unbatched[self.keys.observation].shape)
        return shape[1:] if self.face == "joint" else shape

    def network(self, env: EnvBase, outputs: int, input_stats) -> nn.Module:
        """The face's network with `outputs` per agent: (..., outputs) or (..., m, outputs)."""
        return face_network(self.config, self.face, self.agent_observation_shape(env), outputs,
                            input_stats, self.proprio_stats)

    def _make_actor(self, env: EnvBase, input_stats) -> ProbabilisticActor:
        joint, m = self.face == "joint", self.config.env.num_joints
        prefix = (GROUP,) if joint else ()
        per_agent = 1 if joint else m
        n = env.full_action_spec_unbatched[self.keys.action].space.n \
            if not self.config.env.continuous else None
        if self.config.env.continuous:
            outputs, out_keys = 2 * per_agent, [prefix + ("loc",), prefix + ("scale",)]
            body = _LocScale(self.network(env, outputs, input_stats))
            distribution, kwargs = TanhNormal, {"low": -1.0, "high": 1.0}
            in_keys = out_keys
        else:
            out_keys = [prefix + ("logits",)]
            body = self.network(env, per_agent * n, input_stats)
            body = body if joint else _Reshape(body, (m, n))
            distribution = torch.distributions.Categorical if joint else FactoredCategorical
            kwargs, in_keys = {}, {"logits": out_keys[0]}
        return ProbabilisticActor(
            TensorDictModule(body, in_keys=self.keys.inputs, out_keys=out_keys),
            in_keys=in_keys, out_keys=[self.keys.action], spec=env.full_action_spec_unbatched,
            distribution_class=distribution, distribution_kwargs=kwargs, return_log_prob=True)

    def make_critic(self, env: EnvBase, input_stats) -> ValueOperator:
        """The critic: by default the actor's kind of network on the agent's observation."""
        return ValueOperator(self.network(env, 1, input_stats),
                             in_keys=self.keys.inputs, out_keys=[self.value_key])

    def process_batch(self, batch: TensorDictBase) -> TensorDictBase:
        """Advantages and value targets of the whole batch (GAE), before it is split."""
        with torch.no_grad():
            self.loss.value_estimator(batch, params=self.loss.critic_network_params,
                                      target_params=self.loss.target_critic_network_params)
        return batch

    def learn(self, data: TensorDictBase, optimizer: torch.optim.Optimizer) -> list[float]:
        """`ppo_epochs` passes over `data` in shuffled minibatches of `batch_size`. With
        `augment_pad`, the policy's parameters as the batch left them are kept for the ratio's
        old policy (`update`)."""
        config, losses = self.config, []
        old_policy = (self.loss.actor_network_params.detach().clone()
                      if config.algorithm.augment_pad else None)
        for _ in range(config.algorithm.ppo_epochs):
            for index in torch.randperm(len(data)).split(config.batch_size):
                losses.append(self.update(data[index].to(config.device), optimizer, old_policy))
        return losses

    def update(self, minibatch: TensorDictBase, optimizer: torch.optim.Optimizer,
               old_policy: TensorDictBase | None = None) -> float:
        """One step of the clipped objective, the critic and the entropy bonus, on shifted
        images with `augment_pad` (the advantages stay those of the unshifted batch).

        The ratio's old log-probabilities are then those of `old_policy` (the actor's
        parameters before this batch's first step) on the same shifted images: the collected
        ones are of the unshifted images, so their ratio to the new policy's on a shifted one
        is not 1 even before a step, and the clip would act on the shift, not on the update
        (DrAC, Raileanu et al., 2021)."""
        minibatch = shift_observations(minibatch, self.keys.observation,
                                       self.config.algorithm.augment_pad,
                                       shared_image=self.face == "joint")
        if old_policy is not None:
            minibatch.set(self.loss.tensor_keys.sample_log_prob,
                          self._log_prob(minibatch, old_policy))
        losses = self.loss(minibatch)
        loss = losses["loss_objective"] + losses["loss_critic"] + losses["loss_entropy"]
        if self.probe is not None:
            loss = loss + self.probe(minibatch)
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.loss.parameters(), GRADIENT_CLIP_NORM)
        optimizer.step()
        return float(loss.detach())

    def _log_prob(self, minibatch: TensorDictBase, params: TensorDictBase) -> torch.Tensor:
        """The log-probability of the minibatch's actions under the actor with `params`, shaped
        as the collected one: (B,) on the single-agent faces, (B, m) on the joint face."""
        actor = self.loss.actor_network
        with torch.no_grad(), params.to_module(actor):
            return actor.get_dist(minibatch).log_prob(minibatch[self.keys.action])

    def after_batch(self, frames: int) -> dict:
        """The probe's error over the batch's updates, cm (nothing without the probe)."""
        return self.probe.logged() if self.probe is not None else {}
