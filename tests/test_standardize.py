"""The running standardisation of state inputs: its statistics, when they change, and a real
training run's networks following the observations they collected."""
import pytest
import torch
from torch import nn

from marl_arm.models.standardize import Standardize, observing
from marl_arm.trainers import TrainConfig, Trainer


def test_update_gives_the_statistics_of_every_observation_seen():
    generator = torch.Generator().manual_seed(0)
    prior = torch.randn(600, 5, generator=generator) * 2 + 1
    standardize = Standardize(prior.mean(0), prior.std(0, unbiased=False), count=600)
    later = [torch.randn(300, 5, generator=generator) * 0.5 - 3,
             torch.randn(7, 2, 5, generator=generator)]  # (..., D): leading dims flattened
    for batch in later:
        standardize.update(batch)
    seen = torch.cat([prior, *(b.reshape(-1, 5) for b in later)])
    assert standardize.count.item() == 914
    torch.testing.assert_close(standardize.mean, seen.mean(0))
    torch.testing.assert_close(standardize.var, seen.var(0, unbiased=False))


def test_the_floor_bounds_a_dimension_that_never_moves():
    standardize = Standardize(torch.zeros(2), torch.tensor([1e-4, 1.0]), floor=0.05)
    assert standardize(torch.tensor([0.04, 0.5])).tolist() == pytest.approx([0.8, 0.5])


def test_only_forward_passes_while_observing_change_the_statistics():
    standardize = Standardize(torch.zeros(3), torch.ones(3), count=10)
    shared_twice = nn.ModuleList([nn.Sequential(standardize), nn.Sequential(standardize)])
    x = torch.full((4, 3), 2.0)
    standardize(x)
    assert standardize.count.item() == 10
    with observing(shared_twice, shared_twice[0]):  # one module, found three times
        standardize(x)
    assert standardize.count.item() == 14 and not standardize.observing
    standardize(x)
    assert standardize.count.item() == 14


@pytest.mark.parametrize("algo", ["dqn", "ppo", "mappo"])
def test_training_networks_follow_the_observations_they_collected(tmp_path, algo):
    """After 400 frames every online standardisation has counted them (the rollout's 600
    first; each of m agents' observations on the joint face), the loss's functional copies
    share them and the DQN target reads the same statistics with its own older weights."""
    config = TrainConfig.from_options(algo=algo, frames=400, frames_per_batch=200,
                                      eval_every=400, eval_episodes=1, out=str(tmp_path / "r"))
    trainer = Trainer(config)
    trainer.run()
    counts = {name: value.item() for name, value in trainer.agent.loss.state_dict().items()
              if name.endswith(".count")}
    agents = config.env.num_joints if algo == "mappo" else 1
    online = {name: count for name, count in counts.items() if "target" not in name}
    expected = {"dqn": [600 + 400], "ppo": [1000, 1000], "mappo": [600 + 400 * agents, 1000]}
    assert sorted(online.values()) == sorted(expected[algo]), counts
    state = trainer.agent.loss.state_dict()
    for name in state:
        if name.startswith("target_value_network_params"):
            online = state[name.removeprefix("target_")]
            same = torch.equal(state[name], online)
            assert same if name.endswith((".mean", ".var", ".count")) else not same, name
