"""The mixing learners' double-Q target, checked by hand on a real rollout of the real env."""
from __future__ import annotations

import pytest
import torch

from marl_arm.models.standardize import STATISTICS
from marl_arm.trainers import TrainConfig
from marl_arm.trainers.faces import GROUP, make_env
from marl_arm.trainers.mixing_loss import DoubleQMixerLoss
from marl_arm.trainers.normalization import state_statistics


def _agent(config: TrainConfig):
    """The algorithm of `config` and its probe env (the caller closes it)."""
    env = make_env(config.face, config.env, seed=0)
    return config.algorithm_class(config, env, state_statistics(config)), env


def _q_values(loss, params, tensordict) -> torch.Tensor:
    """Every agent's Q-values `[B, n_agents, n_actions]` under `params`."""
    out = tensordict.clone(False)
    with torch.no_grad(), params.to_module(loss.local_value_network):
        loss.local_value_network(out)
    return out.get((GROUP, "action_value"))


@pytest.fixture(scope="module")
def vdn_batch(tmp_path_factory):
    config = TrainConfig.from_options(algo="vdn", frames=100, frames_per_batch=100,
                                      eval_every=100, max_cycles=10,
                                      out=str(tmp_path_factory.mktemp("run")))
    agent, env = _agent(config)
    torch.manual_seed(0)
    rollout = env.rollout(8, policy=agent.collector_policy, break_when_any_done=False)
    batch = agent.process_batch(rollout)
    env.close()
    batch.set(("next", "terminated"), torch.zeros_like(batch.get(("next", "terminated"))))
    batch.get(("next", "terminated"))[3] = True
    with torch.no_grad():  # target weights that disagree with the online network's
        targets = agent.loss.target_local_value_network_params
        for key, target in targets.items(True, True):
            if key[-1] not in STATISTICS:  # (the standardisation's are shared, see trainer)
                target.add_(0.5 * torch.randn_like(target))
    return config, agent, batch


def test_vdn_and_qmix_use_double_q_targets_by_default(vdn_batch, tmp_path):
    config, agent, _ = vdn_batch
    assert config.algorithm.double_dqn and isinstance(agent.loss, DoubleQMixerLoss)
    qmix = config.replace(algo="qmix", out=str(tmp_path))
    for changes, double in (({}, True), ({"double_dqn": False}, False)):
        qmix_agent, env = _agent(qmix.replace(**changes))
        assert isinstance(qmix_agent.loss, DoubleQMixerLoss) == double
        env.close()


def test_the_target_evaluates_the_online_greedy_actions_with_the_target_network(vdn_batch):
    config, agent, batch = vdn_batch
    loss = agent.loss
    following = batch.get("next")
    online = _q_values(loss, loss.local_value_network_params, following)
    target = _q_values(loss, loss.target_local_value_network_params, following)
    reward = following.get("reward").squeeze(-1)
    alive = (~following.get("terminated").squeeze(-1)).float()
    chosen = target.gather(-1, online.argmax(-1, keepdim=True)).squeeze(-1).sum(-1)  # VDN: sum
    expected = reward + config.gamma * alive * chosen
    assert torch.allclose(loss.td_target(batch), expected, atol=1e-6)
    assert expected[3] == pytest.approx(float(reward[3]))  # no bootstrap past a termination
    plain_max = reward + config.gamma * alive * target.max(-1).values.sum(-1)
    assert not torch.allclose(plain_max, expected)  # the test tells double Q from plain max
    assert torch.isfinite(loss(batch)["loss"])



def test_qmix_starts_without_a_state_dependent_bias(tmp_path):
    """At initialisation the team's value of zero agent values is zero in every state, and each
    agent's value still reaches it (the mixer's weights are not zero)."""
    config = TrainConfig.from_options(algo="qmix", frames=100, frames_per_batch=100,
                                      eval_every=100, max_cycles=10, out=str(tmp_path))
    agent, env = _agent(config)
    rollout = env.rollout(8, policy=agent.collector_policy, break_when_any_done=False)
    env.close()
    loss = agent.loss
    values = torch.zeros(8, config.env.num_joints, 1, requires_grad=True)
    with loss.mixer_network_params.to_module(loss.mixer_network):
        team = loss.mixer_network.module(values, rollout.get("state"))
    assert torch.equal(team, torch.zeros_like(team))
    (slopes,) = torch.autograd.grad(team.sum(), values)
    assert (slopes > 0).all()
