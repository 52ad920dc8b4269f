"""Adding an algorithm is one class and one registry entry: one defined here trains through
the real `marl-arm train` command line, with an option of its own."""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass

import pytest
from torchrl.objectives import DQNLoss

from marl_arm.cli import main as cli_main
from marl_arm.trainers import ALGORITHMS, register_algorithm
from marl_arm.trainers.algorithms.base import option
from marl_arm.trainers.algorithms.q_learning import QLearning, QLearningConfig
from marl_arm.trainers.metrics import read_metrics


@dataclass(frozen=True)
class ScaledRewardConfig(QLearningConfig):
    reward_scale: float = option(1.0, "factor on every reward before learning")


class ScaledRewardDQN(QLearning):
    """DQN without double-Q targets that learns from scaled rewards."""

    name = "scaled-dqn"
    config_class = ScaledRewardConfig
    face = "single"
    batches_seen = 0

    def make_loss(self, env):
        loss = DQNLoss(self.policy, delay_value=True, double_dqn=False,
                       action_space=env.full_action_spec_unbatched[self.keys.action])
        loss.set_keys(action_value=self.action_value_key, value=self.chosen_value_key)
        return loss

    def process_batch(self, batch):
        type(self).batches_seen += 1
        batch = super().process_batch(batch)
        batch.set(("next", "reward"), batch.get(("next", "reward"))
                  * self.config.algorithm.reward_scale)
        return batch


@pytest.fixture
def registered():
    register_algorithm(ScaledRewardDQN)
    yield ScaledRewardDQN
    del ALGORITHMS[ScaledRewardDQN.name]


def test_a_registered_algorithm_trains_through_the_cli(tmp_path, registered, capsys):
    out = str(tmp_path / "run")
    cli_main(["train", "--algo", "scaled-dqn", "--reward-scale", "2.5", "--frames", "200",
              "--frames-per-batch", "100", "--eval-every", "200", "--eval-episodes", "2",
              "--batch-size", "32", "--updates-per-batch", "2", "--max-cycles", "10",
              "--out", out])
    saved = json.load(open(os.path.join(out, "config.json")))
    assert saved["algo"] == "scaled-dqn" and saved["algorithm"]["reward_scale"] == 2.5
    train = [r for r in read_metrics(out) if r["kind"] == "train"]
    assert [r["frames"] for r in train] == [100, 200]
    assert all(math.isfinite(r["loss"]) for r in train)
    assert registered.batches_seen == 2
    assert "over 2 episodes" in capsys.readouterr().out


def test_its_option_is_refused_for_another_algorithm(tmp_path, registered, capsys):
    with pytest.raises(SystemExit):
        cli_main(["train", "--algo", "dqn", "--reward-scale", "2", "--out", str(tmp_path)])
    assert "reward_scale is not an option of 'dqn' (it belongs to scaled-dqn)" in \
        capsys.readouterr().err


@pytest.mark.parametrize("face,match", [("joint", "already registered"), ("arm", "face")])
def test_a_taken_name_or_unknown_face_is_refused(face, match):
    bad = type("Bad", (ScaledRewardDQN,), {"name": "dqn" if face == "joint" else "bad",
                                           "face": face})
    with pytest.raises(ValueError, match=match):
        register_algorithm(bad)
