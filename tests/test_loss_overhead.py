"""`benchmarks/loss_overhead.py` times the learner's update against plain torch doing the same
update: the same arithmetic, or the comparison means nothing."""
from __future__ import annotations

import os
import sys

import pytest
import torch

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))
from loss_overhead import PlainUpdate, learner  # noqa: E402


@pytest.mark.parametrize("algo", ["dqn", "vdn"])
def test_the_plain_update_steps_the_weights_as_the_learner_does(algo, tmp_path):
    agent, optimizer, minibatch = learner(algo, str(tmp_path))
    plain = PlainUpdate(agent, optimizer, minibatch)
    for _ in range(3):
        agent.update(minibatch.clone(), optimizer)
        plain()
    learned = dict(agent.policy[0].module.named_parameters())
    for name, parameter in plain.network.named_parameters():
        torch.testing.assert_close(parameter, learned[name], rtol=1e-4, atol=1e-6)


def test_a_plain_update_of_other_arithmetic_is_refused(tmp_path):
    """The learner's discount moves (as a change to its loss would): the plain update no
    longer computes its loss, and is not timed as if it did."""
    from torchrl.objectives import ValueEstimators

    agent, optimizer, minibatch = learner("dqn", str(tmp_path))
    agent.loss.make_value_estimator(ValueEstimators.TD0, gamma=0.5)
    with pytest.raises(AssertionError, match="is not the learner's"):
        PlainUpdate(agent, optimizer, minibatch)
